"""The planner's bounds and defaults. The joint bounds are the robot's own (``robot.q_min``,
``robot.q_max``, ``robot.qd_max``, ``robot.torque_limit``: the Rust core holds their
CONVENTIONS.md defaults); the defaults of the planner itself are written here once."""

from __future__ import annotations

import math

import numpy as np

from brachiation._core import Robot

DEFAULT_MARGIN = 0.01
"""Extra clearance kept from obstacles, m (the one place this default is written)."""
DEFAULT_KNOT_DT = 0.01
"""Nominal knot step of the planner, s (the paper's 10 ms)."""


def state_bounds(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(q_lo, q_hi, qd_max, tau_max)`` of the planner (rad ``(n,)``, rad ``(n,)``,
    rad/s ``(n,)``, N·m ``(n−1,)``): the robot's joint and torque limits."""
    q_lo = np.array(robot.q_min, dtype=float)
    q_hi = np.array(robot.q_max, dtype=float)
    qd_max = np.array(robot.qd_max, dtype=float)
    return q_lo, q_hi, qd_max, np.full(robot.n - 1, robot.torque_limit)


def fold_sine(robot: Robot, j: int) -> float:
    """Least sine of the angle between links ``j−1`` and ``j`` that the bounds of the relative
    angle ``q[j]`` allow (``j ≥ 1``; 0 when the joint can fold the links onto each other)."""
    widest = max(abs(float(robot.q_min[j])), abs(float(robot.q_max[j])))
    return math.sin(math.pi - widest) if widest < math.pi else 0.0


__all__ = ["DEFAULT_KNOT_DT", "DEFAULT_MARGIN", "fold_sine", "state_bounds"]
