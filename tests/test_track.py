"""Closed-loop tracking (`br.track`): the paper's tracking scenario, physical consistency of the
runs, the stepping interface, disturbances and argument checking."""

import re
import types

import numpy as np
import pytest

import brachiation as br

Q0 = np.array([-2.35, 0.0, -1.55, 0.0])
TARGET = (0.8, 0.0)


@pytest.fixture(scope="module")
def robot() -> br.Robot:
    return br.Robot.paper()


@pytest.fixture(scope="module")
def swing(robot):
    """The tracking scenario's plan: 10 ms knots, T = 2·T_freefall (CONVENTIONS.md)."""
    return br.plan(robot, Q0, TARGET)


@pytest.fixture(scope="module")
def mpc_run(robot, swing):
    return br.track(robot, swing, controller=br.MPC(robot), dt=0.001)


def test_tracking_scenario_meets_the_acceptance(robot, swing, mpc_run):
    run = mpc_run
    assert run.status == "ok" and run.fallbacks == 0
    # The run covers the swing: round(T / dt) steps of 1 ms.
    assert run.tau.shape == (round(swing.T / 0.001), 3)
    # Measured: 0.073 mm from the reference tip at the end (-0.0734, -0.0021 mm), and from the
    # target; 0.5 mm leaves a margin of 7 and still refuses a tracking that is off by a
    # fraction of the 2 cm capture radius.
    ex, ey = run.tip_error[-1]
    assert np.hypot(ex, ey) <= 5e-4, run.tip_error[-1]
    assert np.linalg.norm(run.tip[-1] - np.asarray(TARGET)) <= 5e-4, run.tip[-1]
    assert np.all(np.abs(run.tau).max(axis=0) <= robot.torque_limit)
    # Energy next to the plan's (both are actuator work over the same swing).
    scale = swing.energy_abs
    assert abs(run.energy - swing.energy) <= 0.25 * scale, (run.energy, swing.energy)
    assert abs(run.energy_abs - swing.energy_abs) <= 0.25 * scale
    # Open loop, for contrast, misses by centimetres (the plan is a 10 ms transcription).
    ol = br.track(robot, swing, controller=br.OpenLoop())
    assert np.linalg.norm(ol.tip_error[-1]) > 5 * np.linalg.norm(run.tip_error[-1])


def test_run_arrays_and_reference(robot, swing, mpc_run):
    run = mpc_run
    k = run.tau.shape[0]
    n = robot.n
    assert run.t.shape == (k + 1,) and run.q.shape == (k + 1, n) and run.qd.shape == (k + 1, n)
    assert run.tip.shape == (k + 1, 2) and run.tip_error.shape == (k + 1, 2)
    assert run.solve_times.shape == (k,) and np.all(run.solve_times > 0)
    assert run.contacts == [] and run.bodies == []
    np.testing.assert_allclose(run.t, np.arange(k + 1) * 1e-3, atol=1e-12)
    # The tip is the plant's forward kinematics; the error is against the plan's tip.
    np.testing.assert_allclose(run.tip, [robot.tip(q) for q in run.q], atol=1e-14)
    np.testing.assert_allclose(run.tip_error, run.tip - run.tip_ref)
    np.testing.assert_allclose(run.q[0], swing.q[0])
    np.testing.assert_allclose(run.tip_error[0], 0.0, atol=1e-12)
    # The reference at the control times is the plan's own interpolant.
    q_ref, qd_ref, _ = swing.at(run.t[run.t <= swing.T])
    m = q_ref.shape[0]
    np.testing.assert_allclose(run.q_ref[:m], q_ref, atol=1e-12)
    np.testing.assert_allclose(run.qd_ref[:m], qd_ref, atol=1e-12)
    # Energy is Σ τ_k·Δq_k over the actuated joints (CONVENTIONS.md).
    work = run.tau * np.diff(run.q[:, 1:], axis=0)
    assert run.energy == pytest.approx(work.sum(), rel=1e-12, abs=1e-12)
    assert run.energy_abs == pytest.approx(np.abs(work).sum(), rel=1e-12)


def test_replaying_the_torques_reproduces_the_run(robot, mpc_run):
    run = mpc_run
    xs = br.simulate(robot, np.concatenate([run.q[0], run.qd[0]]), run.tau, 0.001)
    np.testing.assert_array_equal(xs[:, :4], run.q)
    np.testing.assert_array_equal(xs[:, 4:], run.qd)
    # Work–energy theorem on the plant: actuator work = change of mechanical energy.
    e0 = sum(robot.energy(run.q[0], run.qd[0]))
    e1 = sum(robot.energy(run.q[-1], run.qd[-1]))
    assert run.energy == pytest.approx(e1 - e0, abs=1e-6)


