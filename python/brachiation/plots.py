"""Figures of the paper, in one consistent style (SI units on every axis, degrees only in labels).

Every function takes an optional ``ax`` and returns the figure it drew on, so that callers can
compose panels; :func:`save` writes PNGs at a resolution readable at README size.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import LogNorm
from matplotlib.patches import Circle

from brachiation import io
from brachiation.chain import actuated_joints, torque_labels

STYLE = {
    "figure.dpi": 110,
    "savefig.dpi": 140,
    "font.size": 9.5,
    "axes.grid": True,
    "grid.alpha": 0.3,
    "axes.spines.top": False,
    "axes.spines.right": False,
    "legend.frameon": False,
    "lines.linewidth": 1.6,
}
PLAN_STYLE = {"color": "0.45", "ls": "--", "lw": 1.4}
RUN_COLORS = ["C0", "C3", "C2", "C1", "C4", "C5"]
plt.rcParams.update(STYLE)


def _fig(ax, figsize=(6.0, 4.0)):
    if ax is None:
        fig, ax = plt.subplots(figsize=figsize, layout="constrained")
        return fig, ax
    return ax.figure, ax


def save(fig, path: str | Path) -> Path:
    """Writes ``fig`` as PNG (creating the folder, atomically) and closes it."""
    path = Path(path)
    try:
        with io.atomic(path) as tmp:
            fig.savefig(tmp, format=path.suffix.lstrip(".") or "png")
    finally:
        plt.close(fig)
    return path


def draw_bar(ax, xy, label: str | None = None, color="k"):
    """A bar (grip point) seen end-on: a filled circle with a short horizontal stroke."""
    x, y = xy
    ax.plot([x - 0.05, x + 0.05], [y, y], color=color, lw=3, solid_capstyle="round", zorder=5)
    ax.plot([x], [y], "o", color=color, ms=5, zorder=6)
    if label:
        ax.annotate(label, (x, y), xytext=(0, 8), textcoords="offset points", ha="center")


def draw_discs(ax, discs, color="C1", label: str | None = None, alpha=0.35):
    """Discs to scale (obstacles or free bodies): anything with ``center`` and ``radius``."""
    for i, d in enumerate(discs):
        c = Circle(
            tuple(d.center),
            d.radius,
            facecolor=color,
            edgecolor=color,
            alpha=alpha,
            label=label if i == 0 else None,
            zorder=3,
        )
        ax.add_patch(c)


def stick_diagram(
    robot,
    q: np.ndarray,
    *,
    ax=None,
    every: int | None = None,
    target=None,
    obstacles: Sequence = (),
    bodies: Sequence = (),
    tip_path: np.ndarray | None = None,
    tip_ref: np.ndarray | None = None,
    title: str | None = None,
    frames: int = 12,
):
    """Stick diagram of a swing: ``q`` (K, n) joint trajectory, rad; positions in m.

    Draws ``frames`` evenly spaced poses (or every ``every``-th), coloured from light (start) to
    dark (end), the tip path, the grip bar at the origin, the target bar and discs to scale.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    fig, ax = _fig(ax, figsize=(6.4, 4.2))
    idx = (
        np.arange(0, len(q), every)
        if every
        else np.unique(np.linspace(0, len(q) - 1, frames).round().astype(int))
    )
    if idx[-1] != len(q) - 1:
        idx = np.r_[idx, len(q) - 1]
    cmap = plt.get_cmap("viridis")
    for j, k in enumerate(idx):
        p = robot.joint_positions(q[k])
        c = cmap(0.15 + 0.8 * j / max(len(idx) - 1, 1))
        ax.plot(p[:, 0], p[:, 1], "-", color=c, lw=2.0, alpha=0.9, zorder=4)
        ax.plot(p[1:-1, 0], p[1:-1, 1], "o", color=c, ms=2.5, zorder=4)
    if tip_ref is not None:
        ax.plot(tip_ref[:, 0], tip_ref[:, 1], label="planned tip", **PLAN_STYLE)
    if tip_path is None:
        tip_path = np.array([robot.tip(qk) for qk in q])
    ax.plot(tip_path[:, 0], tip_path[:, 1], color="C3", lw=1.2, label="tip path", zorder=4)
    draw_discs(ax, obstacles, color="C1", label="obstacle")
    draw_discs(ax, bodies, color="C4", label="free body")
    draw_bar(ax, (0.0, 0.0), "grip")
    if target is not None:
        draw_bar(ax, target, "target", color="C2")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    ax.legend(loc="lower right", fontsize=8)
    return fig


