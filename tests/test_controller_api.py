"""The controller for other people's simulators: reference at any t, clock offset, behaviour
past T, visible fallbacks, the applied torque, and errors for misuse."""

import numpy as np
import pytest

import brachiation as br

Q0 = [-2.35, 0.0, -1.55, 0.0]


def test_reference_at_any_time_and_the_end(swing):
    robot, plan = swing
    ctrl = br.MPC(robot)
    ctrl.reset(plan, t0=10.0)
    assert ctrl.T == pytest.approx(plan.T)
    q, qd, tau, tip = ctrl.reference(10.0)
    np.testing.assert_allclose(q, plan.q[0], atol=1e-12)
    np.testing.assert_allclose(tip, robot.tip(plan.q[0]), atol=1e-12)
    q, qd, tau, tip = ctrl.reference(10.0 + plan.T + 5.0)  # past T: held, at rest
    np.testing.assert_allclose(q, plan.q[-1], atol=1e-12)
    np.testing.assert_array_equal(qd, 0.0)
    # The holding torque balances gravity with a force at the tip (no hidden zero torque).
    assert np.abs(tau).max() > 0.1
    assert not ctrl.finished(10.0 + plan.T - 0.01) and ctrl.finished(10.0 + plan.T)


def test_clock_offset_gives_the_same_torques(swing):
    robot, plan = swing
    a, b = br.MPC(robot), br.MPC(robot)
    a.reset(plan)
    b.reset(plan, t0=3.25)
    for t in (0.0, 0.1, 0.5):
        q, qd, _, _ = a.reference(t)
        np.testing.assert_array_equal(a.step(t, q, qd), b.step(3.25 + t, q, qd))


def test_after_end_choices(swing):
    robot, plan = swing
    q, qd = plan.q[-1], np.zeros(4)
    ctrl = br.PDFeedforward(robot)
    ctrl.reset(plan, after_end="passive")
    np.testing.assert_array_equal(ctrl.step(plan.T + 0.1, q, qd), 0.0)
    ctrl.reset(plan, after_end="raise")
    ctrl.step(plan.T, q, qd)  # the end itself is still the plan
    with pytest.raises(br.ParameterError, match="past the plan's end"):
        ctrl.step(plan.T + 0.1, q, qd)
    ctrl.reset(plan)  # hold: the reference's holding torque at the final pose
    np.testing.assert_allclose(ctrl.step(plan.T + 0.1, q, qd), ctrl.reference(plan.T + 1)[2])
    with pytest.raises(br.ParameterError, match="after_end"):
        ctrl.reset(plan, after_end="coast")


def test_fallbacks_are_counted(swing):
    robot, plan = swing
    ctrl = br.MPC(robot)
    ctrl.reset(plan)
    ctrl.step(0.0, plan.q[0], plan.qd[0])
    assert (ctrl.steps, ctrl.fallbacks, ctrl.last_fallback) == (1, 0, False)
    tau = ctrl.step(0.001, np.full(4, np.nan), plan.qd[0])
    assert ctrl.last_fallback and ctrl.fallbacks == 1 and ctrl.steps == 2
    np.testing.assert_allclose(tau, np.clip(ctrl.reference(0.001)[2], -5, 5))
    ctrl.reset(plan)
    assert ctrl.fallbacks == 0


def test_misuse_raises(swing):
    robot, plan = swing
    ctrl = br.MPC(robot)
    with pytest.raises(br.NotResetError, match="before `reset"):
        ctrl.step(0.0, plan.q[0], plan.qd[0])
    assert issubclass(br.NotResetError, RuntimeError)
    with pytest.raises(br.NotResetError, match="`T`"):
        _ = ctrl.T
    ctrl.reset(plan)
    with pytest.raises(br.NonFiniteError, match="`t`"):
        ctrl.step(np.nan, plan.q[0], plan.qd[0])
    with pytest.raises(br.NonFiniteError, match="`t0`"):
        ctrl.reset(plan, t0=np.inf)


