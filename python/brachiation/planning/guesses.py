"""Initial guesses of the planner's NLP. The problem has several local optima (a straight
joint-space interpolation and a passive-swing guess land at different ones), so without a warm
start :meth:`~brachiation.Planner.solve` tries every kind in ``GUESSES`` and keeps the verified
plan of least cost; with one, a previous plan mapped onto the new knots comes first."""

from __future__ import annotations

import math

import numpy as np

from brachiation._core import Robot, simulate
from brachiation.chain import mirrored_pose, tip_state
from brachiation.errors import ParameterError
from brachiation.planning.limits import state_bounds
from brachiation.planning.verify import obstacle_clearance

GUESSES = ("passive", "passive-ik", "interpolation")
"""Initial guesses tried (in this order) when no warm start is given: the passive swing; the
passive swing blended into an inverse-kinematics pose at the target; straight interpolation to
that pose."""


def ik(robot: Robot, target: np.ndarray, seed: np.ndarray) -> tuple[np.ndarray, float]:
    """Pose ``(n,)`` rad nearest ``seed`` with the tip at ``target`` ``(2,)`` m (Gauss–Newton,
    minimum norm) and its remaining tip error, m."""
    q_lo, q_hi, _, _ = state_bounds(robot)
    q = seed.copy()
    for _ in range(100):
        pos, _ = tip_state(robot, q[None], np.zeros((1, robot.n)))
        err = target - pos[0]
        if np.linalg.norm(err) < 1e-12:
            break
        jac = np.asarray(robot.tip_jacobian(q))
        step = seed - q
        # Newton on the constraint, least change from the seed in the null space.
        q = q + step + np.linalg.lstsq(jac, err - jac @ step, rcond=None)[0]
        q = np.clip(q, q_lo + 1e-6, q_hi - 1e-6)
    pos, _ = tip_state(robot, q[None], np.zeros((1, robot.n)))
    return q, float(np.linalg.norm(target - pos[0]))


def final_pose(robot: Robot, obstacles, margin: float, q0: np.ndarray, target) -> np.ndarray:
    """A collision-free IK pose at the target, seeded with the mirror image of ``q0`` (its
    bones mirrored about the vertical through the grip, :func:`brachiation.chain.mirrored_pose`)."""
    mirror = mirrored_pose(robot, q0)
    best, best_err = None, math.inf
    for seed in (mirror, q0):
        q, err = ik(robot, target, seed)
        ok = obstacle_clearance(robot, q[None], obstacles)[0] >= margin
        if err < 1e-9 and ok:
            return q
        if err < best_err:
            best, best_err = q, err
    return best


def initial_guess(kind: str, robot: Robot, obstacles, margin: float, q0, qd0, target, T, N):
    """Knot arrays ``(q, qd, tau)`` of guess ``kind`` (one of ``GUESSES``) for ``N`` steps over
    ``T`` s; ``tau`` is zero."""
    t = np.linspace(0.0, T, N + 1)
    u = t / T
    q_f = final_pose(robot, obstacles, margin, q0, target)
    n = robot.n
    if kind == "interpolation":
        q = q0 + u[:, None] * (q_f - q0)
        qd = np.tile((q_f - q0) / T, (N + 1, 1))
    else:
        sub = 10
        passive = np.zeros((sub * N, robot.n_actuated))
        xs = np.asarray(simulate(robot, np.r_[q0, qd0], passive, T / N / sub))
        q, qd = xs[::sub, :n].copy(), xs[::sub, n:].copy()
        if kind == "passive-ik":
            s = 3 * u**2 - 2 * u**3  # smooth step 0 → 1, zero slope at both ends
            ds = (6 * u - 6 * u**2) / T
            q = q + s[:, None] * (q_f - q[-1])
            qd = qd * (1 - s[:, None]) + ds[:, None] * (q_f - q[-1])
    q_lo, q_hi, qd_max, _ = state_bounds(robot)
    q = np.clip(q, q_lo, q_hi)
    qd = np.clip(qd, -qd_max, qd_max)
    q[0], qd[0] = q0, qd0
    return q, qd, np.zeros((N + 1, robot.n_actuated))


def warm_guess(prev, method: str, N: int, T: float):
    """``(q, qd, tau, multipliers)`` from the previous plan ``prev`` mapped onto ``N`` steps
    over ``T`` s by normalised time (velocities scaled by the time ratio); the solver's
    multipliers come along when ``prev`` carries them."""
    s = prev.T / T
    t = np.linspace(0.0, T, N + 1)
    q, qd, tau = prev.at(np.clip(t * s, 0.0, prev.T))
    qd = qd * s  # time scaling of velocities
    if method in ("paper", "rk4"):  # the held-torque transcriptions: τ_N = 0
        tau[-1] = 0.0
    st = prev._solver_state
    lam = None if st is None else (st["key"], st["lam_x"], st["lam_g"])
    return q, qd, tau, lam


__all__ = ["GUESSES", "final_pose", "ik", "initial_guess", "warm_guess"]


def guess_names(guesses, *, allow_empty: bool) -> tuple[str, ...]:
    """``guesses`` (a name or names of :data:`GUESSES`) as a tuple; empty only if allowed (a
    warm start alone)."""
    names = (guesses,) if isinstance(guesses, str) else tuple(guesses)
    if any(g not in GUESSES for g in names) or not (names or allow_empty):
        need = "a subset" if allow_empty else "a non-empty subset"
        raise ParameterError(f"`guesses` must be {need} of {GUESSES}, got {names}")
    return names