def joints(plan=None, run=None, *, title: str | None = None):
    """Joint positions [deg], velocities [rad/s] and torques [N·m] over time, plan vs run.

    Torques are labelled by their joint (``τj`` for actuated joint j, 1-based), drawn in the
    colour of that joint's angle, with each joint's ``±torque_limit`` dotted (black when all
    limits are equal)."""
    src = run if run is not None else plan
    n = src.q.shape[1]
    fig, axes = plt.subplots(1, 3, figsize=(12.0, 3.6), layout="constrained")
    for i in range(n):
        c = f"C{i}"
        if run is not None:
            axes[0].plot(run.t, np.degrees(run.q[:, i]), color=c, label=f"q{i + 1}")
            axes[1].plot(run.t, run.qd[:, i], color=c, label=f"q̇{i + 1}")
        if plan is not None:
            only = run is None
            kw = {"color": c, "ls": "-" if only else "--", "lw": 1.6 if only else 1.1}
            axes[0].plot(
                plan.t, np.degrees(plan.q[:, i]), label=f"q{i + 1}" if only else None, **kw
            )
            axes[1].plot(plan.t, plan.qd[:, i], label=f"q̇{i + 1}" if only else None, **kw)
    robot = getattr(src, "robot", None)
    nu = np.shape(src.tau)[1]
    if robot is not None and robot.n_actuated == nu:
        joint_of = [int(j) for j in actuated_joints(robot)]
        names = torque_labels(robot)
        limits = np.asarray(robot.torque_limit, dtype=float).reshape(nu)
    else:  # a plan-like object without its robot: the torques' order only
        joint_of, names, limits = list(range(nu)), [f"u{k + 1}" for k in range(nu)], None
    for k, (j, name) in enumerate(zip(joint_of, names, strict=True)):
        c = f"C{j}"  # the colour of the joint's angle
        if run is not None:
            axes[2].step(run.t[:-1], run.tau[:, k], where="post", color=c, label=name)
        if plan is not None:
            only = run is None
            kw = {"color": c, "ls": "-" if only else "--", "lw": 1.6 if only else 1.1}
            axes[2].plot(plan.t, plan.tau[:, k], label=name if only else None, **kw)
    if limits is not None and limits.size:
        uniform = bool(np.all(limits == limits[0]))
        for k, lim in enumerate(limits[:1] if uniform else limits):
            c = "k" if uniform else f"C{joint_of[k]}"
            for s in (-1, 1):
                axes[2].axhline(s * lim, color=c, lw=0.8, ls=":")
    axes[0].set_ylabel("joint angle [deg]")
    axes[1].set_ylabel("joint velocity [rad/s]")
    axes[2].set_ylabel("torque [N·m]")
    for ax in axes:
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=7, ncol=2, loc="best")
    if plan is not None and run is not None:
        axes[0].set_title("solid: run, dashed: plan", fontsize=8)
    if title:
        fig.suptitle(title)
    return fig


def tip_tracking(run, plan=None, *, title: str | None = None):
    """Tip x, y [m] over time (run vs reference) and the tip error [mm]."""
    fig, axes = plt.subplots(1, 2, figsize=(10.0, 3.6), layout="constrained")
    ref = run.tip_ref
    for j, name in enumerate("xy"):
        axes[0].plot(run.t, run.tip[:, j], color=f"C{j}", label=f"tip {name} (run)")
        axes[0].plot(run.t, ref[:, j], color=f"C{j}", ls="--", lw=1.1, label=f"tip {name} (plan)")
        axes[1].plot(run.t, 1e3 * run.tip_error[:, j], color=f"C{j}", label=f"error {name}")
    if plan is not None:
        axes[0].axvline(plan.t[-1], color="k", lw=0.8, ls=":", label="swing time T")
        axes[1].axvline(plan.t[-1], color="k", lw=0.8, ls=":")
    axes[0].set_ylabel("tip position [m]")
    axes[1].set_ylabel("tip error [mm]")
    for ax in axes:
        ax.set_xlabel("t [s]")
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    return fig


def tip_error_comparison(runs: dict, *, t_hit: float | None = None, title: str | None = None):
    """Tip-error norm [mm] over time for several controllers (``{name: run}``), log scale."""
    fig, ax = _fig(None, figsize=(6.4, 3.6))
    for j, (name, run) in enumerate(runs.items()):
        err = 1e3 * np.linalg.norm(run.tip_error, axis=1)
        ax.semilogy(run.t, np.maximum(err, 1e-3), color=RUN_COLORS[j % 6], label=name)
    if t_hit is not None:
        ax.axvline(t_hit, color="k", lw=0.8, ls=":", label="impact")
    ax.axhline(20.0, color="0.5", lw=0.8, ls="--", label="2 cm")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("‖tip error‖ [mm]")
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    return fig


def clearance(t: np.ndarray, series: dict, *, margin: float | None = None, title=None):
    """Clearance [mm] between robot and obstacle over time, one line per label."""
    fig, ax = _fig(None, figsize=(6.4, 3.4))
    for j, (name, c) in enumerate(series.items()):
        ax.plot(t[: len(c)], 1e3 * np.asarray(c), color=RUN_COLORS[j % 6], label=name)
    ax.axhline(0.0, color="k", lw=0.8)
    if margin is not None:
        ax.axhline(1e3 * margin, color="0.5", lw=0.8, ls="--", label="margin")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("clearance [mm]")
    ax.legend(fontsize=8)
    if title:
        ax.set_title(title)
    return fig


