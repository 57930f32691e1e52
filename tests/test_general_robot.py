"""Plan, verify, track, catch, save and draw with a general robot, end to end.

The robot leaves every special case of the paper's rods: rotated joint frames, COMs off the
link axes, armature, a tip off the last link's axis, joint 2 passive between the actuated
joints 1 and 3, and a torque limit per joint (6 N·m on joint 1, 0.8 N·m on joint 3). Anything
that still assumed ``tau`` columns for joints 2…n, one scalar torque limit, rods from joint to
joint or ``q = (−π/2, 0, …)`` as the hanging pose fails here.
"""

import math

import matplotlib
import numpy as np
import pytest

import brachiation as br
from brachiation import chain, player, plots
from brachiation.planning import Planner, freefall_time
from brachiation.planning.guesses import final_pose, ik
from brachiation.planning.limits import state_bounds

matplotlib.use("Agg")

TARGET = (0.45, 0.0)
LIMITS = (6.0, 0.8)


def general_3link(**kw) -> br.Robot:
    params = {
        "placements": [[0.0, 0.0, 0.4], [0.3, 0.06, -0.7], [0.25, -0.05, 0.9]],
        "tip_offset": [0.22, 0.04],
        "masses": [0.9, 0.6, 0.4],
        "coms": [[0.12, 0.03], [0.1, -0.04], [0.08, 0.02]],
        "inertias": [0.012, 0.008, 0.004],
        "armature": [0.01, 0.004, 0.015],
        "actuated": [True, False, True],
        "torque_limit": list(LIMITS),
    }
    return br.Robot(**{**params, **kw})


@pytest.fixture(scope="module")
def robot() -> br.Robot:
    return general_3link()


@pytest.fixture(scope="module")
def q0(robot) -> np.ndarray:
    """Tilted back from the hanging pose by 0.6 rad at the grip."""
    return chain.hanging_pose(robot) + np.array([-0.6, 0.0, 0.0])


@pytest.fixture(scope="module")
def swing(robot, q0):
    return br.plan(robot, q0, TARGET, method="paper")  # its accelerations are per knot


@pytest.fixture(scope="module")
def mpc_run(robot, swing):
    return br.track(robot, swing, controller=br.MPC(robot))


def test_the_planner_bounds_each_actuated_joint_by_its_own_limit(robot, swing):
    p = swing
    assert p.success and not p.failures
    assert p.tau.shape == (p.N + 1, 2)
    _, _, _, tau_max = state_bounds(robot)
    np.testing.assert_array_equal(tau_max, LIMITS)
    peak = np.abs(p.tau).max(axis=0)
    assert np.all(peak <= np.asarray(LIMITS) + 1e-6)
    # Joint 3's bound is active; joint 1 goes past it (measured 1.41 N·m), within its own.
    assert peak[1] == pytest.approx(LIMITS[1], abs=1e-5)
    assert peak[0] > 1.2
    assert np.linalg.norm(robot.tip(p.q[-1]) - TARGET) < 1e-6
    assert np.linalg.norm(robot.tip_velocity(p.q[-1], p.qd[-1])) < 1e-6
    # The independent check refuses joint 3 past its limit, though joint 1's would allow it.
    over = p.tau.copy()
    over[:, 1] *= 1.1
    bad = br.Plan(t=p.t, q=p.q, qd=p.qd, tau=over, robot=robot, target=p.target)
    assert any("bounds violated" in f for f in Planner(robot).check(bad))
    assert not Planner(robot).check(p)


def test_the_torques_drive_joints_1_and_3(robot, swing):
    """The inverse dynamics of the transcription's accelerations: the plan's torques at joints
    1 and 3 and no force at the passive joint 2; the energy is their work."""
    p = swing
    h = np.diff(p.t)[:, None]
    qdd = np.diff(p.qd, axis=0) / h
    needed = np.array(
        [robot.inverse_dynamics(a, b, c) for a, b, c in zip(p.q[:-1], p.qd[:-1], qdd, strict=True)]
    )
    np.testing.assert_allclose(needed[:, [0, 2]], p.tau[:-1], rtol=0, atol=1e-8)
    np.testing.assert_allclose(needed[:, 1], 0.0, rtol=0, atol=1e-8)
    work = p.tau[:-1] * np.diff(p.q[:, [0, 2]], axis=0)
    assert p.energy == pytest.approx(work.sum(), abs=1e-12)
    assert p.energy_abs == pytest.approx(np.abs(work).sum(), abs=1e-12)
    assert abs(p.energy) > 0.1


