"""Helpers shared by the experiments: output folders, JSON metrics, printing."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np

from brachiation import io


def out_dir(path: str | Path) -> Path:
    p = Path(path)
    p.mkdir(parents=True, exist_ok=True)
    return p


def _plain(x):
    if isinstance(x, dict):
        return {k: _plain(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.floating | np.integer):
        return x.item()
    return x


def write_json(path: Path, data: dict) -> Path:
    """Writes ``data`` (numpy values made plain) as indented JSON, atomically."""
    return io.write_text(path, json.dumps(_plain(data), indent=2) + "\n")


def write_csv(path: Path, rows: list[dict], columns: list[str]) -> Path:
    """Writes ``rows`` as CSV with the header ``columns`` (other keys ignored), atomically."""
    with io.atomic(path) as tmp, tmp.open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    return Path(path)


def plan_metrics(plan) -> dict:
    """Numbers that describe a plan (SI units)."""
    return {
        "T_s": float(plan.T),
        "knots": len(plan.t),
        "method": plan.method,
        "cost": float(plan.cost),
        "energy_J": float(plan.energy),
        "energy_abs_J": float(plan.energy_abs),
        "tau_min_Nm": float(plan.tau.min()),
        "tau_max_Nm": float(plan.tau.max()),
        "solve_time_s": float(plan.solve_time),
        "iterations": int(plan.iterations),
        "status": str(plan.status),
        "replay_error_rad": float(plan.replay_error),
    }


def run_metrics(run) -> dict:
    """Numbers that describe a closed-loop run (SI units; solve times in µs)."""
    st = np.asarray(run.solve_times) * 1e6
    return {
        "final_tip_error_m": [float(v) for v in run.tip_error[-1]],
        "max_tip_error_m": float(np.linalg.norm(run.tip_error, axis=1).max()),
        "energy_J": float(run.energy),
        "energy_abs_J": float(run.energy_abs),
        "tau_min_Nm": float(run.tau.min()),
        "tau_max_Nm": float(run.tau.max()),
        "solve_time_median_us": float(np.median(st)) if st.size else 0.0,
        "solve_time_p99_us": float(np.percentile(st, 99)) if st.size else 0.0,
        "fallbacks": int(run.fallbacks),
        "status": str(run.status),
    }


def timed_by_the_clock(task: tuple) -> bool:
    """Whether a study's task for the controller row named by its first item re-plans (the
    row's name ends in "re-planning"), so that its outcome depends on measured solve times:
    the hit map and the Monte-Carlo run those tasks alone (``run_tasks(alone=)``)."""
    return str(task[0]).endswith("re-planning")
