"""The nonlinear MPC in the loop: its update times and outcomes on the hit map, side by side
with the re-planners, and the counts under load.

Scenario: the hit map's (``brachiation robustness --map``): the paper's tracking swing, a free
0.4 kg disc (radius 0.05 m) on the planned path of each joint and the tip, hit at 25 … 75 % of
the swing; ``br.NMPC`` with its defaults (5 ms updates of one box-FDDP iteration, the linear
MPC at 1 kHz in between). Measured:

- **updates**: the wall time of every NMPC update (shift + iteration + hand-over, timed inside
  the core) over the nominal swing and the 24 hit runs: median, p99, max;
- **outcomes**: hits recovered (the hit map's criterion: within 2 cm of the bar and slower
  than 0.1 m/s at the run's end) and caught with ``grasp=br.Bar(target)``; for each loss, the
  physical check: a cold IPOPT plan (``br.plan``, free time in [0.2, 2] s, every initial
  guess) from the state 1 ms after the contact, with the motors' full limits and with the
  NMPC's torque headroom;
- **side by side**: from each NMPC hit run's state 20 ms after the first contact, the warm
  IPOPT re-plan (``br.Replanner``, NLPs built once) and the Rust one (``solver="rust"``), their
  solve times (median, p95) against the NMPC update's p99;
- **load** (``--loads``, default 0 1 2 3 4 busy processes on this 2-core machine): the NMPC
  row and the IPOPT "MPC + re-planning" row (measured latencies) of the hit map at each load,
  their recovered counts.

Prints the table and writes ``benchmarks/results/nmpc.json`` (with ``provenance.stamp``).
Run: ``python benchmarks/bench_nmpc.py [--quick]`` (``--quick``: the tip's row, no load runs).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import platform
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import brachiation as br
from brachiation._core import FreeBody
from brachiation.config import load as load_scenario
from brachiation.experiments.hitmap import FRACTIONS, RECOVERED_ERROR, RECOVERED_SPEED, hit_cells
from brachiation.experiments.robustness import place_body
from brachiation.experiments.tracking import make_plan
from provenance import load, speed_probe, stamp

RESULTS = Path(__file__).parent / "results" / "nmpc.json"
MASS, RADIUS = 0.4, 0.05


def percentile(xs, p: float) -> float:
    return float(np.percentile(np.asarray(xs), p))


def outcome(robot, run) -> tuple[float, float]:
    """Final tip error (m) and speed (m/s)."""
    err = float(np.linalg.norm(run.tip_error[-1]))
    return err, float(np.linalg.norm(robot.tip_velocity(run.q[-1], run.qd[-1])))


def state_after(run, t: float):
    k = min(round(t / run.dt), len(run.t) - 1)
    return float(run.t[k]), run.q[k].copy(), run.qd[k].copy()


def cold_landing(robot, state, target, scale: float) -> dict:
    """A cold IPOPT plan from ``state`` with the torque limits times ``scale``."""
    _, q, qd = state
    d = robot.to_dict()
    d["torque_limit"] = [scale * v for v in d["torque_limit"]]
    weaker = br.Robot.from_dict(d)
    try:
        p = br.plan(weaker, q, target, qd0=qd, T="free", T_bounds=(0.2, 2.0))
    except br.BrachiationError as e:
        return {"torque_scale": scale, "feasible": False, "status": str(e)[:300]}
    peak = np.abs(p.tau).max(axis=0) / np.asarray(weaker.torque_limit)
    return {
        "torque_scale": scale,
        "feasible": True,
        "T_s": float(p.T),
        "peak_torque_over_limit": peak.round(4).tolist(),
    }


def nmpc_cells(plan, points, fractions) -> tuple[list[dict], list[float]]:
    """Every hit tracked by the NMPC, without and with ``grasp=``; the update wall times."""
    robot = plan.robot
    fine = plan.resample(0.001)
    rows, walls = [], []
    for point in points:
        for frac in fractions:
            center = place_body(robot, fine, frac * plan.T, RADIUS, point)
            row = {"point": point, "fraction": frac}
            for grasp in (None, br.Bar(plan.target)):
                ctrl = br.NMPC(robot, plan.target, obstacles=plan.obstacles)
                body = FreeBody(center=center, radius=RADIUS, mass=MASS)
                run = br.track(robot, plan, controller=ctrl, bodies=[body], grasp=grasp)
                if grasp is None:
                    walls += ctrl.updates[:, 1].tolist()
                    err, speed = outcome(robot, run)
                    hit = run.contacts[0].t if run.contacts else None
                    row.update(
                        first_contact_s=hit,
                        final_tip_error_mm=1e3 * err,
                        final_tip_speed_m_s=speed,
                        recovered=err < RECOVERED_ERROR and speed < RECOVERED_SPEED,
                        swing_end_s=ctrl.swing_end,
                        updates=len(ctrl.updates),
                    )
                    row["_after_1ms"] = None if hit is None else state_after(run, hit + 0.001)
                    row["_after_20ms"] = None if hit is None else state_after(run, hit + 0.02)
                else:
                    row.update(caught=bool(run.grasp.caught), catch_speed_m_s=run.grasp.speed)
            rows.append(row)
    return rows, walls


def replans(plan, rows) -> dict:
    """IPOPT and Rust warm re-plans from the NMPC runs' states 20 ms after the contact."""
    robot = plan.robot
    planner = br.Planner(robot, obstacles=plan.obstacles, margin=plan.margin, method=plan.method)
    out = {}
    for solver in ("ipopt", "rust"):
        rp = br.Replanner(planner, plan.target, solver=solver)
        rp.reset(plan)
        times, ok = [], 0
        for row in rows:
            if row["_after_20ms"] is None:
                continue
            r = rp.solve(*row["_after_20ms"])
            times.append(r.solve_time)
            ok += bool(r.success)
        out[solver] = {
            "states": len(times),
            "verified": ok,
            "median_s": statistics.median(times),
            "p95_s": percentile(times, 95),
            "max_s": max(times),
        }
    return out


