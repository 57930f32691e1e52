"""The CasADi model (python/brachiation/symbolic.py) against the Rust core, and its geometry."""

import casadi as ca
import numpy as np
import pytest

import brachiation as br
from brachiation._core import simulate
from brachiation.symbolic import (
    SymbolicRobot,
    ldl_solve,
    segment_point_distance,
    segment_point_distance_sq,
    segment_segment_distance,
    segment_segment_distance_sq_terms,
)
from conftest import general_robot

TOL = 1e-10


def random_robot(n: int, seed: int) -> br.Robot:
    rng = np.random.default_rng(seed)
    lengths = rng.uniform(0.1, 0.6, n)
    masses = rng.uniform(0.1, 1.5, n)
    coms = lengths * rng.uniform(0.05, 0.95, n)
    inertias = masses * lengths**2 * rng.uniform(0.02, 0.2, n)
    return br.Robot(lengths, masses, coms, inertias, link_radius=0.02, torque_limit=5.0)


def general_3link() -> br.Robot:
    """Three links with rotated joint frames, COMs off the link axes, armature, damping and
    friction, and joint 2 passive between the actuated joints 1 and 3 (torque limits 4, 6 N·m):
    nothing of the rod chain's special case is left."""
    return br.Robot(
        placements=[[0.0, 0.0, 0.4], [0.3, 0.06, -0.7], [0.25, -0.05, 0.9]],
        tip_offset=[0.22, 0.04],
        masses=[0.9, 0.6, 0.4],
        coms=[[0.12, 0.03], [0.1, -0.04], [0.08, 0.02]],
        inertias=[0.012, 0.008, 0.004],
        armature=[0.01, 0.004, 0.015],
        damping=[0.02, 0.05, 0.03],
        friction=[0.0, 0.01, 0.02],
        actuated=[True, False, True],
        torque_limit=[4.0, 6.0],
        g=9.7,
    )


ROBOTS = [
    pytest.param(br.Robot.paper(), id="paper"),
    pytest.param(br.Robot.paper_with_ratio(0.3), id="ratio-0.3"),
    pytest.param(random_robot(2, 1), id="random-2"),
    pytest.param(random_robot(3, 2), id="random-3"),
    pytest.param(random_robot(5, 3), id="random-5"),
    pytest.param(general_3link(), id="general-3"),
    # Random general chains n = 2…8 (placements, rotated frames, off-axis COMs, armature,
    # mixed actuation, per-joint torque limits, another gravity).
    *[
        pytest.param(general_robot(np.random.default_rng(100 + n), n, g=3.0 + n), id=f"general-{n}")
        for n in range(2, 9)
    ],
]


def test_the_general_robots_leave_the_rod_special_case():
    """The general parameters really are general (else the agreement above proves less)."""
    for p in ROBOTS[5:]:
        r = p.values[0]
        assert not r.is_rod_chain
        assert np.abs(np.asarray(r.placements)[:, 2]).min() > 0  # every frame turned
        assert np.abs(np.asarray(r.coms)[:, 1]).min() > 0  # every COM off its link's axis
        assert np.asarray(r.armature).min() > 0
        assert 0 < r.n_actuated < r.n  # a mix of actuated and passive joints
        if r.n >= 3:  # joint 2 passive: not "joint 1 alone passive"
            assert r.actuated[1] is False
    assert any(p.values[0].actuated[0] for p in ROBOTS[5:])  # an actuated grip joint too
    assert {p.values[0].g for p in ROBOTS[6:]} != {9.81}


def states(robot, count=12, seed=0):
    rng = np.random.default_rng(seed)
    n = robot.n
    for _ in range(count):
        yield (
            rng.uniform(-np.pi, np.pi, n),
            rng.uniform(-6.0, 6.0, n),
            rng.uniform(-5.0, 5.0, robot.n_actuated),
            rng.uniform(-30.0, 30.0, n),
        )


def num(x):
    return np.asarray(x, dtype=float).squeeze()


