"""Re-planning speed from the hit map's post-impact states, warm against cold.

Scenario: the paper's tracking swing (q0 = [-2.35, 0, -1.55, 0], target (0.8, 0)); a free
0.4 kg disc (radius 0.05 m) on the planned path of each joint and the tip, hit at 25 … 75 % of
the swing, tracked by the MPC alone; the post-impact state is the one 20 ms after the first
contact (the issue's reference). From each state, timed (wall clock):

- **warm**: ``Replanner.solve`` — the free-time re-plan the loop runs (trapezoidal twin planner,
  warm-started from the rest of the plan, NLPs built once beforehand), median of
  ``--repeats`` solves per state;
- **rust**: ``Replanner(solver="rust")`` — the Rust swing solver (box-FDDP in an augmented
  Lagrangian) on the RK4 transcription, same knots, bounds and checks, median of ``--repeats``;
  also its core solve alone (the ``SwingSolver.solve`` call, without the Python checks) and its
  DDP iterations;
- **same transcription**: the IPOPT re-plan on the RK4 transcription without approach window
  (``Replanner(method="rk4", approach=None)``), once per state: the cost the Rust solver must
  reach (within 1 %) where both converge;
- **cold**: ``br.plan(robot, q, target, qd0=qd, T="free", T_bounds=…)`` with the same bounds —
  a fresh Planner and every initial guess, as a user without a re-planner would do (once per
  state: it takes seconds).

All warm solves run first, then the cold plans (a cold plan between two warm solves slowed
them). Prints the medians, the p95 and the cold/warm ratios, and writes
``benchmarks/results/replan.json``. With ``--hitmap`` it then runs the hit map
(``brachiation robustness --map``: MPC, MPC + re-planning, MPC with W = 1e5 + re-planning,
TVLQR + re-planning and NMPC, measured latencies, the re-planning rows one at a time)
``--map-runs`` times (3) and writes ``benchmarks/results/hitmap.json``: the cells of the first
run and the recovered counts of every run (``--hitmap-only``: the map alone).
Run: ``python benchmarks/bench_replan.py [--quick] [--hitmap | --hitmap-only]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import numpy as np

import brachiation as br
from brachiation.experiments.robustness import post_impact_state

Q0 = np.array([-2.35, 0.0, -1.55, 0.0])
TARGET = (0.8, 0.0)
FRACTIONS = (0.25, 0.35, 0.45, 0.55, 0.65, 0.75)
RESULTS = Path(__file__).parent / "results" / "replan.json"
HITMAP = Path(__file__).parent / "results" / "hitmap.json"


def post_impact_states(robot, plan, points, fractions):
    """``(label, t, q, qd)`` 20 ms after the first contact of each hit (MPC alone)."""
    out = []
    for point in points:
        for frac in fractions:
            state = post_impact_state(robot, plan, frac, point)
            if state is not None:
                out.append((f"point {point} at {frac:.2f}", *state))
    return out


def hit_maps(args) -> None:
    """The hit map ``--map-runs`` times; writes ``hitmap.json``."""
    import tempfile

    from brachiation.config import load
    from brachiation.experiments.hitmap import hit_map

    # The counts vary from run to run (measured solve times decide where each re-plan starts
    # and whether it arrives in time): the map is run --map-runs times, the cells of the first
    # run are stored, and every run's counts.
    runs = []
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(args.map_runs):
            runs.append(hit_map(load(None), tmp, workers=args.workers, quiet=bool(runs)))
    res = runs[0]
    res["runs"] = [{c: r["controllers"][c]["recovered"] for c in r["controllers"]} for r in runs]
    machine = {"cpus": os.cpu_count(), "load_1min": os.getloadavg()[0]}
    HITMAP.write_text(json.dumps({"machine": machine, **res}, indent=1) + "\n")


def replan_times(args) -> None:
    """Warm re-plans (``--repeats`` each, median) from every post-impact state, then the cold
    plans: all warm solves first, so that no cold plan (a fresh Planner building its NLPs)
    runs between two of them; writes ``replan.json``."""
    robot = br.Robot.paper()
    planner = br.Planner(robot, method="paper")
    plan = planner.solve(Q0, TARGET)
    points = (robot.n,) if args.quick else tuple(range(1, robot.n + 1))
    fractions = (0.35, 0.55) if args.quick else FRACTIONS
    repeats = 1 if args.quick else args.repeats
    states = post_impact_states(robot, plan, points, fractions)
    rp = br.Replanner(planner, TARGET)
    t0 = time.perf_counter()
    rp.reset(plan)
    build = time.perf_counter() - t0
    rows = []
    rust = br.Replanner(planner, TARGET, solver="rust")
    rust.reset(plan)
    core_times = []
    solve_core = rust._swing.solve

    def timed_core(*a, **k):
        t1 = time.perf_counter()
        out = solve_core(*a, **k)
        core_times.append(time.perf_counter() - t1)
        return out

    rust._swing = type("Timed", (), {"solve": staticmethod(timed_core)})()
    same = br.Replanner(planner, TARGET, method="rk4", approach=None, time_limit=5.0)
    same.reset(plan)
    for label, t, q, qd in states:
        warm, ok = [], True
        for _ in range(repeats):
            r = rp.solve(t, q, qd)
            warm.append(r.solve_time)
            ok = ok and r.success
        rows.append(
            {
                "state": label,
                "t_s": t,
                "warm_s": statistics.median(warm),
                "warm_success": ok,
                "warm_iterations": int(r.plan.iterations) if r.plan is not None else None,
            }
        )
        times, core, rok = [], [], True
        for _ in range(repeats):
            core_times.clear()
            r = rust.solve(t, q, qd)
            times.append(r.solve_time)
            core.append(sum(core_times))
            rok = rok and r.success
        ref = same.solve(t, q, qd)
        rows[-1].update(
            rust_s=statistics.median(times),
            rust_core_s=statistics.median(core),
            rust_success=rok,
            rust_iterations=int(r.plan.iterations) if r.plan is not None else None,
            rust_cost=float(r.plan.cost) if r.plan is not None else None,
            rk4_ipopt_s=ref.solve_time,
            rk4_ipopt_success=ref.success,
            rk4_ipopt_cost=float(ref.plan.cost) if ref.plan is not None else None,
        )
        print(
            f"{label:>20}: warm {rows[-1]['warm_s'] * 1e3:6.1f} ms (ok={ok}), rust "
            f"{rows[-1]['rust_s'] * 1e3:5.1f} ms (core {rows[-1]['rust_core_s'] * 1e3:5.1f}, "
            f"{rows[-1]['rust_iterations']} it, ok={rok})",
            flush=True,
        )
    if not args.no_cold:
        for row, (label, t, q, qd) in zip(rows, states, strict=True):
            lo, _, hi = rp.swing_time(t, q)  # the re-planner's own bounds
            t1 = time.perf_counter()
            try:
                br.plan(robot, q, TARGET, qd0=qd, T="free", T_bounds=(lo, hi), method="paper")
                cold_ok = True
            except br.PlanningError:
                cold_ok = False
            row.update(cold_s=time.perf_counter() - t1, cold_success=cold_ok)
            row["ratio"] = row["cold_s"] / row["warm_s"]
            print(f"{label:>20}: cold {row['cold_s'] * 1e3:8.1f} ms (ok={cold_ok})", flush=True)
    warm = np.array([r["warm_s"] for r in rows])
    summary = {
        "states": len(rows),
        "nlp_build_s": build,
        "warm_median_s": float(np.median(warm)),
        "warm_p95_s": float(np.percentile(warm, 95)),
        "warm_success": int(sum(r["warm_success"] for r in rows)),
    }
    rust_t = np.array([r["rust_s"] for r in rows])
    core_t = np.array([r["rust_core_s"] for r in rows])
    both = [r for r in rows if r["rust_success"] and r["rk4_ipopt_success"]]
    gaps = [abs(r["rust_cost"] / r["rk4_ipopt_cost"] - 1) for r in both]
    summary.update(
        rust_median_s=float(np.median(rust_t)),
        rust_p95_s=float(np.percentile(rust_t, 95)),
        rust_core_median_s=float(np.median(core_t)),
        rust_core_p95_s=float(np.percentile(core_t, 95)),
        rust_success=int(sum(r["rust_success"] for r in rows)),
        rust_iterations_median=float(np.median([r["rust_iterations"] or 0 for r in rows])),
        p95_ratio_ipopt_over_rust=float(np.percentile(warm, 95) / np.percentile(rust_t, 95)),
        rk4_ipopt_median_s=float(np.median([r["rk4_ipopt_s"] for r in rows])),
        rk4_ipopt_success=int(sum(r["rk4_ipopt_success"] for r in rows)),
        cost_gap_max=float(max(gaps)) if gaps else None,
        cost_gap_states=len(both),
    )
    if not args.no_cold:
        cold = np.array([r["cold_s"] for r in rows])
        summary.update(
            cold_median_s=float(np.median(cold)),
            cold_success=int(sum(r["cold_success"] for r in rows)),
            ratio_of_medians=float(np.median(cold) / np.median(warm)),
            ratio_min=float(min(r["ratio"] for r in rows)),
        )
    print(json.dumps(summary, indent=1))
    if not args.quick:
        RESULTS.parent.mkdir(parents=True, exist_ok=True)
        machine = {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_1min": os.getloadavg()[0],
        }
        RESULTS.write_text(
            json.dumps({"machine": machine, "summary": summary, "rows": rows}, indent=1) + "\n"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true", help="two states, one repeat (smoke run)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--no-cold", action="store_true", help="skip the cold plans")
    ap.add_argument("--hitmap", action="store_true", help="also run the hit map (after)")
    ap.add_argument(
        "--hitmap-only", action="store_true", help="the hit map alone (replan.json kept)"
    )
    ap.add_argument(
        "--workers", type=int, default=2, help="hit map worker processes (re-planning rows alone)"
    )
    ap.add_argument("--map-runs", type=int, default=3, help="hit map repetitions (3)")
    args = ap.parse_args()
    # The re-plan times first: run after the hit map (whose re-planning rows run in this
    # process) the same solves once read a p95 of 53 ms against 40.
    if not args.hitmap_only:
        replan_times(args)
    if args.hitmap or args.hitmap_only:
        hit_maps(args)


if __name__ == "__main__":
    main()
