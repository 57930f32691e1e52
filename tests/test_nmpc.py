"""The nonlinear MPC (``br.NMPC``): the same use as the MPC (``reset``, ``step``, ``reference``,
:func:`brachiation.track` with ``grasp=``, sensors and motors, another simulator), recovery
from a hit the linear MPC alone loses, obstacles kept clear, and errors that name the
setting."""

import hypothesis.strategies as st
import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis.extra.numpy import arrays

import brachiation as br
from brachiation._core import FreeBody
from brachiation.config import AVOID_OBSTACLE, AVOID_TARGET
from brachiation.experiments.robustness import place_body

Q0 = [-2.35, 0.0, -1.55, 0.0]
TARGET = (0.8, 0.0)


def tip_miss(robot, run):
    """Final tip error (m) and speed (m/s) of a run."""
    err = float(np.linalg.norm(run.tip_error[-1]))
    return err, float(np.linalg.norm(robot.tip_velocity(run.q[-1], run.qd[-1])))


def test_nominal_swing_lands_with_an_update_every_period(swing):
    robot, plan = swing
    ctrl = br.NMPC(robot, TARGET)
    run = br.track(robot, plan, controller=ctrl)
    err, speed = tip_miss(robot, run)
    assert err < 1e-3 and speed < 0.05
    # track() runs to the NMPC's own swing end (its free time), not the plan's T.
    assert run.t[-1] == pytest.approx(ctrl.swing_end, abs=1e-3)
    u = ctrl.updates
    assert u.shape[1] == 5 and np.all(u[:, 3] == 1.0)
    period, rest = ctrl.options["period"], ctrl.options["min_remaining"]
    np.testing.assert_allclose(np.diff(u[:, 0]), period, atol=1e-9)
    # Updates stop when less than `min_remaining` of the swing is left.
    assert u[-1, 4] - u[-1, 0] > rest and u[-1, 4] - (u[-1, 0] + period) <= rest + 1e-9
    # Real-time iteration: one iteration per update, the violation converges as the swing goes.
    assert np.all(u[:, 1] > 0.0) and u[1, 2] < u[0, 2] and np.all(u[5:, 2] < 1e-3)
    _, _, xs, us = ctrl.solution
    assert xs.shape == (len(us) + 1, 8) and us.shape[1] == 3
    assert np.abs(us).max() <= ctrl.options["torque_headroom"] * 5.0 + 1e-9
    assert ctrl.steps == len(run.t) - 1


def test_runs_are_deterministic(swing):
    """Nothing in the NMPC reads the wall clock: the same run twice gives the same torques."""
    robot, plan = swing
    a, b = (br.track(robot, plan, controller=br.NMPC(robot, TARGET)) for _ in range(2))
    np.testing.assert_array_equal(a.tau, b.tau)


def test_recovers_a_hit_the_linear_mpc_loses(swing):
    """A free 0.4 kg disc on the tip's path at 45 % of the swing: the MPC alone misses the bar
    by centimetres; the NMPC re-optimises the rest of the swing and lands."""
    robot, plan = swing
    center = place_body(robot, plan.resample(0.001), 0.45 * plan.T, 0.05, 4)
    runs = {}
    for ctrl in (br.MPC(robot), br.NMPC(robot, TARGET)):
        body = FreeBody(center=center, radius=0.05, mass=0.4)
        runs[ctrl.name] = run = br.track(robot, plan, controller=ctrl, bodies=[body])
        assert run.contacts
    assert tip_miss(robot, runs["mpc"])[0] > 0.02
    err, speed = tip_miss(robot, runs["nmpc"])
    assert err < 2e-3 and speed < 0.1


def test_grasp_catches_the_bar(swing):
    robot, plan = swing
    ctrl = br.NMPC(robot, TARGET)
    run = br.track(robot, plan, controller=ctrl, grasp=br.Bar(TARGET))
    assert run.grasp.caught and run.grasp.speed < 0.2
    assert run.grasp.t < ctrl.swing_end


