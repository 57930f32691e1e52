"""brachiation: plan and track energy-optimal swings of underactuated brachiation robots.

The pipeline reads model → planning → control, replan → runs, closedloop → experiments →
plots/player → cli. The dynamics, simulation, collision queries and the MPC run in the compiled
Rust core (``brachiation._core``); the collocation planner (CasADi + IPOPT), the experiments and
the plots live here. SI units everywhere (m, kg, s, rad, N·m, J).
"""

from importlib.metadata import version as _dist_version

from brachiation._core import (
    Bar,
    BodyTrajectory,
    ContactEvent,
    ContactModel,
    FreeBody,
    Obstacle,
    Robot,
    simulate,
)
from brachiation.catching import Catch
from brachiation.closedloop import Pulse, Push, track
from brachiation.control import MPC, NMPC, TVLQR, OpenLoop, PDFeedforward
from brachiation.errors import (
    BrachiationError,
    ConfigError,
    FileFormatError,
    IdentificationError,
    LogError,
    MissingDependencyError,
    ModelFileError,
    NonFiniteError,
    NotResetError,
    ParameterError,
    PlanFileError,
    PlanningError,
    RunFileError,
    ShapeError,
    SolverError,
    StateError,
    TraversalError,
    UnreachableTargetError,
)
from brachiation.export import replay_in_mujoco
from brachiation.identification import Identification, identify
from brachiation.logs import Log
from brachiation.planning import Plan, Planner, freefall_time, plan
from brachiation.player import write_html
from brachiation.replan import MonitorSettings, Replan, Replanner
from brachiation.runs import Run
from brachiation.sensing import Actuators, Sensors
from brachiation.traversal import Traversal, ladder, traverse

__all__ = [
    "MPC",
    "NMPC",
    "TVLQR",
    "Actuators",
    "Bar",
    "BodyTrajectory",
    "BrachiationError",
    "Catch",
    "ConfigError",
    "ContactEvent",
    "ContactModel",
    "FileFormatError",
    "FreeBody",
    "Identification",
    "IdentificationError",
    "Log",
    "LogError",
    "MissingDependencyError",
    "ModelFileError",
    "MonitorSettings",
    "NonFiniteError",
    "NotResetError",
    "Obstacle",
    "OpenLoop",
    "PDFeedforward",
    "ParameterError",
    "Plan",
    "PlanFileError",
    "Planner",
    "PlanningError",
    "Pulse",
    "Push",
    "Replan",
    "Replanner",
    "Robot",
    "Run",
    "RunFileError",
    "Sensors",
    "ShapeError",
    "SolverError",
    "StateError",
    "Traversal",
    "TraversalError",
    "UnreachableTargetError",
    "freefall_time",
    "identify",
    "ladder",
    "plan",
    "replay_in_mujoco",
    "simulate",
    "track",
    "traverse",
    "write_html",
]
# One source of truth: Cargo.toml's version, which maturin writes into the package metadata.
__version__ = _dist_version("brachiation")
