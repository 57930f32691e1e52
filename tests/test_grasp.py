"""The simulated grasp: the tracking swing is caught and holds; misses are misses."""

import numpy as np
import pytest

import brachiation as br

Q0 = [-2.35, 0.0, -1.55, 0.0]
BAR = (0.8, 0.0)


def scaled(robot, k):
    return br.Robot(
        lengths=robot.lengths,
        masses=robot.masses * k,
        coms=robot.coms,
        inertias=robot.inertias * k,
    )


def test_bar_defaults_and_validation():
    bar = br.Bar(position=BAR)
    assert (bar.capture_radius, bar.capture_speed) == (0.02, 0.2)
    assert bar == br.Bar(BAR, capture_radius=0.02)
    with pytest.raises(br.ParameterError, match="capture_radius"):
        br.Bar(BAR, capture_radius=0.0)
    with pytest.raises(br.NonFiniteError, match="position"):
        br.Bar((np.nan, 0.0))


def test_tracking_swing_is_caught_and_holds_for_two_seconds(swing):
    robot, plan = swing
    run = br.track(robot, plan, grasp=br.Bar(position=BAR), duration=plan.T + 2.5)
    g = run.grasp
    assert g.caught and run.status == "ok"
    assert abs(g.t - plan.T) < 0.05
    assert g.distance <= 0.02 and g.speed <= 0.2
    assert 0.0 < g.energy_lost < 0.1
    hanging = run.t >= g.t
    assert run.t[-1] - g.t >= 2.0
    d = np.linalg.norm(run.tip[hanging] - BAR, axis=1)
    assert d.max() < 1e-3
    # The hold law brings the chain to rest at the planned final pose.
    assert np.abs(run.q[-1] - plan.q[-1]).max() < 1e-3
    assert np.abs(run.qd[-1]).max() < 1e-3


def test_without_grasp_track_is_unchanged(swing):
    robot, plan = swing
    a = br.track(robot, plan, duration=plan.T + 0.5)
    b = br.track(robot, plan, duration=plan.T + 0.5, grasp=None)
    assert a.grasp is None
    np.testing.assert_array_equal(a.q, b.q)
    np.testing.assert_array_equal(a.tau, b.tau)


def test_open_loop_on_heavier_plant_misses(swing):
    # Feedforward alone on a plant 30 % heavier arrives 0.2 m short: nothing closes.
    robot, plan = swing
    run = br.track(
        robot,
        plan,
        controller=br.OpenLoop(),
        plant=scaled(robot, 1.3),
        grasp=br.Bar(BAR),
        duration=plan.T + 0.5,
    )
    assert not run.grasp.caught
    assert np.isnan(run.grasp.t)
    assert "never came within 20 mm" in run.grasp.reason
    assert np.linalg.norm(run.tip[-1] - BAR) > 0.02  # the swing went on, no silent catch


def test_mpc_rejects_a_heavier_plant_and_catches(swing):
    # The MPC corrects a 30 % mass error: the same plan is caught, as on the nominal plant.
    robot, plan = swing
    run = br.track(robot, plan, plant=scaled(robot, 1.3), grasp=br.Bar(BAR), duration=plan.T + 0.5)
    assert run.grasp.caught and abs(run.grasp.t - plan.T) < 0.05


def test_a_swing_shortened_by_a_tenth_misses(swing):
    # The gripper's last chance 0.1 s before the planned arrival: the tip is still far and fast.
    robot, plan = swing
    run = br.track(robot, plan, grasp=br.Bar(BAR), duration=plan.T - 0.1)
    assert not run.grasp.caught
    assert "closest approach" in run.grasp.reason


def test_too_fast_is_a_miss(swing):
    robot, plan = swing
    bar = br.Bar(BAR, capture_speed=1e-3)
    run = br.track(robot, plan, grasp=bar, duration=plan.T + 0.3)
    assert not run.grasp.caught
    assert "only faster than 0.001 m/s" in run.grasp.reason


def test_grasp_round_trips_through_a_run_file(swing, tmp_path):
    robot, plan = swing
    run = br.track(robot, plan, grasp=br.Bar(BAR), duration=plan.T + 0.1)
    back = br.Run.load(run.save(tmp_path / "r.npz"))
    assert back.grasp == run.grasp
    miss = br.track(robot, plan, grasp=br.Bar(BAR), duration=0.5)
    back = br.Run.load(miss.save(tmp_path / "m.npz"))
    assert not back.grasp.caught and back.grasp.reason == miss.grasp.reason


def test_grasp_must_be_a_bar(swing):
    robot, plan = swing
    with pytest.raises(br.ParameterError, match="`grasp`"):
        br.track(robot, plan, grasp=(0.8, 0.0))
