"""A replayable animation page: one self-contained HTML file for one run or several.

The page needs no network at view time: the data (decimated, rounded) and a plain-JavaScript
``<canvas>`` player are inlined. It draws the robot as capsules of its link radius, the grip and
target bars, obstacles and free bodies to scale, the planned tip path against the tracked one,
with a time slider, play/pause, speed 0.1×–2× and live readouts of t, joint angles, torques and
tip error. Several runs are either *overlaid* on one clock (e.g. MPC against the baselines) or
*chained* one after another (the swings of a ladder traversal, each drawn in its own grip frame
shifted by its world ``origin``).

Drawing is a pure function of the slider position, so tests can compare pixels; the page
exposes ``window.brachiationPlayer`` (``setTick``, ``state()``, ``toPixel``) for that.
"""

from __future__ import annotations

import html
import json
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from brachiation import io, validate
from brachiation.chain import actuated_joints, geometry
from brachiation.errors import ParameterError
from brachiation.runs import Run

MODES = ("overlay", "chain")
DEFAULT_MAX_FRAMES = 2000
# Colour-blind-safe-ish run colours; green, orange and purple are kept for the target bar,
# obstacles and free bodies.
COLORS = ("#1f77b4", "#d62728", "#17becf", "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22")
BAR_RADIUS = 0.0125  # drawn bar cross-section [m]; only for the picture
# Rounding of the inlined data: 1 µs, 10 µrad, 0.1 mN·m, 10 µm.
_DP_T, _DP_Q, _DP_TAU, _DP_XY = 6, 5, 4, 5


@dataclass
class _Entry:
    """One run, checked and in the player's terms (local grip frame, SI units)."""

    label: str
    robot: object
    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    tip: np.ndarray
    ref: np.ndarray
    origin: np.ndarray
    target: np.ndarray | None
    obstacles: list = field(default_factory=list)
    bodies: list = field(default_factory=list)
    summary: str = ""
    replans: list = field(default_factory=list)


def _array(run, name: str, i: int, shape: tuple) -> np.ndarray:
    v = getattr(run, name, None)
    if v is None:
        raise ParameterError(f"runs[{i}] has no `{name}`")
    a = np.asarray(v, dtype=float)
    if a.shape != shape:
        raise ParameterError(f"runs[{i}].{name} has shape {a.shape}, expected {shape}")
    if not np.all(np.isfinite(a)):
        raise ParameterError(f"runs[{i}].{name} contains NaN or inf")
    return a