def test_with_real_sensors_and_motors(swing):
    """Delay (compensated), a 500 Hz sample rate, 4096-count encoders, a filtered speed and
    lagging, noisy motors: the NMPC still lands within the paper's 2 cm."""
    robot, plan = swing
    sensors = br.Sensors(delay=0.005, rate=500.0, encoder_counts=4096, speed_filter=(5, 2))
    motors = br.Actuators(lag=0.005, noise=0.02)
    ctrl = br.NMPC(robot, TARGET)
    run = br.track(robot, plan, controller=ctrl, sensors=sensors, actuators=motors)
    assert tip_miss(robot, run)[0] < 0.02
    assert len(ctrl.updates) > 100


def test_keeps_obstacles_clear():
    """The paper's obstacle scenario: with the disc, the NMPC's solutions keep the link
    capsules out of it; without it, they cut through (the unconstrained optimum does)."""
    robot = br.Robot.paper()
    disc = br.Obstacle(center=AVOID_OBSTACLE[0], radius=AVOID_OBSTACLE[1])
    plan = br.plan(robot, Q0, AVOID_TARGET, obstacles=[disc])
    ctrl = br.NMPC(robot, AVOID_TARGET, obstacles=[disc])
    run = br.track(robot, plan, controller=ctrl)
    assert tip_miss(robot, run)[0] < 1e-3
    assert robot.clearance(run.q, [disc]).min() > 0.0
    blind = br.NMPC(robot, AVOID_TARGET)
    run = br.track(robot, plan, controller=blind)
    assert robot.clearance(run.q, [disc]).min() < 0.0


def test_driven_by_hand_like_another_simulator(swing):
    """``reset(t0=)``, ``step`` and ``reference`` on the caller's clock, one RK4 step of the
    plant per control step: the same torques as :func:`brachiation.track`."""
    robot, plan = swing
    dt, steps = 1e-3, 300
    ref = br.track(robot, plan, controller=br.NMPC(robot, TARGET), duration=steps * dt)
    ctrl = br.NMPC(robot, TARGET)
    ctrl.reset(plan, t0=5.0)
    q, _, _, tip = ctrl.reference(5.0)
    np.testing.assert_allclose(q, plan.q[0], atol=1e-12)
    np.testing.assert_allclose(tip, robot.tip(plan.q[0]), atol=1e-12)
    x = np.concatenate([plan.q[0], plan.qd[0]])
    for k in range(steps):
        tau = ctrl.step(5.0 + k * dt, x[:4], x[4:])
        np.testing.assert_allclose(tau, ref.tau[k], atol=1e-9)
        x = br.simulate(robot, x, tau[None, :], dt)[-1]
    assert ctrl.steps == steps and ctrl.fallbacks == 0
    # Its reference is the latest solution, not the plan: through its knots (off the 1 ms
    # samples, interpolated linearly between them).
    start, h, xs, _ = ctrl.solution
    q_ref, qd_ref, _, _ = ctrl.reference(5.0 + start)
    np.testing.assert_allclose(np.r_[q_ref, qd_ref], xs[0], atol=1e-9)
    q_ref, qd_ref, _, _ = ctrl.reference(5.0 + start + 3 * h)
    np.testing.assert_allclose(q_ref, xs[3, :4], atol=1e-5)
    np.testing.assert_allclose(qd_ref, xs[3, 4:], atol=5e-3)


def test_its_end_is_its_own_swing_time(swing):
    """``T``, ``finished`` and ``after_end`` go by the NMPC's own swing end: stepped past the
    plan's ``T`` with ``after_end="passive"``, it still steers until its solution ends."""
    robot, plan = swing
    ctrl = br.NMPC(robot, TARGET)
    with pytest.raises(br.NotResetError, match="reset"):
        _ = ctrl.T
    ctrl.reset(plan, after_end="passive")
    assert ctrl.T == pytest.approx(plan.T)
    x, dt = np.concatenate([plan.q[0], plan.qd[0]]), 1e-3
    for k in range(round((plan.T + 0.02) / dt)):
        tau = ctrl.step(k * dt, x[:4], x[4:])
        x = br.simulate(robot, x, tau[None, :], dt)[-1]
    assert ctrl.T == ctrl.swing_end > plan.T + 0.04
    assert not ctrl.finished(plan.T + 0.02) and ctrl.finished(ctrl.swing_end)
    assert np.abs(tau).max() > 0.1


