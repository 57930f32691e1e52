"""Travelling along a ladder as one continuous simulation: plan, track, catch, re-root, repeat.

Each swing is tracked with the simulated grasp (``rust/grasp.rs``): the gripper closes on the
next bar when the tip is within the capture radius and slow enough, the chain hangs from both
bars, the old grip opens, and the chain is re-rooted at the new bar: the robot becomes
``robot.reversed()`` and the state is mapped into the new frame by :func:`regrasp_state`.
Bars are given in the world frame whose origin is the first grip; each swing runs in the frame
of its own grip (translated, never rotated), so the targets are differences of bar positions.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence

import numpy as np

from brachiation import validate
from brachiation._core import Bar, Obstacle, Robot
from brachiation.closedloop import track
from brachiation.control import MPC
from brachiation.errors import (
    NonFiniteError,
    PlanningError,
    ShapeError,
    TraversalError,
    UnreachableTargetError,
)
from brachiation.planning import Planner
from brachiation.planning.limits import DEFAULT_KNOT_DT, DEFAULT_MARGIN
from brachiation.planning.trajectory import DEFAULT_METHOD
from brachiation.runs import Run


def regrasp_state(q: np.ndarray, qd: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Maps the state ``q, qd`` (n,) of a chain hanging from joint 1 to the same physical state
    of the reversed chain hanging from the old tip (rad, rad/s).

    Absolute link angles map as θ'_i = θ_{n+1−i} + π (each link now points the other way), so
    q'_1 = θ_n + π and q'_i = −q_{n+2−i} for i ≥ 2; velocities map by the same linear rule
    without the constant.
    """
    q = np.asarray(q, dtype=float)
    qd = np.asarray(qd, dtype=float)
    if q.ndim != 1 or q.shape != qd.shape or q.size < 2:
        raise ShapeError(f"`q` and `qd` must be equal-length 1-D arrays, got {q.shape}, {qd.shape}")
    theta_n = np.sum(q)
    thetad_n = np.sum(qd)
    q_new = np.empty_like(q)
    qd_new = np.empty_like(qd)
    q_new[0] = np.arctan2(np.sin(theta_n + np.pi), np.cos(theta_n + np.pi))
    qd_new[0] = thetad_n
    q_new[1:] = -q[:0:-1]
    qd_new[1:] = -qd[:0:-1]
    return q_new, qd_new


class Traversal(list):
    """A ladder traversal: one continuous simulation, kept as the list of its swings (one Run
    per swing, each in the frame of its own grip) with

    - ``catches``: one :class:`~brachiation.Catch` per swing attempted (the last one a miss if
      the traversal stopped early); ``completed`` (every bar caught) and ``reason`` (why it
      stopped, or None);
    - ``run``: the whole traversal as one :class:`~brachiation.Run` on one clock (see
      :func:`traverse`);
    - totals ``energy``, ``energy_abs`` (J), ``time`` (s); per swing ``plans``, ``robots`` and
      ``origins`` (the world position of each swing's grip, m); ``bars`` and ``obstacles``
      (world, m)."""

    def __init__(self):
        super().__init__()
        self.plans: list = []
        self.robots: list = []
        self.origins: list = []
        self.catches: list = []
        self.energy = 0.0
        self.energy_abs = 0.0
        self.time = 0.0
        self.bars: list = []
        self.obstacles: tuple = ()
        self.completed = False
        self.reason: str | None = None
        self.run = None

    @property
    def runs(self) -> list:
        return list(self)