@pytest.mark.parametrize("robot", ROBOTS)
def test_dynamics_equal_rust(robot):
    f = SymbolicRobot(robot).functions()
    for q, qd, tau, qdd in states(robot):
        m_rust = robot.mass_matrix(q)
        scale = max(1.0, np.abs(m_rust).max())
        assert np.abs(num(f["mass_matrix"](q)) - m_rust).max() < TOL * scale
        assert np.abs(num(f["bias"](q, qd)) - robot.bias(q, qd)).max() < TOL * 10
        assert np.abs(num(f["gravity"](q)) - robot.gravity(q)).max() < TOL
        a_rust = robot.forward_dynamics(q, qd, tau)
        a_sym = num(f["forward_dynamics"](q, qd, tau))
        assert np.abs(a_sym - a_rust).max() < TOL * max(1.0, np.abs(a_rust).max())
        id_rust = robot.inverse_dynamics(q, qd, qdd)
        assert np.abs(num(f["inverse_dynamics"](q, qd, qdd)) - id_rust).max() < TOL * 100
        kin, pot = f["energy"](q, qd)
        assert np.allclose([float(kin), float(pot)], robot.energy(q, qd), rtol=0, atol=TOL)


@pytest.mark.parametrize("robot", ROBOTS)
def test_kinematics_equal_rust(robot):
    f = SymbolicRobot(robot).functions()
    for q, qd, _, _ in states(robot, seed=5):
        assert np.abs(num(f["joint_positions"](q)).T - robot.joint_positions(q)).max() < TOL
        assert np.abs(num(f["tip"](q)) - robot.tip(q)).max() < TOL
        assert np.abs(num(f["tip_jacobian"](q)).reshape(2, -1) - robot.tip_jacobian(q)).max() < TOL
        assert np.abs(num(f["tip_velocity"](q, qd)) - robot.tip_velocity(q, qd)).max() < TOL


@pytest.mark.parametrize("robot", ROBOTS)
def test_tip_jacobian_is_the_derivative_of_tip(robot):
    sym = SymbolicRobot(robot)
    q = ca.SX.sym("q", robot.n)
    jac = ca.Function("j", [q], [ca.jacobian(sym.tip(q), q) - sym.tip_jacobian(q)])
    for qk, *_ in states(robot, count=4):
        assert np.abs(num(jac(qk))).max() < 1e-12


@pytest.mark.parametrize("robot", ROBOTS)
def test_residual_vanishes_exactly_at_forward_dynamics(robot):
    sym = SymbolicRobot(robot)
    n = robot.n
    nu = robot.n_actuated
    q, qd, a, u = (ca.SX.sym(s, k) for s, k in (("q", n), ("qd", n), ("a", n), ("u", nu)))
    res = ca.Function("r", [q, qd, a, u], [sym.dynamics_residual(q, qd, a, u)])
    for qk, qdk, tau, qdd in states(robot, count=6):
        a_rust = robot.forward_dynamics(qk, qdk, tau)
        assert np.abs(num(res(qk, qdk, a_rust, tau))).max() < 1e-9
        # Any other acceleration leaves a residual (the form is not trivially zero).
        assert np.abs(num(res(qk, qdk, a_rust + qdd, tau))).max() > 1e-3


@pytest.mark.parametrize("robot", [br.Robot.paper(), general_3link().reversed()])
def test_energy_balance_along_a_rust_rollout(robot):
    """d(K+V)/dt = q̇ᵀBτ: the symbolic energy, sampled on a Rust RK4 run, balances the work of
    the actuated joints (the general robot without its damping and friction, which dissipate)."""
    if not robot.is_rod_chain:
        d = robot.to_dict()
        robot = br.Robot.from_dict({**d, "damping": [0.0] * robot.n, "friction": [0.0] * robot.n})
    n = robot.n
    f = SymbolicRobot(robot).functions()
    rng = np.random.default_rng(7)
    tau = np.tile(rng.uniform(-1, 1, robot.n_actuated), (400, 1))
    x0 = np.r_[np.array([-2.35, 0.1, -1.5, 0.2])[:n], np.zeros(n)]
    x = np.asarray(simulate(robot, x0, tau, 1e-3))
    e = np.array([sum(map(float, f["energy"](xk[:n], xk[n:]))) for xk in x])
    act = np.flatnonzero(robot.actuated)
    dq = np.diff(x[:, act], axis=0)
    work = np.concatenate([[0.0], np.cumsum((tau * dq).sum(axis=1))])
    assert np.abs(work).max() > 0.05  # the torques do work
    assert np.abs((e - e[0]) - work).max() < 1e-6


