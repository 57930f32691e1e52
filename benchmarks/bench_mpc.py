"""MPC speed on the paper's tracking swing, next to quadprog and Clarabel-Python in one run.

Scenario (CONVENTIONS.md): the paper's robot, q0 = [-2.35, 0, -1.55, 0] at rest, target
(0.8, 0), T = 2·T_freefall, plan at 10 ms (``br.plan``), MPC at 1 kHz on the RK4 plant at 1 kHz.
Timed (wall clock, this machine's 2 shared cores):

- the MPC step (linearise + discretise + condense + Clarabel solve) from the closed loop in Rust
  (``run.solve_times`` over several swings): median, p99, max; split into build and QP from the
  controller's own timers (``MPC.last_times``) while stepping along the run's states;
- the whole closed-loop swing (``br.track``: plan resampling, the Rust loop, the result arrays)
  against the swing's duration (× real time);
- the same condensed QPs (``MPC.qp`` at states along the run) solved from Python by quadprog
  (Goldfarb–Idnani, the paper's QuadProg++ family) and by Clarabel's Python package (setup +
  solve, and its own ``solve_time``), next to the Rust Clarabel solve of the same QP; every
  solution is checked against the Rust one first;
- the same numbers for other formulations: no input blocking (60 variables), the paper's linear
  prediction, forward Euler, a 40 ms look-ahead.

The criterion numbers of ``cargo bench --bench mpc`` are read from ``target/criterion`` when present
(``--criterion`` runs the bench first). Writes ``benchmarks/results/mpc.json``.
Run: ``python benchmarks/bench_mpc.py`` (``--quick`` for fewer repeats).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import time
from pathlib import Path

import clarabel
import numpy as np
import quadprog
from scipy import sparse

import brachiation as br

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "mpc.json"
Q0 = np.array([-2.35, 0.0, -1.55, 0.0])
TARGET = (0.8, 0.0)
DT = 1e-3

VARIANTS = {
    "default (20×1 ms, blocks 2+6+12, 9 vars)": {},
    "unblocked (20×1 ms, 60 vars)": {"blocks": [1] * 20},
    "2 blocks 1+19 (6 vars)": {"blocks": [1, 19]},
    "paper's linear prediction": {"prediction": "linear"},
    "forward Euler": {"discretization": "euler"},
    "40 ms look-ahead (10×4 ms)": {"horizon": 10, "dt": 0.004},
}


def pct(a, q) -> float:
    return float(np.percentile(a, q))


def step_stats(robot, plan, kw, repeats: int) -> dict:
    """Closed-loop step times over `repeats` swings, tracking errors, and the build/QP split."""
    times, walls = [], []
    run = None
    for _ in range(repeats):
        ctrl = br.MPC(robot, **kw)
        t0 = time.perf_counter()
        run = br.track(robot, plan, controller=ctrl, dt=DT)
        walls.append(time.perf_counter() - t0)
        times.append(run.solve_times)
    st = np.concatenate(times) * 1e6
    ctrl = br.MPC(robot, **kw)
    ctrl.reset(plan, dt=DT)
    build, qp = [], []
    for k in range(run.tau.shape[0]):
        ctrl.step(run.t[k], run.q[k], run.qd[k])
        b, q = ctrl.last_times
        build.append(b)
        qp.append(q)
    build = np.array(build) * 1e6
    qp = np.array(qp) * 1e6
    wall = float(np.median(walls))
    return {
        "n_variables": ctrl.n_variables,
        "step_median_us": pct(st, 50),
        "step_p99_us": pct(st, 99),
        "step_max_us": float(st.max()),
        "build_median_us": pct(build, 50),
        "qp_median_us": pct(qp, 50),
        "qp_p99_us": pct(qp, 99),
        "swing_wall_s": wall,
        "swing_T_s": float(plan.T),
        "x_real_time": float(plan.T / wall),
        "final_tip_error_mm": (1e3 * run.tip_error[-1]).tolist(),
        "max_tip_error_mm": float(1e3 * np.linalg.norm(run.tip_error, axis=1).max()),
        "max_abs_tau_Nm": float(np.abs(run.tau).max()),
        "energy_J": run.energy,
        "energy_abs_J": run.energy_abs,
        "fallbacks": run.fallbacks,
        "run": run,
    }


def solve_quadprog(d):
    p, c, lb, ub = d.P, d.q, d.lb, d.ub
    nv = c.size
    cmat = np.hstack([np.eye(nv), -np.eye(nv)])
    b = np.concatenate([lb, -ub])
    return lambda: quadprog.solve_qp(p, -c, cmat, b)[0]


def solve_clarabel_py(d):
    p, c, lb, ub = d.P, d.q, d.lb, d.ub
    nv = c.size
    pu = sparse.csc_matrix(np.triu(p))
    a = sparse.csc_matrix(np.vstack([np.eye(nv), -np.eye(nv)]))
    b = np.concatenate([ub, -lb])
    cones = [clarabel.NonnegativeConeT(2 * nv)]

    def run():
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        s = clarabel.DefaultSolver(pu, c, a, b, cones, settings)
        sol = s.solve()
        return np.array(sol.x), sol.solve_time

    return run


def timed(fn, reps: int):
    best = []
    out = None
    for _ in range(reps):
        t0 = time.perf_counter()
        out = fn()
        best.append(time.perf_counter() - t0)
    return float(np.median(best)) * 1e6, out


def qp_comparison(robot, plan, kw, run, every: int, reps: int) -> dict:
    """The QPs the closed loop solved at every `every`-th step of `run`, re-solved by quadprog and
    Clarabel-Python, next to the Rust solve time of the same QP.

    Stepping a fresh controller along the run's states reproduces the run's QPs exactly (same
    reference, same last torque); ``MPC.qp`` returns the QP the next ``step`` is about to solve.
    """
    ctrl = br.MPC(robot, **kw)
    ctrl.reset(plan, dt=DT)
    rust_qp, qp_py, cl_wall, cl_own, err = [], [], [], [], 0.0
    for k in range(run.tau.shape[0]):
        probe = k % every == 0
        if probe:
            d = ctrl.qp(run.t[k], run.q[k], run.qd[k])
            us, xq = timed(solve_quadprog(d), reps)
            qp_py.append(us)
            us, (xc, own) = timed(solve_clarabel_py(d), reps)
            cl_wall.append(us)
            cl_own.append(own * 1e6)
            scale = max(1.0, np.abs(d.x).max())
            err = max(err, np.abs(xq - d.x).max() / scale, np.abs(xc - d.x).max() / scale)
        ctrl.step(run.t[k], run.q[k], run.qd[k])
        if probe:
            rust_qp.append(ctrl.last_times[1] * 1e6)
    if err > 1e-4:
        raise SystemExit(f"QP solutions disagree with the Rust Clarabel one by {err:.2e}")
    return {
        "qps": len(rust_qp),
        "max_rel_disagreement": err,
        "rust_clarabel_us": float(np.median(rust_qp)),
        "quadprog_python_us": float(np.median(qp_py)),
        "clarabel_python_wall_us": float(np.median(cl_wall)),
        "clarabel_python_solve_time_us": float(np.median(cl_own)),
    }


def criterion(run: bool) -> dict[str, float]:
    if run:
        subprocess.run(
            ["cargo", "bench", "--bench", "mpc", "--", "--warm-up-time", "1"],
            cwd=ROOT,
            check=True,
            stdout=subprocess.DEVNULL,
        )
    out = {}
    for name in ("mpc_step_default", "mpc_step_unblocked", "discretize_exact_1ms"):
        path = ROOT / "target" / "criterion" / name / "new" / "estimates.json"
        if path.exists():
            out[name + "_us"] = json.loads(path.read_text())["median"]["point_estimate"] / 1e3
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument("--criterion", action="store_true", help="run `cargo bench --bench mpc`")
    args = parser.parse_args()
    repeats = 2 if args.quick else 5
    robot = br.Robot.paper()
    plan = br.plan(robot, Q0, TARGET, method="paper")
    print(
        f"plan: T = {plan.T:.4f} s, {plan.N} knots, E = {plan.energy:.3f} J, "
        f"E_abs = {plan.energy_abs:.3f} J"
    )

    variants = {}
    for name, kw in VARIANTS.items():
        reps = 1 if kw.get("blocks") == [1] * 20 else repeats
        variants[name] = step_stats(robot, plan, kw, reps)
    default = next(iter(VARIANTS))
    base = variants[default]
    qps = qp_comparison(robot, plan, {}, base["run"], every=10, reps=3 if args.quick else 7)
    unb = "unblocked (20×1 ms, 60 vars)"
    qps_unblocked = qp_comparison(robot, plan, VARIANTS[unb], variants[unb]["run"], 50, 3)
    for v in variants.values():
        v.pop("run")

    print(f"\nMPC step on the tracking swing ({base['swing_T_s']:.3f} s at 1 kHz), this machine")
    print(
        f"  {'formulation':42s} {'vars':>4s} {'median':>8s} {'p99':>8s} {'build':>7s} "
        f"{'QP':>7s} {'×RT':>6s} {'final tip err (mm)':>19s} {'|τ|max':>6s}"
    )
    for name, v in variants.items():
        e = v["final_tip_error_mm"]
        print(
            f"  {name:42s} {v['n_variables']:4d} {v['step_median_us']:7.1f}µ "
            f"{v['step_p99_us']:7.1f}µ {v['build_median_us']:6.1f}µ {v['qp_median_us']:6.1f}µ "
            f"{v['x_real_time']:6.1f} ({e[0]:+7.3f}, {e[1]:+7.3f}) {v['max_abs_tau_Nm']:6.2f}"
        )
    print(f"\nThe same condensed QPs ({qps['qps']} states along the run), µs per solve")
    print(f"  {'solver':44s} {'9 vars':>9s} {'× Rust':>7s} {'60 vars':>9s} {'× Rust':>7s}")
    rows = [
        ("Clarabel, Rust, in the step (update + solve)", "rust_clarabel_us"),
        ("quadprog from Python", "quadprog_python_us"),
        ("Clarabel Python package, setup + solve", "clarabel_python_wall_us"),
        ("Clarabel Python package, its solve_time", "clarabel_python_solve_time_us"),
    ]
    for label, key in rows:
        a, b = qps[key], qps_unblocked[key]
        print(
            f"  {label:44s} {a:9.1f} {a / qps['rust_clarabel_us']:7.2f} {b:9.1f} "
            f"{b / qps_unblocked['rust_clarabel_us']:7.2f}"
        )
    crit = criterion(args.criterion)
    if crit:
        print(
            "\ncriterion (cargo bench --bench mpc), µs: "
            + ", ".join(f"{k} {v:.1f}" for k, v in crit.items())
        )
    targets = {
        "step_median_le_100us": base["step_median_us"] <= 100,
        "step_p99_le_300us": base["step_p99_us"] <= 300,
        "swing_ge_10x_real_time": base["x_real_time"] >= 10,
    }
    print("targets: " + ", ".join(f"{k} {'met' if v else 'MISSED'}" for k, v in targets.items()))

    result = {
        "scenario": "paper robot, q0=[-2.35,0,-1.55,0] → (0.8,0), T=2·T_freefall, plan 10 ms, "
        "MPC and RK4 plant at 1 kHz",
        "plan": {
            "T_s": plan.T,
            "knots": plan.N + 1,
            "energy_J": plan.energy,
            "energy_abs_J": plan.energy_abs,
        },
        "variants": {name: {"kwargs": VARIANTS[name], **v} for name, v in variants.items()},
        "same_qps_default": qps,
        "same_qps_unblocked": qps_unblocked,
        "criterion": crit,
        "targets": targets,
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "cpus": os.cpu_count(),
            "load_average": os.getloadavg(),
            "python": platform.python_version(),
            "brachiation": br.__version__,
            "clarabel_python": clarabel.__version__,
            "numpy": np.__version__,
        },
        "repeats": repeats,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    tmp = RESULTS.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result, indent=2) + "\n")
    tmp.replace(RESULTS)
    print(f"wrote {RESULTS.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