def _bars(bars) -> np.ndarray:
    try:
        b = np.asarray(bars, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(
            f"`bars` must be a sequence of (x, y) points in m, got {bars!r:.80}"
        ) from None
    if b.ndim != 2 or b.shape[1] != 2 or len(b) < 1:
        raise ShapeError(f"`bars` must be a sequence of (x, y) points in m, got shape {b.shape}")
    if not np.all(np.isfinite(b)):
        raise NonFiniteError("`bars` contain NaN or inf")
    return b


def check_reachable(robot: Robot, bars: np.ndarray, start=(0.0, 0.0)) -> None:
    """Refuses, before any motion, a bar farther from the previous grip than the chain reaches."""
    prev = np.asarray(start, dtype=float)
    for i, b in enumerate(bars):
        d = float(np.linalg.norm(b - prev))
        if d >= robot.reach:
            raise UnreachableTargetError(
                f"bar {i} at ({b[0]:.3f}, {b[1]:.3f}) m is {d:.3f} m from the previous grip: "
                f"out of reach (the stretched robot spans {robot.reach:.3f} m)"
            )
        if d < 1e-3:
            raise UnreachableTargetError(
                f"bar {i} at ({b[0]:.3f}, {b[1]:.3f}) m coincides with the previous grip"
            )
        prev = b


def traverse(
    robot: Robot,
    bars: Sequence,
    q0,
    *,
    qd0=None,
    controller_factory=None,
    dt_plan: float = DEFAULT_KNOT_DT,
    method: str = DEFAULT_METHOD,
    capture_radius: float | None = None,
    capture_speed: float | None = None,
    hang: float = 0.3,
    obstacles=(),
    margin: float = DEFAULT_MARGIN,
    sensors=None,
    actuators=None,
) -> Traversal:
    """Travels along ``bars`` (world frame, origin at the first grip, m) as one continuous
    simulation and returns the :class:`Traversal`.

    Per bar: plan the swing from the state measured at the release (:class:`Planner`, swing
    time ``2·T_freefall``), track it with ``grasp=`` the bar (:func:`~brachiation.track`, the
    controller from ``controller_factory(robot)``, default MPC) for ``T + hang`` s, so the
    chain hangs from both bars for about ``hang`` s after the catch; then the old grip
    releases and the chain is re-rooted at the new bar (``robot.reversed()`` and
    ``regrasp_state``; the tip is pinned, so the state maps exactly) and the next swing
    starts from that state. ``capture_radius`` (m) and ``capture_speed`` (m/s) default to
    :class:`~brachiation.Bar`'s. ``obstacles`` are fixed discs in the world frame: each swing
    is planned around them (clearance ``margin`` m) and simulated against them, both in its
    grip's frame (the discs shifted by the grip's world position). ``sensors`` and
    ``actuators`` (``brachiation.sensing``) act on every swing as in :func:`track`.

    Stops at the first miss: ``completed`` False and ``reason`` naming the swing and the
    closest approach (no exception: the swings so far are kept). ``Traversal.run`` is one
    world-frame :class:`~brachiation.Run`: ``t`` on one clock from 0, ``tip``/``tip_ref``
    in the world frame, ``q``/``qd`` in the coordinates of the grip holding at that time
    (``meta["grips"]``: per swing ``t0``, ``t1`` s, the grip ``origin`` m and ``reversed``,
    whether the chain then hangs by its other end, ``robot.reversed()``); the samples at each
    release are kept once (the state before re-rooting). ``meta["catches"]`` lists the
    catches. A later swing that cannot be planned from the state its catch left stops the
    traversal the same way (``reason`` names the swing and the planner's error), the swings so
    far kept. Raises :class:`~brachiation.errors.UnreachableTargetError` naming an unreachable
    bar before moving, and the planner's ``PlanningError`` if the first swing cannot be
    planned.
    """
    b = _bars(bars)
    check_reachable(robot, b)
    factory = controller_factory or (lambda r: MPC(r))
    q = np.asarray(q0, dtype=float)
    qd = np.zeros_like(q) if qd0 is None else np.asarray(qd0, dtype=float)
    if q.shape != (robot.n,):
        raise ShapeError(f"`q0` must have shape ({robot.n},), got {q.shape}")
    hang = validate.nonnegative(hang, "hang")
    world_obstacles = validate.obstacles(obstacles)
    margin = validate.nonnegative(margin, "margin")
    crit = {"capture_radius": capture_radius, "capture_speed": capture_speed}
    crit = {k: v for k, v in crit.items() if v is not None}
    origin = np.zeros(2)
    current = robot
    planners: dict[int, Planner] = {}
    out = Traversal()
    out.bars = b.tolist()
    out.obstacles = world_obstacles
    for i, bar in enumerate(b):
        target = bar - origin
        here = _shifted(world_obstacles, origin)
        key = i % 2 if not here else i  # discs move with the grip's frame: one NLP per swing
        if key not in planners:
            planners[key] = Planner(
                current, method=method, dt=dt_plan, obstacles=here, margin=margin
            )
        try:
            p = planners[key].solve(q, target, T=None, qd0=qd)
        except PlanningError as e:
            if i == 0:
                raise  # nothing done yet: as plan() would
            out.reason = (
                f"swing {i} to bar {i}: no verified plan from the state after catch {i}: {e}"
            )
            break
        run = track(
            current,
            p,
            controller=factory(current),
            duration=p.T + hang,
            grasp=Bar(tuple(target), **crit),
            obstacles=here,
            sensors=sensors,
            actuators=actuators,
        )
        out.append(run)
        out.plans.append(p)
        out.robots.append(current)
        out.origins.append(origin.copy())
        out.energy += float(run.energy)
        out.energy_abs += float(run.energy_abs)
        catch = dataclasses.replace(run.grasp, t=out.time + run.grasp.t)
        out.catches.append(catch)
        out.time += float(run.t[-1])
        if not catch.caught:
            out.reason = f"swing {i} missed bar {i}: {catch.reason}"
            break
        # The old grip opens: re-root at the new bar, the tip (pinned, at rest) is the new grip.
        q, qd = regrasp_state(run.q[-1], run.qd[-1])
        origin = bar.copy()
        current = current.reversed()
    out.completed = out.reason is None
    out.run = _world_run(out)
    return out


def _shifted(obstacles, origin) -> tuple:
    """The world-frame discs ``obstacles`` in the frame of a grip at ``origin`` (m)."""
    return tuple(
        Obstacle(center=(o.center[0] - origin[0], o.center[1] - origin[1]), radius=o.radius)
        for o in obstacles
    )


def _world_run(tr: Traversal):
    """The swings of ``tr`` as one Run on one clock (see :func:`traverse`)."""
    t0 = 0.0
    parts: dict[str, list] = {k: [] for k in _CAT}
    grips = []
    for i, (run, origin) in enumerate(zip(tr, tr.origins, strict=True)):
        first = 0 if i == 0 else 1  # the first sample repeats the previous release
        shift = {"tip": origin, "tip_ref": origin}
        for k in _CAT:
            a = getattr(run, k)
            a = a[first:] if k in _STATES else a
            parts[k].append(a + shift[k] if k in shift else (a + t0 if k == "t" else a))
        t1 = t0 + float(run.t[-1])
        grips.append({"t0": t0, "t1": t1, "origin": origin.tolist(), "reversed": i % 2 == 1})
        t0 += float(run.t[-1])
    last = tr[-1]
    return Run(
        **{k: np.concatenate(v) for k, v in parts.items()},
        energy=tr.energy,
        energy_abs=tr.energy_abs,
        fallbacks=sum(r.fallbacks for r in tr),
        status="; ".join(f"swing {i}: {r.status}" for i, r in enumerate(tr) if r.status != "ok")
        or "ok",
        controller=last.controller,
        dt=last.dt,
        T=t0,
        completed=all(r.completed for r in tr),
        robot=tr.robots[0],
        target=tuple(float(v) for v in tr.bars[len(tr) - 1]),
        obstacles=list(tr.obstacles),
        meta={"grips": grips, "catches": [c.to_dict() for c in tr.catches], "ladder": True},
        grasp=tr.catches[-1],
    )


_STATES = ("t", "q", "qd", "tip", "tip_ref", "q_ref", "qd_ref")
_CAT = (*_STATES, "tau", "tau_ref", "solve_times")


def ladder(robot: Robot, bars: Sequence, q0, **kw) -> Traversal:
    """``br.ladder``: :func:`traverse`, raising :class:`~brachiation.errors.TraversalError`
    (a ``RuntimeError``, the traversal so far on ``error.traversal``) at a miss."""
    tr = traverse(robot, bars, q0, **kw)
    if not tr.completed:
        raise TraversalError(tr.reason, traversal=tr)
    return tr
