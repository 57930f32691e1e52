"""URDF/MJCF export: the files load in Pinocchio and MuJoCo and give the core's dynamics."""

from __future__ import annotations

import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest

import brachiation as br
from brachiation.export import FORMATS, export, model_string, replay_in_mujoco
from conftest import general_robot

RTOL = 1e-9
Q1_RANGE = (-1.5 * np.pi, 0.5 * np.pi)
Q_REL = 2.8


def random_robot(n: int, seed: int) -> br.Robot:
    rng = np.random.default_rng(seed)
    lengths = rng.uniform(0.1, 0.6, n)
    masses = rng.uniform(0.1, 1.0, n)
    coms = rng.uniform(0.05, 0.95, n) * lengths
    inertias = masses * lengths**2 * rng.uniform(0.02, 0.15, n)
    return br.Robot(
        lengths,
        masses,
        coms,
        inertias,
        link_radius=rng.uniform(0.005, 0.04),
        torque_limit=rng.uniform(1.0, 10.0),
    )


ROBOTS = {
    "paper": br.Robot.paper(),
    "ratio0.3": br.Robot.paper_with_ratio(0.3),
    "n2": random_robot(2, 1),
    "n3": random_robot(3, 2),
    "n5": random_robot(5, 3),
    "n5-reversed": random_robot(5, 4).reversed(),
    # General chains: rotated joint frames, off-axis COMs and tip, armature, mixed actuation
    # with a limit per joint, another gravity.
    "g2": general_robot(np.random.default_rng(21), 2, g=7.0),
    "g3": general_robot(np.random.default_rng(22), 3, g=9.81),
    "g6": general_robot(np.random.default_rng(23), 6, g=3.7),
    "g6-reversed": general_robot(np.random.default_rng(24), 6).reversed(),
}


def random_states(robot: br.Robot, count: int, seed: int):
    """States strictly inside the joint ranges (where MuJoCo's limits are inactive)."""
    rng = np.random.default_rng(seed)
    n = robot.n
    for _ in range(count):
        q = np.r_[rng.uniform(*Q1_RANGE), rng.uniform(-Q_REL, Q_REL, n - 1)] * 0.99
        qd = rng.uniform(-8.0, 8.0, n)
        tau = rng.uniform(-1.0, 1.0, robot.n_actuated) * robot.torque_limit
        yield q, qd, tau


def full_torque(robot, tau) -> np.ndarray:
    """Bτ (n,): the actuated joints' torques at their joints, zero at the passive ones."""
    u = np.zeros(robot.n)
    u[np.flatnonzero(robot.actuated)] = tau
    return u


def pin_model(robot: br.Robot):
    """The URDF in Pinocchio, with the robot's gravity and armature (URDF has no standard
    armature element: the file's ``drake:rotor_inertia`` is Drake's, which Pinocchio skips)."""
    model = pin.buildModelFromXML(robot.to_urdf())
    model.gravity.linear = np.array([0.0, -robot.g, 0.0])
    model.armature = np.asarray(robot.armature, dtype=float)
    return model, model.createData()


def mj_model(robot: br.Robot, **kw):
    model = mujoco.MjModel.from_xml_string(robot.to_mjcf(**kw))
    return model, mujoco.MjData(model)


def rel_err(a, b) -> float:
    return float(np.abs(np.asarray(a) - np.asarray(b)).max() / max(np.abs(b).max(), 1.0))


# ---------------------------------------------------------------------------------------------
# The files are valid XML and say what the robot is.


@pytest.mark.parametrize("name", ROBOTS)
def test_urdf_structure(name):
    robot = ROBOTS[name]
    n = robot.n
    root = ET.fromstring(robot.to_urdf())
    assert root.tag == "robot"
    joints = [j for j in root.findall("joint") if j.get("type") == "revolute"]
    assert [j.get("name") for j in joints] == [f"joint{i}" for i in range(1, n + 1)]
    limits = iter(robot.torque_limit)
    for i, j in enumerate(joints):
        assert j.find("axis").get("xyz") == "0 0 1"
        lim = j.find("limit")
        assert float(lim.get("effort")) == (next(limits) if robot.actuated[i] else 0.0)
        xyz = [float(v) for v in j.find("origin").get("xyz").split()]
        x, y, alpha = robot.placements[i]
        assert xyz == [x, y, 0.0]
        rpy = [float(v) for v in j.find("origin").get("rpy").split()]
        assert rpy == [0.0, 0.0, alpha]
    actuated = [t.find("joint").get("name") for t in root.findall("transmission")]
    assert actuated == [f"joint{i + 1}" for i in range(n) if robot.actuated[i]]
    links = {link.get("name"): link for link in root.findall("link")}
    for i in range(n):
        inertial = links[f"link{i + 1}"].find("inertial")
        assert float(inertial.find("mass").get("value")) == robot.masses[i]
        cx, cy, cz = (float(v) for v in inertial.find("origin").get("xyz").split())
        assert [cx, cy, cz] == [*robot.coms[i], 0.0]
        assert float(inertial.find("inertia").get("izz")) == robot.inertias[i]


