"""Exception hierarchy. Bad input raises a ``ValueError`` subclass, solver failures a
``RuntimeError`` subclass; every message names the offending argument or the solver status."""

from brachiation._core import (
    BrachiationError,
    NonFiniteError,
    ParameterError,
    ShapeError,
    SolverError,
)


class UnreachableTargetError(BrachiationError, ValueError):
    """The target cannot be reached by the robot (too far, or inside an obstacle)."""


class PlanningError(SolverError):
    """The planner did not return a verified plan. ``status`` is the solver's status,
    ``plan`` the last iterate (a :class:`~brachiation.plan.Plan` with ``success=False``)."""

    def __init__(self, message: str, status: str = "", plan=None):
        super().__init__(message)
        self.status = status
        self.plan = plan


__all__ = [
    "BrachiationError",
    "NonFiniteError",
    "ParameterError",
    "PlanningError",
    "ShapeError",
    "SolverError",
    "UnreachableTargetError",
]
