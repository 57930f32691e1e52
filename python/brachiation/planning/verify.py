"""The independent check of a plan: transcription residuals, boundary conditions, bounds and
clearances recomputed with the Rust core (dynamics, kinematics, capsule queries), so that a plan
is only called a success when something other than CasADi agrees."""

from __future__ import annotations

import math

import numpy as np

from brachiation import validate
from brachiation._core import Robot, simulate
from brachiation.errors import ParameterError, UnreachableTargetError
from brachiation.planning.freefall import freefall_time, pendulum_half_period
from brachiation.planning.limits import state_bounds

# Tolerances of the independent check (SI units). IPOPT solves to 1e-8 (scaled); these leave
# room for its scaling and bound relaxation while still catching any wrong plan.
CHECK_TRANSCRIPTION = 1e-6  # max residual of the transcription, rad and rad/s
CHECK_TIP = 1e-6  # final tip position error, m
CHECK_TIP_VELOCITY = 1e-6  # final tip speed, m/s
CHECK_BOUNDS = 1e-6  # bound violation, rad, rad/s, N·m
CHECK_CLEARANCE = 1e-6  # clearance shortfall at the knots, m
CHECK_DT = 1e-3  # step of the resampled trajectory the check inspects, s


def obstacle_clearance(robot: Robot, q: np.ndarray, obstacles) -> np.ndarray:
    """Least signed surface distance link–obstacle per state ``(K,)``, m (Rust capsule queries;
    +inf without obstacles)."""
    q = np.atleast_2d(q)
    if not obstacles:
        return np.full(q.shape[0], np.inf)
    return np.atleast_1d(np.asarray(robot.clearance(q, list(obstacles)), dtype=float))


def link_clearances(robot: Robot, q: np.ndarray, obstacles) -> np.ndarray:
    """Signed distance of every link to every obstacle ``(K, n, obstacles)``, m (Rust)."""
    return np.asarray(robot.distances(np.atleast_2d(q), list(obstacles)), dtype=float)