def _point(v, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.shape != (2,) or not np.all(np.isfinite(a)):
        raise ParameterError(f"{what} must be a finite (x, y) point in m, got {v!r}")
    return a


def _entry(run, i: int, label, robot, origin, target, obstacles, chain: bool) -> _Entry:
    stem = None
    if isinstance(run, str | os.PathLike):
        stem = Path(run).stem
        run = Run.load(run)
    robot = robot if robot is not None else getattr(run, "robot", None)
    if robot is None:
        raise ParameterError(f"runs[{i}] carries no robot; pass robots=[...]")
    n = int(robot.n)
    t = getattr(run, "t", None)
    if t is None:
        raise ParameterError(f"runs[{i}] has no `t`")
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 1:
        raise ParameterError(f"runs[{i}].t must be a non-empty 1-D array of times in s")
    k1 = t.size
    t = _array(run, "t", i, (k1,))
    if np.any(np.diff(t) <= 0):
        raise ParameterError(f"runs[{i}].t must be strictly increasing")
    q = _array(run, "q", i, (k1, n))
    tau = _array(run, "tau", i, (k1 - 1, int(robot.n_actuated)))
    tip = _array(run, "tip", i, (k1, 2))
    ref = _array(run, "tip_ref", i, (k1, 2))
    meta = dict(getattr(run, "meta", None) or {})
    if origin is None:
        origin = meta.get("origin", (0.0, 0.0))
    origin = _point(origin, f"origin of runs[{i}]")
    if target is None:
        target = getattr(run, "target", None)
    target = None if target is None else _point(target, f"target of runs[{i}]")
    if obstacles is None:
        obstacles = getattr(run, "obstacles", None) or []
    discs = []
    for o in obstacles:
        c = _point(o.center, f"obstacle centre of runs[{i}]")
        if not (np.isfinite(o.radius) and o.radius > 0):
            raise ParameterError(f"obstacle radius of runs[{i}] must be positive, got {o.radius}")
        discs.append((c, float(o.radius)))
    bodies = []
    for j, b in enumerate(getattr(run, "bodies", None) or []):
        pos = np.asarray(b.position, dtype=float)
        if pos.shape != (k1, 2) or not np.all(np.isfinite(pos)):
            raise ParameterError(
                f"runs[{i}].bodies[{j}].position must be finite with shape ({k1}, 2), "
                f"got {pos.shape}"
            )
        bodies.append((pos, float(b.radius)))
    replans = []
    for r in getattr(run, "replans", None) or []:
        xy = [float(np.interp(r.t_trigger, t, tip[:, j])) for j in range(2)]
        applied = None if r.t_applied is None else float(r.t_applied - t[0])
        replans.append(
            {
                "t_trigger": float(r.t_trigger - t[0]),
                "t_applied": applied,
                "xy": xy,
                "reason": str(r.reason),
                "success": bool(r.success),
            }
        )
    if label is None:
        label = meta.get("label") or meta.get("controller") or getattr(run, "controller", None)
        label = label or (f"swing {i + 1}" if chain else stem or f"run {i + 1}")
    parts = [f"{t[-1] - t[0]:.3f} s"]
    for key, unit, name in (("energy", "J", "E"), ("energy_abs", "J", "E_abs")):
        v = getattr(run, key, None)
        if v is not None and np.isfinite(v):
            parts.append(f"{name} = {float(v):.3f} {unit}")
    e_end = 1e3 * float(np.linalg.norm(tip[-1] - ref[-1]))
    parts.append(f"final tip error {e_end:.1f} mm")
    if replans:
        parts.append(
            f"{sum(r['t_applied'] is not None for r in replans)}/{len(replans)} re-plans applied"
        )
    status = getattr(run, "status", None)
    if status:
        parts.append(str(status))
    return _Entry(
        label=str(label),
        robot=robot,
        t=t,
        q=q,
        tau=tau,
        tip=tip,
        ref=ref,
        origin=origin,
        target=target,
        obstacles=discs,
        bodies=bodies,
        summary=f"{label}: " + ", ".join(parts),
        replans=replans,
    )


def decimate(t: np.ndarray, max_frames: int) -> np.ndarray:
    """Indices of at most ``max_frames`` frames spread evenly in time; the first and the last
    frame are always kept (a swing must end where it ended, not one frame early)."""
    k1 = len(t)
    if k1 <= max_frames:
        return np.arange(k1)
    idx = np.searchsorted(t, np.linspace(t[0], t[-1], max_frames))
    idx = np.unique(np.clip(idx, 0, k1 - 1))
    idx[0], idx[-1] = 0, k1 - 1
    return idx


def _flat(a: np.ndarray, dp: int) -> list:
    return np.round(np.asarray(a, dtype=float), dp).ravel().tolist()


def _frame_budgets(entries: list[_Entry], mode: str, max_frames: int) -> list[int]:
    if mode == "overlay":
        return [max_frames] * len(entries)
    # chain: one timeline, shared in proportion to duration
    durs = np.array([max(e.t[-1] - e.t[0], 0.0) for e in entries])
    total = float(durs.sum())
    if total <= 0:
        return [max(2, max_frames // len(entries))] * len(entries)
    return [max(2, int(max_frames * d / total)) for d in durs]


def _view(entries: list[_Entry], frames: list[np.ndarray]) -> list[float]:
    """World box [x0, x1, y0, y1] (m) holding robot, paths, bars and obstacles; free bodies
    only while they stay near it (a floating disc knocked away must not shrink the robot)."""
    pts = []
    pad = 0.05
    for e, idx in zip(entries, frames, strict=True):
        jp = np.array([e.robot.joint_positions(q) for q in e.q[idx]]).reshape(-1, 2)
        pts += [jp + e.origin, e.tip[idx] + e.origin, e.ref[idx] + e.origin, e.origin[None]]
        if e.target is not None:
            pts.append((e.target + e.origin)[None])
        for c, r in e.obstacles:
            pts.append(c + e.origin + np.array([[-r, -r], [r, r]]))
        pad = max(pad, 2 * float(e.robot.link_radius))
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    near_lo, near_hi = lo - 0.5, hi + 0.5
    for e, idx in zip(entries, frames, strict=True):
        for pos, r in e.bodies:
            p = pos[idx] + e.origin
            keep = np.all((p >= near_lo) & (p <= near_hi), axis=1)
            if np.any(keep):
                lo = np.minimum(lo, p[keep].min(axis=0) - r)
                hi = np.maximum(hi, p[keep].max(axis=0) + r)
    lo = lo - pad - BAR_RADIUS
    hi = hi + pad + BAR_RADIUS
    hi[1] = max(hi[1], lo[1] + 0.2)
    return [round(float(v), 4) for v in (lo[0], hi[0], lo[1], hi[1] + 0.04)]


def _split_grips(run):
    """A world-frame traversal run (``meta["grips"]``, see :func:`brachiation.traverse`) as its
    swings in their grip frames: ``(runs, robots, origins, targets)``; None for other runs."""
    if isinstance(run, str | os.PathLike):
        run = Run.load(run)
    grips = (getattr(run, "meta", None) or {}).get("grips")
    robot = getattr(run, "robot", None)
    if not grips or robot is None:
        return None
    t = np.asarray(run.t, dtype=float)
    tol = 1e-9 * max(1.0, float(abs(t[-1])))
    runs, robots, origins, targets = [], [], [], []
    bars = [g["origin"] for g in grips[1:]] + [getattr(run, "target", None)]
    for i, g in enumerate(grips):
        # The release sample (t0 of a later grip) still holds the previous grip's coordinates.
        start = (t >= g["t0"] - tol) if i == 0 else (t > g["t0"] + tol)
        idx = np.flatnonzero(start & (t <= g["t1"] + tol))
        o = np.asarray(g["origin"], dtype=float)
        a, b = int(idx[0]), int(idx[-1])
        runs.append(
            SimpleNamespace(
                t=t[a : b + 1],
                q=run.q[a : b + 1],
                tau=run.tau[a:b],
                tip=run.tip[a : b + 1] - o,
                tip_ref=run.tip_ref[a : b + 1] - o,
                meta={"label": f"swing {i + 1}"},
            )
        )
        robots.append(robot.reversed() if g["reversed"] else robot)
        origins.append(o)
        targets.append(None if bars[i] is None else np.asarray(bars[i], dtype=float) - o)
    return runs, robots, origins, targets


def page_data(
    runs,
    labels: Sequence[str] | None = None,
    mode: str = "overlay",
    *,
    robots: Sequence | None = None,
    origins: Sequence | None = None,
    targets: Sequence | None = None,
    obstacles: Sequence | None = None,
    max_frames: int = DEFAULT_MAX_FRAMES,
    title: str | None = None,
) -> dict:
    """The JSON document the page replays (see :func:`write_html` for the arguments)."""
    mode = validate.choice(mode, "mode", MODES)
    max_frames = validate.count(max_frames, "max_frames", 2)
    if isinstance(runs, str | os.PathLike) or hasattr(runs, "q"):
        runs = [runs]
    else:
        # a ladder Traversal carries its robots, grip origins and bars
        if robots is None and hasattr(runs, "robots"):
            robots = runs.robots
        if origins is None and hasattr(runs, "origins"):
            origins = runs.origins
        if targets is None and hasattr(runs, "bars") and hasattr(runs, "origins"):
            pairs = zip(runs.bars[: len(runs.origins)], runs.origins, strict=True)
            targets = [np.asarray(b) - np.asarray(o) for b, o in pairs]
        runs = list(runs)
    if not runs:
        raise ParameterError("runs is empty: nothing to replay")
    if len(runs) == 1 and robots is None and origins is None and targets is None:
        split = _split_grips(runs[0])
        if split is not None:  # a traversal's world-frame run: one swing per grip, chained
            runs, robots, origins, targets = split
            mode = "chain"
    per_run = {
        "labels": labels,
        "robots": robots,
        "origins": origins,
        "targets": targets,
        "obstacles": obstacles,
    }
    for name, seq in per_run.items():
        if seq is not None and len(seq) != len(runs):
            raise ParameterError(f"{name} has {len(seq)} entries for {len(runs)} runs")
    if title is not None:
        title = _text(title, "title")
    if labels is not None:
        labels = [_text(x, f"labels[{i}]") for i, x in enumerate(labels)]
    chain = mode == "chain"
    entries = [
        _entry(
            r,
            i,
            None if labels is None else labels[i],
            None if robots is None else robots[i],
            None if origins is None else origins[i],
            None if targets is None else targets[i],
            None if obstacles is None else obstacles[i],
            chain,
        )
        for i, r in enumerate(runs)
    ]
    budgets = _frame_budgets(entries, mode, max_frames)
    frames = [decimate(e.t, b) for e, b in zip(entries, budgets, strict=True)]
    out_runs, rel = [], []
    for k, (e, idx) in enumerate(zip(entries, frames, strict=True)):
        trel = np.round(e.t[idx] - e.t[0], _DP_T)
        rel.append(trel)
        n = e.q.shape[1]
        geo = geometry(e.robot)
        if len(e.tau):
            tau = e.tau[np.minimum(idx, len(e.tau) - 1)]  # held over [t_k, t_k+1)
        else:
            tau = np.zeros((len(idx), e.robot.n_actuated))
        out_runs.append(
            {
                "label": e.label,
                "color": COLORS[k % len(COLORS)],
                "n": n,
                # bones: joint to joint, the last one to the tip (chain.geometry)
                "lengths": [float(v) for v in geo.lengths],
                "bone_offsets": [float(v) for v in geo.bone_offsets],
                "actuated": [int(j) + 1 for j in actuated_joints(e.robot)],
                "link_radius": float(e.robot.link_radius),
                "torque_limit": [float(v) for v in np.atleast_1d(e.robot.torque_limit)],
                "origin": [float(v) for v in e.origin],
                "target": None if e.target is None else [float(v) for v in e.target],
                "obstacles": [[*map(float, c), r] for c, r in e.obstacles],
                "bodies": [{"radius": r, "xy": _flat(p[idx], _DP_XY)} for p, r in e.bodies],
                "t0": float(e.t[0]),
                "t": trel.tolist(),
                "q": _flat(e.q[idx], _DP_Q),
                "tau": _flat(tau, _DP_TAU),
                "tip": _flat(e.tip[idx], _DP_XY),
                "ref": _flat(e.ref[idx], _DP_XY),
                "frames_total": len(e.t),
                "replans": e.replans,
            }
        )
    if chain:
        offsets = np.concatenate([[0.0], np.cumsum([r[-1] for r in rel])[:-1]])
        ticks = np.concatenate([np.round(o + r, _DP_T) for o, r in zip(offsets, rel, strict=True)])
    else:
        ticks = np.unique(np.concatenate(rel))
    if title is None:
        title = "brachiation run" if len(entries) == 1 else f"brachiation: {len(entries)} runs"
        title += " (chained)" if chain and len(entries) > 1 else ""
    return {
        "format": "brachiation.player/1",
        "title": str(title),
        "summary": " · ".join(e.summary for e in entries),
        "mode": mode,
        "bar_radius": BAR_RADIUS,
        "view": _view(entries, frames),
        "ticks": ticks.tolist(),
        "runs": out_runs,
    }


MAX_TEXT = 200
"""Longest title or label of a page, characters."""


def _text(x, name: str) -> str:
    """``x`` as a page text: a string of at most ``MAX_TEXT`` characters that UTF-8 can write
    (a lone surrogate such as ``"\\ud800"`` cannot)."""
    if not isinstance(x, str):
        raise ParameterError(f"`{name}` must be a string, got {type(x).__name__}")
    if len(x) > MAX_TEXT:
        raise ParameterError(f"`{name}` has {len(x)} characters, more than {MAX_TEXT}")
    try:
        x.encode("utf-8")
    except UnicodeEncodeError as e:
        raise ParameterError(f"`{name}` is not valid text ({e.reason} at {e.start})") from None
    return x


def _template() -> str:
    return resources.files("brachiation").joinpath("player_template.html").read_text("utf-8")


def render_html(runs, labels=None, mode: str = "overlay", **kw) -> str:
    """The page as a string (see :func:`write_html`)."""
    data = page_data(runs, labels, mode, **kw)
    # No `<` at all inside the <script> element (`</script>`, `<!--` would end or derail it):
    # `\u003c` is the same JSON string.
    try:
        blob = json.dumps(data, separators=(",", ":"), allow_nan=False)
    except ValueError:  # e.g. a robot whose link radius (1e308 m) puts the view at infinity
        raise ParameterError(
            "the page's geometry is not finite (a robot, obstacle or body too large to draw?)"
        ) from None
    blob = blob.replace("<", "\\u003c")
    subs = {"__TITLE__": html.escape(data["title"]), "__DATA__": blob}
    return re.sub("__TITLE__|__DATA__", lambda m: subs[m.group(0)], _template())


def write_html(
    runs,
    path: str | Path,
    labels: Sequence[str] | None = None,
    mode: str = "overlay",
    *,
    robots: Sequence | None = None,
    origins: Sequence | None = None,
    targets: Sequence | None = None,
    obstacles: Sequence | None = None,
    max_frames: int = DEFAULT_MAX_FRAMES,
    title: str | None = None,
) -> Path:
    """Writes a self-contained HTML page replaying ``runs`` to ``path`` and returns the path.

    ``runs``: one run or a sequence of them; each a :class:`~brachiation.Run` (or an object with its
    attributes), or the path of a saved ``.npz`` (a ladder traversal may be passed as
    is: its robots, grip origins and bars are used). Each run needs ``t`` (K+1,) s, ``q``
    (K+1, n) rad, ``tau`` (K, n_actuated) N·m (the actuated joints in chain order), ``tip``
    and ``tip_ref`` (K+1, 2) m, and a robot (``run.robot`` or ``robots[i]``); ``targets[i]``
    (x, y) m and ``obstacles[i]`` (a list of :class:`~brachiation.Obstacle`) override the
    run's own. ``mode``: ``"overlay"`` puts the runs on one clock, ``"chain"`` plays them one
    after another, each in its grip frame
    shifted by its world origin (``origins[i]``, else ``run.meta["origin"]``, else (0, 0)) in
    m. At most ``max_frames`` frames per run are inlined (overlay) or in total (chain), evenly
    spread in time, the last frame always kept. The file appears only once complete: a bad
    run raises (``RunFileError`` for a damaged file, ``ParameterError`` naming the argument
    otherwise) and leaves ``path`` untouched.
    """
    path = Path(path)
    if path.suffix.lower() not in (".html", ".htm"):
        raise ParameterError(f"player output must end in .html, got {path.name}")
    text = render_html(
        runs,
        labels,
        mode,
        robots=robots,
        origins=origins,
        targets=targets,
        obstacles=obstacles,
        max_frames=max_frames,
        title=title,
    )
    io.write_text(path, text)
    return path


def cli(args) -> Path:
    """``brachiation player RUN.npz [RUN2.npz …] --out page.html``."""
    out = Path(args.out) if args.out else Path(args.runs[0]).with_suffix(".html")
    path = write_html(
        list(args.runs),
        out,
        labels=args.labels,
        mode=args.mode,
        max_frames=args.max_frames,
        title=args.title,
    )
    print(f"wrote {path} ({path.stat().st_size / 1024:.0f} kB)")
    return path
