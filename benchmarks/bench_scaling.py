"""How the cost grows with the robot: chains of n = 2, 3, 4, 6, 8, 12 links.

Each chain keeps the paper's robot's totals — 1.42 m long, 1.82 kg, equal links (uniform rods:
COM at the middle, inertia m·L²/12), torque limit 5 N·m — and the tracking scenario's shape:
link 1 at −2.35 rad, the chain folded by −1.55 rad at its middle joint, target (0.8, 0). Per n:

- rollout µs per RK4 step (``simulate``, 2000 steps of 1 ms, best of 5);
- MPC step median and p99 (µs) over the closed-loop swing at 1 kHz (default MPC);
- first plan (NLP build + all guesses) and warm re-plan (from the first plan) wall times;
- the Rust swing solver (``_core.SwingSolver``, RK4 knots, the first plan's T and knot count):
  cold (from the passive rollout) and warm (from the first plan) solve times, best of 3;
- the NMPC's update (``br.NMPC``, defaults) median and p99 (µs) over the closed-loop swing.

Fits ``time ∝ n^k`` by least squares in log-log and reports k per quantity, and the least n
whose MPC step median or p99 exceeds the 1 kHz budget (1000 µs). Writes
``benchmarks/results/scaling.json`` and ``docs/figures/scaling.png``.
Run: ``python benchmarks/bench_scaling.py [--n 2 3 4 6 8 12]``; ``--smoke`` runs n = 3, 4 only
and writes nothing.
"""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import numpy as np

import brachiation as br

ROOT = Path(__file__).resolve().parents[1]
LENGTH, MASS = 1.42, 1.82
BUDGET_US = 1000.0


