"""The paper's tracking experiment (Section V-B) and the main job of ``brachiation demo``."""

from __future__ import annotations

import time
from pathlib import Path

from brachiation import planning, plots
from brachiation.closedloop import track
from brachiation.config import Scenario
from brachiation.control import MPC
from brachiation.experiments.common import out_dir, plan_metrics, run_metrics, write_json


def make_plan(sc: Scenario, *, obstacles=None):
    """Plans the scenario's swing (``obstacles=None``: the scenario's own)."""
    obstacles = sc.obstacles if obstacles is None else obstacles
    return planning.plan(
        sc.robot,
        list(sc.q0),
        list(sc.target),
        T=sc.T,
        qd0=None if sc.qd0 is None else list(sc.qd0),
        obstacles=tuple(obstacles),
        dt=sc.dt,
        method=sc.method,
        margin=sc.margin,
    )


def make_mpc(sc: Scenario):
    return MPC(sc.robot, settings=sc.mpc)


def demo(sc: Scenario, out: str | Path, *, quiet: bool = False) -> dict:
    """Plan, track with the MPC at 1 kHz, print and write metrics, arrays and figures."""
    out = out_dir(out)
    say = (lambda *a: None) if quiet else print
    t0 = time.perf_counter()
    p = make_plan(sc)
    say(
        f"plan: T = {p.T:.3f} s, {len(p.t)} knots, cost {p.cost:.1f}, E = {p.energy:.3f} J, "
        f"E_abs = {p.energy_abs:.3f} J, tau in [{p.tau.min():.2f}, {p.tau.max():.2f}] N·m, "
        f"solved in {1e3 * p.solve_time:.0f} ms ({p.status})"
    )
    run = track(sc.robot, p, controller=make_mpc(sc), dt=0.001)
    m = run_metrics(run)
    ex, ey = m["final_tip_error_m"]
    say(
        f"track (MPC, 1 kHz): final tip error ({1e3 * ex:+.2f}, {1e3 * ey:+.2f}) mm, "
        f"E = {run.energy:.3f} J, E_abs = {run.energy_abs:.3f} J, "
        f"tau in [{m['tau_min_Nm']:.2f}, {m['tau_max_Nm']:.2f}] N·m, "
        f"MPC step median {m['solve_time_median_us']:.0f} µs, p99 {m['solve_time_p99_us']:.0f} µs, "
        f"fallbacks {m['fallbacks']}, status {run.status}"
    )
    metrics = {
        "scenario": {"q0": sc.q0, "target": sc.target, "dt": sc.dt, "method": sc.method},
        "plan": plan_metrics(p),
        "run": m,
        "wall_time_s": time.perf_counter() - t0,
    }
    write_json(out / "metrics.json", metrics)
    p.save(out / "plan.npz")
    run.save(out / "run.npz")
    ref = p.resample(0.001)
    plots.save(
        plots.stick_diagram(
            sc.robot,
            run.q,
            target=sc.target,
            tip_ref=ref.tip,
            tip_path=run.tip,
            title="Tracking swing (MPC at 1 kHz)",
        ),
        out / "stick.png",
    )
    plots.save(plots.tip_tracking(run, p, title="Tip tracking"), out / "tip_tracking.png")
    plots.save(plots.joints(p, run, title="Joint space: plan vs run"), out / "joints.png")
    say(f"wrote {out}/metrics.json, plan.npz, run.npz, stick.png, tip_tracking.png, joints.png")
    return metrics
