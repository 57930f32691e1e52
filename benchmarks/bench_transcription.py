"""Which transcription should be the default: measured over robots and swing times, not on the
paper's robot alone.

For a 2-, 3-, 4- (the paper's) and 5-link chain, each starting with its tip on the bar behind
and swinging to the bar ahead, at the default swing time and at 1.5× and 2× it, both
transcriptions (``"paper"``, ``"trapezoidal"``) are planned and then tracked by the MPC on the
RK4 plant. Printed and written to ``benchmarks/results/transcription.json``: success, plan
time, the replay drift of the plan's torques (``plan.replay_error``, rad), the tracked run's
final tip error (mm) and E_abs (J).

Run: ``python benchmarks/bench_transcription.py`` (a few minutes).
"""

from __future__ import annotations

import json
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

import brachiation as br
from provenance import load, speed_probe, stamp

OUT = Path(__file__).parent / "results" / "transcription.json"


def rods(n: int, length: float, mass: float, torque: float) -> br.Robot:
    return br.Robot(
        lengths=[length] * n,
        masses=[mass] * n,
        coms=[0.5 * length] * n,
        inertias=[mass * length**2 / 12] * n,
        torque_limit=torque,
    )


def on_back_bar(robot: br.Robot, spacing: float) -> np.ndarray:
    """A pose with the tip on the bar behind, close to hanging."""

    def residual(q):
        return np.r_[robot.tip(q) - [-spacing, 0.0], 1e-2 * q[1:]]

    q = least_squares(residual, np.r_[-2.0, np.full(robot.n - 1, -0.3)]).x
    return (q + np.pi) % (2 * np.pi) - np.pi


ROBOTS = {
    "2-link (0.314 m, 3 N·m)": (
        br.Robot(
            lengths=[0.314, 0.314],
            masses=[1.04, 0.63],
            coms=[0.157, 0.157],
            inertias=[1.04 * 0.314**2 / 12, 0.63 * 0.314**2 / 12],
            torque_limit=3.0,
        ),
        0.34,
    ),
    "3-link (0.3 m, 4 N·m)": (rods(3, 0.3, 0.5, 4.0), 0.5),
    "4-link (paper)": (br.Robot.paper(), None),
    "5-link (0.25 m, 4 N·m)": (rods(5, 0.25, 0.4, 4.0), 0.7),
}


def main() -> dict:
    load0, probe0 = load(), speed_probe()
    rows = []
    for name, (robot, spacing) in ROBOTS.items():
        if spacing is None:
            q0, target = np.array([-2.35, 0.0, -1.55, 0.0]), (0.8, 0.0)
        else:
            q0, target = on_back_bar(robot, spacing), (spacing, 0.0)
        base = br.plan(robot, q0, target).T
        for factor in (1.0, 1.5, 2.0):
            T = factor * base
            for method in ("paper", "trapezoidal"):
                row = {"robot": name, "T_s": round(T, 4), "factor": factor, "method": method}
                t0 = time.perf_counter()
                try:
                    plan = br.plan(robot, q0, target, T=T, method=method)
                except br.PlanningError as e:
                    row.update(success=False, status=e.status)
                    rows.append(row)
                    print(row)
                    continue
                row["plan_s"] = round(time.perf_counter() - t0, 3)
                run = br.track(robot, plan)
                row.update(
                    success=True,
                    replay_error_rad=float(plan.replay_error),
                    tracked_tip_error_mm=float(1e3 * np.linalg.norm(run.tip_error[-1])),
                    E_abs_J=float(plan.energy_abs),
                )
                rows.append(row)
                print(row)
    out = {"rows": rows, "provenance": stamp(load0, probe0)}
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    summary = {}
    for method in ("paper", "trapezoidal"):
        ok = [r for r in rows if r["method"] == method and r["success"]]
        summary[method] = {
            "verified": f"{len(ok)} / {sum(r['method'] == method for r in rows)}",
            "median_tip_error_mm": float(np.median([r["tracked_tip_error_mm"] for r in ok])),
            "max_tip_error_mm": float(max(r["tracked_tip_error_mm"] for r in ok)),
            "median_replay_error_rad": float(np.median([r["replay_error_rad"] for r in ok])),
            "median_plan_s": float(np.median([r["plan_s"] for r in ok])),
        }
    out["summary"] = summary
    OUT.write_text(json.dumps(out, indent=1) + "\n")
    for method, s in summary.items():
        print(method, s)
    return out


if __name__ == "__main__":
    main()
