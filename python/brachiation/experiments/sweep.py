"""The paper's parameter study (Section V-A): energy over arm-length ratio r2 × swing time.

Each (r2, dT) cell plans the study scenario (CONVENTIONS.md: start pose with the tip at (−1, 0),
target (1, 0)) with T = T*(r2) + dT, T* = 2·T_freefall. The cells run on
:func:`~brachiation.experiments.executor.run_tasks` (a local pool of worker processes by
default, the Dask cluster at ``scheduler=ADDRESS`` otherwise) as one dependency graph: the cell
of each r2 nearest dT = 0 (the anchor) is solved cold; every other cell is warm-started from its
solved neighbour towards the anchor and starts as soon as that one is done, the cells with the
longest chain behind them first (``warm=False``: every cell cold and independent, from all the
planner's guesses).

Every finished cell is written to ``cells/`` at once (atomically), so an interrupted sweep
resumes where it stopped and recomputes only what is missing. ``settings.json`` records every
input that changes a cell (method, knot step, start, target, robot family, solver limits, warm
start): resuming with other settings is refused, naming the difference. A cell that cannot be
read is named, set aside (``*.unreadable``) and recomputed; a lock file refuses a second sweep
on the same folder while one runs.
"""

from __future__ import annotations

import json
import math
import os
import time
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from tqdm import tqdm

from brachiation import io, plots, schema, validate
from brachiation._core import Robot
from brachiation.config import SWEEP_Q0, SWEEP_TARGET
from brachiation.errors import ParameterError, PlanningError
from brachiation.experiments.common import out_dir, write_csv, write_json
from brachiation.experiments.executor import run_tasks
from brachiation.planning import Plan, Planner, freefall_time
from brachiation.planning.limits import DEFAULT_KNOT_DT

DEFAULT_R2 = (0.2, 0.35, 0.5, 0.65, 0.8)
MAX_ITER = 250  # IPOPT iterations per initial guess
FATROP_MAX_ITER = 100
"""fatrop iterations per initial guess: over the grid a converging fatrop solve takes 10–100
(one of 60 took 165, tied by another guess) and a failing one runs to its limit before the
IPOPT fallback, so a lower limit mostly saves the time of failures."""
MAX_WALL_TIME = 8.0  # s, per IPOPT attempt
DEFAULT_DT = (-0.5, -0.25, 0.0, 0.25, 0.5)
FORMAT = "brachiation.sweep/2"
"""Tag of ``settings.json`` and of every cell (``/1`` cells carried no settings)."""
LOCK = ".sweep.lock"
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
    "guess",
]


def cell_name(r2: float, dT: float) -> str:
    return f"r2_{r2:.4f}_dT_{dT:+.4f}.json"


def t_star(r2: float) -> float:
    """T* = 2·T_freefall (s) of the study scenario for ratio ``r2``."""
    return 2.0 * freefall_time(Robot.paper_with_ratio(r2), list(SWEEP_Q0), list(SWEEP_TARGET))


def settings(method: str = "paper", dt: float = DEFAULT_KNOT_DT, warm: bool = True) -> dict:
    """Every input that changes a cell's result (the resume key of a sweep folder)."""
    return {
        "format": FORMAT,
        "method": method,
        "dt_s": float(dt),
        "q0": list(SWEEP_Q0),
        "target": list(SWEEP_TARGET),
        "robot_family": "Robot.paper_with_ratio(r2)",
        "robot_at_r2_0.5": Robot.paper_with_ratio(0.5).to_dict(),
        "max_iter": MAX_ITER,
        "fatrop_max_iter": FATROP_MAX_ITER,
        "max_wall_time_s": MAX_WALL_TIME,
        "warm_start": bool(warm),
    }


