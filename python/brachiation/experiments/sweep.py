"""The paper's parameter study (Section V-A): energy over arm-length ratio r2 × swing time.

Each (r2, dT) cell plans the study scenario (CONVENTIONS.md: start pose with the tip at (−1, 0),
target (1, 0)) with T = T*(r2) + dT, T* = 2·T_freefall. Cells run on a ``dask.distributed``
cluster: a local one of worker processes by default, a remote one with ``scheduler=ADDRESS`` —
the same code path. Every finished cell is written to ``cells/`` at once, so an interrupted sweep
resumes where it stopped and recomputes only what is missing.
"""

from __future__ import annotations

import csv
import json
import math
import time
from pathlib import Path

import numpy as np

from brachiation import plots
from brachiation.config import SWEEP_Q0, SWEEP_TARGET
from brachiation.errors import ParameterError
from brachiation.experiments.common import out_dir, write_json
from brachiation.planning.limits import DEFAULT_KNOT_DT

DEFAULT_R2 = (0.2, 0.35, 0.5, 0.65, 0.8)
MAX_ITER = 250  # per initial guess and solver
MAX_WALL_TIME = 8.0  # s, per IPOPT attempt
DEFAULT_DT = (-0.5, -0.25, 0.0, 0.25, 0.5)
COLUMNS = [
    "r2",
    "dT_s",
    "T_star_s",
    "T_s",
    "status",
    "success",
    "cost",
    "energy_J",
    "energy_abs_J",
    "max_abs_tau_Nm",
    "solve_time_s",
]


def cell_name(r2: float, dT: float) -> str:
    return f"r2_{r2:.4f}_dT_{dT:+.4f}.json"


def t_star(r2: float) -> float:
    """T* = 2·T_freefall (s) of the study scenario for ratio ``r2``."""
    from brachiation._core import Robot
    from brachiation.planning import freefall_time

    return 2.0 * freefall_time(Robot.paper_with_ratio(r2), list(SWEEP_Q0), list(SWEEP_TARGET))


def solve_row(
    r2: float, dTs: tuple[float, ...], method: str = "paper", dt: float = DEFAULT_KNOT_DT
) -> list:
    """Plans every dT for one r2 with one reusable Planner (runs on a dask worker)."""
    from brachiation._core import Robot
    from brachiation.errors import PlanningError
    from brachiation.planning import Planner

    robot = Robot.paper_with_ratio(r2)
    ts = t_star(r2)
    # Every T has its own knot count (its own NLP), so a planner per cell costs nothing extra;
    # the iteration cap bounds the time spent on guesses that wander at the window's edges.
    planner = Planner(
        robot,
        method=method,
        dt=dt,
        solver_options={
            "fatrop": {"max_iter": MAX_ITER},
            "ipopt": {"max_iter": MAX_ITER, "max_wall_time": MAX_WALL_TIME},
        },
    )
    rows, warm = [], None
    for dT in dTs:
        T = ts + dT
        t0 = time.perf_counter()
        row = {"r2": r2, "dT_s": dT, "T_star_s": ts, "T_s": T}
        try:
            p = planner.solve(list(SWEEP_Q0), list(SWEEP_TARGET), T=T, warm_start=warm)
            row |= {
                "status": p.status,
                "success": True,
                "cost": p.cost,
                "energy_J": p.energy,
                "energy_abs_J": p.energy_abs,
                "max_abs_tau_Nm": float(np.abs(p.tau).max()),
                "q": p.q.tolist(),
            }
        except PlanningError as e:
            row |= {"status": e.status or str(e), "success": False, "cost": math.nan}
            row |= {"energy_J": math.nan, "energy_abs_J": math.nan, "max_abs_tau_Nm": math.nan}
        row["solve_time_s"] = time.perf_counter() - t0
        rows.append(row)
    return rows


