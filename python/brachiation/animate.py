"""Animations of saved runs: GIF always (Pillow), MP4 where ffmpeg is on the PATH."""

from __future__ import annotations

import math
import shutil
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.animation import FFMpegWriter, FuncAnimation, PillowWriter
from matplotlib.patches import Circle

from brachiation import io, plots, validate
from brachiation.errors import ParameterError
from brachiation.runs import Run

# Each frame is drawn and held in memory until the file is written (~0.5 MB in a GIF writer):
# 3,000 frames are 100 s of swing at 30 fps.
MAX_FRAMES = 3000


def animate(
    run_path: str | Path,
    out: str | Path | None = None,
    *,
    fps: float = 30,
    max_frames: int = MAX_FRAMES,
) -> Path:
    """Renders ``run_path`` (a run.npz) to ``out`` (.gif or .mp4) at ``fps`` frames per second
    of simulated time; obstacles, free bodies, the target bar and the planned tip path drawn.

    A run that would take more than ``max_frames`` frames at ``fps`` is refused before any is
    drawn (lower ``fps``, or raise ``max_frames``). The file is written atomically: a failed
    write leaves an earlier file of that name intact."""
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not 0 < fps < math.inf:
        raise ParameterError(f"fps must be a positive finite number, got {fps!r}")
    max_frames = validate.count(max_frames, "max_frames", 1)
    run = Run.load(run_path)
    out = Path(out) if out else Path(run_path).with_suffix(".gif")
    if out.suffix not in (".gif", ".mp4"):
        raise ParameterError(f"animation output must end in .gif or .mp4, got {out.name}")
    if out.suffix == ".mp4" and shutil.which("ffmpeg") is None:
        raise ParameterError("MP4 output needs ffmpeg on the PATH; write a .gif instead")
    t = run.t
    needed = math.floor((t[-1] - t[0]) * fps) + 2
    if needed > max_frames:
        raise ParameterError(
            f"{t[-1] - t[0]:.3g} s at fps = {fps:g} is {needed} frames, more than max_frames = "
            f"{max_frames}; lower fps or raise max_frames"
        )
    frames = np.unique(np.r_[np.searchsorted(t, np.arange(t[0], t[-1], 1.0 / fps)), len(t) - 1])
    robot = run.robot
    pts_all = np.array([robot.joint_positions(q) for q in run.q[frames]])
    fig, ax = plt.subplots(figsize=(6.0, 4.2), layout="constrained")
    pad = 0.15
    lo = pts_all.reshape(-1, 2).min(axis=0) - pad
    hi = pts_all.reshape(-1, 2).max(axis=0) + pad
    ax.set_xlim(lo[0], hi[0])
    ax.set_ylim(min(lo[1], -0.1), max(hi[1], 0.2))
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.plot(run.tip_ref[:, 0], run.tip_ref[:, 1], label="planned tip", **plots.PLAN_STYLE)
    plots.draw_bar(ax, (0, 0), "grip")
    if run.target is not None:
        plots.draw_bar(ax, run.target, "target", color="C2")
    plots.draw_discs(ax, run.obstacles, color="C1", label="obstacle")
    (arm,) = ax.plot([], [], "-o", color="C0", lw=3, ms=4, zorder=5)
    (trail,) = ax.plot([], [], color="C3", lw=1.2, label="tip")
    discs = [
        ax.add_patch(Circle(tuple(b.position[0]), b.radius, color="C4", alpha=0.5))
        for b in run.bodies
    ]
    label = ax.text(0.02, 0.95, "", transform=ax.transAxes, va="top")
    ax.legend(loc="lower right", fontsize=8)

    def draw(i):
        k = frames[i]
        p = pts_all[i]
        arm.set_data(p[:, 0], p[:, 1])
        trail.set_data(run.tip[: k + 1, 0], run.tip[: k + 1, 1])
        for d, b in zip(discs, run.bodies, strict=True):
            d.center = tuple(b.position[k])
        err = 1e3 * np.linalg.norm(run.tip_error[k])
        label.set_text(f"t = {t[k]:.3f} s   tip error {err:.1f} mm")
        return [arm, trail, label, *discs]

    anim = FuncAnimation(fig, draw, frames=len(frames), blit=True)
    writer = PillowWriter(fps=fps) if out.suffix == ".gif" else FFMpegWriter(fps=fps)
    try:
        with io.atomic(out, suffix=f".tmp{out.suffix}") as tmp:
            anim.save(tmp, writer=writer)
    finally:
        plt.close(fig)
    return out
