"""The general planar chain against the rods-only core it replaced, on the paper's robot.

Issue 22: the general model (joint placements, off-axis COMs, armature, any actuated set) must
not slow the paper's robot: the RK4 rollout µs/step and the MPC step median stay within 10 % of
the code before it (commit 1d592b0). Both builds are timed side by side in one run: each is
installed (release build) in its own venv, and this script starts one child process per venv
and alternates rounds between them, so that both see the same load. Per round and build:

- rollout: one block of ``br.simulate`` calls on the paper's robot from q0 = [−2.35, 0, −1.55, 0]
  at rest, unforced, RK4 at 1 ms, 2000 steps per call (µs per step, as ``bench_dynamics.py``);
- MPC: one closed-loop swing ``br.track(robot, plan, controller=br.MPC(robot), dt=1e-3)`` of the
  paper's tracking scenario (target (0.8, 0)), the median of its ``solve_times``.

The plan is made once by the original build, saved, and loaded by both children, so that both
MPCs track the same reference. Before timing, the children's rollout end states and MPC torques
are compared (the paper's robot is bit-identical by design; the script reports the largest gap).

Writes ``benchmarks/results/general_model.json`` with the provenance of both builds (the
source digests of this tree and of the original's tree, ``provenance.stamp``). Run (after
``pip install`` of each tree into its venv):
``python benchmarks/bench_general_model.py --orig-python /work/venv-xcheck-orig/bin/python
--orig-root /tmp/orig`` (``--rounds`` for more rounds).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "general_model.json"
Q0 = [-2.35, 0.0, -1.55, 0.0]
TARGET = (0.8, 0.0)
DT = 1e-3
STEPS = 2000
ROLLOUTS_PER_ROUND = 20
BUILDS = ("original", "general")


# --- the child: one build, driven over stdin/stdout ---------------------------------------------


def child(plan_path: str, make_plan: bool) -> None:
    """Answers one JSON line per command line: ``setup``, ``round``, ``quit``."""
    import numpy as np

    import brachiation as br

    robot = br.Robot.paper()
    x0 = np.r_[Q0, np.zeros(4)]
    tau_zero = np.zeros((STEPS, 3))
    plan = None

    def reply(obj) -> None:
        sys.stdout.write(json.dumps(obj) + "\n")
        sys.stdout.flush()

    for line in sys.stdin:
        cmd = line.strip()
        if cmd == "setup":
            if make_plan:
                plan = br.plan(robot, np.array(Q0), TARGET)
                plan.save(plan_path)
            else:
                plan = br.Plan.load(plan_path)
            end = br.simulate(robot, x0, tau_zero, DT)[-1]
            run = br.track(robot, plan, controller=br.MPC(robot), dt=DT)
            reply(
                {
                    "brachiation": br.__version__,
                    "module": br.__file__,
                    "python": platform.python_version(),
                    "numpy": np.__version__,
                    "plan_T": float(plan.T),
                    "rollout_end": end.tolist(),
                    "mpc_tau_end": run.tau[-1].tolist(),
                    "mpc_tip_error_mm": (1e3 * run.tip_error[-1]).tolist(),
                }
            )
        elif cmd == "round":
            t0 = time.perf_counter_ns()
            for _ in range(ROLLOUTS_PER_ROUND):
                br.simulate(robot, x0, tau_zero, DT)
            roll = (time.perf_counter_ns() - t0) / 1e3 / (ROLLOUTS_PER_ROUND * STEPS)
            run = br.track(robot, plan, controller=br.MPC(robot), dt=DT)
            st = np.asarray(run.solve_times) * 1e6
            reply(
                {
                    "rollout_us_per_step": roll,
                    "mpc_step_median_us": float(np.median(st)),
                    "mpc_step_p99_us": float(np.percentile(st, 99)),
                }
            )
        elif cmd == "quit":
            return


# --- the parent ---------------------------------------------------------------------------------


class Child:
    def __init__(self, python: str, plan_path: str, make_plan: bool):
        args = [python, str(Path(__file__).resolve()), "--child", "--plan", plan_path]
        if make_plan:
            args.append("--make-plan")
        # Run from outside the tree: the child imports the build installed in its venv.
        self.proc = subprocess.Popen(
            args,
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            cwd=tempfile.gettempdir(),
        )

    def ask(self, cmd: str) -> dict:
        self.proc.stdin.write(cmd + "\n")
        self.proc.stdin.flush()
        line = self.proc.stdout.readline()
        if not line:
            raise SystemExit(f"the child {self.proc.args[0]} ended (exit {self.proc.wait()})")
        return json.loads(line)

    def close(self) -> None:
        self.proc.stdin.write("quit\n")
        self.proc.stdin.flush()
        self.proc.wait(timeout=30)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--make-plan", action="store_true", help=argparse.SUPPRESS)
    parser.add_argument("--plan", help=argparse.SUPPRESS)
    parser.add_argument("--orig-python", default="/work/venv-xcheck-orig/bin/python")
    parser.add_argument(
        "--orig-root", default="/tmp/orig", help="the original's tree (for its source digest)"
    )
    parser.add_argument("--orig-commit", default="1d592b0")
    parser.add_argument("--new-python", default=sys.executable)
    parser.add_argument("--rounds", type=int, default=15)
    args = parser.parse_args()
    if args.child:
        child(args.plan, args.make_plan)
        return

    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from provenance import load, source_digest, speed_probe, stamp

    with tempfile.TemporaryDirectory() as tmp:
        plan_path = str(Path(tmp) / "paper_plan.npz")
        children = {
            "original": Child(args.orig_python, plan_path, make_plan=True),
            "general": Child(args.new_python, plan_path, make_plan=False),
        }
        try:
            setup = {"original": children["original"].ask("setup")}
            setup["general"] = children["general"].ask("setup")
            for b in BUILDS:
                print(f"{b:9s}: brachiation {setup[b]['brachiation']} from {setup[b]['module']}")
            gaps = {
                key: max(
                    abs(a - b)
                    for a, b in zip(setup["original"][key], setup["general"][key], strict=True)
                )
                for key in ("rollout_end", "mpc_tau_end")
            }
            print(
                f"agreement: rollout end state max |Δ| = {gaps['rollout_end']:.1e}, "
                f"last MPC torque max |Δ| = {gaps['mpc_tau_end']:.1e}"
            )
            load_before, probe_before = load(), speed_probe()
            samples = {b: {"rollout_us_per_step": [], "mpc_step_median_us": []} for b in BUILDS}
            p99 = {b: [] for b in BUILDS}
            for r in range(args.rounds):
                # Alternate which build goes first, so that neither always follows the other.
                order = BUILDS if r % 2 == 0 else BUILDS[::-1]
                for b in order:
                    out = children[b].ask("round")
                    for key in samples[b]:
                        samples[b][key].append(out[key])
                    p99[b].append(out["mpc_step_p99_us"])
        finally:
            for c in children.values():
                c.close()

    med = {b: {k: statistics.median(v) for k, v in samples[b].items()} for b in BUILDS}
    ratio = {
        k: med["general"][k] / med["original"][k]
        for k in ("rollout_us_per_step", "mpc_step_median_us")
    }
    # Per-round ratios (each round times both builds back to back): their median and spread.
    paired = {
        k: sorted(g / o for g, o in zip(samples["general"][k], samples["original"][k], strict=True))
        for k in ratio
    }
    print(f"\npaper robot, medians of {args.rounds} interleaved rounds")
    print(
        f"  {'':24s} {'original':>10s} {'general':>10s} {'ratio':>7s} "
        f"{'paired ratio (min–max)':>24s}"
    )
    for k in ratio:
        pr = paired[k]
        print(
            f"  {k:24s} {med['original'][k]:10.3f} {med['general'][k]:10.3f} {ratio[k]:7.3f} "
            f"{statistics.median(pr):8.3f} ({pr[0]:.3f}–{pr[-1]:.3f})"
        )
    provenance = stamp(load_before, probe_before)
    if not provenance["quiet"]:
        print(
            f"warning: load {provenance['load_before']} → {provenance['load_after']}: another "
            "process shared the cores; re-run on a quiet machine"
        )
    within = all(v <= 1.10 for v in ratio.values())
    print(f"within 10 %: {within}")
    result = {
        "scenario": (
            "paper robot; rollout: q0=[-2.35,0,-1.55,0] at rest, unforced, RK4, dt=1 ms, "
            f"{STEPS} steps, {ROLLOUTS_PER_ROUND} calls per round; MPC: br.track with "
            "br.MPC(robot) defaults at 1 kHz on the plan to (0.8, 0) made by the original build"
        ),
        "builds": {
            "original": {
                "commit": args.orig_commit,
                "source_digest": source_digest(Path(args.orig_root)),
                "python": args.orig_python,
                **{k: setup["original"][k] for k in ("brachiation", "module")},
            },
            "general": {
                "source_digest": source_digest(),
                "python": args.new_python,
                **{k: setup["general"][k] for k in ("brachiation", "module")},
            },
        },
        "agreement_max_abs": gaps,
        "median": med,
        "ratio_general_over_original": ratio,
        "paired_ratio_median": {k: statistics.median(v) for k, v in paired.items()},
        "paired_ratio_range": {k: [v[0], v[-1]] for k, v in paired.items()},
        "within_10_percent": within,
        "samples": samples,
        "mpc_step_p99_us": {b: statistics.median(v) for b, v in p99.items()},
        "rounds": args.rounds,
        "machine": {
            "platform": platform.platform(),
            "processor": platform.processor(),
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
        },
        "provenance": provenance,
    }
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    tmp = RESULTS.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(result, indent=2, ensure_ascii=False) + "\n")
    tmp.replace(RESULTS)
    print(f"wrote {RESULTS.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
