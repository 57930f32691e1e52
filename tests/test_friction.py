"""Joint viscous damping and Coulomb friction: one law in the Rust dynamics, the CasADi model,
the exported URDF/MJCF, checked against Pinocchio and MuJoCo."""

import casadi as ca
import mujoco
import numpy as np
import pinocchio as pin
import pytest

import brachiation as br
from brachiation._core import FRICTION_SMOOTHING
from brachiation.symbolic import SymbolicRobot

Q0 = [-2.35, 0.0, -1.55, 0.0]


def rough(robot, b=(0.01, 0.05, 0.04, 0.03), c=(0.02, 0.1, 0.08, 0.06)):
    d = robot.to_dict()
    n = robot.n
    d.update(damping=list(b)[:n], friction=list(c)[:n])
    return br.Robot.from_dict(d)


ROBOTS = {"paper": rough(br.Robot.paper()), "reversed": rough(br.Robot.paper()).reversed()}


def friction_force(robot, qd):
    return -robot.damping * qd - robot.friction * np.tanh(qd / FRICTION_SMOOTHING)


def states(robot, count, seed, speed=8.0):
    rng = np.random.default_rng(seed)
    for _ in range(count):
        q = np.r_[rng.uniform(-3.0, 1.0), rng.uniform(-2.5, 2.5, robot.n - 1)]
        qd = rng.uniform(-speed, speed, robot.n)
        tau = rng.uniform(-5.0, 5.0, robot.n - 1)
        yield q, qd, tau


def test_defaults_are_zero_and_bad_values_name_the_field():
    r = br.Robot.paper()
    np.testing.assert_array_equal(r.damping, 0.0)
    np.testing.assert_array_equal(r.friction, 0.0)
    assert rough(r) != r and br.Robot.from_dict(rough(r).to_dict()) == rough(r)
    with pytest.raises(br.ParameterError, match="damping"):
        br.Robot(r.lengths, r.masses, r.coms, r.inertias, damping=[-1.0, 0, 0, 0])
    with pytest.raises(br.ParameterError, match="friction"):
        br.Robot(r.lengths, r.masses, r.coms, r.inertias, friction=[0.0, 0.0])


def test_reversal_keeps_the_grip_bearing_and_reverses_the_joints():
    r = rough(br.Robot.paper())
    rev = r.reversed()
    np.testing.assert_array_equal(rev.damping, [0.01, 0.03, 0.04, 0.05])
    assert rev.reversed() == r


@pytest.mark.parametrize("name", ROBOTS)
def test_rust_and_casadi_agree(name):
    robot = ROBOTS[name]
    sym = SymbolicRobot(robot)
    q, qd, tau = ca.SX.sym("q", 4), ca.SX.sym("qd", 4), ca.SX.sym("tau", 3)
    fd = ca.Function("fd", [q, qd, tau], [sym.forward_dynamics(q, qd, tau)])
    qdd = ca.SX.sym("qdd", 4)
    idyn = ca.Function("id", [q, qd, qdd], [sym.inverse_dynamics(q, qd, qdd)])
    for x in (8.0, 0.02):  # sliding and inside the smoothing band
        for qv, qdv, tv in states(robot, 10, seed=1, speed=x):
            a = robot.forward_dynamics(qv, qdv, tv)
            np.testing.assert_allclose(fd(qv, qdv, tv).full().ravel(), a, rtol=1e-10, atol=1e-10)
            np.testing.assert_allclose(
                idyn(qv, qdv, a).full().ravel(), np.r_[0.0, tv], rtol=1e-9, atol=1e-9
            )


def test_friction_changes_the_dynamics_by_exactly_its_force():
    r0, r = br.Robot.paper(), ROBOTS["paper"]
    for q, qd, tau in states(r, 5, seed=2):
        m = r.mass_matrix(q)
        np.testing.assert_allclose(
            m @ (r.forward_dynamics(q, qd, tau) - r0.forward_dynamics(q, qd, tau)),
            friction_force(r, qd),
            atol=1e-10,
        )


