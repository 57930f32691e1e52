"""Obstacle-aware tracking under pushes: the MPC without and with clearance rows.

Scenario (CONVENTIONS.md, obstacle avoidance): the paper's robot, q0 = [-2.35, 0, -1.55, 0] at
rest, target (0.5, 0), a disc of radius 0.1 m at (0.55, -0.2), planned around by
``br.Planner(robot, obstacles=[disc]).solve``; the disc is a wall of the plant. 30 seeded runs,
each with one push of 10-40 N for 10 ms in a uniform direction on a uniform random link at a
uniform time before the planned closest approach
(:func:`brachiation.experiments.avoidance.push_trials`). Counts the runs with any contact event
for ``MPC(robot)`` and ``MPC(robot, obstacles=[disc])``, and the controller step wall time
(median, p99 over every step of every run, from the Rust loop's ``run.solve_times``), with the
machine's load average (the 2 cores are shared).
Writes ``benchmarks/results/avoidance_pushes.json``.
Run: ``python benchmarks/bench_avoidance.py`` (``--runs N`` for another count).
"""

from __future__ import annotations

import argparse
import os
import platform
from pathlib import Path

from brachiation.experiments.avoidance import push_trials
from brachiation.experiments.common import write_json

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "avoidance_pushes.json"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    load_before = os.getloadavg()
    res = push_trials(runs=args.runs, seed=args.seed)
    res["machine"] = {
        "cpu_count": os.cpu_count(),
        "platform": platform.platform(),
        "loadavg_before": list(load_before),
        "loadavg_after": list(os.getloadavg()),
    }
    write_json(RESULTS, res)
    for name in ("mpc", "mpc_rows", "mpc_rows_w"):
        d = res[name]
        print(
            f"{name:10s} touches {d['touches']:2d}/{d['runs']}  step median "
            f"{d['step_median_us']:.1f} us  p99 {d['step_p99_us']:.1f} us  fallbacks "
            f"{d['fallbacks']}"
        )
    print(f"load average {load_before} -> {res['machine']['loadavg_after']}; wrote {RESULTS}")


if __name__ == "__main__":
    main()
