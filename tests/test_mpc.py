"""The MPC's QP and the controllers' construction: KKT conditions, agreement with two independent
QP solvers (quadprog's Goldfarb–Idnani and Clarabel's own Python package), the condensed model
against a direct prediction, defaults and argument checking."""

import types

import clarabel
import numpy as np
import pytest
import quadprog
from scipy import sparse

import brachiation as br

Q0 = np.array([-2.35, 0.0, -1.55, 0.0])


@pytest.fixture(scope="module")
def robot() -> br.Robot:
    return br.Robot.paper()


@pytest.fixture(scope="module")
def plan(exact_plan):
    return exact_plan


def _states(plan, rng):
    """Measured states near the plan: small and large offsets (the latter saturate)."""
    out = []
    for k, scale in ((100, 0.0), (200, 0.01), (300, 0.05), (400, 0.3), (450, 0.6)):
        q = plan.q[k] + scale * rng.standard_normal(4)
        qd = plan.qd[k] + 5 * scale * rng.standard_normal(4)
        out.append((plan.t[k], q, qd))
    return out


def test_qp_solution_satisfies_kkt_and_matches_other_solvers(robot, plan, rng):
    ctrl = br.MPC(robot)
    ctrl.reset(plan)
    active = 0
    for t, q, qd in _states(plan, rng):
        d = ctrl.qp(t, q, qd)
        p, c, lb, ub, x = d.P, d.q, d.lb, d.ub, d.x
        nv = ctrl.n_variables
        assert p.shape == (nv, nv) and c.shape == lb.shape == ub.shape == x.shape == (nv,)
        assert d.status in ("Solved", "AlmostSolved")
        np.testing.assert_allclose(p, p.T, rtol=0, atol=1e-9 * np.abs(p).max())
        assert np.linalg.eigvalsh(p).min() > 0
        # KKT of min ½xᵀPx + cᵀx, lb ≤ x ≤ ub, with Clarabel's duals.
        grad = p @ x + c
        scale = max(1.0, np.abs(grad).max(), np.abs(p).max())
        zu, zl = d.z_upper, d.z_lower
        np.testing.assert_allclose(grad + zu - zl, 0.0, atol=1e-5 * scale)
        assert np.all(x <= ub + 1e-6) and np.all(x >= lb - 1e-6)
        assert np.all(zu >= -1e-9) and np.all(zl >= -1e-9)
        np.testing.assert_allclose(zu * (ub - x), 0.0, atol=1e-5 * scale)
        np.testing.assert_allclose(zl * (x - lb), 0.0, atol=1e-5 * scale)
        active += int(np.sum((ub - x < 1e-5) | (x - lb < 1e-5)))
        # quadprog: min ½xᵀGx − aᵀx s.t. Cᵀx ≥ b.
        cmat = np.hstack([np.eye(nv), -np.eye(nv)])
        xq = quadprog.solve_qp(p, -c, cmat, np.concatenate([lb, -ub]))[0]
        # Clarabel's own Python package on the same data.
        a = sparse.csc_matrix(np.vstack([np.eye(nv), -np.eye(nv)]))
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        solver = clarabel.DefaultSolver(
            sparse.csc_matrix(np.triu(p)),
            c,
            a,
            np.concatenate([ub, -lb]),
            [clarabel.NonnegativeConeT(2 * nv)],
            settings,
        )
        xc = np.array(solver.solve().x)
        for other in (xq, xc):
            np.testing.assert_allclose(x, other, atol=1e-5 * max(1.0, np.abs(x).max()))
    assert active > 0, "the large offsets should make some torque bound active"