def test_stepping_interface_reproduces_the_runner(robot, swing, mpc_run):
    ctrl = br.MPC(robot)
    ctrl.reset(swing, dt=0.001)
    for k in range(0, 400):
        tau = ctrl.step(mpc_run.t[k], mpc_run.q[k], mpc_run.qd[k])
        np.testing.assert_array_equal(tau, mpc_run.tau[k])


def test_perfect_model_reproduces_an_exact_plan(robot, exact_plan):
    for ctrl in (br.MPC(robot), br.TVLQR(robot, exact_plan), br.PDFeedforward(robot)):
        run = br.track(robot, exact_plan, controller=ctrl)
        assert np.abs(run.q - exact_plan.q).max() < 1e-8, ctrl
        assert np.abs(run.tip_error).max() < 1e-8, ctrl


def test_baselines_on_the_swing(robot, swing):
    for ctrl in (br.OpenLoop(), br.PDFeedforward(robot), br.TVLQR(robot, swing)):
        run = br.track(robot, swing, controller=ctrl)
        err = np.linalg.norm(run.final_tip_error)
        assert run.fallbacks == 0 and np.all(np.abs(run.tau) <= robot.torque_limit)
        # "ok" exactly when the tip is within 2 cm of the bar at T (open loop: 45 mm off).
        assert (run.status == "ok") == (err <= 0.02), (ctrl, err, run.status)
        if err > 0.02:
            assert run.status.startswith(f"missed the bar: the tip is {1e3 * err:.1f} mm")
    tv = br.track(robot, swing, controller=br.TVLQR(robot, swing))
    assert np.abs(tv.tip_error[-1]).max() < 5e-3


def test_disturbances_are_seeded_and_recovered(robot, swing):
    push = br.Push(t=0.5 * swing.T, link=2, force=(0.0, 30.0), duration=0.01)
    assert push.impulse == pytest.approx((0.0, 0.3))
    kw = dict(noise=(1e-3, 1e-2), delay=1, pushes=[push], seed=3)
    a = br.track(robot, swing, controller=br.MPC(robot), **kw)
    b = br.track(robot, swing, controller=br.MPC(robot), **kw)
    c = br.track(robot, swing, controller=br.MPC(robot), **{**kw, "seed": 4})
    np.testing.assert_array_equal(a.q, b.q)
    assert not np.array_equal(a.q, c.q)
    assert np.abs(a.tip_error[-1]).max() < 0.02
    ol = br.track(robot, swing, controller=br.OpenLoop(), pushes=[push])
    free = br.track(robot, swing, controller=br.OpenLoop())
    k = round(push.t / 1e-3)
    np.testing.assert_array_equal(ol.q[: k + 1], free.q[: k + 1])
    assert np.abs(ol.q[k + 20 :] - free.q[k + 20 :]).max() > 0.01


def test_model_mismatch(robot, swing):
    plant = br.Robot(robot.lengths, robot.masses * 1.1, robot.coms * 0.92, robot.inertias * 1.1)
    run = br.track(robot, swing, controller=br.MPC(robot), plant=plant)
    assert np.abs(run.tip_error[-1]).max() < 0.02
    # The plant is what is simulated: its replay reproduces the run, the model's does not.
    x0 = np.concatenate([run.q[0], run.qd[0]])
    np.testing.assert_array_equal(br.simulate(plant, x0, run.tau, 1e-3)[:, :4], run.q)
    assert np.abs(br.simulate(robot, x0, run.tau, 1e-3)[:, :4] - run.q).max() > 1e-3


def test_after_the_swing_the_reference_holds_the_grasp(robot, swing):
    run = br.track(robot, swing, controller=br.MPC(robot), duration=swing.T + 0.05)
    after = run.t > swing.T + 1e-9
    assert after.sum() >= 40
    np.testing.assert_allclose(run.q_ref[after], np.broadcast_to(swing.q[-1], (after.sum(), 4)))
    np.testing.assert_allclose(run.qd_ref[after], 0.0)
    np.testing.assert_allclose(
        run.tip_ref[after], np.broadcast_to(TARGET, (after.sum(), 2)), atol=1e-9
    )
    # The held torque balances gravity together with a grasp force at the tip: G − Bτ ∈ range(Jᵀ).
    tau_hold = run.tau_ref[after[:-1]][0]
    resid = robot.gravity(swing.q[-1]) - np.concatenate([[0.0], tau_hold])
    jt = robot.tip_jacobian(swing.q[-1]).T
    lam, *_ = np.linalg.lstsq(jt, resid, rcond=None)
    np.testing.assert_allclose(jt @ lam, resid, atol=1e-10)


