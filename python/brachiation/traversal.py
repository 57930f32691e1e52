"""Travelling along a ladder: one planned and tracked swing per bar, re-grasping in between.

When a swing ends with the tip on the next bar (within ``grasp_tolerance`` and with tip speed
below ``grasp_speed``), the gripper closes, the old grip opens, and the chain is re-rooted at the
new bar: the robot becomes ``robot.reversed()`` and the state is mapped into the new frame by
:func:`regrasp_state`. Bars are given in the world frame whose origin is the first grip; each
swing runs in the frame of its own grip (translated, never rotated), so the targets are
differences of bar positions.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from brachiation._core import Robot
from brachiation.errors import (
    NonFiniteError,
    ShapeError,
    TraversalError,
    UnreachableTargetError,
)
from brachiation.planning.limits import DEFAULT_KNOT_DT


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
    """The runs of a ladder traversal, one per swing (a list of Run), with the totals:
    ``energy``, ``energy_abs`` (J), ``time`` (s), and per swing ``plans``, ``robots`` and
    ``origins`` (the world position of each swing's grip, m)."""

    def __init__(self):
        super().__init__()
        self.plans: list = []
        self.robots: list = []
        self.origins: list = []
        self.energy = 0.0
        self.energy_abs = 0.0
        self.time = 0.0
        self.bars: list = []

    @property
    def runs(self) -> list:
        return list(self)


def _bars(bars) -> np.ndarray:
    b = np.asarray(bars, dtype=float)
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
    method: str = "paper",
    grasp_tolerance: float = 0.02,
    grasp_speed: float = 0.1,
    settle: float = 0.1,
) -> Traversal:
    """Plans and tracks one swing per bar (world frame, origin at the first grip).

    Each swing starts from the measured end state of the previous one, mapped by
    :func:`regrasp_state`. Raises :class:`~brachiation.errors.UnreachableTargetError` naming
    an unreachable bar before moving, and :class:`~brachiation.errors.TraversalError` (a
    ``RuntimeError``) if a swing misses its bar (the runs so far are on ``error.traversal``).
    """
    from brachiation.closedloop import track
    from brachiation.control import MPC
    from brachiation.planning import Planner

    b = _bars(bars)
    check_reachable(robot, b)
    factory = controller_factory or (lambda r: MPC(r))
    q = np.asarray(q0, dtype=float)
    qd = np.zeros_like(q) if qd0 is None else np.asarray(qd0, dtype=float)
    if q.shape != (robot.n,):
        raise ShapeError(f"`q0` must have shape ({robot.n},), got {q.shape}")
    origin = np.zeros(2)
    current = robot
    planners: dict[int, Planner] = {}
    out = Traversal()
    out.bars = b.tolist()
    for i, bar in enumerate(b):
        target = bar - origin
        key = i % 2
        if key not in planners:
            planners[key] = Planner(current, method=method, dt=dt_plan)
        p = planners[key].solve(q, target, T=None, qd0=qd)
        run = track(current, p, controller=factory(current), duration=p.T + settle)
        out.append(run)
        out.plans.append(p)
        out.robots.append(current)
        out.origins.append(origin.copy())
        out.energy += float(run.energy)
        out.energy_abs += float(run.energy_abs)
        out.time += float(run.t[-1])
        err = float(np.linalg.norm(run.tip_error[-1]))
        tip_v = current.tip_velocity(run.q[-1], run.qd[-1])
        if err > grasp_tolerance or np.linalg.norm(tip_v) > grasp_speed:
            raise TraversalError(
                f"swing {i} missed bar {i}: tip {1e3 * err:.1f} mm from the bar moving at "
                f"{np.linalg.norm(tip_v):.3f} m/s (tolerance {1e3 * grasp_tolerance:.0f} mm, "
                f"{grasp_speed} m/s)",
                traversal=out,
            )
        # Grasp: the gripper closes on the bar (the tip snaps to it), the old grip opens.
        q, qd = regrasp_state(run.q[-1], run.qd[-1])
        origin = bar.copy()
        current = current.reversed()
    return out


def ladder(robot: Robot, bars: Sequence, q0, **kw) -> Traversal:
    """``br.ladder``: plans and tracks the traversal (see :func:`traverse`); a list of Runs."""
    return traverse(robot, bars, q0, **kw)
