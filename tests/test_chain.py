"""The numeric chain geometry of python/brachiation/chain.py against the Rust core, on rods and
on general chains (rotated frames, off-axis COMs and tip, mixed actuation)."""

import math

import numpy as np
import pytest

import brachiation as br
from brachiation import chain
from brachiation.planning.limits import fold_sine


@pytest.fixture(params=["paper", "g2", "g3", "g5", "g8"])
def robot(request, paper, make_general):
    return paper if request.param == "paper" else make_general(int(request.param[1:]))


def test_geometry_is_the_cores(robot):
    geo = chain.geometry(robot)
    np.testing.assert_allclose(geo.lengths, robot.lengths, rtol=1e-15)
    q = np.zeros(robot.n)
    pts = robot.joint_positions(q)
    bones = np.diff(pts, axis=0)
    np.testing.assert_allclose(np.arctan2(bones[:, 1], bones[:, 0]), geo.bone_offsets, atol=1e-12)


def test_batched_tip_state_equals_the_core(robot, rng):
    n = robot.n
    q = rng.uniform(-np.pi, np.pi, (20, n))
    qd = rng.uniform(-5, 5, (20, n))
    pos, vel = chain.tip_state(robot, q, qd)
    for k in range(20):
        np.testing.assert_allclose(pos[k], robot.tip(q[k]), atol=1e-14)
        np.testing.assert_allclose(vel[k], robot.tip_velocity(q[k], qd[k]), atol=1e-13)


def test_actuated_joints_and_their_labels(make_general):
    r = make_general(3, actuated=[True, False, True])
    np.testing.assert_array_equal(chain.actuated_joints(r), [0, 2])
    assert chain.torque_labels(r) == ["τ1", "τ3"]
    assert chain.torque_labels(br.Robot.paper()) == ["τ2", "τ3", "τ4"]


def test_the_rods_hang_straight_down(paper, make_robot):
    for r in (paper, make_robot(2), make_robot(6)):
        q = chain.hanging_pose(r)
        np.testing.assert_array_equal(q, [-0.5 * math.pi] + [0.0] * (r.n - 1))


def test_a_general_chain_hangs_in_stable_equilibrium(robot, rng):
    """Zero generalised gravity, and every nearby pose has more potential energy."""
    q = chain.hanging_pose(robot)
    assert float(robot.q_min[0]) <= q[0] < float(robot.q_min[0]) + 2 * math.pi
    assert np.all(np.abs(q[1:]) <= math.pi)
    scale = float(np.abs(robot.gravity(q + 0.3)).max())
    assert np.abs(robot.gravity(q)).max() < 1e-12 * max(scale, 1.0)
    v0 = robot.energy(q, np.zeros(robot.n))[1]
    for _ in range(30):
        dq = rng.normal(size=robot.n) * 0.05
        assert robot.energy(q + dq, np.zeros(robot.n))[1] > v0
    # At rest there it stays at rest (the simulator agrees that it is an equilibrium).
    x = br.simulate(robot, np.r_[q, np.zeros(robot.n)], np.zeros((200, robot.n_actuated)), 1e-3)
    assert np.abs(x[-1, : robot.n] - q).max() < 1e-9


def test_the_mirrored_pose_mirrors_every_joint(robot, rng):
    for _ in range(10):
        q = rng.uniform(-1.5, 1.5, robot.n)
        m = chain.mirrored_pose(robot, q)
        a, b = robot.joint_positions(q), robot.joint_positions(m)
        np.testing.assert_allclose(b, a * [-1.0, 1.0], atol=1e-12)


def test_fold_sine_bounds_the_distance_of_a_joint_to_the_next_bone(robot, rng):
    """The planner drops self-collision rows using ``L·fold_sine``: joint j−1 keeps at least
    ``|b_{j−1}|·fold_sine(j)`` from bone j, and joint j+1 as much from bone j−1 scaled by
    ``|b_j|``, for every pose within the bounds (the bones' angle is ``q_j + o_j − o_{j−1}``)."""

    def seg_dist(p, a, b):
        t = np.clip(np.dot(p - a, b - a) / np.dot(b - a, b - a), 0.0, 1.0)
        return float(np.linalg.norm(p - a - t * (b - a)))

    lengths = np.asarray(robot.lengths)
    lo, hi = np.asarray(robot.q_min), np.asarray(robot.q_max)
    for j in range(1, robot.n):
        f = fold_sine(robot, j)
        assert 0.0 <= f <= 1.0
        for _ in range(300):
            q = rng.uniform(lo, hi)
            pts = robot.joint_positions(q)
            assert seg_dist(pts[j - 1], pts[j], pts[j + 1]) >= lengths[j - 1] * f - 1e-12
            assert seg_dist(pts[j + 1], pts[j - 1], pts[j]) >= lengths[j] * f - 1e-12
