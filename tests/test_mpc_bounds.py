"""The MPC's torque bounds, computed here from the torque limit and the reference: the QP's
bounds on the deviation ``v`` from the plan's torque, and the applied torque when they bind."""

import types

import numpy as np
import pytest

import brachiation as br
from brachiation import chain

HORIZON, DT, BLOCKS = 20, 1e-3, (2, 6, 12)


@pytest.fixture(scope="module")
def robot() -> br.Robot:
    return br.Robot.paper()


@pytest.fixture
def mpc(robot, exact_plan):
    ctrl = br.MPC(robot, horizon=HORIZON, dt=DT, blocks=list(BLOCKS))
    ctrl.reset(exact_plan)
    return ctrl


def expected_bounds(plan, t: float, limit) -> tuple[np.ndarray, np.ndarray]:
    """``(lb, ub)`` per block and actuated joint ``(len(BLOCKS)·n_actuated,)``: the deviation
    ``v_b`` keeps ``|u_d,j + v_b| ≤ τ_max`` (``limit``: (n_actuated,) N·m, one per joint) at
    every step ``j`` of its block, with ``u_d,j`` the plan's torque (linearly interpolated) at
    ``t + j·dt``; ``lb = max_j(−τ_max − u_d,j)``, ``ub = min_j(τ_max − u_d,j)``."""
    nu = plan.tau.shape[1]
    ud = np.array(
        [[np.interp(t + j * DT, plan.t, plan.tau[:, i]) for i in range(nu)] for j in range(HORIZON)]
    )
    block_of = np.repeat(np.arange(len(BLOCKS)), BLOCKS)
    lb = np.concatenate([(-limit - ud[block_of == b]).max(axis=0) for b in range(len(BLOCKS))])
    ub = np.concatenate([(limit - ud[block_of == b]).min(axis=0) for b in range(len(BLOCKS))])
    return lb, ub


@pytest.mark.parametrize("k", [0, 150, 300, 450])
def test_qp_bounds_are_the_limit_minus_the_reference(robot, exact_plan, mpc, k):
    t = exact_plan.t[k]
    snap = mpc.qp(t, exact_plan.q[k] + 0.02, exact_plan.qd[k] - 0.1)
    lb, ub = expected_bounds(exact_plan, t, robot.torque_limit)
    # The plan's torques reach 0.4 N·m: a sign error in either bound moves it by up to 0.8.
    assert np.abs(lb + np.tile(robot.torque_limit, len(BLOCKS))).max() > 0.05
    np.testing.assert_allclose(snap.lb, lb, rtol=0, atol=1e-12)
    np.testing.assert_allclose(snap.ub, ub, rtol=0, atol=1e-12)


def test_a_saturating_step_applies_the_limit_and_never_beyond(robot, exact_plan, mpc):
    # Joint 2 spinning 30 rad/s faster than planned: the MPC brakes with everything it has.
    # Every torque sits on a bound of the first block, u = u_d,0 + lb or u_d,0 + ub (to the
    # interior-point solver's 1e-5), within 2 mN·m of ±τ_max (the block's binding step is
    # not the first) and never beyond it.
    k = 200
    t = exact_plan.t[k]
    qd = exact_plan.qd[k].copy()
    qd[1] += 30.0
    limit = robot.torque_limit
    lb, ub = expected_bounds(exact_plan, t, limit)
    u = mpc.step(t, exact_plan.q[k], qd)
    assert mpc.last_fallback is False
    ud0 = exact_plan.tau[k]
    nu = len(ud0)
    sides = np.sign(u)
    np.testing.assert_array_equal(sides, [-1.0, 1.0, -1.0])
    expected = ud0 + np.where(sides < 0, lb[:nu], ub[:nu])
    np.testing.assert_allclose(u, expected, rtol=0, atol=1e-5)
    assert np.all(np.abs(u) <= limit)
    assert np.all(np.abs(u) > limit - 2e-3)


def test_a_saturated_run_stays_within_the_limit(robot, exact_plan):
    # A whole run from a state far off the plan: the applied torque reaches the limit and
    # never goes beyond it.
    ctrl = br.MPC(robot, horizon=HORIZON, dt=DT, blocks=list(BLOCKS))
    ctrl.reset(exact_plan)
    limit = robot.torque_limit
    q, qd = exact_plan.q[0].copy(), exact_plan.qd[0].copy()
    qd[1:] += [20.0, -20.0, 20.0]
    x = np.concatenate([q, qd])
    applied = []
    for k in range(100):
        u = ctrl.step(exact_plan.t[k], x[:4], x[4:])
        applied.append(u)
        x = br.simulate(robot, x, u[None], DT)[-1]
    applied = np.array(applied)
    assert np.all(np.abs(applied) <= limit)
    assert np.sum(np.abs(applied) > limit - 2e-3) >= 10


@pytest.fixture(scope="module")
def general():
    """A 3-link general robot, joint 2 passive, joints 1 and 3 limited to 6 and 0.8 N·m, and an
    exact plan-like swing of it (RK4 states under smooth torques within the limits)."""
    robot = br.Robot(
        placements=[[0.0, 0.0, 0.4], [0.3, 0.06, -0.7], [0.25, -0.05, 0.9]],
        tip_offset=[0.22, 0.04],
        masses=[0.9, 0.6, 0.4],
        coms=[[0.12, 0.03], [0.1, -0.04], [0.08, 0.02]],
        inertias=[0.012, 0.008, 0.004],
        armature=[0.01, 0.004, 0.015],
        actuated=[True, False, True],
        torque_limit=[6.0, 0.8],
    )
    t = np.arange(401) * DT
    tau = np.c_[1.5 * np.sin(3 * t), 0.5 * np.cos(4 * t)]
    x0 = np.r_[chain.hanging_pose(robot) + np.array([-0.6, 0.0, 0.0]), np.zeros(3)]
    xs = br.simulate(robot, x0, tau[:-1], DT)
    return robot, types.SimpleNamespace(t=t, q=xs[:, :3], qd=xs[:, 3:], tau=tau)


def test_the_bounds_are_per_joint_on_a_general_robot(general):
    """Joint 1 may use 6 N·m and joint 3 only 0.8: the QP's bounds, and the torques applied
    when a far-off state saturates them, follow each joint's own limit."""
    robot, plan = general
    ctrl = br.MPC(robot, horizon=HORIZON, dt=DT, blocks=list(BLOCKS))
    ctrl.reset(plan)
    limit = robot.torque_limit
    k = 100
    snap = ctrl.qp(plan.t[k], plan.q[k] + 0.02, plan.qd[k] - 0.1)
    lb, ub = expected_bounds(plan, plan.t[k], limit)
    np.testing.assert_allclose(snap.lb, lb, rtol=0, atol=1e-12)
    np.testing.assert_allclose(snap.ub, ub, rtol=0, atol=1e-12)
    q, qd = plan.q[0].copy(), plan.qd[0] + [15.0, -15.0, 15.0]
    x = np.r_[q, qd]
    applied = []
    for j in range(100):
        u = ctrl.step(plan.t[j], x[:3], x[3:])
        applied.append(u)
        x = br.simulate(robot, x, u[None], DT)[-1]
    peak = np.abs(np.array(applied)).max(axis=0)
    assert np.all(peak <= limit)
    assert peak[0] > 1.0 and peak[1] > 0.8 - 2e-3  # joint 1 beyond joint 3's limit