@pytest.mark.parametrize("name", ROBOTS)
def test_mjcf_structure(name):
    robot = ROBOTS[name]
    n = robot.n
    root = ET.fromstring(robot.to_mjcf())
    assert root.tag == "mujoco"
    model, _ = mj_model(robot)
    assert (model.nq, model.nv, model.nu) == (n, n, robot.n_actuated)
    np.testing.assert_array_equal(model.opt.gravity, [0.0, -robot.g, 0.0])
    assert model.opt.timestep == 1e-3
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_RK4
    assert model.opt.disableflags & mujoco.mjtDisableBit.mjDSBL_CONTACT
    np.testing.assert_array_equal(model.jnt_type, [mujoco.mjtJoint.mjJNT_HINGE] * n)
    np.testing.assert_array_equal(model.jnt_axis, np.tile([0.0, 0.0, 1.0], (n, 1)))
    # Motors drive the actuated joints in chain order (for rods 2..n, ids 1..n-1), gear 1,
    # each ±its torque limit; a passive joint has none.
    np.testing.assert_array_equal(model.actuator_trnid[:, 0], np.flatnonzero(robot.actuated))
    np.testing.assert_array_equal(model.actuator_gear[:, 0], np.ones(robot.n_actuated))
    np.testing.assert_array_equal(
        model.actuator_ctrlrange, np.c_[-robot.torque_limit, robot.torque_limit]
    )
    np.testing.assert_array_equal(model.dof_armature, robot.armature)
    for field in ("dof_damping", "dof_frictionloss", "jnt_stiffness"):
        assert not np.any(getattr(model, field)), field
    np.testing.assert_array_equal(model.geom_contype, 0)
    np.testing.assert_array_equal(model.geom_conaffinity, 0)
    np.testing.assert_allclose(model.geom_size[:, 0], robot.link_radius)
    np.testing.assert_allclose(model.jnt_range[0], Q1_RANGE, rtol=1e-15)
    np.testing.assert_array_equal(model.jnt_range[1:], np.tile([-Q_REL, Q_REL], (n - 1, 1)))
    np.testing.assert_array_equal(model.body_mass[1:], robot.masses)
    np.testing.assert_array_equal(model.body_ipos[1:, :2], robot.coms)
    np.testing.assert_array_equal(model.body_pos[1:, :2], np.asarray(robot.placements)[:, :2])
    np.testing.assert_array_equal(model.body_inertia[1:, 2], robot.inertias)


def test_pinocchio_reads_limits():
    robot = br.Robot.paper()
    model, _ = pin_model(robot)
    np.testing.assert_array_equal(model.effortLimit, [0.0, 5.0, 5.0, 5.0])
    np.testing.assert_array_equal(model.velocityLimit, [15.0] * 4)
    np.testing.assert_allclose(model.lowerPositionLimit, [Q1_RANGE[0], -Q_REL, -Q_REL, -Q_REL])
    np.testing.assert_allclose(model.upperPositionLimit, [Q1_RANGE[1], Q_REL, Q_REL, Q_REL])


# ---------------------------------------------------------------------------------------------
# Kinematics and dynamics agree with the core.


@pytest.mark.parametrize("name", ROBOTS)
def test_pinocchio_matches_core(name):
    robot = ROBOTS[name]
    model, data = pin_model(robot)
    tip = model.getFrameId("tip")
    worst_m = worst_a = 0.0
    for q, qd, tau in random_states(robot, 20, seed=10):
        m_pin = pin.crba(model, data, q)
        m_pin = np.triu(m_pin) + np.triu(m_pin, 1).T
        worst_m = max(worst_m, rel_err(m_pin, robot.mass_matrix(q)))
        a_pin = pin.aba(model, data, q, qd, full_torque(robot, tau))
        worst_a = max(worst_a, rel_err(a_pin, robot.forward_dynamics(q, qd, tau)))
        pin.framesForwardKinematics(model, data, q)
        np.testing.assert_allclose(data.oMf[tip].translation[:2], robot.tip(q), atol=1e-13)
        assert abs(data.oMf[tip].translation[2]) < 1e-15
    assert worst_m < RTOL, worst_m
    assert worst_a < RTOL, worst_a