def test_linearisation_includes_friction():
    r = ROBOTS["paper"]
    for q, qd, tau in states(r, 5, seed=3, speed=0.02):
        a, _ = r.linearize(q, qd, tau)
        h = 1e-7
        for j in range(4):
            e = np.zeros(4)
            e[j] = h
            fd = (r.forward_dynamics(q, qd + e, tau) - r.forward_dynamics(q, qd - e, tau)) / (2 * h)
            np.testing.assert_allclose(a[4:, 4 + j], fd, rtol=1e-5, atol=1e-5)


@pytest.mark.parametrize("name", ROBOTS)
def test_pinocchio_matches_with_friction(name):
    robot = ROBOTS[name]
    model = pin.buildModelFromXML(robot.to_urdf())
    model.gravity.linear = np.array([0.0, -9.81, 0.0])
    data = model.createData()
    np.testing.assert_allclose(model.damping, robot.damping)
    np.testing.assert_allclose(model.friction, robot.friction)
    for q, qd, tau in states(robot, 10, seed=4):
        a = pin.aba(model, data, q, qd, np.r_[0.0, tau] + friction_force(robot, qd))
        np.testing.assert_allclose(a, robot.forward_dynamics(q, qd, tau), rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("name", ROBOTS)
def test_mujoco_matches_with_damping_and_sliding_friction(name):
    robot = ROBOTS[name]
    model = mujoco.MjModel.from_xml_string(robot.to_mjcf(joint_limits=False))
    data = mujoco.MjData(model)
    np.testing.assert_allclose(model.dof_damping, robot.damping)
    np.testing.assert_allclose(model.dof_frictionloss, robot.friction)
    # MuJoCo's frictionloss is a soft constraint on the joint's acceleration (towards
    # −q̇/timeconst), not a Coulomb law: where its force saturates at ∓c (the joint slides) it
    # is the core's law exactly; elsewhere it may be smaller, even push the other way.
    exact = 0
    for q, qd, tau in states(robot, 20, seed=5, speed=3.0):
        qd = np.sign(qd) * np.maximum(np.abs(qd), 1.0)
        data.qpos[:], data.qvel[:], data.ctrl[:] = q, qd, tau
        mujoco.mj_forward(model, data)
        coulomb = -robot.friction * np.tanh(qd / FRICTION_SMOOTHING)
        if np.allclose(data.qfrc_constraint, coulomb, rtol=1e-12, atol=0):
            a = robot.forward_dynamics(q, qd, tau)
            np.testing.assert_allclose(data.qacc, a, rtol=1e-9, atol=1e-9)
            exact += 1
    assert exact >= 3
    # Damping alone is exact.
    d = robot.to_dict()
    d["friction"] = [0.0] * robot.n
    damped = br.Robot.from_dict(d)
    model = mujoco.MjModel.from_xml_string(damped.to_mjcf(joint_limits=False))
    data = mujoco.MjData(model)
    for q, qd, tau in states(robot, 10, seed=6):
        data.qpos[:], data.qvel[:], data.ctrl[:] = q, qd, tau
        mujoco.mj_forward(model, data)
        np.testing.assert_allclose(
            data.qacc, damped.forward_dynamics(q, qd, tau), rtol=1e-9, atol=1e-9
        )


def test_a_plant_with_friction_is_a_realistic_mismatch():
    robot = br.Robot.paper()
    plan = br.plan(robot, Q0, (0.8, 0.0))
    run = br.track(robot, plan, plant=ROBOTS["paper"], grasp=br.Bar((0.8, 0.0)))
    assert run.grasp.caught and np.abs(run.final_tip_error).max() < 0.02
    free = br.track(robot, plan)
    assert run.energy_abs > free.energy_abs  # friction costs actuator work
