"""The binding's error boundary: every exception the compiled core raises is a
``BrachiationError`` subclass (``PyCoreError`` carries the core's errors and Python's own, as
polars' ``PyPolarsErr::Python``); no binding source builds a bare builtin exception."""

import re
from pathlib import Path

import numpy as np
import pytest

import brachiation as br
from brachiation import _core, errors

BINDING = Path(__file__).resolve().parents[1] / "rust" / "python"
#: A builtin exception built directly (`PyRuntimeError::new_err`, `exceptions::PyValueError`,
#: `PyErr::new::<PyTypeError, _>`, …) instead of one of the typed classes of `convert.rs`.
BARE = re.compile(r"\bexceptions::|\bPy(?:[A-Z][a-z]+)*(?:Error|Exception)\b(?<!PyCoreError)")


def test_no_binding_source_raises_a_bare_builtin():
    assert sorted(p.name for p in BINDING.glob("*.rs"))  # the scan sees the sources
    hits = [
        f"{p.name}:{i}: {line.strip()}"
        for p in sorted(BINDING.glob("*.rs"))
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if BARE.search(line) and not line.lstrip().startswith("//")
    ]
    assert not hits, "use a BrachiationError subclass of convert.rs:\n" + "\n".join(hits)


def test_the_scan_catches_a_bare_builtin():
    for line in (
        'pyo3::exceptions::PyRuntimeError::new_err("x")',
        "PyValueError::new_err(msg)",
        "PyErr::new::<PyTypeError, _>(m)",
    ):
        assert BARE.search(line), line
    for line in ("PyCoreError::from(e)", "ParameterError::new_err(m)", "StateError::new_err(m)"):
        assert not BARE.search(line), line


def test_the_exception_classes_are_the_same_on_both_sides():
    for name in ("StateError", "NotResetError", "ParameterError", "SolverError"):
        assert getattr(errors, name) is getattr(_core, name) is getattr(br, name)
        assert name in errors.__all__ and name in br.__all__
    assert issubclass(errors.NotResetError, errors.StateError)
    assert issubclass(errors.StateError, errors.BrachiationError)
    assert issubclass(errors.StateError, RuntimeError)


def _loop(robot, exact_plan):
    ctrl = br.OpenLoop()
    loop = _core.ClosedLoop(
        robot, ctrl._core, exact_plan.t, exact_plan.q, exact_plan.qd, exact_plan.tau, 1e-3, 10
    )
    return ctrl, loop


def test_a_finished_closed_loop_raises_a_state_error(exact_plan):
    robot = br.Robot.paper()
    ctrl, loop = _loop(robot, exact_plan)
    loop.advance(ctrl._core, 10)
    loop.finish()
    for call in (
        loop.finish,
        lambda: loop.time,
        lambda: loop.advance(ctrl._core, 10),
        lambda: loop.last_measurement(),
    ):
        with pytest.raises(errors.StateError, match="already finished") as e:
            call()
        assert isinstance(e.value, br.BrachiationError) and isinstance(e.value, RuntimeError)


def test_python_errors_inside_the_binding_keep_their_typed_class(exact_plan):
    """A conversion error raised in Python (here a bad controller) passes through
    `PyCoreError::Python` unchanged: still the typed class the binding raised."""
    robot = br.Robot.paper()
    with pytest.raises(br.ParameterError, match="must be a brachiation controller"):
        _core.ClosedLoop(
            robot, object(), exact_plan.t, exact_plan.q, exact_plan.qd, exact_plan.tau, 1e-3, 10
        )
    with pytest.raises(errors.NotResetError, match=r"`T` before `reset\(plan\)`"):
        _ = _core.MpcCore(robot).T
    with pytest.raises(br.ShapeError, match=r"plan\.q"):
        _core.MpcCore(robot).reset(
            robot, exact_plan.t, np.zeros((3, 4)), exact_plan.qd, exact_plan.tau
        )
