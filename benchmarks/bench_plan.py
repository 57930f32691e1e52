"""Planner speed on the paper's tracking swing, side by side with a plain CasADi Opti model.

Scenario (CONVENTIONS.md): paper robot, q0 = [-2.35, 0, -1.55, 0] at rest, tip target (0.8, 0),
T = 2·T_freefall, knots every 10 ms. Timed (wall clock, medians):

- first solve including the NLP build (a fresh ``Planner`` + ``solve`` with all guesses);
- re-plan cold (same Planner, all guesses) and from one passive-swing guess;
- re-plan warm-started from the previous plan, with the start pose perturbed (σ = 0.02 rad)
  as before each real swing;
- each for ``solver="auto"`` (fatrop, IPOPT fallback) and ``solver="ipopt"``;
- a plain ``casadi.Opti`` formulation of the same transcription (MX graph, IPOPT/MUMPS, explicit
  forward dynamics, no collision rows), built and solved from scratch from a passive-swing guess.

Also records the tracking plan and the obstacle scenario's numbers for the README. Writes
``benchmarks/results/plan.json``. Run: ``python benchmarks/bench_plan.py [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import time
from pathlib import Path

import casadi as ca
import numpy as np

import brachiation as br
from brachiation._core import simulate
from brachiation.planning import Planner, freefall_time
from brachiation.symbolic import SymbolicRobot

Q0 = np.array([-2.35, 0.0, -1.55, 0.0])
TARGET = np.array([0.8, 0.0])
OBSTACLE = br.Obstacle(center=(0.55, -0.2), radius=0.1)
OBSTACLE_TARGET = np.array([0.5, 0.0])
RESULTS = Path(__file__).parent / "results" / "plan.json"


def timed(fn, repeats: int) -> tuple[float, list[float], object]:
    """Median wall time (s), all times, and the last result of ``fn()``."""
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), times, out


def opti_from_scratch(robot, q0, target, T, dt=0.01):
    """The paper's transcription written plainly with ``casadi.Opti`` (built per call)."""
    n = robot.n
    N = round(T / dt)
    h = T / N
    sym = SymbolicRobot(robot)
    # The model as SX functions called once per knot (the usual Opti idiom).
    nu = robot.n_actuated
    q, qd, u = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("u", nu)
    fd = ca.Function("fd", [q, qd, u], [sym.forward_dynamics(q, qd, u)])
    tip = ca.Function("tip", [q], [sym.tip(q)])
    tip_v = ca.Function("tip_v", [q, qd], [sym.tip_velocity(q, qd)])
    opti = ca.Opti()
    Q = opti.variable(n, N + 1)
    QD = opti.variable(n, N + 1)
    U = opti.variable(nu, N + 1)
    cost = 0
    for k in range(N + 1):
        cost += ca.sumsqr(QD[:, k]) + 10 * ca.sumsqr(U[:, k])
    opti.minimize(cost)
    for k in range(N):
        a = fd(Q[:, k], QD[:, k], U[:, k])
        opti.subject_to(QD[:, k + 1] == QD[:, k] + h * a)
        opti.subject_to(Q[:, k + 1] == Q[:, k] + h * QD[:, k] + 0.5 * h * h * a)
    opti.subject_to(Q[:, 0] == q0)
    opti.subject_to(QD[:, 0] == 0)
    opti.subject_to(U[:, N] == 0)
    opti.subject_to(tip(Q[:, N]) == target)
    opti.subject_to(tip_v(Q[:, N], QD[:, N]) == 0)
    opti.subject_to(opti.bounded(-1.5 * np.pi, Q[0, :], 0.5 * np.pi))
    opti.subject_to(opti.bounded(-2.8, ca.vec(Q[1:, :]), 2.8))
    opti.subject_to(opti.bounded(-15, ca.vec(QD), 15))
    lim = np.repeat(np.asarray(robot.torque_limit)[:, None], N + 1, axis=1)  # per joint
    opti.subject_to(opti.bounded(-lim, U, lim))
    # Passive-swing guess (the start that finds the good local optimum).
    sub = 10
    xs = np.asarray(simulate(robot, np.r_[q0, np.zeros(n)], np.zeros((sub * N, nu)), h / sub))
    opti.set_initial(Q, xs[::sub, :n].T)
    opti.set_initial(QD, xs[::sub, n:].T)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    sol = opti.solve()
    return float(sol.value(cost)), int(sol.stats()["iter_count"])