@pytest.mark.parametrize("name", ROBOTS)
def test_mujoco_matches_core(name):
    robot = ROBOTS[name]
    model, data = mj_model(robot)
    tip = model.site("tip").id
    n = robot.n
    worst_m = worst_a = 0.0
    for q, qd, tau in random_states(robot, 20, seed=11):
        data.qpos[:], data.qvel[:], data.ctrl[:] = q, qd, tau
        mujoco.mj_forward(model, data)
        assert data.nefc == 0  # no limit or contact constraint inside the range
        m_mj = np.zeros((n, n))
        mujoco.mj_fullM(model, data, m_mj)
        worst_m = max(worst_m, rel_err(m_mj, robot.mass_matrix(q)))
        worst_a = max(worst_a, rel_err(data.qacc, robot.forward_dynamics(q, qd, tau)))
        np.testing.assert_allclose(data.site_xpos[tip][:2], robot.tip(q), atol=1e-13)
    assert worst_m < RTOL, worst_m
    assert worst_a < RTOL, worst_a


def test_unlimited_mjcf_has_no_ranges():
    robot = br.Robot.paper()
    model, data = mj_model(robot, joint_limits=False)
    assert not np.any(model.jnt_limited)
    # Far outside the ranges the unlimited model still has the core's dynamics.
    q, qd, tau = np.array([2.5, 3.0, -3.0, 3.1]), np.ones(4), np.array([1.0, -2.0, 3.0])
    data.qpos[:], data.qvel[:], data.ctrl[:] = q, qd, tau
    mujoco.mj_forward(model, data)
    assert data.nefc == 0
    assert rel_err(data.qacc, robot.forward_dynamics(q, qd, tau)) < RTOL


def test_mjcf_options():
    robot = br.Robot.paper()
    model, _ = mj_model(robot, timestep=2e-3, integrator="implicitfast", name="arm")
    assert model.opt.timestep == 2e-3
    assert model.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert ET.fromstring(robot.to_mjcf(name="arm")).get("model") == "arm"
    assert ET.fromstring(robot.to_urdf(name="arm")).get("name") == "arm"


def test_zero_radius_robot_loads():
    robot = br.Robot([0.3, 0.4], [0.5, 0.6], [0.1, 0.2], [0.01, 0.02], link_radius=0.0)
    model, _ = mj_model(robot)
    assert model.ngeom == 0
    pin_model(robot)


# ---------------------------------------------------------------------------------------------
# Errors.


def test_bad_options_raise_value_errors_naming_them():
    robot = br.Robot.paper()
    with pytest.raises(br.ParameterError, match="integrator"):
        robot.to_mjcf(integrator="rk45")
    with pytest.raises(br.ParameterError, match="timestep"):
        robot.to_mjcf(timestep=0.0)
    with pytest.raises(br.ParameterError, match="timestep"):
        robot.to_mjcf(timestep=float("nan"))
    with pytest.raises(br.ParameterError, match="name"):
        robot.to_urdf(name='x" onload="')
    with pytest.raises(TypeError, match="positional"):
        robot.to_mjcf(0.001)  # options are keyword-only


def test_export_writes_files(tmp_path):
    robot = br.Robot.paper()
    for fmt in FORMATS:
        path = export(robot, fmt, tmp_path / f"robot.{fmt}")
        assert path.read_text(encoding="utf-8") == model_string(robot, fmt)
    mujoco.MjModel.from_xml_path(str(tmp_path / "robot.mjcf"))
    pin.buildModelFromUrdf(str(tmp_path / "robot.urdf"))
    with pytest.raises(ValueError, match="fmt"):
        export(robot, "sdf", tmp_path / "robot.sdf")
    assert not (tmp_path / "robot.sdf").exists()


def test_replay_rejects_bad_input():
    robot = br.Robot.paper()
    x0 = np.zeros(8)
    with pytest.raises(br.ShapeError, match="x0"):
        replay_in_mujoco(robot, np.zeros(7), np.zeros((3, 3)))
    with pytest.raises(br.ShapeError, match="tau"):
        replay_in_mujoco(robot, x0, np.zeros((3, 4)))
    with pytest.raises(br.NonFiniteError, match="tau"):
        replay_in_mujoco(robot, x0, np.full((3, 3), np.nan))
    with pytest.raises(br.ParameterError, match="tau"):
        replay_in_mujoco(robot, x0, np.full((3, 3), 5.5))
    with pytest.raises(br.ParameterError, match="dt"):
        replay_in_mujoco(robot, x0, np.zeros((3, 3)), dt=-1e-3)


# ---------------------------------------------------------------------------------------------
# Cross-validation: MuJoCo replays the core's trajectories.

