"""br.identify on synthetic logs: the paper robot tracked along the project's own swings, and a
2-link general chain driven open loop, both with 4096-count encoders and torque noise. The
identified parameters match the truth within the stated tolerances and the identified robot
predicts held-out swings better than a 20 %-wrong prior. Also the regressor binding."""

import time

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import brachiation as br

COUNTS = 4096  # encoder counts per revolution
STEP = 2 * np.pi / COUNTS
TAU_NOISE = 0.02  # N·m, white, on every logged torque


def measured(t, q, tau, rng):
    """What a robot's logger records: quantised angles, noisy torques, no speeds."""
    return br.Log(t=t, q=np.round(q / STEP) * STEP, tau=tau + rng.normal(0.0, TAU_NOISE, tau.shape))


def wrong_prior(robot, factor=1.2):
    """``robot`` with every inertial parameter ×factor and no armature, damping or friction."""
    pi = robot.parameters().copy()
    n = robot.n
    pi[: 4 * n] *= factor
    pi[4 * n :] = 0.0
    return robot.with_parameters(pi)


# ---------------------------------------------------------------- the paper robot, tracked
@pytest.fixture(scope="module")
def paper_truth():
    r = br.Robot.paper()
    pi = r.parameters().copy()
    n = r.n
    pi[4 * n + 1 : 5 * n] = 0.002  # armature of the motors, kg·m²
    pi[5 * n : 6 * n] = [0.01, 0.03, 0.03, 0.02]  # damping, N·m·s/rad
    pi[6 * n : 7 * n] = [0.005, 0.05, 0.05, 0.04]  # Coulomb, N·m
    return r.with_parameters(pi)


@pytest.fixture(scope="module")
def paper_logs(paper_truth):
    """Three swings planned and tracked (MPC) on the true robot; the last is held out."""
    rng = np.random.default_rng(3)
    logs = []
    for q0, target in [
        ([-2.35, 0.0, -1.55, 0.0], (0.8, 0.0)),
        ([-2.2, 0.3, -1.3, 0.2], (0.7, 0.05)),
        ([-2.35, 0.0, -1.55, 0.0], (0.6, -0.05)),
    ]:
        # The paper's transcription: these are the logs the tolerances below were measured on.
        # The default (trapezoidal) plans of the same swings excite the chain less well: worst
        # inertial error 6.3 % (mcx_4) and armature_2 fitted at its bound 0 (the guide says so).
        plan = br.plan(paper_truth, np.array(q0), target=target, method="paper")
        run = br.track(paper_truth, plan, controller=br.MPC(paper_truth))
        exact = br.Log.from_run(run)
        logs.append(measured(exact.t, exact.q, exact.tau, rng))
    return logs


@pytest.fixture(scope="module")
def paper_fit(paper_truth, paper_logs):
    return br.identify(wrong_prior(paper_truth), paper_logs[:2])


# Tolerances (identifiable parameters and base combinations); measured errors in the report.
REL_INERTIAL = 0.05  # relative, inertial base combinations with |value| ≥ 0.01
ABS_SMALL = 0.005  # kg·m or kg·m², inertial combinations whose true value is near 0 (mcy)
ABS_ARMATURE = 0.0015  # kg·m²
ABS_DAMPING = 0.012  # N·m·s/rad
ABS_COULOMB = 0.02  # N·m


def check_recovery(fit, truth):
    got = fit.base_parameters()
    want = fit.base_parameters(truth.parameters())
    assert got, "some parameter was fitted"
    for name, v in got.items():
        w = want[name]
        kind = name.rsplit("_", 1)[0]
        if kind == "armature":
            assert abs(v - w) < ABS_ARMATURE, (name, v, w)
        elif kind == "damping":
            assert abs(v - w) < ABS_DAMPING, (name, v, w)
        elif kind == "friction":
            assert abs(v - w) < ABS_COULOMB, (name, v, w)
        elif abs(w) >= 0.01:
            assert abs(v - w) < REL_INERTIAL * abs(w), (name, v, w)
        else:
            assert abs(v - w) < ABS_SMALL, (name, v, w)


def test_paper_robot_parameters_are_recovered(paper_fit, paper_truth):
    check_recovery(paper_fit, paper_truth)
    # The prior was far off: the same check fails for it.
    prior_values = paper_fit.base_parameters(paper_fit.prior.parameters())
    truth = paper_fit.base_parameters(paper_truth.parameters())
    assert abs(prior_values["I_4"] / truth["I_4"] - 1) > 0.15
    # The residual is the noise's size, not the prior's misfit.
    assert (paper_fit.residual_rms < 0.2).all(), paper_fit.residual_rms


def test_identified_robot_predicts_the_held_out_swing_better_than_the_prior(paper_fit, paper_logs):
    v = paper_fit.validate(paper_logs[2])
    assert v.horizons == (0.05, 0.1, 0.2, 0.5)
    assert v.identified.shape == v.prior.shape == (4, 4)
    assert (v.identified < v.prior).all(), str(v)
    # At 0.5 s the identified robot's error is a fraction of the prior's, and a few mrad.
    assert (v.identified[-1] < 0.3 * v.prior[-1]).all(), str(v)
    assert v.identified[-1].max() < 0.03, str(v)
    assert all(w >= 10 for w in v.windows)