def test_failures_never_raise(robot, swing):
    run = br.track(robot, swing, controller=br.MPC(robot, max_iter=1), duration=0.05)
    assert run.fallbacks == 50 and "fell back" in run.status
    np.testing.assert_array_equal(run.tau, np.clip(run.tau_ref, -5, 5))
    ctrl = br.MPC(robot)
    ctrl.reset(swing)
    tau = ctrl.step(0.1, [np.nan, 0, 0, 0], np.zeros(4))
    np.testing.assert_allclose(tau, swing.at([0.1])[2][0])


def test_bad_arguments_raise_value_errors(robot, swing, exact_plan):
    other = br.Robot.paper_with_ratio(0.4)
    other_plan = types.SimpleNamespace(
        t=swing.t, q=swing.q, qd=swing.qd, tau=swing.tau, robot=other
    )
    three = br.Robot([0.3] * 3, [0.5] * 3, [0.15] * 3, [0.01] * 3)
    cases = [
        dict(plan=other_plan),
        dict(controller=br.MPC(other)),
        dict(plant=three),
        dict(dt=-0.001),
        dict(dt=float("nan")),
        dict(duration=0.0),
        dict(duration=1e9),
        dict(delay=10**9),
        dict(noise=-1.0),
        dict(noise=(1e-3, 1e-2, 1.0)),
        dict(delay=-1),
        dict(delay=1.5),
        dict(seed=-1),
        dict(pushes=[object()]),
        dict(pushes=[br.Push(t=0.1, link=4, force=(1.0, 0.0))]),
        dict(pushes=[br.Push(t=0.1, link=1, force=(1.0, 0.0), s=1.0)]),
        dict(controller="mpc"),
        dict(plan=types.SimpleNamespace(t=swing.t, q=swing.q[:, :3], qd=swing.qd, tau=swing.tau)),
        dict(plan=types.SimpleNamespace(t=swing.t[::-1], q=swing.q, qd=swing.qd, tau=swing.tau)),
        dict(plan=object()),
    ]
    for kw in cases:
        args = dict(plan=swing, controller=br.OpenLoop())
        args.update(kw)
        plan = args.pop("plan")
        key = next(iter(kw))
        with pytest.raises(ValueError, match=re.escape({"pushes": "push"}.get(key, key))):
            br.track(robot, plan, **args)
    for bad in (
        dict(t=-1.0, link=0, force=(1, 0)),
        dict(t=0.1, link=-1, force=(1, 0)),
        dict(t=0.1, link=0, force=(1, 0), duration=0.0),
        dict(t=0.1, link=0, force=(np.nan, 0)),
        dict(t=0.1, link=0, force=(1, 0, 0)),
    ):
        with pytest.raises(ValueError, match=r"`Push\.(t|link|duration|force)` must be"):
            br.Push(**bad)
    with pytest.raises(br.NotResetError, match="before `reset"):
        br.MPC(robot).step(0.0, np.zeros(4), np.zeros(4))  # no reset yet: a RuntimeError
    with pytest.raises(ValueError, match=r"`q` has the wrong shape"):
        ctrl = br.MPC(robot)
        ctrl.reset(exact_plan)
        ctrl.step(0.0, np.zeros(3), np.zeros(4))


def test_a_push_that_throws_the_tip_off_the_bar_is_not_ok(robot, swing):
    push = br.Push(t=0.5 * swing.T, link=2, force=(500.0, 0.0), duration=0.01)
    run = br.track(robot, swing, pushes=[push])  # the case: 688 mm from the bar
    err = np.linalg.norm(run.final_tip_error)
    assert err > 0.5 and run.fallbacks == 0
    assert run.status.startswith("missed the bar: the tip is ")


def test_every_step_falling_back_is_not_ok(robot, swing):
    run = br.track(robot, swing, controller=br.MPC(robot, max_iter=1))
    assert run.fallbacks == run.tau.shape[0] and run.status != "ok"
    assert f"{run.fallbacks} of {run.fallbacks} steps fell back" in run.status


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pushes": 5}, "`pushes` must be a sequence of brachiation.Push"),
        ({"pushes": [br.Pulse(0.1, 1, 1.0, 0.01)]}, "`pushes` must hold brachiation.Push"),
        ({"pulses": [1]}, r"`pulses` must hold brachiation.Pulse objects, got 1"),
        ({"pulses": [br.Pulse(0.1, 4, 1.0, 0.01)]}, "pulse.joint 4 does not exist"),
    ],
)
def test_pushes_and_pulses_of_the_wrong_kind_are_refused_by_name(robot, swing, kwargs, match):
    with pytest.raises(br.ParameterError, match=match):
        br.track(robot, swing, **kwargs)
