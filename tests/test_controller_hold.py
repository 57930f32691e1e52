"""The hold after a catch, for a controller driven from another simulator: ``hold()`` switches
``step`` to the very law ``track(grasp=)`` applies once its gripper has closed."""

import numpy as np
import pytest

import brachiation as br

Q0 = [-2.35, 0.0, -1.55, 0.0]
BAR = (0.8, 0.0)


@pytest.fixture(scope="module")
def plan():
    return br.plan(br.Robot.paper(), Q0, BAR)


def test_hold_gives_the_torque_the_simulated_gripper_applies(plan):
    run = br.track(plan.robot, plan, grasp=br.Bar(position=BAR), duration=plan.T + 0.3)
    assert run.grasp.caught
    ctrl = br.MPC(plan.robot)
    ctrl.reset(plan)
    ctrl.hold()
    after = np.flatnonzero(run.t[:-1] > run.grasp.t + 0.01)[:50]
    for k in after:
        tau = ctrl.step(run.t[k], run.q[k], run.qd[k])
        np.testing.assert_allclose(tau, run.tau[k], rtol=0, atol=1e-12)
    # Tracking on instead differs: the hold is not what the controller does by itself.
    ctrl.hold(False)
    k = after[0]
    assert np.abs(ctrl.step(run.t[k], run.q[k], run.qd[k]) - run.tau[k]).max() > 1e-3


def test_hold_is_refused_before_a_reset_and_ended_by_one(plan):
    ctrl = br.PDFeedforward(plan.robot)
    with pytest.raises(br.NotResetError, match="hold"):
        ctrl.hold()
    ctrl.reset(plan)
    ctrl.hold()
    assert ctrl.holding
    ctrl.reset(plan)
    assert not ctrl.holding


def test_the_hold_acts_on_the_actuated_joints_of_a_general_chain():
    # Joint 2 passive, joints 1 and 3 actuated, with its own limits: the hold's torque has one
    # entry per motor, saturated at that motor's limit.
    robot = br.Robot(
        masses=[0.5, 0.4, 0.3],
        coms=[[0.15, 0.02], [0.12, -0.01], [0.1, 0.0]],
        inertias=[0.01, 0.008, 0.005],
        placements=[[0, 0, 0.2], [0.3, 0.0, -0.1], [0.28, 0.02, 0.0]],
        tip_offset=[0.25, 0.0],
        actuated=[True, False, True],
        torque_limit=[4.0, 0.5],
    )
    q = np.array([-1.2, 0.3, -0.4])
    t = np.linspace(0.0, 1.0, 11)
    plan_like = br.Plan(
        robot=robot,
        t=t,
        q=np.tile(q, (11, 1)),
        qd=np.zeros((11, 3)),
        tau=np.zeros((11, 2)),
        target=tuple(robot.tip(q)),
    )
    ctrl = br.PDFeedforward(robot)
    ctrl.reset(plan_like)
    ctrl.hold()
    tau = ctrl.step(0.5, q + np.array([0.0, 0.0, 1.0]), np.zeros(3))
    assert tau.shape == (2,)
    assert tau[1] == pytest.approx(-0.5)  # 50 N·m/rad · (−1 rad) saturates at the 0.5 N·m motor
