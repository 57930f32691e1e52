"""Re-grasping re-roots the chain at the old tip: the physical state must not change."""

import numpy as np
import pytest

import brachiation as br
from brachiation.traversal import check_reachable, regrasp_state
from conftest import general_robot


def random_robot(rng, n):
    lengths = rng.uniform(0.15, 0.5, n)
    return br.Robot(
        lengths=lengths,
        masses=rng.uniform(0.1, 1.0, n),
        coms=lengths * rng.uniform(0.1, 0.9, n),
        inertias=rng.uniform(1e-3, 3e-2, n),
    )


@pytest.mark.parametrize("kind", ["rods", "general"])
@pytest.mark.parametrize("n", [2, 3, 4, 5, 7])
def test_regrasp_keeps_positions_and_kinetic_energy(n, kind):
    """Also on general chains (rotated frames, off-axis COMs and tip, armature zero: a rotor's
    joint-space inertia does not re-root with the chain)."""
    rng = np.random.default_rng(n)
    if kind == "rods":
        robot = random_robot(rng, n)
    else:
        robot = general_robot(rng, n, armature=np.zeros(n))
    rev = robot.reversed()
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, n)
        # At a grasp the tip is at rest: only then are both grip-fixed frames inertial for the
        # same motion, so project qd onto the null space of the tip Jacobian.
        J = robot.tip_jacobian(q)
        qd = rng.uniform(-5, 5, n)
        qd = qd - np.linalg.pinv(J) @ (J @ qd)
        q2, qd2 = regrasp_state(q, qd)
        old = robot.joint_positions(q)
        new = rev.joint_positions(q2) + old[-1]  # new frame's origin is the old tip
        np.testing.assert_allclose(new, old[::-1], atol=1e-12)
        ke_old, pe_old = robot.energy(q, qd)
        ke_new, pe_new = rev.energy(q2, qd2)
        assert ke_new == pytest.approx(ke_old, rel=1e-12, abs=1e-12)
        # Potential energy differs only by the grip height change: m_total · g · Δy.
        dy = -old[-1][1]
        assert pe_new == pytest.approx(pe_old + robot.masses.sum() * 9.81 * dy, abs=1e-9)
        # Mapping twice (re-grasp back) returns the original state up to 2π in q1.
        q3, qd3 = regrasp_state(q2, qd2)
        np.testing.assert_allclose(np.angle(np.exp(1j * (q3 - q))), 0, atol=1e-12)
        np.testing.assert_allclose(qd3, qd, atol=1e-12)


def test_regrasp_keeps_tip_velocity_as_new_grip_at_rest():
    robot = br.Robot.paper()
    rng = np.random.default_rng(0)
    q = rng.uniform(-2, 2, 4)
    qd = rng.uniform(-3, 3, 4)
    q2, qd2 = regrasp_state(q, qd)
    # The old grip (joint 1) is the new tip: its velocity in the new chain is minus the old tip's
    # velocity (both frames are fixed to grips; relative motion is the same).
    v_old_tip = robot.tip_velocity(q, qd)
    v_new_tip = robot.reversed().tip_velocity(q2, qd2)
    np.testing.assert_allclose(v_new_tip, -v_old_tip, atol=1e-12)


def test_unreachable_bar_is_named():
    robot = br.Robot.paper()
    with pytest.raises(ValueError, match=r"bar 1 .* out of reach"):
        check_reachable(robot, np.array([[0.8, 0.0], [3.0, 0.0]]))


def test_regrasp_rejects_bad_shapes():
    with pytest.raises(ValueError, match="`q` and `qd` must be equal-length 1-D arrays"):
        regrasp_state(np.zeros(4), np.zeros(3))
