"""Exception hierarchy. Bad input raises a ``ValueError`` subclass, solver failures a
``RuntimeError`` subclass; every message names the offending argument or the solver status."""

from brachiation._core import (
    BrachiationError,
    ModelFileError,
    NonFiniteError,
    NotResetError,
    ParameterError,
    ShapeError,
    SolverError,
    StateError,
    UnreachableTargetError,
)


class FileFormatError(BrachiationError, ValueError):
    """A file (plan, run or configuration) that is missing, truncated or malformed:
    ``problem`` says what is wrong, ``path`` names the file (``None`` when no file is involved,
    e.g. a bad command-line flag combination); the message is ``"{path}: {problem}"``."""

    def __init__(self, problem: str, path=None):
        self.path = None if path is None else str(path)
        self.problem = problem
        super().__init__(problem if path is None else f"{path}: {problem}")


class PlanFileError(FileFormatError):
    """A plan file that :meth:`brachiation.Plan.load` cannot read."""


class RunFileError(FileFormatError):
    """A run file that :meth:`brachiation.Run.load` cannot read."""


class LogError(FileFormatError):
    """A joint log (:class:`~brachiation.Log`) that cannot be used: a missing or non-numeric
    column, non-monotonic time, a run of NaN values, columns that do not match the robot's
    joints, angles that look like degrees, a wrong shape. ``column`` and ``row`` name where
    (``None`` when the problem is not one cell's); ``path`` the file, if any."""

    def __init__(self, problem: str, path=None, column: str | None = None, row: int | None = None):
        super().__init__(problem, path=path)
        self.column = column
        self.row = row


class IdentificationError(BrachiationError, ValueError):
    """:func:`~brachiation.identify` cannot fit the logs: no log, no parameter to fit, too few
    equations, or an identified robot that is not physical even after the projection."""


class ConfigError(FileFormatError):
    """A malformed configuration file or command-line flag combination."""


class PlanningError(SolverError):
    """The planner did not return a verified plan. ``status`` is the solver's status,
    ``plan`` the last iterate (a :class:`~brachiation.Plan` with ``success=False``)."""

    def __init__(self, message: str, status: str = "", plan=None):
        super().__init__(message)
        self.status = status
        self.plan = plan


class MissingDependencyError(BrachiationError, ImportError):
    """An optional package a function needs (e.g. ``mujoco`` for ``replay_in_mujoco``) is not
    installed; the message names it and how to install it."""


class TraversalError(SolverError):
    """A ladder traversal stopped at a swing. ``traversal`` is the
    :class:`~brachiation.traversal.Traversal` so far (its plans and runs up to the failure)."""

    def __init__(self, message: str, traversal=None):
        super().__init__(message)
        self.traversal = traversal


__all__ = [
    "BrachiationError",
    "ConfigError",
    "FileFormatError",
    "IdentificationError",
    "LogError",
    "MissingDependencyError",
    "ModelFileError",
    "NonFiniteError",
    "NotResetError",
    "ParameterError",
    "PlanFileError",
    "PlanningError",
    "RunFileError",
    "ShapeError",
    "SolverError",
    "StateError",
    "TraversalError",
    "UnreachableTargetError",
]