def tracking_numbers(p) -> dict:
    return {
        "T_s": p.T,
        "knots": int(p.t.size),
        "step_s": p.dt,
        "cost": p.cost,
        "energy_J": p.energy,
        "energy_abs_J": p.energy_abs,
        "tau_min_Nm": float(p.tau.min()),
        "tau_max_Nm": float(p.tau.max()),
        "tau_range_per_joint_Nm": [
            [float(a), float(b)] for a, b in zip(p.tau.min(0), p.tau.max(0), strict=True)
        ],
        "replay_error_rad": p.replay_error,
        "iterations": p.iterations,
        "status": p.status,
        "guess": p._solver_state["guess"],
    }


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="fewer repeats")
    ap.add_argument("--out", type=Path, default=RESULTS)
    args = ap.parse_args(argv)
    rep_first, rep_cold, rep_warm = (2, 3, 7) if args.quick else (3, 5, 15)

    robot = br.Robot.paper()
    t_ff_med, _, t_ff = timed(lambda: freefall_time(robot, Q0, TARGET), 5)
    T = 2.0 * t_ff
    print(f"T_freefall = {t_ff:.6f} s ({t_ff_med * 1e3:.2f} ms to compute), T = {T:.6f} s")
    rng = np.random.default_rng(0)
    perturbations = [rng.normal(0.0, 0.02, 4) for _ in range(rep_warm)]

    rows = {}
    plans = {}
    for solver in ("auto", "ipopt"):
        first_med, first_all, p = timed(
            lambda s=solver: Planner(robot, method="paper", solver=s).solve(Q0, TARGET), rep_first
        )
        planner = Planner(robot, method="paper", solver=solver)
        t0 = time.perf_counter()
        planner.nlp(planner.knots(T))
        build = time.perf_counter() - t0
        base = planner.solve(Q0, TARGET, T)
        planner.solve(Q0 + perturbations[0], TARGET, T, warm_start=base)  # builds the warm solver
        cold_med, _, _ = timed(lambda pl=planner: pl.solve(Q0, TARGET, T), rep_cold)
        single = Planner(robot, method="paper", solver=solver, guesses=("passive",))
        single.solve(Q0, TARGET, T)
        single_med, _, _ = timed(lambda pl=single: pl.solve(Q0, TARGET, T), rep_cold)
        warm_times, warm_cpu, warm_iters = [], [], []
        for dq in perturbations:
            t0, c0 = time.perf_counter(), time.process_time()
            pw = planner.solve(Q0 + dq, TARGET, T, warm_start=base)
            warm_times.append(time.perf_counter() - t0)
            warm_cpu.append(time.process_time() - c0)  # less sensitive to other load
            warm_iters.append(pw.iterations)
            assert pw.success
        rows[solver] = {
            "build_s": build,
            "first_solve_incl_build_s": first_med,
            "first_solve_all_s": first_all,
            "replan_cold_all_guesses_s": cold_med,
            "replan_cold_one_guess_s": single_med,
            "replan_warm_s": statistics.median(warm_times),
            "replan_warm_all_s": warm_times,
            "replan_warm_cpu_s": statistics.median(warm_cpu),
            "replan_warm_iterations_median": statistics.median(warm_iters),
            "cost": base.cost,
        }
        plans[solver] = base

    opti_med, opti_all, (opti_cost, opti_iters) = timed(
        lambda: opti_from_scratch(robot, Q0, TARGET, T), rep_first
    )
    rows["opti_from_scratch"] = {
        "solve_incl_build_s": opti_med,
        "all_s": opti_all,
        "cost": opti_cost,
        "iterations": opti_iters,
    }

    # The README's numbers: the tracking plan of both transcriptions and the obstacle scenario.
    p = plans["auto"]
    trap = Planner(robot, method="trapezoidal").solve(Q0, TARGET, T)
    free = Planner(robot, method="paper").solve(Q0, OBSTACLE_TARGET)
    avoid_planner = Planner(robot, method="paper", obstacles=(OBSTACLE,))
    t0 = time.perf_counter()
    avoid = avoid_planner.solve(Q0, OBSTACLE_TARGET)
    avoid_time = time.perf_counter() - t0

    def min_clear(plan):
        return float(np.min(robot.clearance(plan.resample(1e-3).q, [OBSTACLE])))

    scenarios = {
        "tracking_paper": tracking_numbers(p),
        "tracking_trapezoidal": tracking_numbers(trap),
        "obstacle_without_constraint": tracking_numbers(free)
        | {"min_clearance_1ms_m": min_clear(free)},
        "obstacle_with_constraint": tracking_numbers(avoid)
        | {"min_clearance_1ms_m": min_clear(avoid), "solve_incl_build_s": avoid_time},
    }

    a, o = rows["auto"], rows["opti_from_scratch"]
    print(f"{'':34s}{'auto (fatrop)':>15s}{'ipopt':>12s}")
    for key, label in (
        ("build_s", "NLP build"),
        ("first_solve_incl_build_s", "first solve incl. build"),
        ("replan_cold_all_guesses_s", "re-plan, cold, all guesses"),
        ("replan_cold_one_guess_s", "re-plan, cold, one guess"),
        ("replan_warm_s", "re-plan, warm start"),
        ("replan_warm_cpu_s", "  (its CPU time)"),
    ):
        print(f"{label:34s}{a[key] * 1e3:12.1f} ms{rows['ipopt'][key] * 1e3:9.1f} ms")
    opti_s = o["solve_incl_build_s"]
    print(f"{'plain Opti from scratch':34s}{opti_s * 1e3:12.1f} ms  (cost {o['cost']:.2f})")
    print(
        f"ratios: Opti / first solve = {opti_s / a['first_solve_incl_build_s']:.1f}x, "
        f"Opti / warm re-plan = {opti_s / a['replan_warm_s']:.0f}x, "
        f"ipopt / fatrop warm re-plan = {rows['ipopt']['replan_warm_s'] / a['replan_warm_s']:.1f}x"
    )
    for name, s in scenarios.items():
        extra = (
            f", min clearance {s['min_clearance_1ms_m'] * 1e3:+.1f} mm"
            if "min_clearance_1ms_m" in s
            else ""
        )
        print(
            f"{name}: T {s['T_s']:.4f} s, cost {s['cost']:.1f}, E {s['energy_J']:.3f} J, "
            f"E_abs {s['energy_abs_J']:.3f} J, "
            f"tau [{s['tau_min_Nm']:.2f}, {s['tau_max_Nm']:.2f}] N·m, "
            f"replay {s['replay_error_rad']:.3f} rad{extra}"
        )
    result = {
        "machine": {
            "python": platform.python_version(),
            "casadi": ca.__version__,
            "cpus": os.cpu_count(),
            "load_average_1min_at_end": os.getloadavg()[0],
        },
        "T_freefall_s": t_ff,
        "T_s": T,
        "timings": rows,
        "scenarios": scenarios,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=2))
    print(f"wrote {args.out}")
    return result


if __name__ == "__main__":
    main()
