"""The paper's obstacle-avoidance experiment (Section V-C): plans without and with the disc
constraint, both tracked by the MPC, clearances on the 1 ms trajectories."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from brachiation import plots
from brachiation._core import Obstacle, Robot
from brachiation.closedloop import Push, track
from brachiation.config import AVOID_OBSTACLE, AVOID_TARGET, LOW_TIP_WEIGHT, PAPER_Q0, Scenario
from brachiation.control import MPC
from brachiation.experiments.common import out_dir, plan_metrics, run_metrics, write_json
from brachiation.experiments.tracking import make_mpc, make_plan
from brachiation.planning import Planner


def default_scenario(sc: Scenario | None = None) -> Scenario:
    """The paper's obstacle scenario: target (0.5, 0), disc r = 0.1 m at (0.55, −0.2), on top
    of ``sc``'s robot and settings (``None``: the paper's). Command-line flags and config keys
    are applied on top of this scenario, so an explicit target (even (0.8, 0)) wins."""
    sc = sc or Scenario()
    disc = Obstacle(center=AVOID_OBSTACLE[0], radius=AVOID_OBSTACLE[1])
    return replace(sc, target=AVOID_TARGET, obstacles=(disc,))


def avoid(sc: Scenario, out: str | Path, *, quiet: bool = False) -> dict:
    out = out_dir(out)
    say = (lambda *a: None) if quiet else print
    obstacles = list(sc.obstacles)
    results, runs, plans = {}, {}, {}
    for name, obs in (("without avoidance", ()), ("with avoidance", tuple(obstacles))):
        p = make_plan(sc, obstacles=obs)
        fine = p.resample(0.001)
        c_plan = sc.robot.clearance(fine.q, obstacles)
        run = track(sc.robot, p, controller=make_mpc(sc), dt=0.001)
        c_run = sc.robot.clearance(run.q, obstacles)
        plans[name], runs[name] = p, run
        results[name] = {
            "plan": plan_metrics(p),
            "run": run_metrics(run),
            "plan_min_clearance_m": float(np.min(c_plan)),
            "run_min_clearance_m": float(np.min(c_run)),
            "clearance_plan": c_plan,
            "clearance_run": c_run,
        }
        tag = name.split()[0]
        p.save(out / f"plan_{tag}.npz")
        # Drawn with the disc although the run was not simulated against it (no walls).
        replace(run, obstacles=list(obstacles)).save(out / f"run_{tag}.npz")
        say(
            f"{name}: E = {p.energy:.3f} J (E_abs {p.energy_abs:.3f} J), min clearance plan "
            f"{1e3 * np.min(c_plan):+.1f} mm, tracked run {1e3 * np.min(c_run):+.1f} mm, "
            f"final tip error {1e3 * np.linalg.norm(run.tip_error[-1]):.2f} mm"
        )
    for name, p in plans.items():
        fig = plots.stick_diagram(
            sc.robot,
            runs[name].q,
            target=sc.target,
            obstacles=obstacles,
            tip_ref=p.resample(0.001).tip,
            tip_path=runs[name].tip,
            title=f"Obstacle scenario, {name}",
        )
        plots.save(fig, out / f"stick_{name.split()[0]}.png")
    t = runs["with avoidance"].t
    fig = plots.clearance(
        t,
        {
            "without avoidance (run)": results["without avoidance"]["clearance_run"],
            "with avoidance (run)": results["with avoidance"]["clearance_run"],
        },
        margin=sc.margin,
        title="Clearance between links and obstacle",
    )
    plots.save(fig, out / "clearance.png")
    summary = {
        k: {kk: vv for kk, vv in v.items() if not kk.startswith("clearance_")}
        for k, v in results.items()
    }
    write_json(out / "metrics.json", summary)
    return summary


def push_trials(
    robot=None,
    *,
    runs: int = 30,
    seed: int = 0,
    force: tuple[float, float] = (10.0, 40.0),
    push_duration: float = 0.01,
    mpc_options: dict | None = None,
    tip_weight: float = LOW_TIP_WEIGHT,
) -> dict:
    """Pushes during the avoidance swing, tracked by the MPC without and with clearance rows,
    and with the rows and a lower tip weight.

    The paper's avoidance scenario (``q0 = [−2.35, 0, −1.55, 0]``, target (0.5, 0), disc of
    radius 0.1 m at (0.55, −0.2)), planned around the disc by ``Planner(robot,
    obstacles=[disc]).solve``. Run ``i`` (seeded by ``seed + i``) gets one :class:`Push` of
    uniform magnitude in ``force`` N, uniform direction, ``push_duration`` s long, on a uniform
    random link (at its centre of mass), at a uniform time in ``[0, t_closest)`` (``t_closest``:
    the planned closest approach, from the 1 ms resampled plan). The disc is a wall of the plant
    (``track(..., obstacles=[disc])``); a run *touches* when it records any contact event.
    Every controller sees the same pushes; ``mpc_options`` go to both MPCs with rows
    (``obstacles=[disc]`` is added). The third, ``"mpc_rows_w"``, also has ``W = tip_weight``
    (1/m², default :data:`~brachiation.config.LOW_TIP_WEIGHT` = 1e5, a tenth of the MPC's
    default): clearance belongs to the whole
    configuration, and the default tip weight lets the configuration drift from the plan while
    the tip tracks (joint errors of 0.16 rad on the nominal tracking swing, over 1 rad after a
    push on link 4 early in this swing), toward the disc faster than the 20 ms horizon's rows
    can turn it back.

    Returns a dict: ``scenario``, ``t_closest_s``, ``plan_min_clearance_m``, ``tip_weight``,
    per controller (``"mpc"``, ``"mpc_rows"``, ``"mpc_rows_w"``) ``touches`` (runs with
    contact), ``min_clearance_m`` (per run, link–disc surface distance, m),
    ``final_tip_error_m`` (per run, norm), ``fallbacks``, ``step_median_us``, ``step_p99_us``
    (controller step wall time over all runs), and
    ``pushes`` (per run: ``t`` s, ``link``, ``force`` N).
    """
    robot = robot or Robot.paper()
    disc = Obstacle(center=AVOID_OBSTACLE[0], radius=AVOID_OBSTACLE[1])
    planner = Planner(robot, obstacles=[disc], method=Scenario.method)  # the paper's
    plan = planner.solve(list(PAPER_Q0), AVOID_TARGET)
    fine = plan.resample(0.001)
    c_plan = robot.clearance(fine.q, [disc])
    t_closest = float(fine.t[int(np.argmin(c_plan))] - fine.t[0])
    pushes = []
    for i in range(runs):
        rng = np.random.default_rng(seed + i)
        mag = rng.uniform(*force)
        ang = rng.uniform(0.0, 2.0 * np.pi)
        pushes.append(
            Push(
                t=float(rng.uniform(0.0, t_closest)),
                link=int(rng.integers(robot.n)),
                force=(float(mag * np.cos(ang)), float(mag * np.sin(ang))),
                duration=push_duration,
            )
        )
    controllers = {
        "mpc": lambda: MPC(robot),
        "mpc_rows": lambda: MPC(robot, obstacles=[disc], **(mpc_options or {})),
        "mpc_rows_w": lambda: MPC(robot, obstacles=[disc], W=tip_weight, **(mpc_options or {})),
    }
    out: dict = {
        "scenario": (
            "paper robot, q0=[-2.35,0,-1.55,0] -> (0.5,0), disc r=0.1 m at (0.55,-0.2) as a "
            "plant wall, plan around it (Planner(obstacles=[disc])), MPC and RK4 plant at 1 kHz"
        ),
        "t_closest_s": t_closest,
        "tip_weight": tip_weight,
        "plan_min_clearance_m": float(np.min(c_plan)),
        "pushes": [{"t": p.t, "link": p.link, "force": list(p.force)} for p in pushes],
    }
    for name, make in controllers.items():
        touched, clear, err, times, fallbacks = [], [], [], [], 0
        for p in pushes:
            run = track(robot, plan, controller=make(), obstacles=[disc], pushes=[p])
            touched.append(bool(run.contacts))
            clear.append(float(np.min(robot.clearance(run.q, [disc]))))
            err.append(float(np.linalg.norm(run.tip_error[-1])))
            times.append(np.asarray(run.solve_times))
            fallbacks += int(run.fallbacks)
        st = np.concatenate(times) * 1e6
        out[name] = {
            "touches": int(sum(touched)),
            "runs": runs,
            "touched": touched,
            "min_clearance_m": clear,
            "final_tip_error_m": err,
            "fallbacks": fallbacks,
            "step_median_us": float(np.median(st)),
            "step_p99_us": float(np.percentile(st, 99)),
        }
    return out