def test_qp_is_the_prediction_cost(robot, plan):
    """½vᵀPv + qᵀv equals the cost of rolling the prediction out directly, up to a constant
    (linear prediction: the paper's affine model about the measured state)."""
    ctrl = br.MPC(robot, horizon=6, dt=0.002, blocks=[2, 4], prediction="linear")
    ctrl.reset(plan)
    k = 150
    q, qd = plan.q[k] + 0.01, plan.qd[k] - 0.05
    t = plan.t[k]
    d = ctrl.qp(t, q, qd)
    u_star = plan.tau[0]  # the torque "applied last": after reset, the plan's first
    a, b = robot.linearize(q, qd, u_star)
    f0 = np.concatenate([qd, robot.forward_dynamics(q, qd, u_star)])
    # Exact zero-order hold of the affine model, by the augmented matrix exponential.
    from scipy.linalg import expm

    m = np.zeros((8 + 3 + 1, 8 + 3 + 1))
    m[:8, :8], m[:8, 8:11], m[:8, 11] = a, b, f0
    e = expm(m * 0.002)
    phi, bd, cd = e[:8, :8], e[:8, 8:11], e[:8, 11]
    jac, tip = robot.tip_jacobian(q), robot.tip(q)
    qm, wm, rm = ctrl.Q, ctrl.W, ctrl.R

    def ref(s):
        i = round(s / 1e-3)
        return plan.q[i], plan.qd[i], plan.tau[i], robot.tip(plan.q[i])

    def cost(v):
        dx = np.zeros(8)
        total = 0.0
        for j in range(6):
            dv = v[:3] if j < 2 else v[3:]
            ud = ref(t + j * 0.002)[2]
            dx = phi @ dx + bd @ (ud + dv - u_star) + cd
            xq, xv, _, yd = ref(t + (j + 1) * 0.002)
            ex = np.concatenate([q, qd]) + dx - np.concatenate([xq, xv])
            ey = tip + jac @ dx[:4] - yd
            total += ex @ qm @ ex + ey @ wm @ ey + dv @ rm @ dv
        return total

    rng = np.random.default_rng(1)
    c0 = cost(np.zeros(6))
    for _ in range(5):
        v = rng.uniform(-2, 2, 6)
        quad = 0.5 * v @ d.P @ v + d.q @ v
        assert cost(v) - c0 == pytest.approx(quad, rel=1e-7, abs=1e-7)


def test_defaults_and_weight_forms(robot):
    ctrl = br.MPC(robot)
    assert ctrl.horizon == 20 and ctrl.dt == pytest.approx(0.001)
    assert ctrl.blocks == (2, 6, 12) and ctrl.n_variables == 9
    np.testing.assert_allclose(ctrl.Q, np.diag([10.0] * 4 + [1.0] * 4))
    np.testing.assert_allclose(ctrl.W, 1e6 * np.eye(2))
    np.testing.assert_allclose(ctrl.R, 1e-2 * np.eye(3))
    assert ctrl.discretization == "exact" and ctrl.prediction == "nonlinear"
    # Scalar, diagonal and full forms of the same weight agree.
    for w in (3.0, [3.0, 3.0], 3.0 * np.eye(2)):
        np.testing.assert_allclose(br.MPC(robot, W=w).W, 3.0 * np.eye(2))
    c = br.MPC(robot, horizon=10)
    assert sum(c.blocks) == 10 and len(c.blocks) == 3
    assert br.MPC(robot, horizon=1).blocks == (1,)
    # Semidefinite (not definite) weights are allowed.
    br.MPC(robot, Q=np.diag([1, 0, 1, 0, 0, 0, 0, 0]), R=0.0)
    assert "MPC(" in repr(ctrl)


def test_bad_controller_arguments_raise_value_errors(robot, plan):
    bad = [
        dict(horizon=-1),
        dict(horizon=0),
        dict(horizon=2.5),
        dict(horizon=True),
        dict(horizon=10**9),
        dict(dt=0.0),
        dict(dt=-1e-3),
        dict(dt=float("inf")),
        dict(blocks=[5, 5]),
        dict(blocks=[0, 20]),
        dict(blocks="abc"),
        dict(Q=-np.eye(8)),
        dict(Q=np.eye(7)),
        dict(Q=[1.0] * 7),
        dict(Q=np.diag([1.0] * 7 + [-1e-3])),
        dict(W=np.array([[1.0, 2.0], [0.0, 1.0]])),
        dict(W=np.array([[1.0, 2.0], [2.0, 1.0]])),  # symmetric, indefinite
        dict(R=np.full((3, 3), np.nan)),
        dict(R=-1.0),
        dict(discretization="rk9"),
        dict(prediction="quadratic"),
        dict(linearize_about="future"),
        dict(tol=0.0),
        dict(max_iter=0),
    ]
    for kw in bad:
        with pytest.raises(ValueError, match=f"`{next(iter(kw))}`"):
            br.MPC(robot, **kw)
    with pytest.raises(ValueError, match=r"`robot` must be a brachiation\.Robot, got str"):
        br.MPC("paper")
    for kw in (dict(kp=-1.0), dict(kd=[1.0, 2.0]), dict(kp=np.nan)):
        with pytest.raises(ValueError, match=f"`{next(iter(kw))}`"):
            br.PDFeedforward(robot, **kw)
    for kw in (dict(R=0.0), dict(Q=-np.eye(8)), dict(Qf=np.eye(3)), dict(W=np.eye(3))):
        with pytest.raises(ValueError, match=f"`{next(iter(kw))}`"):
            br.TVLQR(robot, plan, **kw)
    other = types.SimpleNamespace(**vars(plan), robot=br.Robot.paper_with_ratio(0.3))
    for make in (lambda: br.TVLQR(robot, other), lambda: br.MPC(robot).reset(other)):
        with pytest.raises(ValueError, match="another robot"):
            make()