def test_unidentifiable_parameters_are_reported_and_kept(paper_fit):
    row = paper_fit.row
    # A planar chain's masses regroup into the first moments and inertias of the links before.
    for i in (1, 2, 3, 4):
        assert not row(f"m_{i}").identifiable and not row(f"m_{i}").fitted
    # Link 1's mass appears nowhere in the dynamics: it keeps the prior exactly.
    assert row("m_1").value == row("m_1").prior
    # Joint 1's armature is indistinguishable from link 1's inertia about the joint.
    assert row("armature_1").value == row("armature_1").prior and not row("armature_1").fitted
    assert "armature_1" in row("I_1").base and "m_2" in row("I_1").base
    assert "0.355·m_4" in row("mcx_3").base  # the bone length of link 3
    for name in ("mcx_4", "I_4", "mcy_2", "armature_3", "damping_2", "friction_3"):
        assert row(name).identifiable and row(name).fitted and row(name).std_error > 0
    assert len(paper_fit.base) == 6
    text = str(paper_fit)
    assert "std err" in text and "friction_4" in text and "in combination" in text
    # The physical-consistency step: every inertia about the COM stays positive.
    assert (np.asarray(paper_fit.robot.inertias) > 0).all()
    assert (np.asarray(paper_fit.robot.masses) > 0).all()


def test_params_chooses_what_is_fitted(paper_truth, paper_logs):
    prior = paper_truth  # the true inertial parameters, no friction known
    pi = prior.parameters().copy()
    pi[4 * 4 + 4 :] = 0.0  # damping and Coulomb unknown (zero); armature true
    prior = prior.with_parameters(pi)
    fit = br.identify(prior, paper_logs[:2], params="friction")
    for r in fit.parameters:
        kind = r.name.rsplit("_", 1)[0]
        if kind in ("damping", "friction"):
            assert r.fitted
        else:
            assert not r.fitted and r.value == r.prior, r
    assert abs(fit.row("damping_3").value - 0.03) < ABS_DAMPING
    one = br.identify(prior, paper_logs[:2], params=["damping_2", "friction_2"])
    assert [r.name for r in one.parameters if r.fitted] == ["damping_2", "friction_2"]
    with pytest.raises(br.ParameterError, match="unknown group or parameter 'mass'"):
        br.identify(prior, paper_logs[:2], params="mass")


# ---------------------------------------------------------------- a general 2-link chain
def general_truth():
    return br.Robot(
        placements=[[0.0, 0.0, 0.3], [0.3, 0.05, -0.2]],
        tip_offset=[0.25, 0.03],
        masses=[0.8, 0.5],
        coms=[[0.12, 0.02], [0.1, -0.01]],
        inertias=[0.01, 0.006],
        armature=[0.0, 0.003],
        damping=[0.02, 0.05],
        friction=[0.01, 0.08],
        actuated=[False, True],
        torque_limit=[3.0],
    )


def open_loop_log(robot, seed, seconds=10.0, dt=0.001):
    """The chain driven by a multi-sine torque (open loop, RK4), then measured."""
    rng = np.random.default_rng(seed)
    t = dt * np.arange(int(seconds / dt))
    f = rng.uniform(0.3, 2.0, 4)
    tau = sum(0.15 * np.sin(2 * np.pi * fi * t + rng.uniform(0, 6)) for fi in f)[:, None]
    x0 = np.array([-1.8, 0.3, 0.0, 0.0])
    x = br.simulate(robot, x0, tau, dt)[:-1]
    return measured(t, x[:, :2], tau, rng)


def test_general_chain_with_friction_is_recovered_and_predicts_better():
    truth = general_truth()
    logs = [open_loop_log(truth, s) for s in (1, 2, 3)]
    prior = wrong_prior(truth, 0.8)
    t0 = time.perf_counter()
    fit = br.identify(prior, logs[:2])
    elapsed = time.perf_counter() - t0
    check_recovery(fit, truth)
    # Joint 2's damping and Coulomb friction are identifiable on their own.
    for name, want, tol in (
        ("damping_2", 0.05, ABS_DAMPING),
        ("friction_2", 0.08, ABS_COULOMB),
        ("armature_2", 0.003, ABS_ARMATURE),
    ):
        assert fit.row(name).identifiable
        assert abs(fit.row(name).value - want) < tol, fit.row(name)
    v = fit.validate(logs[2], horizons=(0.1, 0.5))
    assert (v.identified < v.prior).all(), str(v)
    assert (v.identified[-1] < 0.3 * v.prior[-1]).all(), str(v)
    assert elapsed < 10.0  # two 10 000-sample logs (about 0.3 s on a quiet machine)


