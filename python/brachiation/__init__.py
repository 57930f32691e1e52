"""brachiation: plan and track energy-optimal swings of underactuated brachiation robots.

The pipeline reads model → plan → control → simulate → experiments → plots → cli. The
dynamics, simulation, collision queries and the MPC run in the compiled Rust core
(``brachiation._core``); the collocation planner (CasADi + IPOPT), the experiments and the
plots live here. SI units everywhere (m, kg, s, rad, N·m, J).
"""

from brachiation._core import BodyTrajectory, ContactEvent, ContactModel, FreeBody, Obstacle, Robot
from brachiation._core import simulate as _core_simulate
from brachiation.control import MPC, TVLQR, OpenLoop, PDFeedforward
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
from brachiation.ladder import Traversal, ladder
from brachiation.plan import Plan, Planner, freefall_time, plan
from brachiation.simulate import Push, Run, track

# Importing the module `brachiation.simulate` (home of `track`) binds the package attribute
# `simulate` to that module; the public name is the RK4 rollout function.
simulate = _core_simulate

__all__ = [
    "MPC",
    "TVLQR",
    "BodyTrajectory",
    "BrachiationError",
    "ContactEvent",
    "ContactModel",
    "FreeBody",
    "NonFiniteError",
    "Obstacle",
    "OpenLoop",
    "PDFeedforward",
    "ParameterError",
    "Plan",
    "Planner",
    "PlanningError",
    "Push",
    "Robot",
    "Run",
    "ShapeError",
    "SolverError",
    "Traversal",
    "UnreachableTargetError",
    "freefall_time",
    "ladder",
    "plan",
    "replay_in_mujoco",
    "simulate",
    "track",
]
__version__ = "0.1.0"