def test_ldl_solve_matches_numpy():
    rng = np.random.default_rng(3)
    for k in (1, 2, 4, 6):
        a = rng.normal(size=(k, k))
        a = a @ a.T + k * np.eye(k)
        b = rng.normal(size=k)
        x = num(ldl_solve(ca.DM(a), ca.DM(b)))
        assert np.allclose(x, np.linalg.solve(a, b), atol=1e-12)


def brute_point_segment(a, b, p, samples=20001):
    s = np.linspace(0, 1, samples)[:, None]
    return np.linalg.norm(a + s * (b - a) - p, axis=1).min()


def test_segment_point_distance_is_exact():
    rng = np.random.default_rng(11)
    for _ in range(200):
        a, b, p = rng.uniform(-1, 1, (3, 2))
        d = float(segment_point_distance(ca.DM(a), ca.DM(b), ca.DM(p)))
        brute = brute_point_segment(a, b, p)
        assert d <= brute + 1e-12
        assert brute - d < 1e-4  # the sampling's own resolution
        d_len = float(segment_point_distance_sq(ca.DM(a), ca.DM(b), ca.DM(p), np.sum((b - a) ** 2)))
        assert abs(d_len - d * d) < 1e-12


def test_segment_point_distance_sq_is_continuously_differentiable():
    """∇_p d² = 2(p − projection): continuous across the endpoint regions (no kink)."""
    a, b = np.array([0.0, 0.0]), np.array([1.0, 0.0])
    p = ca.SX.sym("p", 2)
    d2 = segment_point_distance_sq(ca.DM(a), ca.DM(b), p)
    grad = ca.Function("g", [p], [ca.gradient(d2, p)])
    for x in (-0.3, -1e-9, 0.0, 1e-9, 0.5, 1.0 - 1e-9, 1.0, 1.0 + 1e-9, 1.4):
        point = np.array([x, 0.37])
        proj = np.array([min(max(x, 0.0), 1.0), 0.0])
        assert np.allclose(num(grad(point)), 2 * (point - proj), atol=1e-8)


def test_segment_segment_distance_is_exact():
    rng = np.random.default_rng(12)
    s = np.linspace(0, 1, 401)
    crossings = 0
    for _ in range(80):
        a, b, c, d = rng.uniform(-1, 1, (4, 2))
        dist = float(segment_segment_distance(*(ca.DM(v) for v in (a, b, c, d))))
        p1 = a + s[:, None] * (b - a)
        p2 = c + s[:, None] * (d - c)
        brute = np.linalg.norm(p1[:, None, :] - p2[None, :, :], axis=2).min()
        assert dist <= brute + 1e-12
        assert brute - dist < 1e-2  # the sampling's own resolution
        if dist == 0.0:
            crossings += 1
        else:
            terms = segment_segment_distance_sq_terms(*(ca.DM(v) for v in (a, b, c, d)))
            assert abs(min(float(t) for t in terms) - dist**2) < 1e-12
    assert crossings > 3  # the crossing branch was exercised


@pytest.mark.parametrize("robot", [br.Robot.paper(), general_3link()], ids=["paper", "general"])
def test_capsule_clearance_matches_rust(robot):
    obs = br.Obstacle(center=(0.3, -0.5), radius=0.1)
    sym = SymbolicRobot(robot)
    rng = np.random.default_rng(4)
    n = robot.n
    for _ in range(20):
        q = rng.uniform(-np.pi, np.pi, n)
        pts = np.asarray(sym.joint_positions(q))
        d = min(
            float(segment_point_distance(ca.DM(pts[:, i]), ca.DM(pts[:, i + 1]), ca.DM(obs.center)))
            for i in range(n)
        )
        expected = d - obs.radius - robot.link_radius
        assert abs(float(np.asarray(robot.clearance(q, [obs]))) - expected) < 1e-9
