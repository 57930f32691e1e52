"""The compiled core through its Python bindings: physics identities, an independent
cross-check against Pinocchio, shapes and errors."""

import json
import pickle

import numpy as np
import pinocchio as pin
import pytest

import brachiation as br

# 9 links: past the fixed-size fast path (n ≤ 8), through the workspace path. "gN": a random
# general chain of N links (rotated joint frames, off-axis COMs, armature, a tip off the last
# link's axis, mixed actuated and passive joints, per-joint torque limits, another gravity).
CHAINS = ["paper", 2, 3, 5, 7, 9, "g2", "g3", "g5", "g8"]
# The paper's start pose (CONVENTIONS.md, "Scenarios").
Q0 = np.array([-2.35, 0.0, -1.55, 0.0])


def chain(spec, paper, make_robot, make_general, rng) -> br.Robot:
    if spec == "paper":
        return paper
    if isinstance(spec, str):
        return make_general(int(spec[1:]), g=rng.uniform(3.0, 12.0))
    return make_robot(spec)


def random_state(rng, robot, speed=3.0):
    n = robot.n
    return (
        rng.uniform(-np.pi, np.pi, n),
        rng.uniform(-speed, speed, n),
        rng.uniform(-5.0, 5.0, robot.n_actuated),
    )


def full_torque(robot, tau) -> np.ndarray:
    """Bτ (n,): the actuated joints' torques at their joints, zero at the passive ones."""
    u = np.zeros(robot.n)
    u[np.flatnonzero(robot.actuated)] = tau
    return u


def rel_err(a, b) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1e-300))


def total_energy(robot, x) -> float:
    n = robot.n
    return sum(robot.energy(x[:n], x[n:]))


# --- Pinocchio, built independently from the same parameters ----------------------------------


def pinocchio_model(robot: br.Robot):
    """The planar chain as a Pinocchio model: revolute-z joints, joint i placed at
    ``placements[i] = (x, y, α)`` in link i−1's frame (turned by α about z; for rods
    ``(L_{i−1}, 0, 0)``, so q1 is absolute from +x and every later joint relative). Inertia at
    the COM ``(cx, cy, 0)`` with I_zz the planar inertia (the other two axes do not enter planar
    motion), the rotor armature on each joint, the tip frame at ``tip_offset`` in the last
    link, gravity (0, −g, 0) in the x-y plane."""
    model = pin.Model()
    model.gravity.linear = np.array([0.0, -robot.g, 0.0])
    parent = 0
    for i in range(robot.n):
        x, y, alpha = robot.placements[i]
        placement = pin.SE3(pin.utils.rotate("z", alpha), np.array([x, y, 0.0]))
        m, (cx, cy), inertia = robot.masses[i], robot.coms[i], robot.inertias[i]
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        body = pin.Inertia(m, np.array([cx, cy, 0.0]), np.diag([inertia] * 3))
        model.appendBodyToJoint(jid, body, pin.SE3.Identity())
        parent = jid
    model.armature = np.asarray(robot.armature, dtype=float)
    tx, ty = robot.tip_offset
    tip_place = pin.SE3(np.eye(3), np.array([tx, ty, 0.0]))
    tip = model.addFrame(pin.Frame("tip", parent, tip_place, pin.FrameType.OP_FRAME))
    return model, model.createData(), tip


