"""The Rust swing optimal-control solver through its binding (``_core.SwingSolver``): status,
shapes, the plan it returns, and typed errors for bad input."""

import numpy as np
import pytest

import brachiation as br
from brachiation import _core

Q0 = [-2.35, 0.0, -1.55, 0.0]
TARGET = [0.8, 0.0]


@pytest.fixture(scope="module")
def robot():
    return _core.Robot.paper()


@pytest.fixture(scope="module")
def solved(robot):
    T = 2.0 * br.freefall_time(robot, Q0, TARGET)
    x0 = np.array(Q0 + [0.0] * 4)
    return T, x0, _core.SwingSolver().solve(robot, x0, TARGET, 40, T)


def test_solve_converges_onto_the_bar_within_the_torque_limits(robot, solved):
    T, x0, sol = solved
    assert sol.status == "converged"
    assert sol.xs.shape == (41, 8) and sol.us.shape == (40, 3)
    assert sol.xs.flags.c_contiguous and sol.T == pytest.approx(T)
    np.testing.assert_allclose(sol.xs[0], x0)
    assert np.abs(sol.us).max() <= 5.0
    tip = np.asarray(robot.tip(sol.xs[-1, :4]))
    speed = np.linalg.norm(robot.tip_velocity(sol.xs[-1, :4], sol.xs[-1, 4:]))
    assert np.linalg.norm(tip - TARGET) < 1e-4 and speed < 1e-3
    # The knots are the plant's own RK4 rollout of the torques.
    np.testing.assert_allclose(_core.simulate(robot, x0, sol.us, T / 40), sol.xs, atol=1e-9)
    assert sol.max_violation <= 1e-6 and sol.iterations > 0 and sol.cost > 0
    assert "converged" in repr(sol)


def test_warm_start_from_the_solution_converges_at_once(robot, solved):
    T, x0, sol = solved
    warm = _core.SwingSolver().solve(robot, x0, TARGET, 40, T, warm_xs=sol.xs, warm_us=sol.us)
    assert warm.status == "converged" and warm.iterations <= 3
    assert warm.cost == pytest.approx(sol.cost, rel=1e-4)


def test_an_impossible_swing_time_is_reported_not_converged(robot):
    x0 = np.array(Q0 + [0.0] * 4)
    sol = _core.SwingSolver().solve(robot, x0, TARGET, 40, 0.25)
    assert sol.status in ("infeasible", "iteration_limit")
    assert sol.max_violation > 1e-3


@pytest.mark.parametrize(
    ("kwargs", "error", "match"),
    [
        ({"x0": np.zeros(7)}, br.ShapeError, "x0"),
        ({"x0": [np.nan] + [0.0] * 7}, br.NonFiniteError, "x0"),
        ({"target": [1.5, 0.3]}, br.ParameterError, "unreachable"),
        ({"T": None, "T_bounds": (1.2, 0.8)}, br.ParameterError, "T_min"),
        ({"T": None}, br.ParameterError, "give `T`"),
        ({"torque_limits": [0.0, 0.0, 0.0]}, br.ParameterError, "every limit is 0"),
        ({"warm_xs": np.zeros((41, 8))}, br.ParameterError, "go together"),
        ({"warm_xs": np.zeros((40, 8)), "warm_us": np.zeros((40, 3))}, br.ShapeError, "warm_xs"),
        ({"obstacles": [0.3]}, br.ParameterError, "obstacles"),
        ({"R1": np.zeros((3, 3))}, br.ParameterError, "R1"),
        ({"knots": 1}, br.ParameterError, "knots"),
    ],
)
def test_bad_input_raises_a_typed_error(robot, kwargs, error, match):
    args = {"x0": np.array(Q0 + [0.0] * 4), "target": TARGET, "knots": 40, "T": 1.0}
    args.update(kwargs)
    with pytest.raises(error, match=match):
        _core.SwingSolver().solve(robot, **args)


def test_a_slow_final_approach_is_kept_at_the_knots_of_its_duration(robot):
    x0 = np.array(Q0 + [0.0] * 4)
    sol = _core.SwingSolver().solve(robot, x0, TARGET, 40, 1.0, approach=(0.1, 0.05))
    assert sol.status == "converged"
    # 0.1 s over 25 ms steps: knots 36…39, and the final one at rest.
    speeds = [np.linalg.norm(robot.tip_velocity(x[:4], x[4:])) for x in sol.xs[36:]]
    assert max(speeds) <= 0.05 + 1e-6
    with pytest.raises(br.ParameterError, match="approach"):
        _core.SwingSolver().solve(robot, x0, TARGET, 40, 1.0, approach=(-0.1, 0.05))


def test_a_general_chain_lands_where_its_own_kinematics_put_the_tip():
    """The solver's terminal rows (its own tip and tip-velocity formula) against the robot's
    kinematics, on a chain with rotated, off-axis placements, a tip off the link axis and a
    passive middle joint: a wrong formula would converge somewhere else."""
    robot = br.Robot(
        placements=[[0.0, 0.0, 0.3], [0.3, 0.05, -0.2], [0.25, -0.04, 0.4]],
        tip_offset=[0.25, 0.03],
        masses=[0.8, 0.5, 0.4],
        coms=[[0.12, 0.02], [0.1, -0.01], [0.1, 0.03]],
        inertias=[0.01, 0.006, 0.004],
        actuated=[False, False, True],
        torque_limit=[3.0],
    )
    q0 = np.array([-1.8, 0.3, 0.2])
    tip0 = np.asarray(robot.tip(q0))
    target = [-0.8 * tip0[0], tip0[1]]
    x0 = np.r_[q0, np.zeros(3)]
    sol = _core.SwingSolver().solve(robot, x0, target, 40, 1.5)
    assert sol.status == "converged"
    q, qd = sol.xs[-1, :3], sol.xs[-1, 3:]
    np.testing.assert_allclose(robot.tip(q), target, atol=2e-6)
    np.testing.assert_allclose(robot.tip_velocity(q, qd), [0.0, 0.0], atol=2e-6)
    np.testing.assert_allclose(_core.simulate(robot, x0, sol.us, 1.5 / 40), sol.xs, atol=1e-9)