Q0 = np.array([-2.35, 0.0, -1.55, 0.0])


def pd_swing(robot: br.Robot, seconds: float = 2.0, dt: float = 1e-3):
    """A closed-loop swing in the core: PD on the relative joints toward a moving arm shape,
    torques saturated at the limit. Returns (states (K+1, 2n), torques (K, n-1))."""
    n = robot.n
    x = np.r_[Q0, np.zeros(n)]
    shape0 = Q0[1:]
    states, taus = [x], []
    for k in range(round(seconds / dt)):
        t = k * dt
        goal = shape0 + np.array([0.8, 0.5, -0.8]) * np.sin([3 * t, 2 * t, 3 * t])
        tau = np.clip(-20.0 * (x[1:n] - goal) - 2.0 * x[n + 1 :], -5.0, 5.0)
        x = br.simulate(robot, x, tau[None], dt)[1]
        states.append(x)
        taus.append(tau)
    return np.array(states), np.array(taus)


def test_replay_matches_simulate_closed_loop():
    """2 s at 1 ms of a closed-loop swing from the tracking start pose: MuJoCo (RK4) replaying
    the torques open loop retraces the core's trajectory."""
    robot = br.Robot.paper()
    states, tau = pd_swing(robot)
    # One rollout of all the torques is the same trajectory as the step-by-step loop.
    ref = br.simulate(robot, states[0], tau, 1e-3)
    np.testing.assert_array_equal(ref, states)
    # A real swing (link 1 sweeps > 1.5 rad, torques saturate) within the joint ranges.
    assert np.ptp(ref[:, 0]) > 1.5
    assert np.abs(tau).max() == 5.0
    assert np.all(np.abs(ref[:, 1:4]) < Q_REL)
    got = replay_in_mujoco(robot, states[0], tau, 1e-3)
    assert got.shape == ref.shape == (2001, 8)
    gap = np.abs(got[:, :4] - ref[:, :4]).max()
    assert gap < 1e-9, gap
    # A wrong model would be caught: a 1 % heavier link 2 drifts visibly.
    heavier = br.Robot(robot.lengths, robot.masses * [1, 1.01, 1, 1], robot.coms, robot.inertias)
    assert np.abs(replay_in_mujoco(heavier, states[0], tau, 1e-3)[:, :4] - ref[:, :4]).max() > 1e-4


def test_replay_matches_tracked_run():
    """The paper's tracking swing (plan, then MPC at 1 kHz on the RK4 plant): MuJoCo replaying
    ``run.tau`` from ``run.q[0], run.qd[0]`` retraces ``run.q``."""
    from brachiation.planning import plan

    robot = br.Robot.paper()
    run = br.track(robot, plan(robot, Q0, [0.8, 0.0]), dt=1e-3)
    assert run.status == "ok"
    assert np.abs(run.final_tip_error).max() < 0.02
    assert np.all(np.abs(run.q[:, 1:]) < Q_REL)
    got = replay_in_mujoco(robot, np.r_[run.q[0], run.qd[0]], run.tau, 1e-3)
    assert got.shape == (len(run.t), 8)
    gap = np.abs(got[:, :4] - run.q).max()
    assert gap < 1e-9, gap
    np.testing.assert_allclose(got[:, 4:], run.qd, rtol=0, atol=1e-8)


def test_replay_of_a_general_robot_and_its_per_joint_limits():
    """Joints 1 and 3 actuated, joint 2 passive, armature, rotated frames: MuJoCo replaying the
    torques retraces the core, and a torque past one joint's own limit is refused naming it
    (joint 1's larger limit would allow it)."""
    robot = general_robot(
        np.random.default_rng(31), 3, actuated=[True, False, True], torque_limit=[4.0, 1.0]
    )
    t = np.arange(1000) * 1e-3
    tau = np.c_[0.6 * np.sin(3 * t), 0.4 * np.sin(5 * t)]
    x0 = np.r_[-2.0, 0.3, -0.4, np.zeros(3)]
    ref = br.simulate(robot, x0, tau, 1e-3)
    assert np.ptp(ref[:, 0]) > 0.5
    got = replay_in_mujoco(robot, x0, tau, 1e-3, joint_limits=False)
    assert np.abs(got - ref).max() < 1e-8
    with pytest.raises(br.ParameterError, match=r"joint 3 reaches 1\.5 N·m.* limit 1 N·m"):
        replay_in_mujoco(robot, x0, np.c_[np.zeros(3), np.full(3, 1.5)])
    replay_in_mujoco(robot, x0, np.c_[np.full(3, 3.9), np.zeros(3)])