def test_the_swing_time_is_twice_the_passive_freefall(robot, q0, swing):
    t_ff = freefall_time(robot, q0, TARGET)
    assert swing.T == pytest.approx(2 * t_ff, abs=1e-12)
    # The passive robot's tip (the core's kinematics) crosses x_mid at t_ff.
    x_mid = 0.5 * (robot.tip(q0)[0] + TARGET[0])
    steps = int(t_ff / 1e-4)
    xs = br.simulate(robot, np.r_[q0, np.zeros(3)], np.zeros((steps + 1, 2)), 1e-4)
    x_tip = np.array([robot.tip(x[:3])[0] for x in xs[steps : steps + 2]])
    assert x_tip[0] <= x_mid + 1e-9 and x_tip[1] >= x_mid - 1e-9


def test_the_guesses_reach_the_target_on_the_general_chain(robot, q0):
    q, err = ik(robot, np.asarray(TARGET), q0)
    assert err < 1e-9
    np.testing.assert_allclose(robot.tip(q), TARGET, atol=1e-9)
    qf = final_pose(robot, (), 0.01, q0, TARGET)
    np.testing.assert_allclose(robot.tip(qf), TARGET, atol=1e-9)


def test_the_plan_file_keeps_the_general_robot(robot, swing, tmp_path):
    back = br.Plan.load(swing.save(tmp_path / "g.npz"))
    assert back.robot == robot and back.robot.actuated == [True, False, True]
    np.testing.assert_array_equal(back.tau, swing.tau)
    np.testing.assert_array_equal(back.R1, 10.0 * np.eye(2))


@pytest.mark.parametrize("name", ["mpc", "tvlqr"])
def test_mpc_and_tvlqr_track_it_within_the_per_joint_limits(robot, swing, mpc_run, name):
    run = mpc_run if name == "mpc" else br.track(robot, swing, controller=br.TVLQR(robot, swing))
    assert run.status == "ok" and run.fallbacks == 0
    assert run.tau.shape == (round(swing.T / 0.001), 2)
    # Measured: MPC 7.2 mm, TVLQR 3.4 mm from the bar at T; open loop 32 mm.
    assert np.linalg.norm(run.final_tip_error) < 0.012
    assert np.all(np.abs(run.tau) <= np.asarray(LIMITS))
    ol = br.track(robot, swing, controller=br.OpenLoop())
    assert np.linalg.norm(ol.final_tip_error) > 2 * np.linalg.norm(run.final_tip_error)
    # The run's energy is the work of joints 1 and 3.
    work = run.tau * np.diff(run.q[:, [0, 2]], axis=0)
    assert run.energy == pytest.approx(work.sum(), rel=1e-9, abs=1e-12)


def test_the_grasp_catches_and_the_run_file_round_trips(robot, swing, tmp_path):
    run = br.track(robot, swing, grasp=br.Bar(TARGET), duration=swing.T + 0.3)
    assert run.grasp.caught and run.status == "ok"
    back = br.Run.load(run.save(tmp_path / "run.npz"))
    assert back.robot == robot
    np.testing.assert_array_equal(back.tau, run.tau)


def test_a_plant_that_actuates_other_joints_is_refused(robot, swing):
    other = general_3link(actuated=[False, True, True], torque_limit=[5.0, 5.0])
    with pytest.raises(br.ParameterError, match=r"actuates joints \[2, 3\] but `robot` joints"):
        br.track(robot, swing, plant=other)


def test_the_figures_name_the_actuated_joints(robot, swing, mpc_run, tmp_path):
    fig = plots.joints(swing, mpc_run)
    ax = fig.axes[2]
    labels = [line.get_label() for line in ax.get_lines() if not line.get_label().startswith("_")]
    assert labels == ["τ1", "τ3"]
    # One dotted pair of limit lines per joint (the limits differ), at ±6 and ±0.8 N·m.
    levels = sorted(
        round(float(line.get_ydata()[0]), 6) for line in ax.get_lines() if line.get_ls() == ":"
    )
    assert levels == [-6.0, -0.8, 0.8, 6.0]
    plots.save(fig, tmp_path / "joints.png")
    fig = plots.stick_diagram(robot, swing.q, target=TARGET)
    # The drawn chain ends at the tip (the tip offset), not at a rod's end.
    poses = [ln.get_xydata() for ln in fig.axes[0].get_lines() if len(ln.get_xydata()) == 4]
    np.testing.assert_allclose(poses[-1], robot.joint_positions(swing.q[-1]), atol=1e-12)
    np.testing.assert_allclose(poses[-1][-1], robot.tip(swing.q[-1]), atol=1e-12)
    assert plots.save(fig, tmp_path / "stick.png").stat().st_size > 10_000


