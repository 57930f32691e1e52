"""Run and plan files: lossless round trips field by field (wall and free-body contacts, body
spin, the reference, dt and T), the same types as in memory, and clear errors for broken
files."""

import dataclasses

import numpy as np
import pytest

import brachiation as br
from brachiation.closedloop import Run

Q0 = [-2.35, 0.0, -1.55, 0.0]


@pytest.fixture(scope="module")
def plan_and_robot():
    robot = br.Robot.paper()
    return robot, br.plan(robot, Q0, [0.5, 0.0])  # plans straight through the wall below


@pytest.fixture(scope="module")
def busy_run(plan_and_robot):
    """A run that touches a wall and knocks a free body away (both kinds of contact)."""
    robot, plan = plan_and_robot
    wall = br.Obstacle(center=(0.55, -0.2), radius=0.1)
    tip = plan.resample(0.001).tip
    body = br.FreeBody(center=tuple(tip[200] + [0.0, -0.06]), radius=0.05, mass=0.4)
    run = br.track(robot, plan, bodies=[body], obstacles=[wall])
    assert {c.obstacle for c in run.contacts} >= {0}, "the run must touch the wall"
    assert any(c.body == 0 for c in run.contacts), "the run must hit the body"
    return run


def _same(a, b, where: str):
    """Field-by-field equality: arrays bit for bit, floats exactly, Rust objects by fields."""
    if isinstance(a, br.ContactEvent | br.BodyTrajectory):
        assert type(b) is type(a), where
        names = [k for k in dir(a) if not k.startswith("_") and not callable(getattr(a, k))]
        assert names, where
        for k in names:
            _same(getattr(a, k), getattr(b, k), f"{where}.{k}")
    elif isinstance(a, np.ndarray):
        assert isinstance(b, np.ndarray) and b.dtype == a.dtype, where
        np.testing.assert_array_equal(b, a, err_msg=where)
    elif isinstance(a, list | tuple):
        assert type(b) is type(a) and len(b) == len(a), where
        for i, (x, y) in enumerate(zip(a, b, strict=True)):
            _same(x, y, f"{where}[{i}]")
    else:
        assert type(b) is type(a) and b == a, f"{where}: {a!r} != {b!r}"


def test_run_round_trip_is_lossless_field_by_field(tmp_path, busy_run):
    run = dataclasses.replace(busy_run, meta={"label": "busy", "origin": [0.1, 0.0]})
    back = Run.load(run.save(tmp_path / "run.npz"))
    assert type(back) is Run
    for f in dataclasses.fields(Run):
        _same(getattr(run, f.name), getattr(back, f.name), f.name)
    c = back.contacts[0]
    assert isinstance(c, br.ContactEvent) and isinstance(back.bodies[0], br.BodyTrajectory)
    assert {"obstacle", "other_body", "point", "normal", "gap"} <= set(dir(c))
    assert back.bodies[0].spin.shape == (len(back.t),)
    for k in ("tip_error", "final_tip_error", "x"):
        np.testing.assert_array_equal(getattr(back, k), getattr(run, k))


def test_plan_round_trip_is_lossless(tmp_path, plan_and_robot):
    _, plan = plan_and_robot
    path = plan.save(tmp_path / "plan")
    assert path.suffix == ".npz"
    back = br.Plan.load(path)
    for f in dataclasses.fields(br.Plan):
        if f.name != "_solver_state":
            _same(getattr(plan, f.name), getattr(back, f.name), f.name)


def test_broken_files(tmp_path, busy_run, plan_and_robot):
    good = busy_run.save(tmp_path / "good.npz")
    data = good.read_bytes()
    (tmp_path / "cut.npz").write_bytes(data[: len(data) // 2])
    with pytest.raises(br.RunFileError, match=r"cut\.npz"):
        Run.load(tmp_path / "cut.npz")
    np.savez(tmp_path / "other.npz", a=np.zeros(3))
    with pytest.raises(br.RunFileError, match="not a brachiation file"):
        Run.load(tmp_path / "other.npz")
    with pytest.raises(br.RunFileError, match="not found"):
        Run.load(tmp_path / "missing.npz")
    plan_path = plan_and_robot[1].save(tmp_path / "plan.npz")
    with pytest.raises(br.RunFileError, match=r"unknown format 'brachiation\.plan/2'"):
        Run.load(plan_path)
    with pytest.raises(br.PlanFileError, match=r"unknown format 'brachiation\.run/3'"):
        br.Plan.load(good)


def test_run_page(tmp_path, busy_run):
    page = br.write_html(busy_run, tmp_path / "r.html")
    text = page.read_text()
    assert "<canvas" in text and "http://" not in text and "https://" not in text