def test_a_joint_that_never_moves_keeps_its_prior():
    """Both joints actuated, joint 2 locked: its armature, damping and friction are not
    excited at all and stay at the prior, flagged not identifiable; the fit is exact."""
    truth = br.Robot(
        placements=[[0.0, 0.0, 0.0], [0.3, 0.0, 0.4]],
        tip_offset=[0.3, 0.0],
        masses=[0.8, 0.5],
        coms=[[0.12, 0.01], [0.15, 0.0]],
        inertias=[0.01, 0.006],
        damping=[0.03, 0.0],
        actuated=[True, True],
        torque_limit=[5.0, 5.0],
    )
    dt = 0.001
    t = dt * np.arange(3000)
    q = np.c_[-1.5 + 0.6 * np.sin(2.0 * t) + 0.2 * np.sin(5.1 * t), np.full(len(t), 0.4)]
    qd = np.c_[1.2 * np.cos(2.0 * t) + 1.02 * np.cos(5.1 * t), np.zeros(len(t))]
    qdd = np.c_[-2.4 * np.sin(2.0 * t) - 5.202 * np.sin(5.1 * t), np.zeros(len(t))]
    tau = np.array([truth.inverse_dynamics(*s) for s in zip(q, qd, qdd, strict=True)])
    # Order: 8 inertial, then armature, damping, Coulomb of joints 1 and 2.
    prior = truth.with_parameters(
        np.r_[truth.parameters()[:8] * 1.1, 0.0, 0.001, 0.0, 0.02, 0.0, 0.03]
    )
    fit = br.identify(prior, br.Log(t=t, q=q, qd=qd, tau=tau), window=0.02)
    for name in ("armature_2", "damping_2", "friction_2"):
        r = fit.row(name)
        assert not r.fitted and not r.identifiable and r.value == r.prior, r
    assert fit.row("damping_1").identifiable
    assert abs(fit.row("damping_1").value - 0.03) < 1e-3
    assert (fit.residual_rms < 1e-3).all(), fit.residual_rms


# ---------------------------------------------------------------- refusals
def test_bad_inputs_are_refused_by_name(paper_truth, paper_logs):
    with pytest.raises(br.IdentificationError, match="non-empty list of Logs"):
        br.identify(paper_truth, [])
    log = paper_logs[0]
    two = br.Log(t=log.t, q=log.q[:, :2], tau=log.tau[:, :1])
    with pytest.raises(br.LogError, match="2 position columns"):
        br.identify(paper_truth, two)
    with pytest.raises(br.LogError, match="needs torques"):
        br.identify(paper_truth, br.Log(t=log.t, q=log.q))
    fit = br.identify(paper_truth, paper_logs[0], params="damping")
    with pytest.raises(br.LogError, match=r"too short for a 5\.0 s horizon"):
        fit.validate(paper_logs[1], horizons=(5.0,))
    assert issubclass(br.IdentificationError, br.BrachiationError)


# ---------------------------------------------------------------- the regressor binding
@settings(max_examples=30, deadline=None)
@given(
    n=st.integers(2, 6),
    seed=st.integers(0, 10_000),
)
def test_regressor_reproduces_inverse_dynamics_single_and_batched(n, seed):
    from conftest import general_robot

    rng = np.random.default_rng(seed)
    robot = general_robot(rng, n, damping=rng.uniform(0, 0.1, n), friction=rng.uniform(0, 0.1, n))
    q, qd, qdd = (rng.uniform(-3, 3, (5, n)) for _ in range(3))
    y = robot.regressor(q, qd, qdd)
    pi = robot.parameters()
    assert y.shape == (5, n, 7 * n) and len(robot.parameter_names()) == 7 * n
    for k in range(5):
        want = robot.inverse_dynamics(q[k], qd[k], qdd[k])
        np.testing.assert_allclose(y[k] @ pi, want, rtol=1e-12, atol=1e-12 * np.abs(want).max())
        np.testing.assert_array_equal(robot.regressor(q[k], qd[k], qdd[k]), y[k])
    back = robot.with_parameters(pi)
    np.testing.assert_allclose(back.parameters(), pi, rtol=1e-13, atol=1e-15)


def test_with_parameters_refuses_non_physical_values_by_name(paper):
    pi = paper.parameters()
    bad = pi.copy()
    bad[3] = 0.0  # I_1 below m·|c|²
    with pytest.raises(br.ParameterError, match=r"I_1 .*COM"):
        paper.with_parameters(bad)
    bad = pi.copy()
    bad[8] = -0.5
    with pytest.raises(br.ParameterError, match="m_3"):
        paper.with_parameters(bad)
    with pytest.raises(br.ShapeError, match=r"`pi` .*expected \(28,\), got \(27,\)"):
        paper.with_parameters(pi[:-1])
    with pytest.raises(br.NonFiniteError, match="`pi` contains a non-finite"):
        paper.with_parameters(np.r_[pi[:-1], np.nan])
    with pytest.raises(br.ShapeError, match=r"`qd` .*expected \(3, 4\), got \(2, 4\)"):
        paper.regressor(np.zeros((3, 4)), np.zeros((2, 4)), np.zeros((3, 4)))
