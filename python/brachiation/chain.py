"""Numeric geometry of a general planar chain, read from a robot's public parameters (numpy
only, no CasADi): actuated joints and their labels, bone and first-moment angles, batched tip
kinematics and the hanging pose.

Conventions as in :mod:`brachiation.symbolic` (the CasADi mirror, which builds on the same
:func:`geometry`): link ``i``'s frame has the absolute angle ``Σ_{k≤i} (α_k + q_k)`` (``α`` the
fixed placement angles, zero for the paper's rods); its *bone* ``b_i`` runs from its joint to
the next joint (the last link's to the tip) and has the angle ``ψ_i = Σ_{k≤i} q_k + o_i``; its
first moment ``G_i = m_i c_i + (Σ_{k>i} m_k) b_i`` has the angle ``χ_i = Σ_{k≤i} q_k + o'_i``.
For rods every offset is zero, so that ``ψ_i`` is the paper's absolute link angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Geometry:
    """The constant geometry of a chain (SI units; arrays of one row per link)."""

    bones: np.ndarray
    """(n, 2) bone vectors in the link frames, m."""
    moments: np.ndarray
    """(n, 2) first moments ``G_i`` in the link frames, kg·m."""
    lengths: np.ndarray
    """(n,) bone lengths ``|b_i|``, m (``robot.lengths``)."""
    first_moments: np.ndarray
    """(n,) ``|G_i|``, kg·m."""
    bone_offsets: np.ndarray
    """(n,) ``o_i``: bone angle minus the running joint-angle sum, rad."""
    moment_offsets: np.ndarray
    """(n,) ``o'_i``: first-moment angle minus the running joint-angle sum, rad."""


def geometry(robot) -> Geometry:
    """The :class:`Geometry` of ``robot`` (placements, tip offset, masses and COMs)."""
    n = int(robot.n)
    placements = np.asarray(robot.placements, dtype=float).reshape(n, 3)
    tip = np.asarray(robot.tip_offset, dtype=float).reshape(2)
    m = np.asarray(robot.masses, dtype=float)
    coms = np.asarray(robot.coms, dtype=float).reshape(n, 2)
    bones = np.vstack([placements[1:, :2], tip[None, :]])
    distal = np.array([m[i + 1 :].sum() for i in range(n)])
    moments = m[:, None] * coms + distal[:, None] * bones
    frame = np.cumsum(placements[:, 2])
    return Geometry(
        bones=bones,
        moments=moments,
        lengths=np.hypot(bones[:, 0], bones[:, 1]),
        first_moments=np.hypot(moments[:, 0], moments[:, 1]),
        bone_offsets=frame + np.arctan2(bones[:, 1], bones[:, 0]),
        moment_offsets=frame + np.arctan2(moments[:, 1], moments[:, 0]),
    )


def actuated_joints(robot) -> np.ndarray:
    """(n_actuated,) 0-based indices of the actuated joints in chain order: ``tau[..., k]``
    drives joint ``actuated_joints(robot)[k]``."""
    return np.flatnonzero(np.asarray(robot.actuated, dtype=bool))


def torque_labels(robot) -> list[str]:
    """``"τj"`` for each actuated joint ``j`` (1-based, as in messages), in ``tau``'s order."""
    return [f"τ{j + 1}" for j in actuated_joints(robot)]


def tip_state(robot, q, qd) -> tuple[np.ndarray, np.ndarray]:
    """Tip position and velocity ``(K, 2)`` each (m, m/s) of the batches ``q, qd: (K, n)``
    (rad, rad/s); the same values as ``robot.tip`` and ``robot.tip_velocity`` per row."""
    geo = geometry(robot)
    psi = np.cumsum(q, axis=-1) + geo.bone_offsets
    thd = np.cumsum(qd, axis=-1)
    length = geo.lengths
    c, s = np.cos(psi), np.sin(psi)
    pos = np.stack([(length * c).sum(-1), (length * s).sum(-1)], axis=-1)
    vel = np.stack([-(length * s * thd).sum(-1), (length * c * thd).sum(-1)], axis=-1)
    return pos, vel


def _wrap(a: float) -> float:
    """``a`` in (−π, π], rad."""
    return a - 2.0 * math.pi * math.ceil((a - math.pi) / (2.0 * math.pi))


def hanging_pose(robot) -> np.ndarray:
    """(n,) rad: the stable rest pose of the chain hanging from its grip with zero torque.

    The potential is ``V = g Σ_i |G_i| sin χ_i``, and the running sums ``Σ_{k≤i} q_k`` are
    independent coordinates, so ``V`` is least with every first moment pointing down
    (``χ_i = −π/2``): ``q_1 = −π/2 − o'_1``, ``q_i = o'_{i−1} − o'_i``. For rods this is
    ``(−π/2, 0, …, 0)`` exactly. Relative angles are wrapped into (−π, π], ``q_1`` into
    ``[q_min[0], q_min[0] + 2π)``; a link with no first moment (none of its own mass or
    beyond it off the joint) keeps the angle of its parent. The pose may lie outside the joint
    bounds of a robot whose bounds exclude hanging.
    """
    geo = geometry(robot)
    chi = np.full(int(robot.n), -0.5 * math.pi) - geo.moment_offsets
    chi[geo.first_moments == 0.0] = np.nan
    q = np.empty(int(robot.n))
    prev = 0.0
    for i, c in enumerate(chi):
        theta = prev if math.isnan(c) else float(c)
        q[i] = theta - prev if i else theta
        prev = theta
    lo = float(robot.q_min[0])
    q[0] = (q[0] - lo) % (2.0 * math.pi) + lo if q[0] < lo or q[0] >= lo + 2 * math.pi else q[0]
    q[1:] = [_wrap(float(v)) for v in q[1:]]
    return q


def mirrored_pose(robot, q) -> np.ndarray:
    """(n,) rad: the pose whose bones mirror those of ``q`` about the vertical through the
    grip (bone angles ``ψ → π − ψ``): ``q'_1 = π − q_1 − 2 o_1``,
    ``q'_i = −q_i − 2 (o_i − o_{i−1})``; for rods ``(π − q_1, −q_2, …)``. ``q'_1`` is wrapped
    into ``[q_min[0], q_min[0] + 2π)``."""
    o = geometry(robot).bone_offsets
    q = np.asarray(q, dtype=float)
    out = -q - 2.0 * np.diff(o, prepend=0.0)
    out[0] += math.pi
    lo = float(robot.q_min[0])
    out[0] = (out[0] - lo) % (2 * math.pi) + lo
    return out


__all__ = [
    "Geometry",
    "actuated_joints",
    "geometry",
    "hanging_pose",
    "mirrored_pose",
    "tip_state",
    "torque_labels",
]