def solve_chain(
    r2: float,
    dTs: tuple[float, ...],
    method: str = "paper",
    dt: float = DEFAULT_KNOT_DT,
    seed: dict | None = None,
    warm: bool = True,
) -> list[dict]:
    """Plans the cells ``dTs`` of one r2 in order with one reusable Planner (runs on a worker).
    With ``warm``, each is warm-started from the last solved cell (``seed``: a cell row with
    ``q``, ``qd``, ``tau``, or ``None``: the first from the guesses alone) and then explores the
    planner's standard guesses too, keeping the best (``Planner.solve(explore=True)``): never
    worse than a cold solve from those guesses. Returns the cell rows."""
    robot = Robot.paper_with_ratio(r2)
    ts = t_star(r2)
    planner = Planner(
        robot,
        method=method,
        dt=dt,
        solver_options={
            "fatrop": {"max_iter": FATROP_MAX_ITER},
            "ipopt": {"max_iter": MAX_ITER, "max_wall_time": MAX_WALL_TIME},
        },
    )
    prev = None
    if warm and seed is not None and seed.get("success"):
        q = np.asarray(seed["q"], dtype=float)
        prev = Plan(
            t=np.linspace(0.0, seed["T_s"], len(q)),
            q=q,
            qd=np.asarray(seed["qd"], dtype=float),
            tau=np.asarray(seed["tau"], dtype=float),
            robot=robot,
            target=np.asarray(SWEEP_TARGET),
            method=method,
            success=True,
        )
    rows = []
    for dT in dTs:
        T = ts + dT
        t0 = time.perf_counter()
        row = {"r2": r2, "dT_s": dT, "T_star_s": ts, "T_s": T}
        try:
            p = planner.solve(
                list(SWEEP_Q0), list(SWEEP_TARGET), T=T, warm_start=prev, explore=True
            )
            row |= {
                "status": p.status,
                "success": True,
                "cost": p.cost,
                "energy_J": p.energy,
                "energy_abs_J": p.energy_abs,
                "max_abs_tau_Nm": float(np.abs(p.tau).max()),
                "guess": p._solver_state["guess"],
                "q": p.q.tolist(),
                "qd": p.qd.tolist(),
                "tau": p.tau.tolist(),
            }
            prev = p if warm else None
        except PlanningError as e:
            row |= {"status": e.status or str(e), "success": False, "cost": math.nan}
            row |= {"energy_J": math.nan, "energy_abs_J": math.nan, "max_abs_tau_Nm": math.nan}
            row["guess"] = ""
        row["solve_time_s"] = time.perf_counter() - t0
        rows.append(row)
    return rows


def _check_settings(out: Path, cells: Path, wanted: dict) -> None:
    """Writes ``settings.json``, or refuses a folder computed with other settings."""
    path = out / "settings.json"
    if not path.exists():
        if any(cells.glob("*.json")):
            raise ParameterError(
                f"{cells} holds cells of a sweep without {path.name} (an older format, settings "
                "unknown): resume refused; use another --out or delete the folder"
            )
        write_json(path, wanted)
        return
    try:
        have = json.loads(path.read_text())
        if not isinstance(have, dict):
            raise ParameterError("not a JSON object")
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise ParameterError(
            f"{path}: unreadable sweep settings ({e}); delete the folder or use another --out"
        ) from None
    diff = [k for k in wanted if have.get(k) != wanted[k]]
    if diff:
        was = ", ".join(f"{k} = {have.get(k)!r}" for k in diff)
        now = ", ".join(f"{k} = {wanted[k]!r}" for k in diff)
        raise ParameterError(
            f"{out} holds a sweep computed with {was}; this one has {now}: resume refused "
            "(use another --out, or the same settings)"
        )


def _read_cell(path: Path, say) -> dict | None:
    """The row stored in ``path``; ``None`` if absent; an unreadable or foreign cell is named,
    renamed to ``*.unreadable`` and reported as absent (so it is recomputed)."""
    if not path.exists():
        return None
    try:
        row = json.loads(path.read_text())
        if not isinstance(row, dict) or row.get("format") != FORMAT:
            raise ParameterError(f"not a {FORMAT} cell")
        _check_cell(row, path.name)  # schema.Invalid is a ValueError
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as e:
        aside = path.with_name(path.name + ".unreadable")
        os.replace(path, aside)
        say(f"sweep: {path} is unreadable ({e}); set aside as {aside.name}, recomputing it")
        return None
    return row


