"""The paper's obstacle-avoidance experiment (Section V-C): plans without and with the disc
constraint, both tracked by the MPC, clearances on the 1 ms trajectories."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from brachiation import plots
from brachiation._core import Obstacle
from brachiation.config import AVOID_OBSTACLE, AVOID_TARGET, Scenario
from brachiation.experiments.common import out_dir, plan_metrics, run_metrics, write_json
from brachiation.experiments.tracking import make_mpc, make_plan


def default_scenario(sc: Scenario | None = None) -> Scenario:
    """The paper's obstacle scenario: target (0.5, 0), disc r = 0.1 m at (0.55, −0.2), on top
    of ``sc``'s robot and settings (``None``: the paper's). Command-line flags and config keys
    are applied on top of this scenario, so an explicit target (even (0.8, 0)) wins."""
    sc = sc or Scenario()
    disc = Obstacle(center=AVOID_OBSTACLE[0], radius=AVOID_OBSTACLE[1])
    return replace(sc, target=AVOID_TARGET, obstacles=(disc,))


def avoid(sc: Scenario, out: str | Path, *, quiet: bool = False) -> dict:
    from brachiation.closedloop import track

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
