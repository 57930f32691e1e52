"""The hit map: a free disc on the planned path of every joint and the tip, hit at every swing
fraction, tracked by the MPC alone, with in-loop re-planning (the MPC, the MPC with a tenth
of its tip weight, :data:`~brachiation.config.LOW_TIP_WEIGHT`, and TVLQR), and by the
:class:`~brachiation.control.NMPC` (which re-optimises the rest of the swing at every update,
with no monitor and no re-planner).

A hit is *recovered* when, at the end of the last plan (the run's end: re-planned swings end
later than the nominal one), the tip is within :data:`RECOVERED_ERROR` of the bar and slower
than :data:`RECOVERED_SPEED` — the bar can be grasped.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np

from brachiation import plots
from brachiation._core import FreeBody, MonitorSettings, MPCSettings, TVLQRSettings
from brachiation.closedloop import track
from brachiation.config import LOW_TIP_WEIGHT, LOW_TIP_WEIGHT_ROW, Scenario
from brachiation.control import MPC, NMPC, TVLQR
from brachiation.experiments.common import out_dir, timed_by_the_clock, write_csv, write_json
from brachiation.experiments.executor import run_tasks
from brachiation.experiments.robustness import place_body
from brachiation.experiments.tracking import make_plan
from brachiation.planning import Plan, Planner
from brachiation.replan import MISS_SPEED, Replanner
from brachiation.runs import MISS_TOLERANCE

FRACTIONS = (0.25, 0.35, 0.45, 0.55, 0.65, 0.75)
CONTROLLERS = ("MPC", "MPC + re-planning", LOW_TIP_WEIGHT_ROW, "TVLQR + re-planning", "NMPC")
RECOVERED_ERROR = MISS_TOLERANCE
"""m: the paper's 2 cm, the tolerance a tracked run's status is judged by."""
RECOVERED_SPEED = MISS_SPEED
"""m/s: slow enough to close a gripper on the bar; the re-planner's outcome check uses the same
speed to decide that a plan still reaches the bar."""
COLUMNS = [
    "controller",
    "point",
    "fraction",
    "first_contact_s",
    "final_tip_error_mm",
    "final_tip_speed_m_s",
    "recovered",
    "replans",
    "replans_applied",
    "t_end_s",
]


def hit_cells(
    controller: str,
    plan_file: str,
    points: tuple,
    fractions: tuple,
    mass: float,
    radius: float,
    latency: float | None,
    mpc: MPCSettings | None = None,
    tvlqr: TVLQRSettings | None = None,
    monitor: MonitorSettings | None = None,
) -> list[dict]:
    """Every (point, fraction) hit of one controller (runs on a worker: one Planner and one
    Replanner, their NLPs built once, serve all the cells), with the scenario's settings of
    the MPC, TVLQR and the re-planner's monitor (``None``: the core's defaults)."""
    plan = Plan.load(plan_file)
    robot = plan.robot
    fine = plan.resample(0.001)
    replanner = None
    if controller.endswith("re-planning"):
        planner = Planner(robot, obstacles=plan.obstacles, margin=plan.margin, method=plan.method)
        replanner = Replanner(planner, plan.target, latency=latency, settings=monitor)
    rows = []
    for point in points:
        for frac in fractions:
            center = place_body(robot, fine, frac * plan.T, radius, point)
            if controller.startswith("TVLQR"):
                ctrl = TVLQR(robot, plan, settings=tvlqr)
            elif controller == "NMPC":
                ctrl = NMPC(robot, plan.target, obstacles=plan.obstacles, mpc=mpc)
            elif controller == LOW_TIP_WEIGHT_ROW:
                ctrl = MPC(robot, W=LOW_TIP_WEIGHT, settings=mpc)
            else:
                ctrl = MPC(robot, settings=mpc)
            body = FreeBody(center=center, radius=radius, mass=mass)
            run = track(robot, plan, controller=ctrl, bodies=[body], replan=replanner)
            err = float(np.linalg.norm(run.tip_error[-1]))
            speed = float(np.linalg.norm(robot.tip_velocity(run.q[-1], run.qd[-1])))
            hits = [c.t for c in run.contacts]
            rows.append(
                {
                    "controller": controller,
                    "point": point,
                    "fraction": frac,
                    "first_contact_s": min(hits) if hits else float("nan"),
                    "final_tip_error_mm": 1e3 * err,
                    "final_tip_speed_m_s": speed,
                    "recovered": err < RECOVERED_ERROR and speed < RECOVERED_SPEED,
                    "replans": len(run.replans),
                    "replans_applied": sum(r.t_applied is not None for r in run.replans),
                    "t_end_s": float(run.t[-1]),
                    "solve_times_s": [r.solve_time for r in run.replans],
                }
            )
    return rows


def hit_map(
    sc: Scenario,
    out: str | Path,
    *,
    controllers=CONTROLLERS,
    fractions=FRACTIONS,
    points=None,
    mass: float = 0.4,
    radius: float = 0.05,
    latency: float | None = None,
    workers: int = 2,
    scheduler: str | None = None,
    quiet: bool = False,
) -> dict:
    """Runs the map (``points``: joint indices 1…n, n = the tip; default all) and writes
    ``hitmap.csv``, ``hitmap.png`` and ``metrics.json`` (recovered counts per controller and
    the re-plan solve times) to ``out``. ``latency`` is the re-planner's (``None``: measured
    solve times; the re-planning controllers then run one at a time on a local executor).
    The controllers and the monitor take the scenario's settings (``sc.mpc``, ``sc.tvlqr``,
    ``sc.monitor``; the low-tip-weight row sets ``W`` on top of ``sc.mpc``).
    ``workers`` local processes or the Dask cluster at ``scheduler`` run the controllers."""
    out = out_dir(out)
    say = (lambda *a: None) if quiet else print
    plan = make_plan(sc)
    points = tuple(range(1, sc.robot.n + 1)) if points is None else tuple(points)
    with tempfile.TemporaryDirectory() as tmp:
        plan_file = str(plan.save(Path(tmp) / "plan.npz"))
        settings = (sc.mpc, sc.tvlqr, sc.monitor)
        tasks = [
            (c, plan_file, points, tuple(fractions), mass, radius, latency, *settings)
            for c in controllers
        ]
        # Re-planning with measured latencies times its solves on the wall clock: those rows
        # run alone (two at once recovered 21–23 hits where one alone recovers 22–24).
        results = run_tasks(
            hit_cells,
            tasks,
            workers=workers,
            scheduler=scheduler,
            alone=timed_by_the_clock if latency is None else None,
        )
    rows = [r for rs in results for r in rs]
    write_csv(out / "hitmap.csv", rows, COLUMNS)
    summary = {}
    for c in controllers:
        mine = [r for r in rows if r["controller"] == c]
        times = [t for r in mine for t in r["solve_times_s"]]
        summary[c] = {
            "recovered": sum(r["recovered"] for r in mine),
            "hits": len(mine),
            "replans": sum(r["replans"] for r in mine),
            "replan_solve_median_s": float(np.median(times)) if times else None,
            "replan_solve_p95_s": float(np.percentile(times, 95)) if times else None,
        }
        say(f"{c:>20}: {summary[c]['recovered']} of {summary[c]['hits']} hits recovered")
    fig = plots.hit_map(rows, controllers, points, fractions)
    plots.save(fig, out / "hitmap.png")
    result = {
        "recovered_error_m": RECOVERED_ERROR,
        "recovered_speed_m_s": RECOVERED_SPEED,
        "mass_kg": mass,
        "radius_m": radius,
        "latency_s": latency,
        "controllers": summary,
        "cells": rows,
    }
    write_json(out / "metrics.json", result)
    return result
