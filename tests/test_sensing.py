"""Real sensors and motors in the closed loop (``track(sensors=, actuators=)``): ideal models
change nothing to the bit, a known delay is compensated by the controller's own prediction,
the control rate holds the torque, the speed filter is what it says, bad models are refused."""

import numpy as np
import pytest

import brachiation as br
from brachiation.sensing import loop_options

Q0 = [-2.35, 0.0, -1.55, 0.0]


@pytest.fixture(scope="module")
def robot():
    return br.Robot.paper()


@pytest.fixture(scope="module")
def plan(robot):
    return br.plan(robot, Q0, (0.8, 0.0), method="paper")


def tip_error_mm(run):
    return 1e3 * float(np.linalg.norm(run.final_tip_error))


def test_ideal_models_change_nothing_to_the_bit(robot, plan):
    kw = {"noise": (1e-4, 1e-3), "seed": 7}
    base = br.track(robot, plan, **kw)
    same = br.track(robot, plan, sensors=br.Sensors(), actuators=br.Actuators(), **kw)
    for name in ("q", "qd", "tau"):
        np.testing.assert_array_equal(getattr(same, name), getattr(base, name))


def test_a_known_delay_is_compensated_by_the_controllers_own_prediction(robot, plan):
    ideal = br.track(robot, plan)
    late = br.Sensors(delay=0.02)
    blind = br.track(robot, plan, sensors=late, compensate=False)
    seen = br.track(robot, plan, sensors=late)
    assert "missed the bar" in blind.status  # 20 ms of stale state throws the swing off
    # With the exact model, the prediction over the delay is the true state: the ideal run.
    assert seen.status == "ok"
    np.testing.assert_allclose(seen.q, ideal.q, atol=1e-9)
    # The same delay given as unknown steps is the uncompensated run.
    np.testing.assert_array_equal(br.track(robot, plan, delay=20).q, blind.q)


def test_the_known_lag_is_part_of_the_prediction(robot, plan):
    motors = br.Actuators(lag=0.02)
    late = br.Sensors(delay=0.015)
    with_lag = br.track(robot, plan, sensors=late, actuators=motors)
    # The motor with that lag and no delay: what a perfect predictor hands the controller.
    no_delay = br.track(robot, plan, actuators=motors)
    np.testing.assert_allclose(with_lag.q, no_delay.q, atol=1e-9)
    _, opts = loop_options(robot, late, motors, 1e-3, True)
    assert opts["compensation"][1:] == (15, 0.02, 1.0)  # delay steps, lag s, response


@pytest.mark.parametrize(("lag", "response"), [(0.02, 1.0), (0.05, 1.0)])
def test_the_known_lag_is_inverted_and_the_bar_caught(robot, plan, lag, response):
    bar = br.Bar(position=(0.8, 0.0))
    motors = br.Actuators(lag=lag, response=response)
    kw = {"actuators": motors, "grasp": bar, "duration": plan.T + 0.3}
    inverted = br.track(robot, plan, **kw)
    blind = br.track(robot, plan, compensate=False, **kw)
    assert inverted.grasp.caught and inverted.status == "ok"
    assert not blind.grasp.caught  # the same motors, not inverted: 0.63-0.86 m off


def test_the_control_rate_holds_the_torque(robot, plan):
    run = br.track(robot, plan, sensors=br.Sensors(rate=200.0))
    k = len(run.tau) // 5 * 5  # whole control periods
    blocks = run.tau[:k].reshape(-1, 5, robot.n_actuated)
    np.testing.assert_array_equal(blocks, np.repeat(blocks[:, :1], 5, axis=1))
    assert not np.array_equal(blocks[0, 0], blocks[1, 0])
    st = run.solve_times[:k].reshape(-1, 5)
    assert np.all(st[:, 1:] == 0.0) and np.all(st[:, 0] > 0.0)
    assert run.status == "ok" and tip_error_mm(run) < 20.0


@pytest.mark.parametrize(("window", "order"), [(5, 1), (7, 2), (9, 3)])
def test_the_speed_filter_is_the_causal_savitzky_golay_derivative(window, order):
    s = br.Sensors(speed_filter=(window, order), rate=250.0)
    dt = 1e-3
    h = 4 * dt
    taps = s.speed_taps(dt)
    t = -np.arange(window) * h  # the samples the taps multiply: now, one period ago, …
    # Exact on polynomials of degree `order`: the derivative at the newest sample.
    for degree in range(order + 1):
        assert taps @ t**degree == pytest.approx(degree * 0.0 ** max(degree - 1, 0), abs=1e-6)
    lag = s.speed_lag(dt)
    if order == 1:
        assert lag == pytest.approx((window - 1) / 2 * h, rel=1e-9)
    else:
        assert abs(lag) < 1e-12


def test_real_sensors_and_motors_still_catch_the_bar(robot, plan):
    sensors = br.Sensors(
        rate=250.0,
        delay=0.004,
        encoder_counts=4096,
        speed_filter=(5, 2),
        imu=True,
        imu_angle_bias=0.002,
        imu_angle_noise=0.002,
        imu_rate_noise=0.02,
    )
    # A 2 ms lag and 0.02 N·m of noise. (With a 5 ms lag and 0.05 N·m on top of these sensors
    # the tip passes within 1 mm of the bar, faster than the 0.2 m/s capture speed: what the
    # robustness protocol measures.)
    motors = br.Actuators(lag=0.002, noise=0.02)
    bar = br.Bar((0.8, 0.0))
    run = br.track(robot, plan, sensors=sensors, actuators=motors, grasp=bar)
    assert run.grasp.caught


@pytest.mark.parametrize(
    ("make", "named"),
    [
        (lambda: br.Actuators(response=2.0), "actuators.response"),
        (lambda: br.Actuators(lag=-0.01), "actuators.lag"),
        (lambda: br.Actuators(noise=float("nan")), "actuators.noise"),
        (lambda: br.Sensors(delay=-1.0), "sensors.delay"),
        (lambda: br.Sensors(rate=0.0), "sensors.rate"),
        (lambda: br.Sensors(encoder_counts=0), "sensors.encoder_counts"),
        (lambda: br.Sensors(speed_filter=(3, 3)), "polyorder 3 must be below"),
        (lambda: br.Sensors(speed_filter=5), "speed_filter"),
        (lambda: br.Sensors(imu_rate_noise=-1.0), "sensors.imu_rate_noise"),
    ],
)
def test_bad_models_are_refused_by_name(make, named):
    with pytest.raises(br.ParameterError, match=named):
        make()


def test_bad_combinations_are_refused(robot, plan):
    with pytest.raises(br.ParameterError, match="not a whole number of plant steps"):
        br.track(robot, plan, sensors=br.Sensors(delay=0.0105))
    with pytest.raises(br.ParameterError, match="not a whole number of plant steps"):
        br.track(robot, plan, sensors=br.Sensors(rate=300.0))
    with pytest.raises(br.ParameterError, match="give the measurement delay once"):
        br.track(robot, plan, delay=3, sensors=br.Sensors(delay=0.01))
    with pytest.raises(br.ParameterError, match=r"brachiation\.Sensors"):
        br.track(robot, plan, sensors={"delay": 0.01})
