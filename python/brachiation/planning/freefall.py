"""Free-fall time: how long the passive robot takes to swing its tip halfway to the target
(CONVENTIONS.md: the swing time is ``T = 2·T_freefall``)."""

from __future__ import annotations

import math

import numpy as np

from brachiation import validate
from brachiation._core import simulate
from brachiation.chain import tip_state
from brachiation.errors import ParameterError

FREEFALL_T_MAX = 10.0  # longest passive swing searched for the x_mid crossing, s
FREEFALL_DT = 1e-3  # RK4 step of that search, s


def freefall_time(robot, q0, target, *, qd0=None, t_max: float = FREEFALL_T_MAX) -> float:
    """Time (s) the passive robot, released at ``q0`` with the joint speeds ``qd0`` (rad/s,
    ``(n,)``; ``None``: from rest), needs to bring its tip to
    ``x_mid = (x_tip(q0) + x_target)/2`` (CONVENTIONS.md: the swing time is ``2·T_freefall``;
    a start already moving toward the bar gets there sooner, one moving away later).

    Every joint is passive (``τ = 0``). The Rust RK4 runs at 1 ms; the crossing is located
    inside the bracketing step by the root of the cubic Hermite interpolant of ``x_tip`` built
    from the positions and the exact tip velocities at both ends (error O(dt⁴), far below the
    step). Raises :class:`~brachiation.errors.ParameterError` (a ``ValueError``) when the
    target has the start's x or the tip does not reach ``x_mid`` within ``t_max``.
    """
    robot = validate.robot(robot)
    n = robot.n
    q0 = validate.vector(q0, "q0", n)
    target = validate.vector(target, "target", 2)
    t_max = validate.positive(t_max, "t_max")
    qd0 = np.zeros(n) if qd0 is None else validate.vector(qd0, "qd0", n)
    x0 = float(robot.tip(q0)[0])
    x_mid = 0.5 * (x0 + target[0])
    direction = math.copysign(1.0, target[0] - x0)
    if abs(target[0] - x0) < 1e-9:
        raise ParameterError(
            f"`target` has the start tip's x = {x0:.6g} m: the swing direction is undefined"
        )
    dt = FREEFALL_DT
    chunk = 250
    state = np.concatenate([q0, qd0])
    t0 = 0.0
    zeros = np.zeros((chunk, robot.n_actuated))
    while t0 < t_max:
        xs = np.asarray(simulate(robot, state, zeros, dt))
        pos, vel = tip_state(robot, xs[:, :n], xs[:, n:])
        g = direction * (pos[:, 0] - x_mid)
        hit = np.nonzero(g[1:] >= 0.0)[0]
        if hit.size:
            j = int(hit[0])
            p0, p1 = g[j], g[j + 1]
            m0, m1 = direction * vel[j, 0] * dt, direction * vel[j + 1, 0] * dt
            # Cubic Hermite on u ∈ [0, 1]; bisection + Newton-safe root by numpy's roots.
            coef = [2 * p0 + m0 - 2 * p1 + m1, -3 * p0 - 2 * m0 + 3 * p1 - m1, m0, p0]
            roots = np.roots(coef)
            real = roots[np.abs(roots.imag) < 1e-9].real
            real = real[(real >= -1e-9) & (real <= 1 + 1e-9)]
            u = float(real.min()) if real.size else p0 / (p0 - p1)
            return t0 + (j + min(max(u, 0.0), 1.0)) * dt
        state = xs[-1]
        t0 += chunk * dt
    raise ParameterError(
        f"the passive robot's tip does not reach x_mid = {x_mid:.4f} m within {t_max} s "
        "(target unreachable by a passive swing): pass T explicitly"
    )


def pendulum_half_period(robot, q0) -> float:
    """Half the small-swing period (s) of the chain about its grip with every joint locked in
    the pose ``q0``: ``π·sqrt(J / (m·g·d))``, ``J`` the chain's inertia about the grip (the
    mass matrix's first entry) and ``m·g·d`` its gravity stiffness, read from the gravity
    torque on ``q1`` at ``q0`` and a quarter turn on (a rigid rotation gives
    ``G₁(φ) = m g d · sin(φ − φ₀)``).

    The default swing time when :func:`freefall_time` is undefined: a start at rest in a
    hanging equilibrium never swings by itself, yet its motors pump a swing of about half a
    pendulum period (the free-time retry of :meth:`Planner.solve` then adjusts it).
    """
    robot = validate.robot(robot)
    q0 = validate.vector(q0, "q0", robot.n)
    turned = q0.copy()
    turned[0] += 0.5 * math.pi
    stiffness = math.hypot(float(robot.gravity(q0)[0]), float(robot.gravity(turned)[0]))
    if stiffness <= 0.0:
        raise ParameterError("the chain's centre of mass is at the grip: no pendulum period")
    return math.pi * math.sqrt(float(robot.mass_matrix(q0)[0, 0]) / stiffness)


__all__ = ["freefall_time", "pendulum_half_period", "tip_state"]