def energy_heatmap(
    r2: np.ndarray, dT: np.ndarray, energy: np.ndarray, *, title=None, label="energy E [J]"
):
    """Energy [J] over arm-length ratio r2 (rows) and swing-time offset dT [s] (columns)."""
    fig, ax = _fig(None, figsize=(6.0, 4.2))
    e = np.ma.masked_invalid(np.asarray(energy, dtype=float))
    im = ax.imshow(e, origin="lower", aspect="auto", cmap="magma_r")
    ax.set_xticks(range(len(dT)), [f"{d:+.2f}" for d in dT])
    ax.set_yticks(range(len(r2)), [f"{r:.2f}" for r in r2])
    norm = im.norm
    for i in range(e.shape[0]):
        for j in range(e.shape[1]):
            masked = np.ma.is_masked(e[i, j])
            txt = "fail" if masked else f"{e[i, j]:.2f}"
            dark = not masked and norm(e[i, j]) > 0.6  # white text on the dark end of magma_r
            ax.text(j, i, txt, ha="center", va="center", fontsize=7.5, color="w" if dark else "0.1")
    ax.grid(False)
    ax.set_xlabel("swing time offset T − T* [s]")
    ax.set_ylabel("r2 = L1 / (L1 + L2)")
    fig.colorbar(im, ax=ax, label=label)
    if title:
        ax.set_title(title)
    return fig


def freefall_vs_ratio(r2: np.ndarray, t_star: np.ndarray, *, title=None):
    """The planner's swing time T* = 2·T_freefall [s] against r2."""
    fig, ax = _fig(None, figsize=(5.0, 3.4))
    ax.plot(r2, t_star, "o-", color="C0")
    ax.set_xlabel("r2 = L1 / (L1 + L2)")
    ax.set_ylabel("T* = 2·T_freefall [s]")
    if title:
        ax.set_title(title)
    return fig


def hit_map(rows: Sequence[dict], controllers: Sequence[str], points, fractions):
    """One panel per controller: final tip error (mm, log colour scale) of the hit at each
    (point, swing fraction); recovered cells are marked ✓."""
    with plt.rc_context(STYLE):
        fig, axes = plt.subplots(
            1, len(controllers), figsize=(3.3 * len(controllers), 3.0), squeeze=False
        )
        for ax, c in zip(axes[0], controllers, strict=True):
            grid = np.full((len(points), len(fractions)), np.nan)
            ok = np.zeros_like(grid, dtype=bool)
            for r in rows:
                if r["controller"] != c:
                    continue
                i, j = list(points).index(r["point"]), list(fractions).index(r["fraction"])
                grid[i, j] = max(r["final_tip_error_mm"], 0.01)
                ok[i, j] = r["recovered"]
            im = ax.imshow(grid, cmap="magma_r", norm=LogNorm(0.1, 1000.0), aspect="auto")
            for i in range(len(points)):
                for j in range(len(fractions)):
                    v = grid[i, j]
                    txt = f"{v:.0f}" if v >= 10 else f"{v:.1f}"
                    ax.text(
                        j,
                        i,
                        txt + (" ✓" if ok[i, j] else ""),
                        ha="center",
                        va="center",
                        fontsize=7,
                        color="w" if v > 30 else "k",
                    )
            ax.set_xticks(range(len(fractions)), [f"{f:.2f}" for f in fractions])
            n = max(points)
            ax.set_yticks(
                range(len(points)), ["tip" if p == n else f"joint {p + 1}" for p in points]
            )
            ax.set_xlabel("swing fraction at the hit")
            ax.set_title(f"{c}: {int(ok.sum())}/{ok.size} recovered", fontsize=9)
            ax.grid(False)
        fig.colorbar(im, ax=axes[0].tolist(), label="final tip error [mm]", shrink=0.85)
    return fig


def protocol(scores: dict, levels: dict):
    """One panel per category of the robustness protocol: success rate (%) against level,
    one line per controller; the legend gives each controller's score."""
    cats = list(levels)
    with plt.rc_context(STYLE):
        cols = min(3, len(cats))
        rows = -(-len(cats) // cols)
        fig, axes = plt.subplots(rows, cols, figsize=(3.6 * cols, 2.8 * rows), squeeze=False)
        for ax, cat in zip(axes.flat, cats, strict=False):
            names = levels[cat]
            for k, (ctrl, s) in enumerate(scores.items()):
                per = s["categories"][cat]["levels"]
                ax.plot(
                    range(len(names)),
                    [100 * per.get(name, np.nan) for name in names],
                    marker="o",
                    ms=3,
                    color=RUN_COLORS[k % len(RUN_COLORS)],
                    label=f"{ctrl} ({100 * s['score']:.0f} %)",
                )
            ax.set_xticks(range(len(names)), names, rotation=45, ha="right", fontsize=7)
            ax.set_ylim(-5, 105)
            ax.set_title(cat, fontsize=9)
            ax.set_ylabel("caught [%]")
        for ax in list(axes.flat)[len(cats) :]:
            ax.set_visible(False)
        axes.flat[0].legend(fontsize=7, loc="lower left")
        fig.tight_layout()
    return fig