_ROWS = schema.List(schema.List(schema.Real(), max_len=64), min_len=2, max_len=100_000)
_CELL = {
    "format": schema.Str((FORMAT,)),
    "r2": schema.Real(),
    "dT_s": schema.Real(),
    "T_star_s": schema.Real(gt=0.0),
    "T_s": schema.Real(gt=0.0),
    "status": schema.Str(),
    "success": schema.Bool(),
    "solve_time_s": schema.Real(lo=0.0),
}
_NUMBERS = ("cost", "energy_J", "energy_abs_J", "max_abs_tau_Nm")
SOLVED_CELL = schema.Record(
    _CELL | {k: schema.Real() for k in _NUMBERS} | {"q": _ROWS, "qd": _ROWS, "tau": _ROWS},
    {"guess": schema.Str()},
)
"""A solved cell (:mod:`brachiation.schema`): its numbers finite, its arrays (the next cell's
warm start) lists of rows of finite numbers."""
FAILED_CELL = schema.Record(
    _CELL | {k: schema.Real(nan=True, inf=True) for k in _NUMBERS}, {"guess": schema.Str()}
)
"""A cell whose plan failed: its numbers may be NaN."""


def _check_cell(row: dict, name: str) -> None:
    """Raises ``schema.Invalid`` naming the first field of a stored cell that is missing, of the
    wrong type or out of range (:data:`SOLVED_CELL`, :data:`FAILED_CELL`), or when the cell is
    another cell's (its r2 and dT name another file) or its arrays are not ``(K, n)``,
    ``(K, n)``, ``(K, n−1)`` for the sweep's robot."""
    schema.Record({"success": schema.Bool()}, extra=schema.Json())(row)
    row = (SOLVED_CELL if row["success"] else FAILED_CELL)(row)
    r2, dT = row["r2"], row["dT_s"]
    if cell_name(r2, dT) != name:
        raise schema.Invalid(
            "", f"it holds the cell r2 = {r2:g}, dT = {dT:g} (another cell's name)"
        )
    if row["success"]:
        n, nu = len(SWEEP_Q0), Robot.paper().n_actuated  # the paper family
        arrays = {k: np.asarray(row[k], dtype=float) for k in ("q", "qd", "tau")}
        if any(a.ndim != 2 for a in arrays.values()):
            raise schema.Invalid("q", "`qd` and `tau` must be lists of rows of equal length")
        k = arrays["q"].shape[0]
        schema.arrays(arrays, {"q": (k, n), "qd": (k, n), "tau": (k, nu)})


def _blocked(cell, dTs, stored, warm) -> bool:
    """Whether ``cell`` waits for another missing cell: with ``warm``, each cell is seeded by
    its neighbour towards the anchor (the dT nearest 0), so it waits while one between it and
    the anchor (included) is not computed."""
    if not warm:
        return False
    r, d = cell
    anchor = min(dTs, key=abs)
    return any(
        stored.get((r, e)) is None for e in dTs if e != d and min(anchor, d) <= e <= max(anchor, d)
    )


def _waiting_behind(d, dTs, warm) -> list[float]:
    """The dT values of one r2 whose cells wait for the cell at ``d`` (itself included): its
    side of the anchor from it outwards (both sides for the anchor); only itself without
    ``warm``."""
    anchor = min(dTs, key=abs)
    if not warm:
        return [d]
    if d == anchor:
        return list(dTs)
    outward = [e for e in dTs if (e - anchor) * (d - anchor) > 0]
    return [e for e in outward if abs(e - anchor) >= abs(d - anchor)]


def _seed(cell, dTs, stored, warm) -> dict | None:
    """The solved cell nearest ``cell`` on the anchor's side (``None``: a cold start)."""
    if not warm:
        return None
    r, d0 = cell
    anchor = min(dTs, key=abs)
    inward = sorted(
        (d for d in dTs if min(anchor, d0) <= d <= max(anchor, d0) and d != d0),
        key=lambda d: abs(d - d0),
    )
    for d in inward:
        row = stored.get((r, d))
        if row is not None and row.get("success"):
            return row
    return None