@pytest.mark.parametrize("spec", CHAINS)
def test_mass_matrix_and_forward_dynamics_match_pinocchio(
    spec, paper, make_robot, make_general, rng
):
    robot = chain(spec, paper, make_robot, make_general, rng)
    model, data, _ = pinocchio_model(robot)
    for _ in range(25):
        q, qd, tau = random_state(rng, robot)
        m_pin = pin.crba(model, data, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        assert rel_err(robot.mass_matrix(q), m_pin) < 1e-9
        qdd_pin = pin.aba(model, data, q, qd, full_torque(robot, tau))
        assert rel_err(robot.forward_dynamics(q, qd, tau), qdd_pin) < 1e-9
        # Bias, gravity and inverse dynamics through RNEA.
        zero = np.zeros(robot.n)
        assert rel_err(robot.bias(q, qd), pin.rnea(model, data, q, qd, zero)) < 1e-9
        assert rel_err(robot.gravity(q), pin.computeGeneralizedGravity(model, data, q)) < 1e-9
        qdd = rng.uniform(-10, 10, robot.n)
        assert rel_err(robot.inverse_dynamics(q, qd, qdd), pin.rnea(model, data, q, qd, qdd)) < 1e-9


@pytest.mark.parametrize("spec", CHAINS)
def test_kinematics_energy_and_linearisation_match_pinocchio(
    spec, paper, make_robot, make_general, rng
):
    robot = chain(spec, paper, make_robot, make_general, rng)
    model, data, tip = pinocchio_model(robot)
    n = robot.n
    for _ in range(10):
        q, qd, tau = random_state(rng, robot)
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(robot.tip(q), data.oMf[tip].translation[:2], atol=1e-14)
        for i in range(n):
            np.testing.assert_allclose(
                robot.joint_positions(q)[i], data.oMi[i + 1].translation[:2], atol=1e-14
            )
        jac = pin.computeFrameJacobian(model, data, q, tip, pin.LOCAL_WORLD_ALIGNED)
        np.testing.assert_allclose(robot.tip_jacobian(q), jac[:2], atol=1e-13)
        kin, pot = robot.energy(q, qd)
        assert kin == pytest.approx(pin.computeKineticEnergy(model, data, q, qd), rel=1e-12)
        assert pot == pytest.approx(
            pin.computePotentialEnergy(model, data, q), rel=1e-12, abs=1e-13
        )
        a, b = robot.linearize(q, qd, tau)
        pin.computeABADerivatives(model, data, q, qd, full_torque(robot, tau))
        assert rel_err(a[n:, :n], data.ddq_dq) < 1e-8
        assert rel_err(a[n:, n:], data.ddq_dv) < 1e-8
        minv = np.triu(data.Minv) + np.triu(data.Minv, 1).T
        assert rel_err(b[n:], minv[:, np.flatnonzero(robot.actuated)]) < 1e-8


# --- identities through the bindings -----------------------------------------------------------


@pytest.mark.parametrize("spec", CHAINS)
def test_identities(spec, paper, make_robot, make_general, rng):
    robot = chain(spec, paper, make_robot, make_general, rng)
    n = robot.n
    for _ in range(10):
        q, qd, tau = random_state(rng, robot)
        m = robot.mass_matrix(q)
        assert m.shape == (n, n)
        np.testing.assert_array_equal(m, m.T)
        assert np.linalg.eigvalsh(m).min() > 0
        # inverse(forward(τ)) = Bτ (zero at the passive joints).
        qdd = robot.forward_dynamics(q, qd, tau)
        f = robot.inverse_dynamics(q, qd, qdd)
        np.testing.assert_allclose(
            f, full_torque(robot, tau), atol=1e-10 * (1 + np.abs(m @ qdd).max())
        )
        # qdᵀ(½Ṁ − C)qd = 0 with Ṁ from central differences along qd, C·qd = bias − gravity.
        h = 1e-6
        mdot = (robot.mass_matrix(q + h * qd) - robot.mass_matrix(q - h * qd)) / (2 * h)
        cqd = robot.bias(q, qd) - robot.gravity(q)
        scale = np.abs(m).max() * np.abs(qd).max() ** 3 * n
        assert abs(0.5 * qd @ mdot @ qd - qd @ cqd) < 1e-7 * scale
        # Kinetic energy is the quadratic form of M.
        assert robot.energy(q, qd)[0] == pytest.approx(0.5 * qd @ m @ qd, rel=1e-12)


@pytest.mark.parametrize("spec", CHAINS)
def test_linearisation_matches_central_differences(spec, paper, make_robot, make_general, rng):
    robot = chain(spec, paper, make_robot, make_general, rng)
    n = robot.n
    q, qd, tau = random_state(rng, robot)
    a, b = robot.linearize(q, qd, tau)
    assert a.shape == (2 * n, 2 * n) and b.shape == (2 * n, robot.n_actuated)

    def f(x, u):
        return np.r_[x[n:], robot.forward_dynamics(x[:n], x[n:], u)]

    x = np.r_[q, qd]
    h = 1e-6
    eye_x, eye_u = np.eye(2 * n), np.eye(robot.n_actuated)
    a_fd = np.column_stack([(f(x + h * e, tau) - f(x - h * e, tau)) / (2 * h) for e in eye_x])
    b_fd = np.column_stack([(f(x, tau + h * e) - f(x, tau - h * e)) / (2 * h) for e in eye_u])
    np.testing.assert_allclose(a, a_fd, atol=1e-6 * (1 + np.abs(a_fd).max()))
    np.testing.assert_allclose(b, b_fd, atol=1e-6 * (1 + np.abs(b_fd).max()))


@pytest.mark.parametrize("spec", CHAINS)
def test_tip_jacobian_matches_finite_differences(spec, paper, make_robot, make_general, rng):
    robot = chain(spec, paper, make_robot, make_general, rng)
    q, qd, _ = random_state(rng, robot)
    h = 1e-6
    jac_fd = np.column_stack(
        [(robot.tip(q + h * e) - robot.tip(q - h * e)) / (2 * h) for e in np.eye(robot.n)]
    )
    np.testing.assert_allclose(robot.tip_jacobian(q), jac_fd, atol=1e-8)
    np.testing.assert_allclose(robot.tip_velocity(q, qd), robot.tip_jacobian(q) @ qd, atol=1e-14)
    # A force at the tip does the virtual work fᵀJ.
    force = np.array([0.3, -2.0])
    np.testing.assert_allclose(
        robot.generalized_force(q, robot.n - 1, robot.lengths[-1], force),
        robot.tip_jacobian(q).T @ force,
        atol=1e-14,
    )


def test_tip_of_the_paper_start_pose(paper):
    np.testing.assert_allclose(paper.tip(Q0), [-1.014, -0.017], atol=1e-3)
    pts = paper.joint_positions(Q0)
    assert pts.shape == (5, 2)
    np.testing.assert_array_equal(pts[0], [0.0, 0.0])
    np.testing.assert_array_equal(pts[-1], paper.tip(Q0))


def test_unforced_simulation_conserves_energy(paper):
    x0 = np.r_[Q0, np.zeros(4)]
    xs = br.simulate(paper, x0, np.zeros((2000, 3)), 1e-3)
    assert xs.shape == (2001, 8)
    np.testing.assert_array_equal(xs[0], x0)
    energies = np.array([total_energy(paper, x) for x in xs])
    assert np.abs(energies - energies[0]).max() < 1e-7
    assert np.abs(xs[-1] - x0).max() > 0.1  # it really swings


def test_energy_change_equals_actuator_work(paper):
    # Zero-order-hold torques: the work over step k is exactly τ_k·(q_{k+1} − q_k) per joint.
    t = np.arange(2000) * 1e-3
    tau = np.column_stack([1.5 * np.sin(3 * t), -2.0 * np.sin(4.5 * t), np.sin(6 * t)])
    xs = br.simulate(paper, np.r_[Q0, np.zeros(4)], tau, 1e-3)
    work_per_step = tau * np.diff(xs[:, 1:4], axis=0)
    work, work_abs = np.sum(work_per_step), np.sum(np.abs(work_per_step))
    assert work_abs > 1.0
    de = total_energy(paper, xs[-1]) - total_energy(paper, xs[0])
    assert abs(de - work) < 1e-7 * (1 + work_abs)


@pytest.mark.parametrize("spec", [2, 3, 5, 7, "g3", "g6"])
def test_simulation_matches_pinocchio_rk4(spec, paper, make_robot, make_general, rng):
    # The same RK4 with Pinocchio's ABA as the vector field: the trajectories agree.
    robot = chain(spec, paper, make_robot, make_general, rng)
    n = robot.n
    model, data, _ = pinocchio_model(robot)
    dt, steps = 1e-3, 200
    x = np.r_[rng.uniform(-np.pi, np.pi, n), np.zeros(n)]
    tau = rng.uniform(-0.2, 0.2, (steps, robot.n_actuated))
    xs = br.simulate(robot, x, tau, dt)

    def f(x, u):
        return np.r_[x[n:], pin.aba(model, data, x[:n], x[n:], full_torque(robot, u))]

    for k in range(steps):
        k1 = f(x, tau[k])
        k2 = f(x + 0.5 * dt * k1, tau[k])
        k3 = f(x + 0.5 * dt * k2, tau[k])
        k4 = f(x + dt * k3, tau[k])
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    np.testing.assert_allclose(xs[-1], x, atol=1e-9 * (1 + np.abs(x).max()))


def test_simulation_is_composable_and_c_ordered(paper, rng):
    x0 = np.r_[Q0, np.zeros(4)]
    tau = rng.uniform(-1, 1, (300, 3))
    full = br.simulate(paper, x0, tau, 1e-3)
    first = br.simulate(paper, x0, tau[:120], 1e-3)
    rest = br.simulate(paper, first[-1], tau[120:], 1e-3)
    np.testing.assert_array_equal(full[120:], rest)
    assert full.flags.c_contiguous and full.dtype == np.float64
    # Zero steps: just the initial state.
    np.testing.assert_array_equal(br.simulate(paper, x0, np.zeros((0, 3)), 1e-3), x0[None])
    # Lists work as inputs, Fortran-ordered arrays too.
    np.testing.assert_array_equal(br.simulate(paper, list(x0), np.asfortranarray(tau), 1e-3), full)


def test_outputs_are_fresh_c_ordered_float64(paper, rng):
    q, qd, tau = random_state(rng, paper)
    outs = [
        paper.mass_matrix(q),
        paper.bias(q, qd),
        paper.gravity(q),
        paper.forward_dynamics(q, qd, tau),
        paper.inverse_dynamics(q, qd, qd),
        paper.joint_positions(q),
        paper.tip(q),
        paper.tip_jacobian(q),
        paper.tip_velocity(q, qd),
        *paper.linearize(q, qd, tau),
    ]
    shapes = [(4, 4), (4,), (4,), (4,), (4,), (5, 2), (2,), (2, 4), (2,), (8, 8), (8, 3)]
    for out, shape in zip(outs, shapes, strict=True):
        assert out.shape == shape
        assert out.dtype == np.float64 and out.flags.c_contiguous and out.flags.writeable
    # Row-major means what it says: M[0, 1] couples joints 1 and 2, J[1] is the y row.
    m = paper.mass_matrix(q)
    e = np.eye(4)
    assert m[0, 1] == pytest.approx(e[0] @ m @ e[1])
    jac = paper.tip_jacobian(q)
    h = 1e-7
    assert jac[1, 0] == pytest.approx(
        (paper.tip(q + h * e[0])[1] - paper.tip(q - h * e[0])[1]) / (2 * h), abs=1e-7
    )


def test_robot_attributes_pickle_and_reversal(paper):
    assert paper.n == 4
    np.testing.assert_array_equal(paper.lengths, [0.355] * 4)
    np.testing.assert_array_equal(paper.masses, [0.35, 0.56, 0.56, 0.35])
    # A rod's COM is (c, 0) in its frame; one torque limit per actuated joint (2…4).
    np.testing.assert_array_equal(paper.coms, np.c_[[0.2059, 0.1832, 0.1718, 0.1491], [0.0] * 4])
    np.testing.assert_array_equal(paper.inertias, [0.015, 0.024, 0.024, 0.015])
    assert paper.link_radius == 0.02
    np.testing.assert_array_equal(paper.torque_limit, [5.0] * 3)
    assert paper.actuated == [False, True, True, True] and paper.n_actuated == 3
    assert paper.reach == pytest.approx(1.42)
    assert pickle.loads(pickle.dumps(paper)) == paper
    assert paper != br.Robot.paper_with_ratio(0.3)
    np.testing.assert_allclose(
        br.Robot.paper_with_ratio(0.5).mass_matrix(Q0), paper.mass_matrix(Q0), rtol=1e-14
    )
    rev = paper.reversed()
    np.testing.assert_allclose(rev.coms[:, 0], 0.355 - paper.coms[::-1, 0], rtol=1e-15)
    np.testing.assert_array_equal(rev.coms[:, 1], 0.0)
    np.testing.assert_array_equal(rev.masses, paper.masses[::-1])
    np.testing.assert_allclose(rev.reversed().coms, paper.coms, rtol=1e-15)


def test_joint_limits_default_to_conventions_and_round_trip_through_dict(paper):
    np.testing.assert_array_equal(paper.q_min, [-1.5 * np.pi, -2.8, -2.8, -2.8])
    np.testing.assert_array_equal(paper.q_max, [0.5 * np.pi, 2.8, 2.8, 2.8])
    np.testing.assert_array_equal(paper.qd_max, [15.0] * 4)
    custom = br.Robot(
        **valid_params(),
        link_radius=0.01,
        torque_limit=3.0,
        q_min=[-4.0, -1.0, -2.0],
        q_max=[1.0, 0.5, 0.6],
        qd_max=[9.0, 1.0, 2.0],
    )
    d = custom.to_dict()
    assert json.loads(json.dumps(d)) == d
    back = br.Robot.from_dict(d)
    assert back == custom and back != br.Robot(**valid_params())
    for key in d:
        np.testing.assert_array_equal(getattr(back, key), d[key])
    assert pickle.loads(pickle.dumps(custom)) == custom
    # Keys beyond the four arrays default as in the constructor.
    assert br.Robot.from_dict(valid_params()) == br.Robot(**valid_params())
    np.testing.assert_array_equal(custom.reversed().q_min, [-4.0, -0.6, -0.5])


def test_robot_dict_and_joint_limit_errors_name_the_key():
    with pytest.raises(br.ParameterError, match="lacks the key `coms`"):
        br.Robot.from_dict({k: v for k, v in valid_params().items() if k != "coms"})
    with pytest.raises(br.ParameterError, match="unknown key `mass`"):
        br.Robot.from_dict({**valid_params(), "mass": 1.0})
    with pytest.raises(br.ParameterError, match="must be a dict"):
        br.Robot.from_dict([1.0])
    with pytest.raises(br.ParameterError, match="link_radius"):
        br.Robot.from_dict({**valid_params(), "link_radius": "wide"})
    with pytest.raises(br.ParameterError, match="q_max"):
        br.Robot(**valid_params(), q_min=[0.0] * 3, q_max=[0.0] * 3)
    with pytest.raises(br.ParameterError, match="qd_max"):
        br.Robot(**valid_params(), qd_max=[1.0, 0.0, 1.0])
    with pytest.raises(br.ParameterError, match="q_min"):
        br.Robot(**valid_params(), q_min=[0.0, np.nan, 0.0])
    with pytest.raises(br.ParameterError, match="q_min"):
        br.Robot(**valid_params(), q_min=[0.0, 0.0])


# --- errors ------------------------------------------------------------------------------------


def valid_params():
    return dict(
        lengths=[0.3, 0.25, 0.2],
        masses=[0.5, 0.4, 0.3],
        coms=[0.15, 0.1, 0.1],
        inertias=[0.01, 0.008, 0.005],
    )


@pytest.mark.parametrize("field", ["lengths", "masses", "inertias"])
@pytest.mark.parametrize("bad", [0.0, -0.1, np.nan, np.inf])
def test_bad_parameters_raise_parameter_error_naming_the_field(field, bad):
    params = valid_params()
    params[field][1] = bad
    with pytest.raises(br.ParameterError, match=field):
        br.Robot(**params)


@pytest.mark.parametrize("bad", [-0.01, 0.26, np.nan])
def test_com_outside_its_link_is_a_parameter_error(bad):
    params = valid_params()
    params["coms"][1] = bad
    with pytest.raises(br.ParameterError, match="coms"):
        br.Robot(**params)


def test_other_parameter_errors():
    for field in ["masses", "coms", "inertias"]:
        params = valid_params()
        params[field] = params[field][:2]
        with pytest.raises(br.ParameterError, match=field):
            br.Robot(**params)
    with pytest.raises(br.ParameterError, match="lengths"):
        br.Robot([0.3], [0.5], [0.1], [0.01])
    for kw in ["link_radius", "torque_limit"]:
        with pytest.raises(br.ParameterError, match=kw):
            br.Robot(**valid_params(), **{kw: -1.0})
    for r2 in [0.0, 1.0, np.nan]:
        with pytest.raises(br.ParameterError, match="r2"):
            br.Robot.paper_with_ratio(r2)
    with pytest.raises(br.ParameterError, match="dt"):
        br.simulate(br.Robot.paper(), np.zeros(8), np.zeros((3, 3)), 0.0)
    with pytest.raises(br.ParameterError, match="link"):
        br.Robot.paper().generalized_force(np.zeros(4), 4, 0.1, [1.0, 0.0])


def test_wrong_shapes_raise_shape_error_naming_the_argument(paper):
    q, qd, tau = np.zeros(4), np.zeros(4), np.zeros(3)
    calls = {
        "q": [
            lambda v: paper.mass_matrix(v),
            lambda v: paper.gravity(v),
            lambda v: paper.bias(v, qd),
            lambda v: paper.forward_dynamics(v, qd, tau),
            lambda v: paper.inverse_dynamics(v, qd, qd),
            lambda v: paper.joint_positions(v),
            lambda v: paper.tip(v),
            lambda v: paper.tip_jacobian(v),
            lambda v: paper.tip_velocity(v, qd),
            lambda v: paper.energy(v, qd),
            lambda v: paper.linearize(v, qd, tau),
        ],
        "qd": [
            lambda v: paper.bias(q, v),
            lambda v: paper.forward_dynamics(q, v, tau),
            lambda v: paper.energy(q, v),
        ],
        "tau": [lambda v: paper.forward_dynamics(q, qd, v), lambda v: paper.linearize(q, qd, v)],
        "qdd": [lambda v: paper.inverse_dynamics(q, qd, v)],
    }
    for arg, fns in calls.items():
        k = 3 if arg == "tau" else 4
        wrong = [np.zeros(k - 1), np.zeros(k + 1), np.zeros((k, 1)), np.zeros((1, k)), 1.0, []]
        for fn in fns:
            fn(np.zeros(k))
            for bad in wrong:
                with pytest.raises(br.ShapeError, match=f"`{arg}`"):
                    fn(bad)
            with pytest.raises(br.NonFiniteError, match=f"`{arg}`"):
                fn(np.full(k, np.nan))
    x0 = np.zeros(8)
    for bad in [np.zeros(7), np.zeros((1, 8))]:
        with pytest.raises(br.ShapeError, match="`x0`"):
            br.simulate(paper, bad, np.zeros((2, 3)), 1e-3)
    for bad in [np.zeros(3), np.zeros((2, 4)), np.zeros((2, 3, 1))]:
        with pytest.raises(br.ShapeError, match="`tau`"):
            br.simulate(paper, x0, bad, 1e-3)
    with pytest.raises(br.NonFiniteError, match="`tau`"):
        br.simulate(paper, x0, np.array([[0.0, np.inf, 0.0]]), 1e-3)
    assert issubclass(br.ShapeError, ValueError) and issubclass(br.NonFiniteError, ValueError)
    assert issubclass(br.ParameterError, ValueError) and issubclass(br.SolverError, RuntimeError)
