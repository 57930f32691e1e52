"""Run files: lossless round trip, including wall contacts; clear errors for broken files."""

import numpy as np
import pytest

import brachiation as br
from brachiation.io import RunFileError, load_run, save_run


@pytest.fixture(scope="module")
def wall_run():
    robot = br.Robot.paper()
    wall = br.Obstacle(center=(0.55, -0.2), radius=0.1)
    plan = br.plan(robot, [-2.35, 0.0, -1.55, 0.0], [0.5, 0.0])  # plans straight through it
    return robot, wall, br.track(robot, plan, obstacles=[wall])


def test_round_trip_with_wall_contacts(tmp_path, wall_run):
    robot, wall, run = wall_run
    assert run.contacts, "the unconstrained plan must touch the wall"
    assert all(c.body is None for c in run.contacts)
    path = save_run(run, tmp_path / "run.npz", robot=robot, target=(0.5, 0.0), obstacles=[wall])
    back = load_run(path)
    for k in ("t", "q", "qd", "tau", "tip", "tip_error", "solve_times"):
        np.testing.assert_array_equal(getattr(back, k), getattr(run, k))
    assert back.robot == robot and back.obstacles == [wall] and back.target == (0.5, 0.0)
    assert len(back.contacts) == len(run.contacts)
    assert back.contacts[0].link == run.contacts[0].link
    assert back.energy == run.energy and back.status == run.status


def test_broken_files(tmp_path, wall_run):
    robot, _, run = wall_run
    good = save_run(run, tmp_path / "good.npz", robot=robot)
    data = good.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(RunFileError, match=r"cut\.npz"):
        load_run(tmp_path / "cut.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(RunFileError, match="not a brachiation run"):
        load_run(tmp_path / "other.npz")
    with pytest.raises(RunFileError, match="not found"):
        load_run(tmp_path / "missing.npz")


def test_run_save_and_to_html(tmp_path, wall_run):
    robot, wall, run = wall_run
    assert run.robot == robot and run.target == (0.5, 0.0) and run.obstacles == [wall]
    back = load_run(run.save(tmp_path / "r.npz"))
    np.testing.assert_array_equal(back.q, run.q)
    assert back.obstacles == [wall] and back.meta["controller"] == run.controller
    page = run.to_html(tmp_path / "r.html")
    text = page.read_text()
    assert "<canvas" in text and "http://" not in text and "https://" not in text