def test_the_player_data_draws_bones_to_the_tip(robot, mpc_run):
    data = player.page_data(mpc_run)
    r = data["runs"][0]
    assert r["actuated"] == [1, 3] and r["torque_limit"] == list(LIMITS)
    assert len(r["tau"]) == 2 * len(r["t"])
    # The page's kinematics (JavaScript: θ += q_k, bone at θ + offset_k) in Python.
    q = np.reshape(r["q"], (-1, 3))
    for f in (0, len(q) // 2, len(q) - 1):
        theta = np.cumsum(q[f]) + r["bone_offsets"]
        pts = np.cumsum(np.c_[np.cos(theta), np.sin(theta)] * np.c_[r["lengths"]], axis=0)
        np.testing.assert_allclose(pts, robot.joint_positions(q[f])[1:], atol=1e-12)
    assert not math.isclose(r["bone_offsets"][0], 0.0)


def test_the_monte_carlo_mismatch_keeps_a_general_robot_general(robot):
    """``examples/monte_carlo.py`` perturbs masses and COMs: on a general robot every COM
    moves along its own direction and nothing else changes."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "examples" / "monte_carlo.py"
    spec = importlib.util.spec_from_file_location("monte_carlo_general", path)
    mc = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mc)
    plant = mc.perturbed_plant(robot, np.random.default_rng(3))
    assert plant != robot and plant.actuated == robot.actuated
    np.testing.assert_array_equal(plant.placements, robot.placements)
    np.testing.assert_array_equal(plant.torque_limit, robot.torque_limit)
    ratio = np.asarray(plant.coms) / np.asarray(robot.coms)
    np.testing.assert_allclose(ratio[:, 0], ratio[:, 1], rtol=1e-12)
    assert np.all(np.abs(ratio - 1) <= mc.MISMATCH + 1e-12)


def test_two_passive_joints_between_two_motors():
    """Four links, joints 2 and 4 actuated and joints 1 and 3 passive (n_actuated = 2, not
    n − 1): the plan's torques drive joints 2 and 4 within their own limits (joint 4's bound,
    80 % of its 0.3 N·m, active), the Rust replay of them retraces the plan, and the MPC, with
    the rest of the limits, tracks the (trapezoidal) plan to the bar."""
    robot = br.Robot(
        placements=[[0, 0, 0.3], [0.25, 0.04, -0.5], [0.25, -0.03, 0.4], [0.22, 0.02, -0.3]],
        tip_offset=[0.2, 0.03],
        masses=[0.5, 0.5, 0.4, 0.3],
        coms=[[0.1, 0.02], [0.1, -0.02], [0.09, 0.01], [0.08, 0.0]],
        inertias=[0.004, 0.004, 0.003, 0.002],
        armature=[0.0, 0.005, 0.0, 0.005],
        actuated=[False, True, False, True],
        torque_limit=[3.0, 0.3],
    )
    q0 = chain.hanging_pose(robot) + np.array([-0.6, 0.0, 0.0, 0.0])
    target = (0.5, -0.2)
    p = br.plan(robot, q0, target, method="trapezoidal", torque_headroom=0.8)
    assert p.success and p.tau.shape == (p.N + 1, 2)
    peak = np.abs(p.tau).max(axis=0)
    assert np.all(peak <= [2.4 + 1e-6, 0.24 + 1e-6]) and peak[1] == pytest.approx(0.24, abs=1e-5)
    # The CasADi transcription and the Rust RK4 agree on which joints the torques drive:
    # re-simulated, the plan's torques retrace it (measured 2.5e-3 rad; on joints 2 and 3
    # instead they miss by 1.7 rad).
    assert p.compute_replay_error() < 0.01
    assert p.energy == pytest.approx(
        sum(np.trapezoid(p.tau[:, k] * p.qd[:, j], p.t) for k, j in enumerate([1, 3])), rel=1e-2
    )
    run = br.track(robot, p, controller=br.MPC(robot))
    assert run.status == "ok" and np.all(np.abs(run.tau) <= [3.0, 0.3])
    assert np.linalg.norm(run.final_tip_error) < 0.01  # measured 4.4 mm