def _busy(stop) -> None:
    while not stop.is_set():
        sum(i * i for i in range(10_000))


def under_load(plan_file: str, loads, points, fractions) -> list[dict]:
    """The NMPC and the IPOPT re-planning rows of the hit map with ``k`` busy processes."""
    out = []
    for k in loads:
        stop = mp.Event()
        procs = [mp.Process(target=_busy, args=(stop,), daemon=True) for _ in range(k)]
        for p in procs:
            p.start()
        try:
            counts = {}
            for c in ("NMPC", "MPC + re-planning"):
                cells = hit_cells(c, plan_file, points, fractions, MASS, RADIUS, None)
                counts[c] = sum(r["recovered"] for r in cells)
            out.append({"busy_processes": k, "load_1min": load()[0], "recovered": counts})
            print(f"  load: {k} busy processes → {counts}")
        finally:
            stop.set()
            for p in procs:
                p.join()
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="the tip's row only, no load runs")
    ap.add_argument("--loads", type=int, nargs="*", default=[0, 1, 2, 3, 4])
    args = ap.parse_args()
    load_before, probe_before = load(), speed_probe()
    plan = make_plan(load_scenario(None))
    robot = plan.robot
    points = (robot.n,) if args.quick else tuple(range(1, robot.n + 1))
    fractions = (0.45, 0.75) if args.quick else FRACTIONS

    nominal = br.NMPC(robot, plan.target, obstacles=plan.obstacles)
    run = br.track(robot, plan, controller=nominal)
    err, speed = outcome(robot, run)
    t0 = time.perf_counter()
    rows, walls = nmpc_cells(plan, points, fractions)
    cells_wall = time.perf_counter() - t0
    walls = nominal.updates[:, 1].tolist() + walls
    losses = []
    for row in rows:
        if not row["recovered"] and row["_after_1ms"] is not None:
            st = row["_after_1ms"]
            checks = [cold_landing(robot, st, plan.target, s) for s in (1.0, 0.8)]
            losses.append({"point": row["point"], "fraction": row["fraction"], "cold": checks})
    side = replans(plan, rows)
    for row in rows:
        del row["_after_1ms"], row["_after_20ms"]
    loads = []
    if not args.quick and args.loads:
        with tempfile.TemporaryDirectory() as tmp:
            plan_file = str(plan.save(Path(tmp) / "plan.npz"))
            loads = under_load(plan_file, args.loads, points, fractions)
    p99 = percentile(walls, 99)
    result = {
        "machine": {"cpus": mp.cpu_count(), "python": platform.python_version()},
        "scenario": "hit map: paper tracking swing, 0.4 kg disc r = 0.05 m",
        "settings": nominal.options,
        "nominal": {
            "final_tip_error_mm": 1e3 * err,
            "final_tip_speed_m_s": speed,
            "swing_end_s": nominal.swing_end,
            "plan_T_s": plan.T,
        },
        "updates": {
            "count": len(walls),
            "median_s": statistics.median(walls),
            "p99_s": p99,
            "max_s": max(walls),
            "rate_hz": 1.0 / nominal.options["period"],
        },
        "hits": len(rows),
        "recovered": sum(r["recovered"] for r in rows),
        "caught_with_grasp": sum(r["caught"] for r in rows),
        "cells_wall_s": cells_wall,
        "losses": losses,
        "replan": side,
        "ipopt_p95_over_update_p99": side["ipopt"]["p95_s"] / p99,
        "load_runs": loads,
        "cells": rows,
        "quick": args.quick,
    }
    result["provenance"] = stamp(load_before, probe_before)
    print(
        f"nominal: tip {1e3 * err:.3f} mm, {speed:.3f} m/s, end {nominal.swing_end:.3f} s "
        f"(plan {plan.T:.3f} s)"
    )
    u = result["updates"]
    print(
        f"NMPC update over {u['count']} updates: median {1e3 * u['median_s']:.3f} ms, "
        f"p99 {1e3 * p99:.3f} ms, max {1e3 * u['max_s']:.3f} ms"
    )
    for s, v in side.items():
        print(
            f"re-plan {s:>5} from the same {v['states']} states: median "
            f"{1e3 * v['median_s']:.1f} ms, p95 {1e3 * v['p95_s']:.1f} ms "
            f"({v['verified']} verified); p95 / NMPC update p99 = {v['p95_s'] / p99:.0f}×"
        )
    print(
        f"hits: {result['recovered']} of {len(rows)} recovered, "
        f"{result['caught_with_grasp']} caught with grasp="
    )
    for loss in losses:
        print(f"  lost: point {loss['point']} at {loss['fraction']:.2f}: {loss['cold']}")
    if not args.quick:
        RESULTS.write_text(json.dumps(result, indent=1) + "\n")
        print(f"wrote {RESULTS}")


if __name__ == "__main__":
    main()