def test_tvlqr_gains_and_stepping(robot, plan):
    ctrl = br.TVLQR(robot, plan)
    k0 = ctrl.gain(0)
    assert k0.shape == (3, 8) and np.all(np.isfinite(k0))
    with pytest.raises(ValueError, match="`k` = 10000 is not a grid interval"):
        ctrl.gain(10_000)
    # On the plan the law returns the plan torque; off it, u = u_ref − K (x − x_ref).
    np.testing.assert_allclose(ctrl.step(plan.t[50], plan.q[50], plan.qd[50]), plan.tau[50])
    dq = np.array([0.0, 1e-4, 0.0, 0.0])
    tau = ctrl.step(plan.t[50], plan.q[50] + dq, plan.qd[50])
    np.testing.assert_allclose(tau, plan.tau[50] - ctrl.gain(50)[:, :4] @ dq, atol=1e-12)


def test_open_loop_and_pd_stepping(robot, plan):
    ol = br.OpenLoop()
    ol.reset(types.SimpleNamespace(**vars(plan), robot=robot))
    np.testing.assert_allclose(ol.step(0.2, np.zeros(4), np.zeros(4)), plan.tau[200])
    pd = br.PDFeedforward(robot, kp=[10.0, 20.0, 30.0], kd=2.0)
    pd.reset(plan)
    dq = np.array([0.3, 0.01, -0.02, 0.03])
    tau = pd.step(0.2, plan.q[200] + dq, plan.qd[200])
    np.testing.assert_allclose(tau, plan.tau[200] - np.array([10.0, 20.0, 30.0]) * dq[1:])
    with pytest.raises(ValueError, match="robot"):
        br.OpenLoop().reset(plan)  # no robot to tell the arrays' shape


def test_settings_mirror_the_core_and_name_bad_fields(robot, plan):
    from brachiation import _core

    s = _core.MPCSettings()
    assert (s.horizon, s.dt, s.blocks, s.Q) == (20, 0.001, None, None)
    assert (s.discretization, s.prediction, s.linearize_about) == ("exact", "nonlinear", "applied")
    # The settings in effect resolve blocks and weights; a new horizon re-blocks in the core.
    resolved = _core.MpcCore(robot, _core.MPCSettings(horizon=10)).settings
    assert resolved.blocks == [1, 3, 6] and resolved.Q.shape == (8, 8)
    for field, bad in [("discretization", "rk9"), ("prediction", "x"), ("linearize_about", "x")]:
        with pytest.raises(br.ParameterError, match=field):
            _core.MPCSettings(**{field: bad})
    with pytest.raises(br.ParameterError, match="blocks"):
        _core.MpcCore(robot, _core.MPCSettings(blocks=[5, 5]))
    t = _core.TVLQRSettings()
    assert (t.terminal_scale, t.discretization, t.Qf) == (100.0, "exact", None)
    # The closed loop returns typed histories.
    run = br.track(robot, plan, br.OpenLoop(), duration=0.01)
    assert run.q.shape == (11, 4) and run.tau.shape == (10, 3)


def test_the_tip_weight_trades_the_tip_for_the_joints(robot):
    # The tracking guide's "Near obstacles": the default W = 1e6 keeps the tip closest but lets
    # the joints leave the plan (0.16 rad on the tracking swing); a tenth of it keeps them
    # within 0.07 rad, the tip within 11 mm instead of 5.9 mm. Both still reach the bar.
    from brachiation.config import LOW_TIP_WEIGHT, Scenario
    from brachiation.experiments.tracking import make_plan

    plan = make_plan(Scenario())
    fine = plan.resample(0.001)
    drift, tip = {}, {}
    for w in (None, LOW_TIP_WEIGHT):
        run = br.track(robot, plan, controller=br.MPC(robot, W=w))
        k = min(len(run.q), len(fine.q))
        drift[w] = np.abs(run.q[:k] - fine.q[:k]).max()
        tip[w] = np.linalg.norm(run.tip_error, axis=1).max()
        assert np.linalg.norm(run.tip_error[-1]) < 1e-3
    assert drift[None] > 0.14 and drift[LOW_TIP_WEIGHT] < 0.09, drift
    assert tip[None] < 0.007 < 0.010 < tip[LOW_TIP_WEIGHT], tip
