"""Where in-loop re-planning stops recovering: heavier discs and a second hit.

Scenario: the paper's tracking swing, MPC at 1 kHz with a ``br.Replanner`` (measured latencies
unless ``--latency``). A free disc (radius 0.05 m) on the tip's planned path, hit at 45 % of the
swing, of mass 0.4 … 3.2 kg; and two 0.4 kg discs on the tip's path, hit at 35 % and 60 %.
Recovered = final tip error < 2 cm and tip speed < 0.1 m/s at the end of the last plan. For each
case the script also records what limits the recovery: the largest planned torque of the
applied re-plans against the torque limit, the re-planned swing time against its bound, and
the re-plans that failed or came too late.

The outcome depends on the measured solve times (they decide where each re-plan starts and
whether it arrives in time), so every case runs ``--runs`` times (5), each run with a fresh
re-planner; the rows of the first run are stored with every run's outcome per case
(``runs``: final tip error, mm, final tip speed, m/s, and recovered).

Writes ``benchmarks/results/replan_limits.json``. Run: ``python benchmarks/replan_limits.py``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import brachiation as br
from brachiation.experiments.robustness import place_body

Q0 = np.array([-2.35, 0.0, -1.55, 0.0])
TARGET = (0.8, 0.0)
MASSES = (0.4, 0.8, 1.6, 3.2)
RESULTS = Path(__file__).parent / "results" / "replan_limits.json"


def case(robot, plan, bodies, rp, label) -> dict:
    alone = br.track(robot, plan, bodies=[br.FreeBody(**b) for b in bodies])
    run = br.track(robot, plan, bodies=[br.FreeBody(**b) for b in bodies], replan=rp)
    err = float(np.linalg.norm(run.tip_error[-1]))
    speed = float(np.linalg.norm(robot.tip_velocity(run.q[-1], run.qd[-1])))
    applied = [r for r in run.replans if r.t_applied is not None]
    row = {
        "case": label,
        "mpc_alone_error_mm": 1e3 * float(np.linalg.norm(alone.tip_error[-1])),
        "final_error_mm": 1e3 * err,
        "final_speed_m_s": speed,
        "recovered": err < 0.02 and speed < 0.1,
        "replans": len(run.replans),
        "applied": len(applied),
        "failed": [r.status[:120] for r in run.replans if r.t_applied is None],
        "max_planned_torque_Nm": max(
            (float(np.abs(r.plan.tau).max()) for r in applied), default=None
        ),
        "torque_limit_Nm": float(np.max(robot.torque_limit)),  # the paper's: 5 on every joint
        "max_applied_torque_Nm": float(np.abs(run.tau).max()),
        "replanned_T_s": [float(r.plan.T) for r in applied],
        "t_end_s": float(run.t[-1]),
    }
    print(
        f"{label:>28}: alone {row['mpc_alone_error_mm']:7.1f} mm, re-planning "
        f"{row['final_error_mm']:7.1f} mm at {speed:.3f} m/s, {len(applied)}/{len(run.replans)} "
        f"re-plans applied, |τ| ≤ {row['max_applied_torque_Nm']:.2f} N·m",
        flush=True,
    )
    return row


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--latency", type=float, default=None, help="fixed latency [s]")
    ap.add_argument("--runs", type=int, default=5, help="repetitions of every case (5)")
    args = ap.parse_args()
    robot = br.Robot.paper()
    planner = br.Planner(robot, method="paper")
    plan = planner.solve(Q0, TARGET)
    fine = plan.resample(0.001)
    at45 = place_body(robot, fine, 0.45 * plan.T, 0.05, robot.n)
    cases = [
        (f"{m} kg disc, tip at 45 %", [{"center": at45, "radius": 0.05, "mass": m}]) for m in MASSES
    ]
    first = place_body(robot, fine, 0.35 * plan.T, 0.05, robot.n)
    second = place_body(robot, fine, 0.60 * plan.T, 0.05, robot.n)
    two = [{"center": c, "radius": 0.05, "mass": 0.4} for c in (first, second)]
    cases.append(("two 0.4 kg discs, 35 % and 60 %", two))
    runs = []
    for k in range(args.runs):
        print(f"run {k + 1} of {args.runs}", flush=True)
        rp = br.Replanner(planner, TARGET, latency=args.latency)
        runs.append([case(robot, plan, bodies, rp, label) for label, bodies in cases])
    rows = runs[0]
    for i, row in enumerate(rows):
        row["runs"] = [
            {k: r[i][k] for k in ("final_error_mm", "final_speed_m_s", "recovered")} for r in runs
        ]
        row["recovered_runs"] = sum(r[i]["recovered"] for r in runs)
    for row in rows:
        print(f"{row['case']:>32}: recovered in {row['recovered_runs']} of {args.runs} runs")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({"latency_s": args.latency, "cases": rows}, indent=1) + "\n")


if __name__ == "__main__":
    main()
