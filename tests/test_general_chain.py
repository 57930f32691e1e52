"""The general planar chain (issue 22) against two independent rigid-body libraries.

Random general chains, n = 2…8: joint placements (x, y, α) with rotated frames, off-axis COMs,
armature, any set of actuated joints (joint 1 included), a tip anywhere in the last link's frame
and any gravity. Each robot is rebuilt here, programmatically and not by the project's exporter,
as a Pinocchio model (revolute-z joints placed by SE3(R_z(α), (x, y, 0)), inertia at (cx, cy, 0),
``model.armature``, gravity (0, −g, 0)) and as an MJCF string for MuJoCo (hinges about z, body
``pos``/``euler``, ``inertial pos``/``diaginertia``, joint ``armature``, ``<option gravity>``,
contacts and constraints off). Compared (relative to the oracle's largest entry, ≤ 1e-9): the
mass matrix, the bias, forward and inverse dynamics, tip position and Jacobian, energy, and
``linearize`` against central differences of ``forward_dynamics``. Then identities that need no
oracle: M symmetric positive definite, inverse ∘ forward = Bτ, energy conservation of an unforced
RK4 rollout, and ``reversed()`` describing the same physical chain.

``MAXIMA`` collects the largest relative error per quantity and oracle over the run; run with
``-s`` and ``GENERAL_CHAIN_REPORT=1`` to print them.
"""

import math
import os
from collections import defaultdict

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import brachiation as br
from brachiation.traversal import regrasp_state

