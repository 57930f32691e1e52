"""The planner's bounds and defaults. The joint bounds are the robot's own (``robot.q_min``,
``robot.q_max``, ``robot.qd_max``, ``robot.torque_limit``: the Rust core holds their
CONVENTIONS.md defaults); the defaults of the planner itself are written here once."""

from __future__ import annotations

import math

import numpy as np

from brachiation import _core
from brachiation._core import Robot
from brachiation.chain import geometry
from brachiation.errors import ParameterError, PlanningError

DEFAULT_MARGIN: float = _core.DEFAULT_MARGIN
"""Extra clearance kept from obstacles, m: the core's (``rust/scene.rs``, the one place it is
written), shared by the planner's avoidance constraint and the MPC's clearance rows."""
DEFAULT_KNOT_DT = 0.01
"""Nominal knot step of the planner, s (the paper's 10 ms)."""
MAX_KNOTS = 2000
"""Largest knot count ``N = round(T/dt)`` a planner builds (20 s at 10 ms; the paper's swing has
106): beyond it the NLP's memory and time grow past what a swing needs (``Planner(max_knots=…)``
raises it)."""
MAX_WALL_TIME = 60.0
"""Wall-time budget of one :meth:`~brachiation.planning.Planner.solve`, s (all guesses; the
paper's swing takes ≈ 0.5 s; ``Planner(max_wall_time=…)`` raises it). IPOPT stops at it; a
fatrop solve cannot be stopped midway (CasADi's fatrop interface has no time option and does
not call the iteration callback), so it is bounded by its iteration limit instead, and no
further guess starts once the budget is spent."""


MAX_OBSTACLES = 16
"""Most discs within reach of the robot that a planner takes. Each adds about ``N·n`` rows, with
their Jacobian and Hessian terms, to the NLP: in the paper's swing 10 such discs planned in ~4 s
and 340 MB, 40 in ~38 s and 870 MB (against 0.6 s and 130 MB with none). Discs out of reach add
no rows and are not counted. ``Planner(max_obstacles=…)`` raises it."""


def link_reach(robot: Robot) -> np.ndarray:
    """``(n,)`` m: how far from the grip each link can reach, whatever ``q`` (``L_1 + … + L_i``,
    the bone lengths: a link's capsule runs along its bone)."""
    return np.cumsum(np.asarray(robot.lengths, dtype=float))


def obstacle_gap(robot: Robot, obstacle, margin: float) -> float:
    """Distance from the grip, m, inside which a link axis would violate ``obstacle``'s clearance
    (its radius, the link radius and ``margin`` taken off): a link that cannot reach it never
    touches the disc."""
    return math.hypot(*obstacle.center) - obstacle.radius - robot.link_radius - margin


def check_obstacle_count(robot: Robot, obstacles, margin: float, max_obstacles: int) -> None:
    """Raises ``ParameterError`` naming the limit when more than ``max_obstacles`` discs lie
    within the robot's reach (see :data:`MAX_OBSTACLES`)."""
    reach = float(link_reach(robot)[-1])
    near = sum(obstacle_gap(robot, o, margin) <= reach for o in obstacles)
    if near > max_obstacles:
        raise ParameterError(
            f"{near} obstacles lie within the robot's reach ({reach:g} m of the grip), more "
            f"than the limit max_obstacles = {max_obstacles}: each adds rows at every knot to "
            "the NLP; drop or merge discs, or raise the limit with Planner(max_obstacles=…)"
        )


def knot_count(T: float, dt: float, max_knots: int = MAX_KNOTS) -> int:
    """``N = max(1, round(T/dt))`` for a swing of ``T`` s at knot step ``dt`` s; raises
    ``ParameterError`` naming the limit and how to raise it when ``N > max_knots``."""
    N = max(1, round(T / dt))
    if N > max_knots:
        raise ParameterError(
            f"`T` = {T:g} s at `dt` = {dt:g} s needs {N} knots, more than the limit "
            f"max_knots = {max_knots}: use a shorter T or a larger dt, or raise the "
            "limit with Planner(max_knots=…) / plan(..., max_knots=…)"
        )
    return N


def wall_time_error(max_wall_time: float, tried: int, total: int, plan) -> PlanningError:
    """The error of a solve that found no verified plan within ``max_wall_time`` s."""
    return PlanningError(
        f"no verified plan within the wall-time limit max_wall_time = {max_wall_time:g} s "
        f"({tried} of {total} initial guesses tried; last status {plan.status}): raise it "
        "with Planner(max_wall_time=…) / plan(..., max_wall_time=…)",
        status="wall-time limit",
        plan=plan,
    )


def state_bounds(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(q_lo, q_hi, qd_max, tau_max)`` of the planner (rad ``(n,)``, rad ``(n,)``,
    rad/s ``(n,)``, N·m ``(n_actuated,)``): the robot's joint and torque limits (one torque
    limit per actuated joint, in chain order)."""
    q_lo = np.array(robot.q_min, dtype=float)
    q_hi = np.array(robot.q_max, dtype=float)
    qd_max = np.array(robot.qd_max, dtype=float)
    tau_max = np.array(robot.torque_limit, dtype=float).reshape(robot.n_actuated)
    return q_lo, q_hi, qd_max, tau_max


def fold_sine(robot: Robot, j: int) -> float:
    """Least sine of the angle between bones ``j−1`` and ``j`` that the bounds of the relative
    angle ``q[j]`` allow (``j ≥ 1``; 0 when the joint can fold the bones onto each other).

    The angle between the bones is ``q[j] + o_j − o_{j−1}`` (the bone offsets of
    :func:`brachiation.chain.geometry`, zero for rods): the bones fold where it reaches ±π."""
    off = geometry(robot).bone_offsets
    d = float(off[j] - off[j - 1])
    d -= 2.0 * math.pi * round(d / (2.0 * math.pi))
    lo, hi = float(robot.q_min[j]) + d, float(robot.q_max[j]) + d
    widest = max(abs(lo), abs(hi))
    return math.sin(math.pi - widest) if widest < math.pi else 0.0


__all__ = [
    "DEFAULT_KNOT_DT",
    "DEFAULT_MARGIN",
    "MAX_KNOTS",
    "MAX_WALL_TIME",
    "fold_sine",
    "knot_count",
    "state_bounds",
    "wall_time_error",
]
