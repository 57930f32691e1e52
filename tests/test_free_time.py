"""Free final time: the swing time as a decision variable of the collocation NLP.

A fixed-T plan with the same knot count N is a feasible point of the free-time NLP, so the
free-time optimum must cost no more than any of them; at an interior optimum the fixed-T cost
must be stationary (its neighbours cost more), on a bound the fixed-T plan at that bound must
be the same optimum.
"""

import dataclasses

import numpy as np
import pytest

import brachiation as br
from brachiation.planning import Planner, freefall_time

Q0 = [-2.35, 0.0, -1.55, 0.0]
TARGET = (0.8, 0.0)
BOUNDS = (0.7, 1.6)
REL = 1e-6  # relative solver tolerance on costs


@pytest.fixture(scope="module")
def robot():
    return br.Robot.paper()


@pytest.fixture(scope="module")
def free_sum(robot):
    planner = Planner(robot)
    return planner, planner.solve(Q0, TARGET, T="free", T_bounds=BOUNDS)


def fixed_cost(robot, T, N, cost="sum"):
    """Cost of the fixed-T plan on exactly N steps (a feasible point of the free NLP)."""
    p = Planner(robot, dt=T / N).solve(Q0, TARGET, T=T, cost=cost)
    assert p.success and p.N == N
    return p.cost


def test_free_time_plan_verifies(robot, free_sum):
    planner, p = free_sum
    t_guess = 2.0 * freefall_time(robot, Q0, TARGET)
    assert p.success and p.failures == ()
    assert p.N == round(t_guess / planner.dt)
    assert BOUNDS[0] <= p.T <= BOUNDS[1]
    np.testing.assert_allclose(p.t, np.linspace(0.0, p.T, p.N + 1), rtol=0, atol=1e-15)
    assert planner.check(p, q0=np.array(Q0), qd0=np.zeros(4)) == []
    assert p.cost == pytest.approx(p.objective(), rel=1e-9)
    # The check depends on the time grid: the same knots stretched to another T fail it.
    stretched = dataclasses.replace(p, t=p.t * 1.05, _solver_state=None)
    assert any("transcription" in f for f in planner.check(stretched))


def test_free_time_beats_fixed_times(robot, free_sum):
    _, p = free_sum
    t_star = 2.0 * freefall_time(robot, Q0, TARGET)
    for T in (0.8, 1.0, t_star, 1.3, 1.5):
        assert p.cost <= fixed_cost(robot, T, p.N) * (1 + REL), T
    # Interior optimum: the fixed-T problem at T_opt is the same optimum, its neighbours cost more.
    assert BOUNDS[0] + 0.05 < p.T < BOUNDS[1] - 0.05
    assert fixed_cost(robot, p.T, p.N) == pytest.approx(p.cost, rel=1e-5)
    assert fixed_cost(robot, p.T - 0.05, p.N) > p.cost * (1 + 1e-4)
    assert fixed_cost(robot, p.T + 0.05, p.N) > p.cost * (1 + 1e-4)


def test_optimum_on_a_bound(robot):
    # The fixed-T cost falls towards T ≈ 1.14 s: within (0.7, 0.9) s the best time is 0.9 s.
    bounds = (0.7, 0.9)
    p = Planner(robot).solve(Q0, TARGET, T="free", T_bounds=bounds)
    assert p.success
    assert p.T == pytest.approx(bounds[1], abs=1e-6)
    assert p.cost == pytest.approx(fixed_cost(robot, bounds[1], p.N), rel=1e-5)
    assert p.cost < fixed_cost(robot, 0.8, p.N)


def test_integral_cost(robot):
    p = br.plan(robot, Q0, TARGET, T="free", T_bounds=BOUNDS, cost="integral")
    assert p.success and BOUNDS[0] < p.T < BOUNDS[1]
    assert p.cost == pytest.approx(p.objective() * p.dt, rel=1e-9)
    for T in (0.9, 1.0, 1.2, 1.4):
        assert p.cost <= fixed_cost(robot, T, p.N, cost="integral") * (1 + REL), T
    # For a fixed T the integral is the sum times the constant step: the same plan.
    s = Planner(robot, dt=1.0 / 100).solve(Q0, TARGET, T=1.0)
    i = Planner(robot, dt=1.0 / 100).solve(Q0, TARGET, T=1.0, cost="integral")
    assert i.cost == pytest.approx(s.cost * s.dt, rel=1e-6)
    np.testing.assert_allclose(i.tau, s.tau, atol=1e-5)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"T": "free", "T_bounds": (1.6, 0.7)}, "T_bounds"),
        ({"T": "free", "T_bounds": (1.0, 1.0)}, "T_bounds"),
        ({"T": "free", "T_bounds": (0.0, 1.0)}, "T_bounds"),
        ({"T": "free", "T_bounds": (-1.0, 1.0)}, "T_bounds"),
        ({"T": "free", "T_bounds": (np.nan, 1.0)}, "T_bounds"),
        ({"T": "free", "T_bounds": (0.7, np.inf)}, "T_bounds"),
        ({"T": "free", "T_bounds": (1.0,)}, "T_bounds"),
        ({"T": "free", "T_bounds": "ab"}, "T_bounds"),
        ({"T": "free"}, "T_bounds"),
        ({"T": 1.0, "T_bounds": (0.7, 1.6)}, "T_bounds"),
        ({"T": "fast"}, "`T`"),
        ({"T": "free", "T_bounds": BOUNDS, "cost": "energy"}, "`cost`"),
    ],
)
def test_bad_arguments(robot, kwargs, name):
    planner = Planner(robot)
    with pytest.raises(ValueError, match=name):
        planner.solve(Q0, TARGET, **kwargs)
    assert not planner._nlps  # refused before any NLP was built


def test_free_time_needs_ipopt(robot):
    with pytest.raises(ValueError, match="IPOPT"):
        Planner(robot, method="paper", solver="fatrop").solve(Q0, TARGET, T="free", T_bounds=BOUNDS)
