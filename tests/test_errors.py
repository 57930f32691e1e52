"""Every public error path raises a BrachiationError that is also the right builtin
(ValueError for bad input, RuntimeError for a failed solve or traversal), with a message that
names the argument or the file."""

import sys

import numpy as np
import pytest

import brachiation as br
from brachiation import animate, config, export, symbolic
from brachiation.traversal import regrasp_state

Q0 = [-2.35, 0.0, -1.55, 0.0]


@pytest.fixture(scope="module")
def robot():
    return br.Robot.paper()


@pytest.fixture(scope="module")
def swing(robot):
    return br.plan(robot, Q0, (0.8, 0.0))


def _raises(call, cls, builtin, match):
    with pytest.raises(cls, match=match) as info:
        call()
    assert isinstance(info.value, br.BrachiationError) and isinstance(info.value, builtin)
    return info.value


def test_bad_input_is_a_value_error(robot, swing, tmp_path):
    cases = [
        (lambda: br.plan(robot, [1.0, 2.0], (0.8, 0.0)), br.ShapeError, "q0"),
        (lambda: br.plan(robot, [np.nan, 0, 0, 0], (0.8, 0.0)), br.NonFiniteError, "q0"),
        (lambda: br.plan(robot, Q0, (9.0, 0.0)), br.UnreachableTargetError, "reach"),
        (
            lambda: br.Robot([-1.0] * 4, [1.0] * 4, [0.1] * 4, [0.01] * 4),
            br.ParameterError,
            "lengths",
        ),
        (lambda: br.Planner(robot, Q1=-np.eye(4)), br.ParameterError, "Q1.*semidefinite"),
        (lambda: br.Planner(robot, R1=np.eye(2)), br.ShapeError, "R1"),
        (lambda: br.MPC(robot, Q=np.eye(7)), br.ShapeError, "`Q`"),
        (lambda: br.MPC(robot, W=[[1.0, 2.0], [0.0, 1.0]]), br.ParameterError, "W.*symmetric"),
        (lambda: br.Planner(robot, margin=-1.0), br.ParameterError, "margin"),
        (lambda: br.Planner(robot, method="euler"), br.ParameterError, "method"),
        (lambda: br.Push(t=-1.0, link=0, force=(1.0, 0.0)), br.ParameterError, r"Push\.t"),
        (lambda: br.Push(t=0.1, link=0, force=(1.0,)), br.ParameterError, r"Push\.force"),
        (lambda: br.Push(t=0.1, link=0, force=(1.0, 0), s=np.nan), br.ParameterError, r"Push\.s"),
        (lambda: br.track(robot, swing, noise=-1.0), br.ParameterError, "noise"),
        (lambda: br.track(robot, swing, seed=-1), br.ParameterError, "seed"),
        (lambda: br.track(robot, swing, pushes=[1]), br.ParameterError, "pushes"),
        (lambda: br.track(robot, object()), br.ParameterError, "plan"),
        (
            lambda: br.Plan(swing.t, swing.q[:-1], swing.qd, swing.tau, robot, (0.8, 0)),
            br.ShapeError,
            r"Plan\.q",
        ),
        (lambda: br.ladder(robot, [(9.0, 0.0)], Q0), br.UnreachableTargetError, "bar 0"),
        (lambda: regrasp_state([0.0], [0.0, 1.0]), br.ShapeError, "`q`"),
        (lambda: br.write_html(swing, tmp_path / "page.png"), br.ParameterError, r"\.html"),
        (lambda: animate.animate(tmp_path / "r.npz", fps=0), br.ParameterError, "fps"),
        (lambda: export.model_string(robot, "sdf"), br.ParameterError, "fmt"),
        (lambda: symbolic.SymbolicRobot(robot).tip([0.0]), br.ShapeError, "entries"),
    ]
    for call, cls, match in cases:
        _raises(call, cls, ValueError, match)


def test_bad_files_name_the_file(robot, swing, tmp_path):
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"not a zip")
    e = _raises(lambda: br.Run.load(junk), br.RunFileError, ValueError, r"junk\.npz")
    assert isinstance(e, br.FileFormatError) and e.path == str(junk)
    _raises(lambda: br.Plan.load(junk), br.PlanFileError, ValueError, "not a readable")
    _raises(lambda: br.Run.load(tmp_path / "none.npz"), br.RunFileError, ValueError, "not found")
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot]\nwings = 2\n")
    _raises(lambda: config.load(bad), br.ConfigError, ValueError, "unknown key")
    bad.write_text("[robot\n")
    e = _raises(lambda: config.load(bad), br.ConfigError, ValueError, r"bad\.toml: malformed")
    assert isinstance(e, br.FileFormatError)


def test_failures_are_runtime_errors(robot):
    e = _raises(
        lambda: br.plan(
            robot,
            Q0,
            (0.8, 0.0),
            T=0.2,
            guesses="interpolation",
            solver="ipopt",
            solver_options={"ipopt": {"max_iter": 3}},
        ),
        br.PlanningError,
        RuntimeError,
        "no verified plan",
    )
    assert isinstance(e, br.SolverError) and isinstance(e.plan, br.Plan) and not e.plan.success
    e = _raises(
        lambda: br.ladder(robot, [(0.8, 0.0), (1.55, 0.05)], Q0, capture_radius=1e-9),
        br.TraversalError,
        RuntimeError,
        "swing 0 missed bar 0",
    )
    assert isinstance(e, br.SolverError) and isinstance(e.traversal, br.Traversal)
    assert len(e.traversal) == 1 and len(e.traversal.plans) == 1


def test_a_missing_optional_package_is_an_import_error(robot, monkeypatch):
    monkeypatch.setitem(sys.modules, "mujoco", None)  # `import mujoco` now fails
    _raises(
        lambda: br.replay_in_mujoco(robot, np.zeros(8), np.zeros((3, 3)), 1e-3),
        br.MissingDependencyError,
        ImportError,
        "pip install mujoco",
    )