def run_sweep(
    r2s=DEFAULT_R2,
    dTs=DEFAULT_DT,
    out: str | Path = "out/sweep",
    *,
    workers: int = 2,
    scheduler: str | None = None,
    method: str = "paper",
    progress: bool = True,
    quiet: bool = False,
) -> list[dict]:
    """Runs (or resumes) the sweep; returns one row per cell and writes CSV, JSON and figures."""
    from dask.distributed import Client, LocalCluster, as_completed
    from tqdm import tqdm

    out = out_dir(out)
    cells = out_dir(out / "cells")
    say = (lambda *a: None) if quiet else print
    r2s, dTs = tuple(float(r) for r in r2s), tuple(float(d) for d in dTs)
    for r in r2s:
        if not 0.0 < r < 1.0:
            raise ParameterError(f"r2 must lie in (0, 1), got {r}")
    todo = {r: tuple(d for d in dTs if not (cells / cell_name(r, d)).exists()) for r in r2s}
    todo = {r: d for r, d in todo.items() if d}
    n_cells = sum(len(d) for d in todo.values())
    say(f"sweep: {len(r2s)}×{len(dTs)} cells, {n_cells} to compute, results in {out}")
    t0 = time.perf_counter()
    if todo:
        cluster = None
        if scheduler:
            client = Client(scheduler)
        else:
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None
            )
            client = Client(cluster)
        try:
            # One task per cell, the edges of the time window (the slowest) first, so that the
            # workers stay busy to the end.
            cells_todo = sorted(
                ((r, d) for r, ds in todo.items() for d in ds), key=lambda c: -abs(c[1])
            )
            tasks = [client.submit(solve_row, r, (d,), method, pure=False) for r, d in cells_todo]
            bar = tqdm(total=n_cells, disable=not progress, desc="cells", unit="cell")
            for fut in as_completed(tasks):
                for row in fut.result():
                    path = cells / cell_name(row["r2"], row["dT_s"])
                    path.write_text(json.dumps(row))
                    bar.update(1)
            bar.close()
        finally:
            client.close()
            if cluster is not None:
                cluster.close()
    wall = time.perf_counter() - t0
    rows = [json.loads((cells / cell_name(r, d)).read_text()) for r in r2s for d in dTs]
    with (out / "sweep.csv").open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=COLUMNS, extrasaction="ignore")
        w.writeheader()
        w.writerows(rows)
    energy = np.array([[_cell(rows, r, d)["energy_J"] for d in dTs] for r in r2s], dtype=float)
    energy_abs = np.array(
        [[_cell(rows, r, d)["energy_abs_J"] for d in dTs] for r in r2s], dtype=float
    )
    plots.save(
        plots.energy_heatmap(
            np.array(r2s), np.array(dTs), energy, title="Net actuator work E (paper's measure)"
        ),
        out / "heatmap.png",
    )
    plots.save(
        plots.energy_heatmap(
            np.array(r2s),
            np.array(dTs),
            energy_abs,
            title="Absolute actuator work E_abs",
            label="E_abs [J]",
        ),
        out / "heatmap_abs.png",
    )
    ts = np.array([_cell(rows, r, dTs[0])["T_star_s"] for r in r2s])
    plots.save(plots.freefall_vs_ratio(np.array(r2s), ts), out / "t_star.png")
    _stick_examples(rows, r2s, dTs, out)
    summary = {"E": conclusions(r2s, dTs, energy), "E_abs": conclusions(r2s, dTs, energy_abs)}
    summary["findings"] = [f"E: {f}" for f in summary["E"]["findings"]] + [
        f"E_abs: {f}" for f in summary["E_abs"]["findings"]
    ]
    summary |= {"wall_time_s": wall, "cells_computed": n_cells, "workers": workers}
    write_json(out / "metrics.json", summary)
    say(f"sweep done in {wall:.1f} s; " + "; ".join(summary["findings"]))
    return rows


def _cell(rows, r, d):
    for row in rows:
        if math.isclose(row["r2"], r) and math.isclose(row["dT_s"], d):
            return row
    raise ParameterError(f"the sweep has no cell r2 = {r}, dT = {d} s")


def conclusions(r2s, dTs, energy: np.ndarray) -> dict:
    """The paper's three claims, checked in numbers (not forced)."""
    findings = []
    best_dT = []
    for i, r in enumerate(r2s):
        row = energy[i]
        if np.all(np.isnan(row)):
            best_dT.append(math.nan)
            continue
        j = int(np.nanargmin(row))
        best_dT.append(dTs[j])
        findings.append(f"r2={r:.2f}: minimum {row[j]:.3f} J at dT={dTs[j]:+.2f} s")
    col0 = int(np.argmin(np.abs(np.array(dTs))))
    e_star = energy[:, col0]
    monotone = bool(np.all(np.diff(e_star[~np.isnan(e_star)]) > 0))
    return {
        "r2": list(r2s),
        "dT_s": list(dTs),
        "energy_J": energy,
        "best_dT_per_r2_s": best_dT,
        "best_energy_per_r2_J": [
            float(np.nanmin(r)) if np.any(~np.isnan(r)) else None for r in energy
        ],
        "min_inside_window": bool(
            all(not math.isnan(b) and min(dTs) < b < max(dTs) for b in best_dT)
        ),
        "energy_at_T_star_J": e_star,
        "shorter_lower_arm_lower_energy_at_T_star": monotone,
        "findings": findings,
    }


def _stick_examples(rows, r2s, dTs, out: Path) -> None:
    from brachiation._core import Robot

    col0 = dTs[int(np.argmin(np.abs(np.array(dTs))))]
    picks = [r2s[0], r2s[-1]] if len(r2s) > 1 else [r2s[0]]
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, len(picks), figsize=(6.0 * len(picks), 4.0), layout="constrained")
    axes = np.atleast_1d(axes)
    for ax, r in zip(axes, picks, strict=True):
        row = _cell(rows, r, col0)
        if not row.get("success"):
            ax.set_title(f"r2 = {r:.2f}: no plan ({row['status']})")
            continue
        plots.stick_diagram(
            Robot.paper_with_ratio(r),
            np.array(row["q"]),
            ax=ax,
            target=SWEEP_TARGET,
            title=f"r2 = {r:.2f}, T = T* = {row['T_s']:.2f} s, E = {row['energy_J']:.2f} J",
        )
    plots.save(fig, out / "sticks.png")