def run_sweep(
    r2s=DEFAULT_R2,
    dTs=DEFAULT_DT,
    out: str | Path = "out/sweep",
    *,
    workers: int = 2,
    scheduler: str | None = None,
    method: str = "paper",
    dt: float = DEFAULT_KNOT_DT,
    warm: bool = True,
    progress: bool = True,
    quiet: bool = False,
) -> list[dict]:
    """Runs (or resumes) the sweep over ``r2s`` × ``dTs`` (s) with ``workers`` local processes
    or on the Dask cluster at ``scheduler``; returns one row per cell and writes CSV, JSON and
    figures to ``out``. Bad arguments (r2 outside (0, 1), a non-finite or repeated dT,
    ``workers`` < 1, another ``method``/``dt`` than the folder's) raise ``ParameterError``
    before any work."""
    workers = validate.count(workers, "workers", 1)
    method = validate.choice(method, "method", ("paper", "trapezoidal"))
    dt = validate.positive(dt, "dt")
    say = (lambda *a: None) if quiet else print
    r2s, dTs = _grid(r2s, "r2"), _grid(dTs, "dT")
    for r in r2s:
        if not 0.0 < r < 1.0:
            raise ParameterError(f"r2 must lie in (0, 1), got {r}")
    out = out_dir(out)
    cells = out_dir(out / "cells")
    wanted = settings(method, dt, warm)
    with io.exclusive(out / LOCK, "sweep"):
        _check_settings(out, cells, wanted)
        stored = {(r, d): _read_cell(cells / cell_name(r, d), say) for r in r2s for d in dTs}
        n_cells = sum(row is None for row in stored.values())
        say(f"sweep: {len(r2s)}×{len(dTs)} cells, {n_cells} to compute, results in {out}")
        t0 = time.perf_counter()
        bar = tqdm(total=n_cells, disable=not progress, desc="cells", unit="cell")

        submitted = set()

        def ready() -> list[tuple]:
            # Missing cells whose seed is computed, as tasks; ``then`` of every finished cell.
            cells_ready = [
                (r, d)
                for r in r2s
                for d in dTs
                if stored[(r, d)] is None
                and (r, d) not in submitted
                and not _blocked((r, d), dTs, stored, warm)
            ]
            submitted.update(cells_ready)
            return [
                (r, (d,), method, dt, _seed((r, d), dTs, stored, warm), warm)
                for r, d in cells_ready
            ]

        def store(_i, rows):
            for row in rows:
                row = {"format": FORMAT, **row}
                io.write_text(cells / cell_name(row["r2"], row["dT_s"]), json.dumps(row))
                stored[(row["r2"], row["dT_s"])] = row
                bar.update(1)

        def downstream(task) -> float:
            # Seconds of swing left in the chain this cell starts: long chains go first.
            r, (d,) = task[0], task[1]
            ts = t_stars[r]
            return sum(ts + e for e in _waiting_behind(d, dTs, warm))

        t_stars = {r: t_star(r) for r in r2s}
        try:
            run_tasks(
                solve_chain,
                ready(),
                workers=workers,
                scheduler=scheduler,
                on_result=store,
                then=lambda _i, _rows: ready(),
                priority=downstream,
                total=n_cells,
            )
        finally:
            bar.close()
        wall = time.perf_counter() - t0
        rows = [stored[(r, d)] for r in r2s for d in dTs]
        summary = summarise(rows, r2s, dTs, out)
        summary |= {
            "wall_time_s": wall,
            "cells_computed": n_cells,
            "workers": workers if scheduler is not None else max(1, min(workers, n_cells)),
        }
        write_json(out / "metrics.json", summary)
    say(f"sweep done in {wall:.1f} s; " + "; ".join(summary["findings"]))
    return rows


def _grid(values, name: str) -> tuple[float, ...]:
    try:
        out = tuple(float(v) for v in values)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be a list of numbers, got {values!r}") from None
    if not out:
        raise ParameterError(f"`{name}` needs at least one value")
    bad = [v for v in out if not math.isfinite(v)]
    if bad:
        raise ParameterError(f"`{name}` values must be finite, got {bad}")
    if len(set(out)) != len(out):
        raise ParameterError(f"`{name}` values must be distinct, got {list(out)}")
    return out


def summarise(rows, r2s, dTs, out: Path) -> dict:
    """Writes ``sweep.csv``, the heat maps, ``t_star.png`` and ``sticks.png`` of the cell
    ``rows``; returns the summary (the paper's conclusions checked)."""
    write_csv(out / "sweep.csv", rows, COLUMNS)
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
    summary["T_star_s"] = ts
    return summary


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
    col0 = dTs[int(np.argmin(np.abs(np.array(dTs))))]
    picks = [r2s[0], r2s[-1]] if len(r2s) > 1 else [r2s[0]]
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