def chain(n: int) -> tuple[br.Robot, np.ndarray]:
    L, m = LENGTH / n, MASS / n
    robot = br.Robot([L] * n, [m] * n, [L / 2] * n, [m * L * L / 12] * n, link_radius=0.02)
    q0 = np.zeros(n)
    q0[0] = -2.35
    q0[n // 2] += -1.55
    return robot, q0


def measure(n: int) -> dict:
    robot, q0 = chain(n)
    x0 = np.r_[q0, np.zeros(n)]
    tau = np.zeros((2000, robot.n_actuated))
    roll = []
    for _ in range(5):
        t0 = time.perf_counter()
        br.simulate(robot, x0, tau, 1e-3)
        roll.append((time.perf_counter() - t0) / 2000 * 1e6)
    t0 = time.perf_counter()
    planner = br.Planner(robot)
    try:
        plan = planner.solve(q0, (0.8, 0.0))
    except br.PlanningError as e:  # recorded, left out of the fits
        return {
            "n": n,
            "rollout_us_per_step": float(min(roll)),
            "plan_failed": e.status or str(e),
            "first_plan_s": time.perf_counter() - t0,
        }
    first = time.perf_counter() - t0
    t0 = time.perf_counter()
    planner.solve(q0, (0.8, 0.0), warm_start=plan)
    warm = time.perf_counter() - t0
    rust = {}
    solver = br._core.SwingSolver()
    for kind, warm_kw in (
        ("cold", {}),
        ("warm", {"warm_xs": np.c_[plan.q, plan.qd], "warm_us": plan.tau[:-1]}),
    ):
        best = np.inf
        for _ in range(3):
            t0 = time.perf_counter()
            sol = solver.solve(robot, x0, (0.8, 0.0), plan.N, plan.T, **warm_kw)
            best = min(best, time.perf_counter() - t0)
        rust[kind] = (best, sol.status, sol.iterations)
    run = br.track(robot, plan)
    st = np.asarray(run.solve_times) * 1e6
    nmpc = br.NMPC(robot, (0.8, 0.0))
    nmpc_run = br.track(robot, plan, controller=nmpc)
    updates = nmpc.updates[:, 1] * 1e6
    return {
        "n": n,
        "rollout_us_per_step": float(min(roll)),
        "mpc_step_median_us": float(np.median(st)),
        "mpc_step_p99_us": float(np.percentile(st, 99)),
        "first_plan_s": first,
        "warm_replan_s": warm,
        "rust_cold_s": rust["cold"][0],
        "rust_cold_status": rust["cold"][1],
        "rust_cold_iterations": rust["cold"][2],
        "rust_warm_s": rust["warm"][0],
        "rust_warm_status": rust["warm"][1],
        "rust_warm_iterations": rust["warm"][2],
        "knots": len(plan.t),
        "final_tip_error_mm": float(1e3 * np.linalg.norm(run.final_tip_error)),
        "run_status": run.status,
        "nmpc_update_median_us": float(np.median(updates)),
        "nmpc_update_p99_us": float(np.percentile(updates, 99)),
        "nmpc_final_tip_error_mm": float(1e3 * np.linalg.norm(nmpc_run.tip_error[-1])),
    }


def exponent(ns, ys) -> float:
    return float(np.polyfit(np.log(ns), np.log(ys), 1)[0])


KEYS = {
    "rollout_us_per_step": "rollout [µs/step]",
    "mpc_step_median_us": "MPC step median [µs]",
    "mpc_step_p99_us": "MPC step p99 [µs]",
    "first_plan_s": "first plan [s]",
    "warm_replan_s": "warm re-plan [s]",
    "rust_cold_s": "Rust solve, cold [s]",
    "rust_warm_s": "Rust solve, warm [s]",
    "nmpc_update_median_us": "NMPC update median [µs]",
    "nmpc_update_p99_us": "NMPC update p99 [µs]",
}


def figure(rows, fits, path: Path) -> None:
    from brachiation import plots

    fig, ax = plots.plt.subplots(figsize=(8.4, 4.2), layout="constrained")
    ns = [r["n"] for r in rows]
    for k, label in KEYS.items():
        ys = [r[k] * (1e6 if k.endswith("_s") else 1.0) for r in rows]
        ax.loglog(ns, ys, "o-", label=f"{label.split(' [')[0]} (n^{fits[k]:.2f})")
    ax.axhline(BUDGET_US, color="k", ls=":", lw=1, label="1 kHz budget (1000 µs)")
    ax.set_xlabel("links n")
    ax.set_ylabel("time [µs]")
    ax.set_xticks(ns, [str(n) for n in ns])
    ax.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.02, 0.5))
    ax.set_title("Cost against chain length")
    plots.save(fig, path)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[2, 3, 4, 6, 8, 12])
    ap.add_argument("--smoke", action="store_true", help="n = 3, 4 only; write nothing")
    a = ap.parse_args(argv)
    ns = [3, 4] if a.smoke else a.n
    rows = []
    for n in ns:
        rows.append(measure(n))
        r = rows[-1]
        if "plan_failed" in r:
            print(f"n = {n:2d}: no verified first plan ({r['plan_failed']}): left out of the fits")
            continue
        print(
            f"n = {n:2d}: rollout {r['rollout_us_per_step']:.2f} µs/step, MPC step "
            f"{r['mpc_step_median_us']:.0f} / {r['mpc_step_p99_us']:.0f} µs, first plan "
            f"{r['first_plan_s']:.2f} s, warm re-plan {1e3 * r['warm_replan_s']:.0f} ms, Rust "
            f"cold {1e3 * r['rust_cold_s']:.1f} ms ({r['rust_cold_status']}, "
            f"{r['rust_cold_iterations']} it), warm {1e3 * r['rust_warm_s']:.1f} ms "
            f"({r['rust_warm_status']}, {r['rust_warm_iterations']} it), NMPC update "
            f"{r['nmpc_update_median_us']:.0f} / {r['nmpc_update_p99_us']:.0f} µs "
            f"(tip {r['nmpc_final_tip_error_mm']:.2f} mm)"
        )
    result = summarise(rows)
    print("exponents:", {k: round(v, 2) for k, v in result["exponents"].items()})
    print("leaves the 1 kHz budget:", result["budget"])
    if not a.smoke:
        from brachiation.experiments.common import write_json

        write_json(ROOT / "benchmarks" / "results" / "scaling.json", result)
        planned = [r for r in rows if "plan_failed" not in r]
        figure(planned, result["exponents"], ROOT / "docs" / "figures" / "scaling.png")
    return result


def summarise(rows: list[dict]) -> dict:
    """Exponents and the 1 kHz budget of the measured ``rows``: the least measured n whose MPC
    step median (and, separately, p99) exceeds 1000 µs, and the n where the fitted median
    power law reaches it. Chains without a verified first plan stay in ``rows`` (with
    ``plan_failed``) and out of the fits."""
    everything, rows = rows, [r for r in rows if "plan_failed" not in r]
    if len(rows) < 2:
        raise SystemExit(f"fewer than two chains with a plan: {everything}")
    ns = [r["n"] for r in rows]
    fits = {k: exponent(ns, [r[k] for r in rows]) for k in KEYS}
    med = [r["mpc_step_median_us"] for r in rows]
    coef = np.polyfit(np.log(ns), np.log(med), 1)
    budget = {
        "median_first_n_over": next(
            (r["n"] for r in rows if r["mpc_step_median_us"] > BUDGET_US), None
        ),
        "p99_first_n_over": next((r["n"] for r in rows if r["mpc_step_p99_us"] > BUDGET_US), None),
        "median_fit_reaches_budget_at_n": float(np.exp((np.log(BUDGET_US) - coef[1]) / coef[0])),
    }
    return {
        "chain": f"{LENGTH} m, {MASS} kg, equal uniform links, q1 = -2.35, middle fold -1.55",
        "rows": everything,
        "exponents": fits,
        "budget": budget,
        "machine": {
            "platform": platform.platform(),
            "cpus": os.cpu_count(),
            "load_average": list(os.getloadavg()),
        },
    }


if __name__ == "__main__":
    main()
