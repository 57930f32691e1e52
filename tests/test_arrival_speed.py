"""Arrival at speed: a plan whose tip reaches the bar moving (a hook latches at 1–2 m/s), and
the catch that pays for it with the inelastic impulse's energy loss."""

import numpy as np
import pytest

import brachiation as br

Q0 = [-2.35, 0.0, -1.55, 0.0]
BAR = (0.8, 0.0)
ARRIVAL = (0.0, 1.0)  # m/s, upward into the hook


@pytest.fixture(scope="module")
def fast():
    robot = br.Robot.paper()
    return br.Planner(robot, arrival_velocity=ARRIVAL).solve(Q0, BAR)


def test_the_plan_arrives_with_the_asked_velocity_and_passes_the_checks(fast):
    robot = fast.robot
    assert fast.success
    np.testing.assert_allclose(robot.tip_velocity(fast.q[-1], fast.qd[-1]), ARRIVAL, atol=1e-6)
    np.testing.assert_allclose(robot.tip(fast.q[-1]), BAR, atol=1e-6)
    # The checks judge the velocity asked for: the same plan fails the at-rest check.
    from brachiation.planning import verify

    assert any("final tip speed" in f for f in verify.check(fast, self_collision=False))
    assert verify.check(fast, self_collision=False, arrival_velocity=ARRIVAL) == []


def test_the_catch_at_speed_reports_the_impulse_energy_loss(fast):
    robot = fast.robot
    bar = br.Bar(position=BAR, capture_speed=1.5)
    run = br.track(robot, fast, grasp=bar, duration=fast.T + 0.3)
    catch = run.grasp
    assert catch.caught and catch.speed > 0.8
    # The inelastic impulse removes ½ vᵀ (J M⁻¹ Jᵀ)⁻¹ v of kinetic energy: check it at the
    # state one step before the catch.
    k = int(np.searchsorted(run.t, catch.t)) - 1
    q, qd = run.q[k], run.qd[k]
    jac = np.asarray(robot.tip_jacobian(q))
    v = jac @ qd
    lam = np.linalg.inv(jac @ np.linalg.solve(robot.mass_matrix(q), jac.T))
    expected = 0.5 * v @ lam @ v
    assert catch.energy_lost == pytest.approx(expected, rel=0.1)
    assert catch.energy_lost > 0.2  # J: a swing that brakes to rest loses ~0.01 J


def test_arrival_speed_and_a_slow_approach_are_refused_together():
    with pytest.raises(br.ParameterError, match="arrival_velocity"):
        br.Planner(br.Robot.paper(), arrival_velocity=ARRIVAL, approach=(0.1, 0.2))
