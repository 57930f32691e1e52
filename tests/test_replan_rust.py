"""The Rust swing solver as the re-planner (``Replanner(solver="rust")``): on the RK4
transcription it reaches the cost IPOPT reaches on the same NLP, its plans pass the same
independent checks, are tracked onto the bar, recover a hit in the loop, and a plan that breaks
a bound or a solve that cannot converge is refused."""

import dataclasses

import numpy as np
import pytest

import brachiation as br
from brachiation import _core
from brachiation.experiments.robustness import place_body, post_impact_state

Q0 = np.array([-2.35, 0.0, -1.55, 0.0])
TARGET = (0.8, 0.0)


@pytest.fixture(scope="module")
def robot():
    return br.Robot.paper()


@pytest.fixture(scope="module")
def planner(robot):
    return br.Planner(robot)


@pytest.fixture(scope="module")
def nominal(planner):
    return planner.solve(Q0, TARGET)


@pytest.fixture(scope="module")
def rk4_plan(robot):
    return br.Planner(robot, method="rk4").solve(Q0, TARGET, T=1.0)


def test_the_rk4_transcription_is_the_plants_integrator(robot, rk4_plan):
    assert rk4_plan.success and rk4_plan.method == "rk4"
    assert np.all(rk4_plan.tau[-1] == 0.0)
    # Each knot is one RK4 step of the plant from the one before, under the held torque.
    x = np.c_[rk4_plan.q, rk4_plan.qd]
    np.testing.assert_allclose(
        _core.simulate(robot, x[0], rk4_plan.tau[:-1], rk4_plan.dt), x, atol=1e-7
    )
    assert rk4_plan.replay_error < 1e-4


def test_the_check_refuses_an_rk4_plan_off_its_dynamics(planner, rk4_plan):
    q = rk4_plan.q.copy()
    q[40, 2] += 1e-3
    bad = dataclasses.replace(rk4_plan, q=q)
    assert any("transcription residual" in f for f in planner.check(bad))


def test_the_rust_solver_reaches_ipopts_cost_on_the_same_transcription(robot, rk4_plan):
    x0 = np.r_[Q0, np.zeros(4)]
    sol = _core.SwingSolver().solve(robot, x0, TARGET, rk4_plan.N, rk4_plan.T)
    assert sol.status == "converged"
    assert sol.cost == pytest.approx(rk4_plan.cost, rel=1e-4)
    np.testing.assert_allclose(sol.us, rk4_plan.tau[:-1], atol=1e-2)


def post_impact(robot, nominal, fraction, point):
    state = post_impact_state(robot, nominal, fraction, point)
    assert state is not None
    return state


@pytest.mark.parametrize(("fraction", "point"), [(0.35, 3), (0.45, 4), (0.75, 4)])
def test_a_rust_replan_is_verified_tracked_onto_the_bar_and_costs_what_ipopt_finds(
    robot, planner, nominal, fraction, point
):
    t, q, qd = post_impact(robot, nominal, fraction, point)
    rust = br.Replanner(planner, TARGET, solver="rust")
    rust.reset(nominal)
    r = rust.solve(t, q, qd)
    assert r.success, r.status
    assert r.plan.method == "rk4" and not r.plan.failures
    assert r.plan.replay_error < 1e-3
    # The same free-time problem solved by IPOPT on the RK4 transcription, no approach window.
    ipopt = br.Replanner(planner, TARGET, method="rk4", approach=None, time_limit=30.0)
    ipopt.reset(nominal)
    ri = ipopt.solve(t, q, qd)
    assert ri.success
    assert r.plan.cost == pytest.approx(ri.plan.cost, rel=0.01)
    run = br.track(robot, r.plan)
    assert np.linalg.norm(run.tip_error[-1]) < 1e-3
    assert np.linalg.norm(robot.tip_velocity(run.q[-1], run.qd[-1])) < 0.05


def test_a_tip_hit_is_recovered_with_the_rust_replanner(robot, planner, nominal):
    center = place_body(robot, nominal.resample(0.001), 0.65 * nominal.T, 0.05, robot.n)

    def body():
        return br.FreeBody(center=center, radius=0.05, mass=0.4)

    bar = br.Bar(position=TARGET)
    alone = br.track(robot, nominal, bodies=[body()], grasp=bar)
    assert not alone.grasp.caught
    rp = br.Replanner(planner, TARGET, solver="rust")
    run = br.track(robot, nominal, bodies=[body()], replan=rp, grasp=bar)
    applied = [r for r in run.replans if r.t_applied is not None and r.success]
    assert applied and all(r.plan.method == "rk4" for r in applied)
    # The plan is ready within a control step or two of the trigger (a few ms of solve).
    assert applied[0].t_applied - applied[0].t_trigger <= 0.05
    assert run.grasp.caught


def test_a_rust_replan_that_cannot_converge_is_refused_and_says_why(robot, planner, nominal):
    t, q, qd = post_impact(robot, nominal, 0.45, 4)
    rp = br.Replanner(planner, TARGET, solver="rust", torque_headroom=0.02)
    rp.reset(nominal)
    r = rp.solve(t, q, qd)
    assert not r.success
    assert "rust solver" in r.status and "did not converge" in r.status


def test_the_check_refuses_a_rust_plan_that_breaks_a_torque_bound(robot, planner, nominal):
    t, q, qd = post_impact(robot, nominal, 0.45, 3)
    rp = br.Replanner(planner, TARGET, solver="rust")
    rp.reset(nominal)
    r = rp.solve(t, q, qd)
    assert r.success
    tau = r.plan.tau.copy()
    tau[3, 0] = 1.01 * robot.torque_limit[0]
    bad = dataclasses.replace(r.plan, tau=tau)
    assert any("bounds violated" in f for f in rp.planner.check(bad, q0=q, qd0=qd))


def test_an_unknown_solver_is_named(planner):
    with pytest.raises(br.ParameterError, match="solver"):
        br.Replanner(planner, TARGET, solver="acados")