SETTINGS = settings(
    max_examples=40,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
TOL = 1e-9
MAXIMA: dict[tuple[str, str], float] = defaultdict(float)


def rel_err(a, b, floor: float = 0.0) -> float:
    """max |a − b| over max |b| (the oracle's scale), or over ``floor`` if larger: the
    quantity's natural scale on this chain, for states where the oracle happens to vanish
    (e.g. the gravity torque of a COM straight below its joint)."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape, (a.shape, b.shape)
    return float(np.max(np.abs(a - b)) / max(float(np.max(np.abs(b))), floor, 1e-300))


def check(quantity: str, oracle: str, ours, theirs, floor: float = 0.0, tol: float = TOL) -> None:
    err = rel_err(ours, theirs, floor)
    MAXIMA[(quantity, oracle)] = max(MAXIMA[(quantity, oracle)], err)
    assert err <= tol, f"{quantity} vs {oracle}: relative error {err:.2e} > {tol:.0e}"


@pytest.fixture(scope="module", autouse=True)
def report():
    yield
    if os.environ.get("GENERAL_CHAIN_REPORT"):
        print("\ncross-check maxima (relative):")
        for (q, o), v in sorted(MAXIMA.items()):
            print(f"  {q:24s} {o:10s} {v:.1e}")


# --- random general chains ----------------------------------------------------------------------


@st.composite
def general_chains(draw, n_min: int = 2, n_max: int = 8, damping: bool = False) -> dict:
    """Parameters of a random general chain (SI units)."""
    n = draw(st.integers(n_min, n_max))

    def floats(lo, hi, k):
        # Dimensions are 0 or at least 0.1 mm: MuJoCo's compiler drops some offsets of 1e-8 m
        # (a site at (0, 1e-8) on a body at the origin lands at 0), hypothesis likes such draws.
        x = st.floats(lo, hi).map(lambda v: 0.0 if abs(v) < 1e-4 else v)
        return np.array(draw(st.lists(x, min_size=k, max_size=k)))

    placements = np.c_[floats(-0.4, 0.4, n), floats(-0.4, 0.4, n), floats(-math.pi, math.pi, n)]
    placements[0, :2] = 0.0  # the grip is the plane's origin
    masses = floats(0.1, 1.5, n)
    coms = np.c_[floats(-0.3, 0.3, n), floats(-0.3, 0.3, n)]
    inertias = floats(1e-3, 0.05, n)
    armature = floats(0.0, 0.02, n) * np.array(
        draw(st.lists(st.booleans(), min_size=n, max_size=n))
    )
    actuated = draw(st.lists(st.booleans(), min_size=n, max_size=n).filter(any))
    tip = floats(-0.4, 0.4, 2)
    g = draw(st.sampled_from([0.0, 1.62, 9.81]) | st.floats(0.0, 20.0))
    limits = floats(0.5, 10.0, sum(actuated))
    params = dict(
        placements=placements,
        masses=masses,
        coms=coms,
        inertias=inertias,
        armature=armature,
        actuated=actuated,
        tip_offset=tip,
        g=g,
        torque_limit=limits,
    )
    if damping:
        params["damping"] = floats(0.0, 0.1, n)
    return params


def build(p: dict) -> br.Robot:
    return br.Robot(
        masses=p["masses"],
        coms=p["coms"],
        inertias=p["inertias"],
        torque_limit=p["torque_limit"],
        damping=p.get("damping"),
        placements=p["placements"],
        tip_offset=p["tip_offset"],
        armature=p["armature"],
        actuated=p["actuated"],
        g=p["g"],
    )


def random_state(data, p: dict):
    n, nu = len(p["masses"]), sum(p["actuated"])

    def vec(bound, k):
        return np.array(data.draw(st.lists(st.floats(-bound, bound), min_size=k, max_size=k)))

    return vec(math.pi, n), vec(3.0, n), vec(5.0, nu)


def scales(p: dict, m: np.ndarray, qd, qdd=None) -> dict:
    """Natural scales of this chain and state (SI): length, force, kinetic and potential energy."""
    length = (
        np.hypot(*p["placements"][:, :2].T).sum()
        + np.hypot(*p["coms"].T).sum()
        + np.hypot(*p["tip_offset"])
    )
    m_max = float(np.abs(m).max())
    rate2 = float(np.max(np.square(qd)))
    acc = 0.0 if qdd is None else float(np.abs(qdd).max())
    weight = p["g"] * p["masses"].sum() * length
    return {
        "length": length,
        "force": m_max * (rate2 + acc) + weight,
        "kinetic": m_max * rate2,
        "potential": weight,
    }


def b_matrix(p: dict) -> np.ndarray:
    """B (n × nu): torque k drives the k-th actuated joint in chain order."""
    act = np.flatnonzero(p["actuated"])
    b = np.zeros((len(p["masses"]), act.size))
    b[act, np.arange(act.size)] = 1.0
    return b


# --- the oracles, built from the parameters -----------------------------------------------------


def rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def pinocchio_model(p: dict):
    """Revolute-z chain: joint i placed at SE3(R_z(α_i), (x_i, y_i, 0)) in its parent joint's
    frame; link i's inertia at (cx, cy, 0) with I_zz the planar inertia; the tip an operational
    frame at (tx, ty, 0) on the last joint."""
    model = pin.Model()
    model.gravity.linear = np.array([0.0, -p["g"], 0.0])
    parent = 0
    for i, (x, y, a) in enumerate(p["placements"]):
        placement = pin.SE3(rz(a), np.array([x, y, 0.0]))
        jid = model.addJoint(parent, pin.JointModelRZ(), placement, f"joint{i + 1}")
        c = np.array([*p["coms"][i], 0.0])
        inertia = pin.Inertia(p["masses"][i], c, np.diag([p["inertias"][i]] * 3))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        parent = jid
    tip = pin.SE3(np.eye(3), np.array([*p["tip_offset"], 0.0]))
    fid = model.addFrame(pin.Frame("tip", parent, tip, pin.FrameType.OP_FRAME))
    model.armature = np.array(p["armature"], dtype=float)
    return model, model.createData(), fid


def mjcf(p: dict) -> str:
    """The chain as nested MuJoCo bodies: body i at ``pos="x y 0" euler="0 0 α"`` (radians) in
    its parent, a hinge about z at its origin, the inertial at (cx, cy, 0), the tip a site."""

    def num(x) -> str:
        return repr(float(x))  # the shortest round-trip decimal: the same double in MuJoCo

    n = len(p["masses"])
    tx, ty = p["tip_offset"]
    body = f'<site name="tip" pos="{num(tx)} {num(ty)} 0"/>'
    for i in reversed(range(n)):
        x, y, a = p["placements"][i]
        inertia = num(p["inertias"][i])
        cx, cy = p["coms"][i]
        body = (
            f'<body name="link{i + 1}" pos="{num(x)} {num(y)} 0" euler="0 0 {num(a)}">'
            f'<joint name="q{i + 1}" type="hinge" axis="0 0 1" damping="0" '
            f'armature="{num(p["armature"][i])}"/>'
            f'<inertial pos="{num(cx)} {num(cy)} 0" mass="{num(p["masses"][i])}" '
            f'diaginertia="{inertia} {inertia} {inertia}"/>{body}</body>'
        )
    return (
        '<mujoco model="general_chain"><compiler angle="radian"/>'
        f'<option gravity="0 {num(-p["g"])} 0">'
        '<flag contact="disable" constraint="disable" energy="enable"/></option>'
        f"<worldbody>{body}</worldbody></mujoco>"
    )


def mujoco_model(p: dict):
    model = mujoco.MjModel.from_xml_string(mjcf(p))
    return model, mujoco.MjData(model)


def mj_state(model, data, q, qd, qfrc=None) -> None:
    mujoco.mj_resetData(model, data)
    data.qpos[:] = q
    data.qvel[:] = qd
    if qfrc is not None:
        data.qfrc_applied[:] = qfrc
    mujoco.mj_forward(model, data)


def mj_mass_matrix(model, data) -> np.ndarray:
    m = np.zeros((model.nv, model.nv))
    try:
        mujoco.mj_fullM(model, data, m)  # MuJoCo ≥ 3.4
    except TypeError:
        mujoco.mj_fullM(model, m, data.qM)
    return m


def sym(m: np.ndarray) -> np.ndarray:
    """Pinocchio's crba fills the upper triangle only."""
    return np.triu(m) + np.triu(m, 1).T


# --- cross-checks -------------------------------------------------------------------------------


@SETTINGS
@given(p=general_chains(), data=st.data())
def test_dynamics_match_pinocchio_and_mujoco(p, data):
    robot = build(p)
    model, pdata, _ = pinocchio_model(p)
    mj, mjd = mujoco_model(p)
    b = b_matrix(p)
    n = robot.n
    assert robot.n_actuated == b.shape[1] and robot.actuated == list(p["actuated"])
    for _ in range(3):
        q, qd, tau = random_state(data, p)
        qdd_any = np.array(data.draw(st.lists(st.floats(-10, 10), min_size=n, max_size=n)))
        u = b @ tau
        m = robot.mass_matrix(q)
        sc = scales(p, m, qd)
        force = sc["force"]
        force_id = scales(p, m, qd, qdd_any)["force"]
        qdd = robot.forward_dynamics(q, qd, tau)
        # An acceleration scale: the largest input force over the largest inertia.
        acc = (force + np.abs(tau).max(initial=0.0)) / np.abs(m).max()
        zero = np.zeros(n)

        check("M", "pinocchio", m, sym(pin.crba(model, pdata, q)))
        check("bias", "pinocchio", robot.bias(q, qd), pin.rnea(model, pdata, q, qd, zero), force)
        grav = pin.computeGeneralizedGravity(model, pdata, q)
        check("gravity", "pinocchio", robot.gravity(q), grav, sc["potential"])
        check("forward dynamics", "pinocchio", qdd, pin.aba(model, pdata, q, qd, u), acc)
        inv = pin.rnea(model, pdata, q, qd, qdd_any)
        check(
            "inverse dynamics", "pinocchio", robot.inverse_dynamics(q, qd, qdd_any), inv, force_id
        )

        mj_state(mj, mjd, q, qd, u)
        check("M", "mujoco", m, mj_mass_matrix(mj, mjd))
        check("bias", "mujoco", robot.bias(q, qd), mjd.qfrc_bias, force)
        check("forward dynamics", "mujoco", qdd, mjd.qacc, acc)
        mjd.qacc[:] = qdd_any
        mujoco.mj_inverse(mj, mjd)
        inv = mjd.qfrc_inverse
        check("inverse dynamics", "mujoco", robot.inverse_dynamics(q, qd, qdd_any), inv, force_id)


@SETTINGS
@given(p=general_chains(), data=st.data())
def test_kinematics_and_energy_match_pinocchio_and_mujoco(p, data):
    robot = build(p)
    model, pdata, fid = pinocchio_model(p)
    mj, mjd = mujoco_model(p)
    n = robot.n
    for _ in range(3):
        q, qd, _ = random_state(data, p)
        sc = scales(p, robot.mass_matrix(q), qd)
        length = sc["length"]
        pin.framesForwardKinematics(model, pdata, q)
        check("tip", "pinocchio", robot.tip(q), pdata.oMf[fid].translation[:2], length)
        joints = np.array([pdata.oMi[i + 1].translation[:2] for i in range(n)])
        check("joint positions", "pinocchio", robot.joint_positions(q)[:n], joints, length)
        jac = pin.computeFrameJacobian(model, pdata, q, fid, pin.LOCAL_WORLD_ALIGNED)
        check("tip Jacobian", "pinocchio", robot.tip_jacobian(q), jac[:2], length)
        kin, pot = robot.energy(q, qd)
        # Pinocchio's kinetic energy is ½ q̇ᵀ(M_links + armature)q̇, as ours.
        kin_pin = pin.computeKineticEnergy(model, pdata, q, qd)
        check("kinetic energy", "pinocchio", kin, kin_pin, sc["kinetic"])
        # Both potentials are Σ m_i g y_i with the reference at the grip (the world origin).
        pot_pin = pin.computePotentialEnergy(model, pdata, q)
        check("potential energy", "pinocchio", pot, pot_pin, sc["potential"])

        mj_state(mj, mjd, q, qd)
        check("tip", "mujoco", robot.tip(q), mjd.site("tip").xpos[:2], length)
        joints = mjd.xanchor[:, :2]
        check("joint positions", "mujoco", robot.joint_positions(q)[:n], joints, length)
        jacp = np.zeros((3, n))
        mujoco.mj_jacSite(mj, mjd, jacp, None, mj.site("tip").id)
        check("tip Jacobian", "mujoco", robot.tip_jacobian(q), jacp[:2], length)
        speed = length * np.abs(qd).max()
        check("tip velocity", "mujoco", robot.tip_velocity(q, qd), jacp[:2] @ qd, speed)
        # MuJoCo's energy = [potential, kinetic] (world origin = grip; armature included).
        check("potential energy", "mujoco", pot, mjd.energy[0], sc["potential"])
        check("kinetic energy", "mujoco", kin, mjd.energy[1], sc["kinetic"])


def central_jacobian(f, x: np.ndarray, h: float) -> np.ndarray:
    """Fourth-order central differences (five-point stencil): error O(h⁴), so that h = 2.5e-4
    leaves truncation ~h⁴·f⁽⁵⁾ and round-off ~ε|f|/h ≈ 1e-12 of the scale (h = 1e-3 left
    1.2e-9 on a 2-link chain with a 1.2e-3 kg·m² link)."""
    cols = []
    for k in range(x.size):
        e = np.zeros_like(x)
        e[k] = h
        cols.append((f(x - 2 * e) - 8 * f(x - e) + 8 * f(x + e) - f(x + 2 * e)) / (12 * h))
    return np.column_stack(cols)


@SETTINGS
@given(p=general_chains(damping=True), data=st.data())
def test_linearize_matches_central_differences(p, data):
    robot = build(p)
    n, nu = robot.n, robot.n_actuated
    q, qd, tau = random_state(data, p)
    a, b = robot.linearize(q, qd, tau)
    assert a.shape == (2 * n, 2 * n) and b.shape == (2 * n, nu)
    x = np.r_[q, qd]

    def f_x(x):
        return np.r_[x[n:], robot.forward_dynamics(x[:n], x[n:], tau)]

    def f_u(u):
        return np.r_[qd, robot.forward_dynamics(q, qd, u)]

    check("linearize A", "central FD", a, central_jacobian(f_x, x, 2.5e-4))
    check("linearize B", "central FD", b, central_jacobian(f_u, tau, 2.5e-4))


# --- identities ---------------------------------------------------------------------------------


@SETTINGS
@given(p=general_chains(damping=True), data=st.data())
def test_mass_matrix_spd_and_inverse_of_forward(p, data):
    robot = build(p)
    b = b_matrix(p)
    for _ in range(3):
        q, qd, tau = random_state(data, p)
        m = robot.mass_matrix(q)
        np.testing.assert_array_equal(m, m.T)
        assert np.linalg.eigvalsh(m).min() > 0
        qdd = robot.forward_dynamics(q, qd, tau)
        # inverse(forward(τ)) = Bτ: zero on the passive joints, τ on the motors.
        f = robot.inverse_dynamics(q, qd, qdd)
        scale = 1.0 + np.abs(m @ qdd).max() + np.abs(robot.bias(q, qd)).max()
        assert np.abs(f - b @ tau).max() <= 1e-12 * scale


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(p=general_chains(), data=st.data())
def test_unforced_rollout_conserves_energy(p, data):
    robot = build(p)
    n = robot.n
    q, qd, _ = random_state(data, p)
    qd = 0.3 * qd
    # The scale: the chain's largest possible potential swing plus the start's kinetic energy.
    reach = np.hypot(p["coms"][:, 0], p["coms"][:, 1]) + np.hypot(
        p["placements"][:, 0], p["placements"][:, 1]
    )
    scale = robot.g * p["masses"].sum() * reach.sum() + robot.energy(q, qd)[0] + 1e-3

    def drift(dt):
        steps = round(0.5 / dt)
        xs = br.simulate(robot, np.r_[q, qd], np.zeros((steps, robot.n_actuated)), dt)
        energy = np.array([sum(robot.energy(x[:n], x[n:])) for x in xs])
        return np.abs(energy - energy[0]).max() / scale

    # Energy is conserved up to RK4's own error, which is 4th order in the step: halving the
    # step divides the drift by ~16 (dynamics inconsistent with the energy would not converge),
    # unless it is already at round-off.
    coarse, fine = drift(1e-3), drift(5e-4)
    assert coarse < 1e-4, f"energy drift {coarse:.1e} of the scale"
    assert fine < 1e-10 or fine < coarse / 8, f"drift {coarse:.1e} → {fine:.1e}: not 4th order"


@SETTINGS
@given(p=general_chains(damping=True), data=st.data())
def test_reversed_chain_is_the_same_physical_chain(p, data):
    robot = build(p)
    rev = robot.reversed()
    assert rev.n == robot.n
    np.testing.assert_allclose(rev.reversed().placements, robot.placements, atol=1e-15)
    mass = p["masses"].sum()
    for _ in range(3):
        q, qd, _ = random_state(data, p)
        q2, qd2 = regrasp_state(q, qd)
        pts = robot.joint_positions(q)
        tip = pts[-1]
        # Reversed: [old tip, joint n, …, joint 2, grip], in a frame whose origin is the old tip.
        np.testing.assert_allclose(rev.joint_positions(q2), pts[::-1] - tip, atol=1e-13)
        # The old grip, now the tip, moves relative to the old tip as minus the old tip's velocity.
        np.testing.assert_allclose(
            rev.tip_velocity(q2, qd2), -np.asarray(robot.tip_velocity(q, qd)), atol=1e-12
        )
        # Kinetic energy is the same only seen from the same frame: with the tip at rest (a
        # catch), the reversed chain's fixed grip is the original's resting tip.
        jac = robot.tip_jacobian(q)
        qd = qd - np.linalg.pinv(jac) @ (jac @ qd)
        q2, qd2 = regrasp_state(q, qd)
        kin, pot = robot.energy(q, qd)
        kin2, pot2 = rev.energy(q2, qd2)
        # The new joint 1 keeps the grip's armature a_1 (by design), now turning at Σq̇.
        a1 = p["armature"][0]
        assert rev.armature[0] == a1
        kin += 0.5 * a1 * (qd2[0] ** 2 - qd[0] ** 2)
        assert kin2 == pytest.approx(kin, rel=1e-12, abs=1e-13)
        # The potential's reference moves from the grip to the old tip: V' = V − m g y_tip.
        assert pot2 == pytest.approx(pot - mass * robot.g * tip[1], rel=1e-12, abs=1e-12)