def test_applied_torque_changes_the_linearisation(swing):
    robot, plan = swing
    a, b = br.MPC(robot), br.MPC(robot)
    a.reset(plan)
    b.reset(plan)
    q, qd = plan.q[50], plan.qd[50]
    t = float(plan.t[50])
    a.step(t, q, qd)
    b.step(t, q, qd)
    u1 = a.step(t + 0.001, q, qd)
    u2 = b.step(t + 0.001, q, qd, applied=np.zeros(3))
    assert np.abs(u1 - u2).max() > 1e-9
    with pytest.raises(br.ShapeError, match="applied"):
        b.step(t, q, qd, applied=np.zeros(2))
    # Stateless laws accept and ignore it.
    pd = br.PDFeedforward(robot)
    pd.reset(plan)
    np.testing.assert_array_equal(pd.step(t, q, qd), pd.step(t, q, qd, applied=np.zeros(3)))


def test_one_control_period_setting(swing):
    robot, plan = swing
    ctrl = br.MPC(robot, dt=0.002)
    assert ctrl.control_period == 0.002
    ctrl.reset(plan)  # the reference on the controller's own grid
    run = br.track(robot, plan, controller=ctrl)  # and the loop at the same period
    assert run.dt == 0.002 and np.allclose(np.diff(run.t), 0.002)
    assert br.PDFeedforward(robot).control_period == 0.001
    assert br.TVLQR(robot, plan, dt=0.004).control_period == 0.004
    # The default is unchanged: 1 ms everywhere.
    assert br.track(robot, plan, duration=0.01).dt == 0.001


@pytest.mark.parametrize("kind", ["mpc", "tvlqr", "pd", "open_loop"])
def test_track_leaves_the_controller_in_the_state_of_its_run(swing, kind):
    """The Rust controller holds the state and the Python object reads it: after `track` the
    controller has the run's plan and counted the run's control updates."""
    robot, plan = swing
    ctrl = {
        "mpc": lambda: br.MPC(robot),
        "tvlqr": lambda: br.TVLQR(robot, plan),
        "pd": lambda: br.PDFeedforward(robot),
        "open_loop": br.OpenLoop,
    }[kind]()
    ctrl.reset(plan, t0=5.0)
    ctrl.step(5.0, plan.q[0], plan.qd[0])
    run = br.track(robot, plan, controller=ctrl, duration=0.3)
    assert ctrl.steps == run.tau.shape[0] == 300
    assert ctrl.fallbacks == run.fallbacks == 0 and not ctrl.last_fallback
    assert ctrl.T == pytest.approx(plan.T, abs=1e-12)
    # the run's clock: the plan starts at 0, as in the run
    np.testing.assert_allclose(ctrl.reference(0.0)[0], plan.q[0], atol=1e-12)
    before = ctrl.steps
    ctrl.step(0.3, run.q[-1], run.qd[-1])
    assert ctrl.steps == before + 1


def test_stepping_by_hand_and_the_passive_end_are_counted_by_the_core(swing):
    robot, plan = swing
    ctrl = br.MPC(robot)
    ctrl.reset(plan, after_end="passive")
    ctrl.step(0.0, plan.q[0], plan.qd[0])
    np.testing.assert_array_equal(ctrl.step(plan.T + 0.5, plan.q[-1], plan.qd[-1]), 0.0)
    assert ctrl.steps == ctrl._core.steps == 2 and ctrl.T == ctrl._core.T


def test_a_replan_switch_keeps_counting_and_moves_the_plan_start(exact_plan):
    """`ClosedLoop.switch_reference` (the re-planner's) continues the run: the controller keeps
    its count and its plan starts at the switch time, while a new loop starts afresh."""
    robot = br.Robot.paper()
    ctrl = br.MPC(robot)
    ref = (exact_plan.t, exact_plan.q, exact_plan.qd, exact_plan.tau)
    loop = br._core.ClosedLoop(robot, ctrl._core, *ref, 1e-3, 30)
    loop.advance(ctrl._core, 10)
    assert (ctrl.steps, ctrl._t0) == (10, 0.0)
    k = 10
    tail = [a[k:] for a in ref]
    tail[0] = tail[0] - tail[0][0]
    loop.switch_reference(ctrl._core, *tail, k * 1e-3)
    loop.advance(ctrl._core, 30)
    assert ctrl.steps == 30 and ctrl._t0 == pytest.approx(0.01)
    assert ctrl.T == pytest.approx(exact_plan.t[-1] - 0.01)
    np.testing.assert_allclose(ctrl.reference(0.01)[0], exact_plan.q[k], atol=1e-12)
    br._core.ClosedLoop(robot, ctrl._core, *ref, 1e-3, 30)
    assert ctrl.steps == 0 and ctrl._t0 == 0.0
