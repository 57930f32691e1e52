"""The planner's bounds and defaults, written once (CONVENTIONS.md, "The paper's robot" and
"Collision primitives"): joint angles, joint speeds, the torque limit of the robot, and the
obstacle margin."""

from __future__ import annotations

import math

import numpy as np

from brachiation._core import Robot

Q1_MIN, Q1_MAX = -1.5 * math.pi, 0.5 * math.pi
"""Bounds of the absolute grip angle q1, rad (CONVENTIONS.md)."""
Q_REL_MAX = 2.8
"""Bound on the relative joint angles |q2…qn|, rad."""
QD_MAX = 15.0
"""Bound on every joint velocity, rad/s."""
DEFAULT_MARGIN = 0.01
"""Extra clearance kept from obstacles, m (the one place this default is written)."""
DEFAULT_KNOT_DT = 0.01
"""Nominal knot step of the planner, s (the paper's 10 ms)."""
FOLD_SIN = math.sin(math.pi - Q_REL_MAX)
"""Least sine of the angle between two adjacent links allowed by |q_i| ≤ Q_REL_MAX."""


def state_bounds(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(q_lo, q_hi, qd_max, tau_max)`` of the planner (rad ``(n,)``, rad ``(n,)``,
    rad/s ``(n,)``, N·m ``(n−1,)``)."""
    n = robot.n
    q_hi = np.full(n, Q_REL_MAX)
    q_lo = -q_hi
    q_lo[0], q_hi[0] = Q1_MIN, Q1_MAX
    return q_lo, q_hi, np.full(n, QD_MAX), np.full(n - 1, robot.torque_limit)


__all__ = [
    "DEFAULT_KNOT_DT",
    "DEFAULT_MARGIN",
    "Q1_MAX",
    "Q1_MIN",
    "QD_MAX",
    "Q_REL_MAX",
    "state_bounds",
]
