"""Bring your own robot: a brachiator read from a hand-written URDF goes through the whole
pipeline with default arguments — plan, track, catch, a three-bar traversal, the command line
(``--robot``, ``--tip``, ``[robot] file``) and an export round trip."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import least_squares

import brachiation as br
from brachiation.config import Scenario
from brachiation.experiments.robustness import robustness
from brachiation.experiments.tracking import make_plan

GALLERY = Path(__file__).parents[1] / "docs" / "gallery" / "plot_own_robot.py"
SPACING = 0.34


def gallery_urdf() -> str:
    """The 2-link URDF of the gallery script (written by hand, as other tools write them)."""
    text = GALLERY.read_text()
    return text.split('URDF = """', 1)[1].split('"""', 1)[0]


@pytest.fixture(scope="module")
def two_link():
    return br.Robot.from_urdf(gallery_urdf(), tip="hook")


def on_back_bar(robot, spacing):
    def near_hanging(q):
        return np.r_[robot.tip(q) - [-spacing, 0.0], 1e-2 * q[1:]]

    for q1 in np.linspace(-np.pi, np.pi, 13):
        q = least_squares(near_hanging, np.r_[q1, np.full(robot.n - 1, 0.4)]).x
        q = least_squares(lambda q: robot.tip(q) - [-spacing, 0.0], q, xtol=1e-15, ftol=1e-15).x
        if np.linalg.norm(robot.tip(q) - [-spacing, 0.0]) < 1e-9:
            return (q + np.pi) % (2 * np.pi) - np.pi
    raise AssertionError("no start pose")


def test_the_file_is_read_in_its_own_plane(two_link):
    # Joint axes along x, gravity −z: the plane's x is the world's y, its y the world's z.
    np.testing.assert_allclose(two_link.plane, [[0, 0, 0], [0, 1, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(two_link.plane_point([0.7, SPACING, 0.0]), [SPACING, 0.0])
    np.testing.assert_allclose(two_link.world_point([SPACING, 0.0]), [0.0, SPACING, 0.0])
    # The zero pose hangs straight down; the hook and the IMU are folded into the links.
    np.testing.assert_allclose(two_link.tip([0.0, 0.0]), [0.0, -0.628], atol=1e-12)
    assert two_link.masses.sum() == pytest.approx(0.98 + 0.06 + 0.55 + 0.08)
    assert list(two_link.actuated) == [False, True]
    assert two_link.torque_limit.tolist() == [3.0] and two_link.damping[1] == 0.044


def test_plan_track_and_catch_with_default_arguments(two_link):
    q0 = on_back_bar(two_link, SPACING)
    bar = br.Bar(position=tuple(two_link.plane_point([0.0, SPACING, 0.0])))
    plan = br.plan(two_link, q0, bar.position)
    assert plan.success
    run = br.track(two_link, plan, grasp=bar, duration=plan.T + 0.5)
    assert run.grasp.caught and run.status == "ok"
    tvlqr = br.track(
        two_link, plan, controller=br.TVLQR(two_link, plan), grasp=bar, duration=plan.T + 0.5
    )
    assert tvlqr.grasp.caught


def five_link():
    """The 5-link MJCF of the gallery script, 0.2 m links (bars 0.6 m apart)."""
    mjcf = GALLERY.read_text().split('MJCF = f"""', 1)[1].split('"""', 1)[0]
    return br.Robot.from_mjcf(mjcf.replace("{LINK}", "0.2"), tip="gripper")


@pytest.mark.parametrize("n", [2, 5])
def test_a_traversal_crosses_three_bars(n):
    if n == 2:
        robot = br.Robot.from_urdf(gallery_urdf(), tip="hook")
        spacing = SPACING
    else:
        robot, spacing = five_link(), 0.6
    bars = [(spacing * k, 0.0) for k in (1, 2, 3)]
    trav = br.traverse(robot, bars=bars, q0=on_back_bar(robot, spacing))
    assert len(trav) == 3 and all(r.grasp.caught for r in trav)


def test_the_robustness_experiment_runs_on_an_imported_robot(tmp_path):
    """The paper's hit by a free disc, on the 5-link MJCF robot: every controller runs, and
    the re-planner (which sees only the measured state) recovers the swing onto the bar."""
    robot = five_link()
    sc = Scenario(robot=robot, q0=tuple(on_back_bar(robot, 0.6)), target=(0.6, 0.0))
    sc = sc.with_(method="trapezoidal")
    plan = make_plan(sc)
    # The hit: a 0.4 kg disc on the tip's path, met at 60 % of the swing.
    result = robustness(sc, tmp_path, t_hit=0.6 * plan.T, point=robot.n, quiet=True)
    rows = {r["controller"]: r for r in result["controllers"]}
    assert set(rows) == {"MPC", "MPC + re-planning", "TVLQR", "PD + feedforward", "open loop"}
    assert all(r["contacts"] >= 1 for r in rows.values())  # every controller meets the disc
    replan = rows["MPC + re-planning"]
    assert replan["replans"] >= 1 and replan["success"], replan
    assert not rows["open loop"]["success"]
    assert (tmp_path / "tip_error.png").stat().st_size > 0


def run_cli(*args, cwd):
    return subprocess.run(
        [sys.executable, "-m", "brachiation", *args], capture_output=True, text=True, cwd=cwd
    )


def test_the_command_line_takes_the_robot_file_and_export_round_trips(tmp_path, two_link):
    (tmp_path / "robots").mkdir()
    (tmp_path / "robots" / "two.urdf").write_text(gallery_urdf())
    q0 = [f"{x:.12f}" for x in on_back_bar(two_link, SPACING)]
    r = run_cli(
        "export",
        "--robot",
        "robots/two.urdf",
        "--tip",
        "hook",
        "--format",
        "urdf",
        "--out",
        "again.urdf",
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr
    again = br.Robot.from_urdf(str(tmp_path / "again.urdf"))
    q, qd = np.array([0.3, -0.7]), np.array([1.0, -2.0])
    np.testing.assert_allclose(again.mass_matrix(q), two_link.mass_matrix(q), rtol=1e-12)
    np.testing.assert_allclose(
        again.forward_dynamics(q, qd, [0.5]), two_link.forward_dynamics(q, qd, [0.5]), rtol=1e-12
    )
    # A config names the file relative to its own folder, and flags override joint values.
    (tmp_path / "robots" / "run.toml").write_text(
        '[robot]\nfile = "two.urdf"\ntip = "hook"\n'
        f"[scenario]\nq0 = [{', '.join(q0)}]\ntarget = [{SPACING}, 0.0]\n"
    )
    r = run_cli(
        "plan",
        "--config",
        "robots/run.toml",
        "--damping",
        "0",
        "0.05",
        "--out",
        "out",
        cwd=tmp_path,
    )
    assert r.returncode == 0, r.stderr + r.stdout
    plan = br.Plan.load(tmp_path / "out" / "plan.npz")
    assert plan.robot.damping.tolist() == [0.0, 0.05] and plan.success
    assert plan.method == "trapezoidal"  # a model file gets the library's default transcription
    bad = run_cli("plan", "--robot", "robots/missing.urdf", "--out", "x", cwd=tmp_path)
    assert bad.returncode == 2 and "robot file not found" in bad.stderr
