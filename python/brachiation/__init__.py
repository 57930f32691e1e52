"""brachiation: plan and track energy-optimal swings of underactuated brachiation robots.

The pipeline reads model → plan → control → simulate → experiments → plots → cli. The
dynamics, simulation, collision queries and the MPC run in the compiled Rust core
(``brachiation._core``); the collocation planner (CasADi + IPOPT), the experiments and the
plots live here. SI units everywhere (m, kg, s, rad, N·m, J).
"""

from brachiation._core import FreeBody, Obstacle, Robot, simulate
from brachiation.errors import (
    BrachiationError,
    NonFiniteError,
    ParameterError,
    PlanningError,
    ShapeError,
    SolverError,
    UnreachableTargetError,
)
from brachiation.export import replay_in_mujoco
from brachiation.plan import Plan, Planner, freefall_time, plan

__all__ = [
    "BrachiationError",
    "FreeBody",
    "NonFiniteError",
    "Obstacle",
    "ParameterError",
    "Plan",
    "Planner",
    "PlanningError",
    "Robot",
    "ShapeError",
    "SolverError",
    "UnreachableTargetError",
    "freefall_time",
    "plan",
    "replay_in_mujoco",
    "simulate",
]
__version__ = "0.1.0"
