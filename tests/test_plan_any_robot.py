"""``br.plan`` with default arguments on robots other than the paper's: the 2-link
brachiators that cannot reach the next bar in 2·T_freefall, a start already moving, and the
error that says what limits a swing that cannot be planned."""

import numpy as np
import pytest

import brachiation as br
from brachiation.planning import freefall_time
from brachiation.planning.planner import DEFAULT_TIME_RANGE

L = 0.314
SPACING = 0.34


def two_link(torque_limit=3.0):
    """0.314 m links, 1.04 / 0.63 kg, one elbow motor: a common research brachiator."""
    return br.Robot(
        lengths=[L, L],
        masses=[1.04, 0.63],
        coms=[0.157, 0.157],
        inertias=[1.04 * L**2 / 12, 0.63 * L**2 / 12],
        torque_limit=torque_limit,
    )


def on_two_bars():
    """Both hooks on bars 0.34 m apart (the tip on the bar behind)."""
    y = np.sqrt(L**2 - (SPACING / 2) ** 2)
    q1 = np.arctan2(-y, -SPACING / 2)
    q2 = np.arctan2(y, -SPACING / 2) - q1
    return np.array([q1, (q2 + np.pi) % (2 * np.pi) - np.pi])


def test_the_two_link_robot_plans_with_default_arguments():
    robot, q0 = two_link(), on_two_bars()
    np.testing.assert_allclose(robot.tip(q0), [-SPACING, 0.0], atol=1e-12)
    t_default = 2 * freefall_time(robot, q0, (SPACING, 0.0))
    # The paper's rule alone finds no swing (an explicit T gets no free-time retry).
    with pytest.raises(br.PlanningError, match=r"no verified plan .*Infeasible_Problem_Detected"):
        br.plan(robot, q0, (SPACING, 0.0), T=t_default)
    plan = br.plan(robot, q0, (SPACING, 0.0))
    assert plan.success
    lo, hi = DEFAULT_TIME_RANGE
    assert lo * t_default <= plan.T <= hi * t_default
    assert np.linalg.norm(robot.tip(plan.q[-1]) - [SPACING, 0.0]) < 1e-6
    assert np.abs(plan.tau).max() <= 3.0 + 1e-9


def test_a_warm_replan_from_a_free_time_plan_starts_at_its_time(monkeypatch):
    """``T=None`` warm-started from a plan the default time could not give re-solves free from
    that plan's own T and knots, not the failing default time and every guess first."""
    robot, q0 = two_link(), on_two_bars()
    planner = br.Planner(robot, method="trapezoidal")
    first = planner.solve(q0, (SPACING, 0.0))
    t_default = 2 * freefall_time(robot, q0, (SPACING, 0.0))
    assert abs(first.T - t_default) > 1e-3  # the default time failed: a free-time plan
    calls = []
    solve = planner._solve

    def recording(q0, target, T, **kw):
        calls.append((T, kw.get("T_guess"), kw.get("knots")))
        return solve(q0, target, T, **kw)

    monkeypatch.setattr(planner, "_solve", recording)
    again = planner.solve(q0, (SPACING, 0.0), warm_start=first)
    assert calls == [("free", first.T, len(first.t) - 1)]
    assert again.success
    np.testing.assert_allclose(again.T, first.T, rtol=1e-6)
    np.testing.assert_allclose(again.cost, first.cost, rtol=1e-6)


def test_a_swing_the_motors_cannot_make_names_the_torque_limit():
    robot, q0 = two_link(torque_limit=0.2), on_two_bars()
    with pytest.raises(br.PlanningError, match="Limiting: torque") as e:
        br.plan(robot, q0, (SPACING, 0.0))
    assert "free swing time in" in str(e.value)


def test_the_default_swing_time_counts_the_start_speed():
    robot = br.Robot.paper()
    q0 = [-2.35, 0.0, -1.55, 0.0]
    rest = freefall_time(robot, q0, (0.8, 0.0))
    toward = freefall_time(robot, q0, (0.8, 0.0), qd0=[1.0, 0.0, 0.0, 0.0])
    away = freefall_time(robot, q0, (0.8, 0.0), qd0=[-1.0, 0.0, 0.0, 0.0])
    assert toward < rest < away
    plan = br.plan(robot, q0, (0.8, 0.0), qd0=[1.0, 0.0, 0.0, 0.0])
    assert plan.T == pytest.approx(2 * toward, rel=0.02)


def test_a_robot_hanging_at_rest_plans_to_the_bar_and_a_back_swing_chains_onto_it():
    robot = two_link()
    hang = np.array([-np.pi / 2, 0.0])
    with pytest.raises(br.BrachiationError, match="x_mid"):
        freefall_time(robot, hang, (SPACING, 0.0))  # it never swings by itself
    direct = br.plan(robot, hang, (SPACING, 0.0))
    assert direct.success
    back = br.plan(robot, hang, (-0.35, -0.35))
    assert np.abs(back.qd[-1]).max() < 1e-6  # a 2-link chain with its tip at rest is at rest
    onto = br.plan(robot, back.q[-1], (SPACING, 0.0), qd0=back.qd[-1])
    assert onto.success and np.linalg.norm(robot.tip(onto.q[-1]) - [SPACING, 0.0]) < 1e-6


def test_the_pendulum_half_period_is_the_physical_pendulums():
    from brachiation.planning.freefall import pendulum_half_period

    # A point mass on a massless rod (the second link negligible): π·sqrt(L/g).
    point = br.Robot(
        lengths=[1.0, 1e-3], masses=[1.0, 1e-6], coms=[1.0, 0.0], inertias=[1e-9, 1e-12]
    )
    assert pendulum_half_period(point, [-np.pi / 2, 0.0]) == pytest.approx(
        np.pi * np.sqrt(1.0 / 9.81), rel=1e-6
    )
    # A uniform rod about its end: J = m L²/3, m g d = m g L/2, whatever the pose it starts in
    # (the locked chain's stiffness is read at a quarter turn as well).
    rod = br.Robot(
        lengths=[0.5, 0.5],
        masses=[1.0, 1.0],
        coms=[0.25, 0.25],
        inertias=[1 / 48, 1 / 48],
        q_min=[-10, -3],
        q_max=[10, 3],
    )
    expected = np.pi * np.sqrt((2.0 * 1.0**2 / 3) / (9.81 * 2.0 * 0.5))
    for q1 in (-np.pi / 2, -1.0, 0.3):
        assert pendulum_half_period(rod, [q1, 0.0]) == pytest.approx(expected, rel=1e-12)
