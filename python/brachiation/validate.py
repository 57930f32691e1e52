"""Argument checks shared by the Python layer: each raises a ``ValueError`` subclass that names
the argument, so that bad input fails at the boundary with a message a user can act on."""

from __future__ import annotations

import math
import numbers

import numpy as np

from brachiation._core import MAX_COORDINATE as _CORE_MAX_COORDINATE
from brachiation._core import Obstacle, Robot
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
    if np.iscomplexobj(x):
        raise ShapeError(f"`{name}` must be real, got a complex array")
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError) as e:
        raise ShapeError(f"`{name}` is not a numeric array: {e}") from None
    if a.shape != (size,):
        raise ShapeError(f"`{name}` has the wrong shape: expected ({size},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise NonFiniteError(f"`{name}` contains NaN or inf: {a}")
    return a.copy()


def finite(x, name: str) -> float:
    """``x`` as a finite float (a time, a coordinate)."""
    if isinstance(x, bool):
        raise ParameterError(f"`{name}` must be a number, got {x!r}")
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be a number, got {x!r}") from None
    if not math.isfinite(v):
        raise ParameterError(f"`{name}` must be finite, got {x!r}")
    return v


MAX_SAMPLES = 1_000_000
"""Most samples of a time grid the package builds (a reference, a resampled plan, a run's
steps): 1000 s at 1 kHz, ~100 MB of arrays for the paper's robot; a larger grid is refused
before it is allocated."""


def sample_count(span: float, dt: float, what: str) -> int:
    """The samples of a grid of step ``dt`` s over ``span`` s (both ends), refused with a
    ``ParameterError`` naming ``what`` and the limit when more than :data:`MAX_SAMPLES`."""
    n = math.floor(span / dt + 1e-9) + 2 if math.isfinite(span / dt) else math.inf
    if n > MAX_SAMPLES:
        raise ParameterError(
            f"{what}: {span:g} s at a step of {dt:g} s is {n:.3g} samples, more than the limit "
            f"of {MAX_SAMPLES:,} (validate.MAX_SAMPLES): use a larger step or a shorter span"
        )
    return int(n)


def nonnegative(x, name: str) -> float:
    """``x`` as a finite float ≥ 0."""
    try:
        v = float(x)
    except (TypeError, ValueError):
        raise ParameterError(f"`{name}` must be a number ≥ 0, got {x!r}") from None
    if not (math.isfinite(v) and v >= 0.0):
        raise ParameterError(f"`{name}` must be finite and ≥ 0, got {x!r}")
    return v


def choice(x, name: str, options: tuple[str, ...]) -> str:
    """``x`` if it is one of ``options``."""
    if not isinstance(x, str) or x not in options:
        raise ParameterError(f"`{name}` must be one of {options}, got {x!r}")
    return x


def weight(w, name: str, size: int, default: float | None = None) -> np.ndarray | None:
    """One contract for every cost weight: a symmetric positive semidefinite ``(size, size)``
    matrix given as a scalar (``w·I``), a vector ``(size,)`` (its diagonal) or the matrix.

    ``None`` gives ``default·I``, or ``None`` when there is no default (the Rust core then uses
    its own). Definiteness beyond semidefinite (e.g. an invertible ``R``) is the core's check."""
    if w is None:
        return None if default is None else default * np.eye(size)
    try:
        a = np.asarray(w, dtype=float)
    except (TypeError, ValueError) as e:
        raise ShapeError(f"`{name}` is not a numeric array: {e}") from None
    if a.ndim == 0:
        a = float(a) * np.eye(size)
    elif a.shape == (size,):
        a = np.diag(a)
    if a.shape != (size, size):
        raise ShapeError(
            f"`{name}` has the wrong shape: expected a scalar, ({size},) or ({size}, {size}), "
            f"got {a.shape}"
        )
    if not np.all(np.isfinite(a)):
        raise NonFiniteError(f"`{name}` contains NaN or inf")
    scale = max(1.0, float(np.abs(a).max()))
    if not np.allclose(a, a.T, rtol=0.0, atol=1e-12 * scale):
        raise ParameterError(f"`{name}` must be symmetric")
    lo = float(np.linalg.eigvalsh(0.5 * (a + a.T)).min())
    if lo < -1e-12 * scale:
        raise ParameterError(f"`{name}` must be positive semidefinite (least eigenvalue {lo:.3g})")
    return 0.5 * (a + a.T)


MAX_COORDINATE = _CORE_MAX_COORDINATE
"""Largest obstacle coordinate or radius taken, m (1000 km from the grip). Beyond it a scene is
not physical, and the core's distance queries, which square coordinates, lose the distance:
a disc at (1e160, 0) m was reported "-0.1 m from q0" and made the contact simulation panic."""


def obstacles(x, name: str = "obstacles") -> tuple[Obstacle, ...]:
    """``x`` as a tuple of :class:`~brachiation.Obstacle` (``None`` → empty; one → a 1-tuple),
    each within :data:`MAX_COORDINATE` of the grip."""
    if x is None:
        return ()
    if isinstance(x, Obstacle):
        return (x,)
    try:
        obs = tuple(x)
    except TypeError:
        raise ParameterError(f"`{name}` must be a sequence of brachiation.Obstacle") from None
    for i, o in enumerate(obs):
        if not isinstance(o, Obstacle):
            raise ParameterError(
                f"`{name}[{i}]` must be a brachiation.Obstacle, got {type(o).__name__}"
            )
        far = max(abs(float(o.center[0])), abs(float(o.center[1])), float(o.radius))
        if far > MAX_COORDINATE:
            raise ParameterError(
                f"`{name}[{i}]` at ({o.center[0]:.3g}, {o.center[1]:.3g}) m, radius "
                f"{o.radius:.3g} m: coordinates beyond {MAX_COORDINATE:g} m "
                "(validate.MAX_COORDINATE) are not a physical scene; the distance queries "
                "would lose the distance"
            )
    return obs


def plan_arrays(plan, robot, name: str = "plan"):
    """``(t, q, qd, tau)`` of a plan-like object as float arrays for ``robot`` (n links,
    n_actuated actuated joints): ``t: (N+1,)`` strictly increasing s, ``q, qd: (N+1, n)``,
    ``tau: (N+1, n_actuated)``, all finite. ``plan`` is any object with those attributes
    (``name`` prefixes the messages)."""
    n, nu = int(robot.n), int(robot.n_actuated)
    try:
        arrays = [np.asarray(getattr(plan, k), dtype=float) for k in ("t", "q", "qd", "tau")]
    except AttributeError as e:
        raise ParameterError(
            f"`{name}` needs arrays t, q, qd and tau (a brachiation.Plan or alike): {e}"
        ) from None
    except (TypeError, ValueError) as e:
        raise ShapeError(f"`{name}` holds a non-numeric array: {e}") from None
    t, q, qd, tau = arrays
    if t.ndim != 1 or t.size < 2:
        raise ShapeError(f"`{name}.t` must have shape (N+1,) with N ≥ 1, got {t.shape}")
    k = t.size
    for key, a, cols in (("q", q, n), ("qd", qd, n), ("tau", tau, nu)):
        if a.shape != (k, cols):
            raise ShapeError(
                f"`{name}.{key}` has the wrong shape: expected ({k}, {cols}) for a {n}-link "
                f"robot with {nu} actuated joints, got {a.shape}"
            )
    for key, a in zip(("t", "q", "qd", "tau"), arrays, strict=True):
        if not np.all(np.isfinite(a)):
            raise NonFiniteError(f"`{name}.{key}` contains NaN or inf")
    if np.any(np.diff(t) <= 0):
        raise ParameterError(f"`{name}.t` must be strictly increasing")
    return t, q, qd, tau


def items(x, name: str, kind: type) -> list:
    """``x`` as a list of ``kind`` instances; else a ParameterError naming ``name`` and the
    first item that is not one."""
    try:
        out = list(x)
    except TypeError:
        what = f"brachiation.{kind.__name__}"
        raise ParameterError(f"`{name}` must be a sequence of {what}") from None
    for item in out:
        if not isinstance(item, kind):
            raise ParameterError(
                f"`{name}` must hold brachiation.{kind.__name__} objects, got {item!r}"
            )
    return out


def noise(x) -> tuple[float, float]:
    """Sensor noise ``(σ_q, σ_qd)`` from one σ ≥ 0 (rad on q, rad/s on qd) or a pair."""
    try:
        a = np.atleast_1d(np.asarray(x, dtype=float))
    except (TypeError, ValueError):
        a = np.array([np.nan])
    if a.shape == (1,):
        a = np.array([a[0], a[0]])
    if a.shape != (2,) or not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ParameterError(
            "`noise` must be a standard deviation ≥ 0 (rad on q and rad/s on qd) or a pair "
            f"(σ_q, σ_qd), got {x!r}"
        )
    return float(a[0]), float(a[1])


def seed(x, name: str = "seed") -> int:
    """``x`` as an int in ``[0, 2**64)`` (the PCG stream's seed)."""
    if isinstance(x, bool) or not isinstance(x, numbers.Integral) or not 0 <= x < 2**64:
        raise ParameterError(f"`{name}` must be an integer in [0, 2**64), got {x!r}")
    return int(x)


def push(t, link, force, duration, s) -> tuple:
    """The fields of a :class:`~brachiation.Push`, checked: ``t ≥ 0`` s, ``link ≥ 0``, a finite
    ``force (2,)`` N, ``duration > 0`` s, ``s`` m along the link or ``None``."""
    t = nonnegative(t, "Push.t")
    link = count(link, "Push.link", 0)
    try:
        f = np.asarray(force, dtype=float)
    except (TypeError, ValueError):
        f = np.array([np.nan])
    if f.shape != (2,) or not np.all(np.isfinite(f)):
        raise ParameterError(f"`Push.force` must be two finite numbers (fx, fy), got {force!r}")
    d = positive(duration, "Push.duration")
    if s is not None:
        try:
            s = float(s)
        except (TypeError, ValueError):
            raise ParameterError(f"`Push.s` must be a number in m or None, got {s!r}") from None
        if not math.isfinite(s):
            raise ParameterError(f"`Push.s` must be finite, got {s!r}")
    return t, link, (float(f[0]), float(f[1])), d, s


def time_bounds(x, name: str = "T_bounds") -> tuple[float, float]:
    """``(T_min, T_max)`` s of a free swing time: finite, ``0 < T_min < T_max``."""
    if x is None:
        raise ParameterError(f"`{name}` = (T_min, T_max) in s is required with T='free'")
    try:
        lo, hi = (float(v) for v in x)
    except (TypeError, ValueError):
        raise ParameterError(
            f"`{name}` must be a pair (T_min, T_max) of numbers in s, got {x!r}"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise NonFiniteError(f"`{name}` must be finite, got ({lo}, {hi})")
    if not 0.0 < lo < hi:
        raise ParameterError(f"`{name}` must satisfy 0 < T_min < T_max, got ({lo}, {hi})")
    return lo, hi


def fraction(x, name: str) -> float:
    """``x`` as a float in (0, 1]."""
    v = positive(x, name)
    if v > 1.0:
        raise ParameterError(f"`{name}` must lie in (0, 1], got {x!r}")
    return v


def approach(x, name: str = "approach") -> tuple[float, float] | None:
    """``None``, or ``(duration s, speed m/s)``, both finite and positive."""
    if x is None:
        return None
    try:
        d, v = (float(a) for a in x)
    except (TypeError, ValueError):
        raise ParameterError(
            f"`{name}` must be None or (duration s, speed m/s), got {x!r}"
        ) from None
    return positive(d, f"{name} duration"), positive(v, f"{name} speed")