def self_clearance(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Least axis distance minus ``2·link_radius`` over non-adjacent link pairs ``(K,)``, m
    (Rust; +inf for two links)."""
    return np.atleast_1d(np.asarray(robot.self_clearance(np.atleast_2d(q)), dtype=float))


def approach_window(approach, dt: float) -> int:
    """Knots before the last one that the ``approach`` speed limit covers (0 without one)."""
    return 0 if approach is None else math.ceil(approach[0] / dt - 1e-9)


def check(
    plan,
    *,
    self_collision: bool = True,
    q0=None,
    qd0=None,
    converged: bool = True,
    approach=None,
    dt: float = 0.01,
    torque_headroom: float = 1.0,
    arrival_velocity=(0.0, 0.0),
) -> list[str]:
    """Independent verification of ``plan`` (a :class:`~brachiation.Plan`) with the Rust
    dynamics, kinematics and collision queries, none of CasADi: the list of failed checks,
    empty if the plan is valid. ``q0``/``qd0`` (n,) are the required start, ``converged``
    whether the solver reported success, ``self_collision`` whether non-adjacent links must
    keep apart; ``approach``, ``dt``, ``torque_headroom`` and ``arrival_velocity`` (the final
    tip velocity, m/s) the planner's. See
    :meth:`brachiation.Planner.solve` for the list. The start state is given, so the velocity
    bound is checked from knot 1 on."""
    robot = plan.robot
    failures = [] if converged else [f"solver did not converge ({plan.status})"]
    h = np.diff(plan.t)[:, None]
    acc = plan.qdd
    if plan.method == "rk4":
        # One RK4 step of the plant's integrator per knot step, from each knot.
        x = np.concatenate([plan.q, plan.qd], axis=1)
        nxt = np.array(
            [simulate(robot, x[k], plan.tau[k : k + 1], float(h[k, 0]))[-1] for k in range(len(h))]
        )
        r_q = plan.q[1:] - nxt[:, : robot.n]
        r_qd = plan.qd[1:] - nxt[:, robot.n :]
    elif plan.method == "paper":
        r_q = plan.q[1:] - plan.q[:-1] - h * plan.qd[:-1] - 0.5 * h * h * acc[:-1]
        r_qd = plan.qd[1:] - plan.qd[:-1] - h * acc[:-1]
    else:
        r_q = plan.q[1:] - plan.q[:-1] - 0.5 * h * (plan.qd[:-1] + plan.qd[1:])
        r_qd = plan.qd[1:] - plan.qd[:-1] - 0.5 * h * (acc[:-1] + acc[1:])
    res = max(np.abs(r_q / h).max(), np.abs(r_qd).max())
    if res > CHECK_TRANSCRIPTION:
        failures.append(f"transcription residual {res:.2e} > {CHECK_TRANSCRIPTION:g}")
    if q0 is not None and np.abs(plan.q[0] - q0).max() > CHECK_BOUNDS:
        failures.append("initial pose differs from q0")
    if qd0 is not None and np.abs(plan.qd[0] - qd0).max() > CHECK_BOUNDS:
        failures.append("initial velocity differs from qd0")
    tip_err = float(np.linalg.norm(np.asarray(robot.tip(plan.q[-1])) - plan.target))
    if tip_err > CHECK_TIP:
        failures.append(f"final tip error {tip_err:.2e} m > {CHECK_TIP:g}")
    v_end = np.asarray(robot.tip_velocity(plan.q[-1], plan.qd[-1])) - np.asarray(
        arrival_velocity, dtype=float
    )
    tip_v = float(np.linalg.norm(v_end))
    if tip_v > CHECK_TIP_VELOCITY:
        what = "speed" if not np.any(arrival_velocity) else "velocity error"
        failures.append(f"final tip {what} {tip_v:.2e} m/s > {CHECK_TIP_VELOCITY:g}")
    m = approach_window(approach, dt)
    if m:
        v_app = max(
            float(np.linalg.norm(robot.tip_velocity(a, b)))
            for a, b in zip(plan.q[-m - 1 :], plan.qd[-m - 1 :], strict=True)
        )
        if v_app > approach[1] + CHECK_TIP_VELOCITY:
            failures.append(f"approach tip speed {v_app:.3f} m/s > {approach[1]:g}")
    q_lo, q_hi, qd_max, tau_max = state_bounds(robot)
    tau_max = torque_headroom * tau_max
    viol = max(
        (q_lo - plan.q).max(),
        (plan.q - q_hi).max(),
        (np.abs(plan.qd[1:]) - qd_max).max(),
        (np.abs(plan.tau) - tau_max).max(),
    )
    if viol > CHECK_BOUNDS:
        failures.append(f"bounds violated by {viol:.2e}")
    if plan.method in ("paper", "rk4") and np.abs(plan.tau[-1]).max() > 0:
        failures.append("tau[N] is not 0")
    fine = plan.resample(CHECK_DT)
    if plan.obstacles:
        c_knots = obstacle_clearance(robot, plan.q, plan.obstacles).min()
        c_fine = obstacle_clearance(robot, fine.q, plan.obstacles).min()
        if c_knots < plan.margin - CHECK_CLEARANCE:
            failures.append(f"obstacle clearance {c_knots:.4f} m < margin at a knot")
        if c_fine < plan.margin - CHECK_CLEARANCE:
            failures.append(
                f"obstacle clearance {c_fine:.4f} m < margin {plan.margin} m on the 1 ms grid"
            )
    if self_collision and robot.n >= 3 and robot.link_radius > 0:
        s_knots = self_clearance(robot, plan.q).min()
        s_fine = self_clearance(robot, fine.q).min()
        if s_knots < -CHECK_CLEARANCE or s_fine < -CHECK_CLEARANCE:
            failures.append(f"self-collision (clearance {min(s_knots, s_fine):.4f} m)")
    return failures


MIN_SCALE, MAX_SCALE = 1e-9, 1e9
"""Range of the largest mass-matrix entry (kg·m²) the planner accepts (the paper's robot: 0.4)."""


def check_swing(robot: Robot, obstacles, margin: float, self_collision: bool, q0, target, T, qd0):
    """The swing's arguments checked before any solve: ``(q0, qd0, target, T)`` as arrays
    (rad ``(n,)``, rad/s ``(n,)``, m ``(2,)``) and T s (``None``: ``2·freefall_time``).

    Raises :class:`~brachiation.errors.UnreachableTargetError` when the target is beyond
    ``robot.reach``, inside the chain's inner unreachable disc or inside an obstacle inflated by
    link radius and margin, and ``ParameterError`` for a start outside the bounds or in
    collision."""
    n = robot.n
    q0 = validate.vector(q0, "q0", n)
    qd0 = np.zeros(n) if qd0 is None else validate.vector(qd0, "qd0", n)
    target = validate.vector(target, "target", 2)
    m = np.abs(np.asarray(robot.mass_matrix(q0)))
    if not (np.all(np.isfinite(m)) and MIN_SCALE <= m.max() <= MAX_SCALE):
        raise ParameterError(
            f"the robot's mass matrix at `q0` has entries up to {m.max():.3g} kg·m², outside "
            f"[{MIN_SCALE:g}, {MAX_SCALE:g}]: the NLP's derivatives (up to fourth powers of "
            "them) would overflow or vanish in double precision; give masses in kg and "
            "lengths in m"
        )
    q_lo, q_hi, _, _ = state_bounds(robot)
    if np.any(q0 < q_lo) or np.any(q0 > q_hi):
        raise ParameterError(
            f"`q0` = {q0} lies outside the joint bounds robot.q_min = {q_lo}, "
            f"robot.q_max = {q_hi} (rad)"
        )
    dist = float(np.linalg.norm(target))
    reach = float(robot.reach)
    if dist > reach:
        raise UnreachableTargetError(
            f"`target` ({target[0]:g}, {target[1]:g}) is {dist:.4f} m from the grip, "
            f"beyond the robot's reach {reach:.4f} m"
        )
    inner = max(0.0, 2.0 * float(np.max(robot.lengths)) - reach)
    if dist < inner:
        raise UnreachableTargetError(
            f"`target` ({target[0]:g}, {target[1]:g}) is {dist:.4f} m from the grip, "
            f"inside the unreachable disc of radius {inner:.4f} m"
        )
    for i, o in enumerate(obstacles):
        r_min = o.radius + robot.link_radius + margin
        if np.linalg.norm(target - np.asarray(o.center)) < r_min:
            raise UnreachableTargetError(
                f"`target` ({target[0]:g}, {target[1]:g}) lies inside obstacle {i} inflated "
                f"by the link radius and margin ({r_min:.4f} m around {o.center})"
            )
    c0 = float(obstacle_clearance(robot, q0[None], obstacles)[0])
    if c0 < margin:
        raise ParameterError(
            f"`q0` is only {c0:.4f} m from an obstacle (margin {margin} m): the start pose collides"
        )
    if self_collision and robot.link_radius > 0:
        s0 = float(self_clearance(robot, q0[None])[0])
        if s0 < 0:
            raise ParameterError(f"`q0` is in self-collision (clearance {s0:.4f} m)")
    if T is None:
        try:
            T = 2.0 * freefall_time(robot, q0, target, qd0=qd0)
        except ParameterError:
            # A start that never swings to x_mid by itself (at rest in equilibrium).
            T = pendulum_half_period(robot, q0)
    else:
        T = validate.positive(T, "T")
    return q0, qd0, target, T


__all__ = ["check", "check_swing", "link_clearances", "obstacle_clearance", "self_clearance"]