def test_a_non_finite_measurement_falls_back(swing):
    robot, plan = swing
    ctrl = br.NMPC(robot, TARGET)
    ctrl.reset(plan)
    tau = ctrl.step(0.0, np.full(4, np.nan), plan.qd[0])
    assert np.all(np.isfinite(tau)) and ctrl.fallbacks == 1
    assert len(ctrl.updates) == 0


@pytest.mark.parametrize(
    ("kw", "error", "match"),
    [
        (dict(period=0.0), br.ParameterError, "period"),
        (dict(period=float("nan")), br.BrachiationError, "period"),
        (dict(iterations=0), br.ParameterError, "iterations"),
        (dict(iterations=-1), br.ParameterError, "iterations"),
        (dict(iterations=1.5), br.ParameterError, "iterations"),
        (dict(knot_step=-0.05), br.ParameterError, "knot_step"),
        (dict(t_extra=-1.0), br.ParameterError, "t_extra"),
        (dict(estimate_time_constant=-0.01), br.ParameterError, "estimate_time_constant"),
        (dict(torque_headroom=1.5), br.ParameterError, "torque_headroom"),
        (dict(torque_headroom="most"), br.ParameterError, "torque_headroom"),
        (dict(margin=-0.01), br.ParameterError, "margin"),
        (dict(Q1=np.ones((3, 3))), br.ShapeError, "Q1"),
        (dict(R1=-np.eye(3)), br.ParameterError, "R1"),
        (dict(mpc="fast"), br.ParameterError, "mpc"),
        (dict(obstacles=[(0.3, -0.5)]), br.BrachiationError, "obstacles"),
    ],
)
def test_bad_settings_are_refused_by_name(kw, error, match):
    with pytest.raises(error, match=match):
        br.NMPC(br.Robot.paper(), TARGET, **kw)


def test_bad_targets_and_misuse(swing):
    robot, plan = swing
    with pytest.raises(br.NonFiniteError, match="target"):
        br.NMPC(robot, (np.nan, 0.0))
    with pytest.raises(br.ShapeError, match="target"):
        br.NMPC(robot, (0.8, 0.0, 0.0))
    with pytest.raises(br.UnreachableTargetError, match="beyond the chain's reach"):
        br.NMPC(robot, (5.0, 0.0))
    disc = br.Obstacle(center=(0.8, 0.0), radius=0.05)
    with pytest.raises(br.UnreachableTargetError, match="obstacle 0"):
        br.NMPC(robot, TARGET, obstacles=[disc])
    with pytest.raises(br.ParameterError, match="robot"):
        br.NMPC("paper", TARGET)
    ctrl = br.NMPC(robot, TARGET)
    with pytest.raises(br.NotResetError, match="reset"):
        ctrl.step(0.0, plan.q[0], plan.qd[0])
    ctrl.reset(plan)
    with pytest.raises(br.ShapeError, match="q"):
        ctrl.step(0.0, plan.q[0][:3], plan.qd[0])
    planner = br.Planner(robot)
    with pytest.raises(br.ParameterError, match="re-plans the rest of the swing itself"):
        br.track(robot, plan, controller=ctrl, replan=br.Replanner(planner, TARGET))
    other = br.Robot.paper_with_ratio(0.8)
    with pytest.raises(br.ParameterError, match="another robot"):
        br.NMPC(other, TARGET).reset(plan)


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    q=arrays(np.float64, 4, elements=st.floats(allow_nan=True, allow_infinity=True, width=64)),
    qd=arrays(np.float64, 4, elements=st.floats(-1e6, 1e6)),
    t=st.floats(0.0, 2.0),
)
def test_any_measurement_gives_a_bounded_torque_or_a_named_error(swing, q, qd, t):
    """Measurements far outside the joint bounds, huge, NaN or infinite: the NMPC's update
    refuses the state (the last solution stays) and the torque is finite and within the limits;
    nothing panics."""
    robot, plan = swing
    ctrl = br.NMPC(robot, TARGET)
    ctrl.reset(plan)
    ctrl.step(0.0, plan.q[0], plan.qd[0])
    try:
        tau = ctrl.step(max(t, 1e-3), q, qd)
    except br.BrachiationError as e:
        assert str(e)
        return
    assert np.all(np.isfinite(tau)) and np.all(np.abs(tau) <= robot.torque_limit + 1e-9)


