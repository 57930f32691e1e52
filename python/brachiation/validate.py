"""Argument checks shared by the Python layer: each raises a ``ValueError`` subclass that names
the argument, so that bad input fails at the boundary with a message a user can act on."""

from __future__ import annotations

import math
import numbers

import numpy as np

from brachiation._core import Robot
from brachiation.errors import NonFiniteError, ParameterError, ShapeError


def robot(x, name: str = "robot") -> Robot:
    """``x`` itself if it is a :class:`~brachiation.Robot`."""
    if not isinstance(x, Robot):
        raise ParameterError(f"`{name}` must be a brachiation.Robot, got {type(x).__name__}")
    return x


def positive(x, name: str) -> float:
    """``x`` as a finite float > 0."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be a positive number, got {x!r}") from None
    if not (math.isfinite(v) and v > 0.0):
        raise ParameterError(f"`{name}` must be finite and positive, got {x!r}")
    return v


def count(x, name: str, minimum: int) -> int:
    """``x`` as an int ≥ ``minimum`` (bools refused)."""
    if isinstance(x, bool) or not isinstance(x, numbers.Integral):
        raise ParameterError(f"`{name}` must be an integer, got {x!r}")
    if int(x) < minimum:
        raise ParameterError(f"`{name}` must be ≥ {minimum}, got {x}")
    return int(x)


def vector(x, name: str, size: int) -> np.ndarray:
    """A finite float copy of ``x`` with shape ``(size,)``."""
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as e:
        raise ShapeError(f"`{name}` is not a numeric array: {e}") from None
    if a.shape != (size,):
        raise ShapeError(f"`{name}` has the wrong shape: expected ({size},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise NonFiniteError(f"`{name}` contains NaN or inf: {a}")
    return a.copy()
