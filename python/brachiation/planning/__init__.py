"""Energy-optimal swing planning by direct collocation (the paper's Section III), as a
pipeline: :mod:`~.limits` (bounds, defaults) → :mod:`~.freefall` (the swing time) →
:mod:`~.guesses` → :mod:`~.transcription` (the CasADi NLP) → :mod:`~.verify` (independent
Rust checks) → :mod:`~.planner` (:class:`Planner`, :func:`plan`); the result is a
:class:`~.trajectory.Plan`."""

from brachiation.planning.freefall import freefall_time
from brachiation.planning.guesses import GUESSES
from brachiation.planning.limits import state_bounds
from brachiation.planning.planner import Planner, plan
from brachiation.planning.trajectory import DEFAULT_METHOD, METHODS, Plan

__all__ = [
    "DEFAULT_METHOD",
    "GUESSES",
    "METHODS",
    "Plan",
    "Planner",
    "freefall_time",
    "plan",
    "state_bounds",
]