def test_the_knots_resolve_a_many_link_chain():
    """A 12-link chain (the scaling benchmark's, 0.118 m links): its fastest linear mode along
    the swing is ~160 rad/s, which one RK4 step per 0.05 s knot does not follow (the NMPC
    missed the bar by 119 mm with them). The NMPC takes the knot step from that mode and
    lands."""
    n, length, mass = 12, 1.42 / 12, 1.82 / 12
    robot = br.Robot(
        [length] * n, [mass] * n, [length / 2] * n, [mass * length**2 / 12] * n, link_radius=0.02
    )
    q0 = np.zeros(n)
    q0[0], q0[n // 2] = -2.35, -1.55
    plan = br.Planner(robot).solve(q0, TARGET)
    ctrl = br.NMPC(robot, TARGET)
    run = br.track(robot, plan, controller=ctrl)
    assert len(ctrl.solution[3]) > 4 * np.ceil(plan.T / ctrl.options["knot_step"])
    assert tip_miss(robot, run)[0] < 1e-3


def test_the_state_estimate_filters_sensor_noise(swing):
    """With ``estimate_time_constant``, knot 0 of each update is the model's prediction pulled
    toward the noisy measurements: nearer the plant's true state than a measurement is (σ =
    0.06 rad/s on the speeds, the Monte-Carlo's 3× noise)."""
    robot, plan = swing
    errors = {}
    for tc in (0.0, 0.01):
        ctrl = br.NMPC(robot, TARGET, estimate_time_constant=tc)
        assert ctrl.options["estimate_time_constant"] == tc
        run = br.track(robot, plan, controller=ctrl, noise=(6e-3, 6e-2), seed=3, duration=0.5)
        start, _, xs, _ = ctrl.solution
        k = round(start / run.dt)
        errors[tc] = np.abs(xs[0, 4:] - run.qd[k]).max()
    assert errors[0.0] > 0.02  # the raw measurement: its noise
    assert errors[0.01] < 0.5 * errors[0.0]


def test_the_applied_torque_reaches_the_nmpc(swing):
    """``step(..., applied=)``: the tracking MPC linearises about the torque the motors really
    gave (here 2 N·m on each, not the ~0.04 N·m commanded), as the plain MPC does; a wrong
    length is refused by name."""
    robot, plan = swing
    taus = {}
    for applied in (None, np.full(3, 2.0)):
        ctrl = br.NMPC(robot, TARGET)
        ctrl.reset(plan)
        ctrl.step(0.0, plan.q[0], plan.qd[0])
        q, qd, _, _ = ctrl.reference(1e-3)
        taus[applied is None] = ctrl.step(1e-3, q, qd, applied=applied)
    assert not np.allclose(taus[True], taus[False])
    with pytest.raises(br.ShapeError, match="applied"):
        ctrl.step(2e-3, q, qd, applied=np.zeros(2))


def test_the_state_estimate_is_exact_on_its_own_model(swing):
    """No noise, the plant the model: the estimate's prediction (one RK4 step under the torque
    the motors gave) is the plant's own step, so knot 0 of each update is the true state to
    rounding. A prediction with another torque or step would leave it off by the correction's
    lag."""
    robot, plan = swing
    ctrl = br.NMPC(robot, TARGET, estimate_time_constant=0.01)
    run = br.track(robot, plan, controller=ctrl, duration=0.3)
    start, h, xs, _ = ctrl.solution
    k = round(start / run.dt)
    assert start > 0.25
    np.testing.assert_allclose(xs[0], np.r_[run.q[k], run.qd[k]], atol=1e-9)
    assert ctrl.swing_end == pytest.approx(start + h * (len(xs) - 1), abs=1e-12)
