"""What the headers and arrays of the package's files may hold: one small declarative layer that
every loader uses (:meth:`brachiation.Plan.load`, :meth:`brachiation.Run.load`, and through them
``track --plan``, the player and ``animate``).

A schema is built from a few checkers (:class:`Real`, :class:`Int`, :class:`Bool`,
:class:`Str`, :class:`Nullable`, :class:`List`, :class:`Row`, :class:`Record`, :class:`Json`);
calling one on a value returns the value in its Python type or raises :class:`Invalid` naming
the field (``replans[2].t_applied``) and what was wrong. The loaders turn :class:`Invalid` into
their file's :class:`~brachiation.errors.FileFormatError` naming the file, so a damaged or
foreign header is one typed error, never a ``TypeError`` deep in a constructor or a wrong value
that surfaces later (``repr(plan)`` raising on a ``cost`` of ``"abc"``).

Values echoed in messages are shortened by :func:`short` (at most 80 characters), so a 20 MB
string in a file or a config makes a one-line message.
"""

from __future__ import annotations

import math
import reprlib

import numpy as np

__all__ = [
    "Bool",
    "Int",
    "Invalid",
    "Json",
    "List",
    "Nullable",
    "Real",
    "Record",
    "Row",
    "Str",
    "arrays",
    "clip",
    "dims",
    "shapes",
    "short",
]

SHORT = 80
"""Most characters of a value echoed in an error message."""

_REPR = reprlib.Repr()  # keywords only from Python 3.12
for _k, _v in {"maxlevel": 3, "maxlist": 6, "maxdict": 6, "maxstring": 60, "maxother": 60}.items():
    setattr(_REPR, _k, _v)
_REPR.maxlong = 40


def short(v) -> str:
    """``repr(v)`` shortened to at most :data:`SHORT` characters (``reprlib``: long strings,
    lists and numbers elided in the middle, nested containers cut at depth 3)."""
    try:
        text = _REPR.repr(v)
    except Exception:  # a hostile __repr__: say what it is, not what it says
        text = f"<{type(v).__name__}>"
    return clip(text)


def clip(text: str, limit: int = SHORT) -> str:
    """``text`` cut to at most ``limit`` characters (an ellipsis marks the cut)."""
    return text if len(text) <= limit else text[: limit - 3] + "..."


class Invalid(ValueError):
    """A value a schema refuses: ``where`` names the field (dotted, with list indices),
    ``problem`` what is wrong; the message is ``"`{where}` {problem}"``."""

    def __init__(self, where: str, problem: str):
        self.where, self.problem = where, problem
        super().__init__(f"`{where}` {problem}" if where else problem)


def _kind(v) -> str:
    return "null" if v is None else type(v).__name__


class Real:
    """A real number (an int or a float, not a bool) as a float: finite unless ``nan`` (NaN
    allowed) or ``inf`` (±inf allowed); ``≥ lo``, ``≤ hi`` and ``> gt`` when given."""

    def __init__(self, lo=None, hi=None, *, gt=None, nan=False, inf=False):
        self.lo, self.hi, self.gt, self.nan, self.inf = lo, hi, gt, nan, inf

    def __call__(self, v, where: str) -> float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise Invalid(where, f"must be a number, got {_kind(v)} {short(v)}")
        try:
            x = float(v)
        except OverflowError:
            raise Invalid(where, f"is too large for a float: {short(v)}") from None
        if math.isnan(x):
            if self.nan:
                return x
            raise Invalid(where, "must be a number, got NaN")
        if math.isinf(x) and not self.inf:
            raise Invalid(where, f"must be finite, got {x}")
        if self.lo is not None and not x >= self.lo:
            raise Invalid(where, f"must be ≥ {self.lo}, got {short(x)}")
        if self.hi is not None and not x <= self.hi:
            raise Invalid(where, f"must be ≤ {self.hi}, got {short(x)}")
        if self.gt is not None and not x > self.gt:
            raise Invalid(where, f"must be > {self.gt}, got {short(x)}")
        return x


class Int:
    """An integer (not a bool) in ``[lo, hi]``."""

    def __init__(self, lo: int = 0, hi: int = 2**62):
        self.lo, self.hi = lo, hi

    def __call__(self, v, where: str) -> int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise Invalid(where, f"must be an integer, got {_kind(v)} {short(v)}")
        if not self.lo <= v <= self.hi:
            raise Invalid(where, f"must be an integer in [{self.lo}, {self.hi}], got {short(v)}")
        return v


class Bool:
    """``true`` or ``false``."""

    def __call__(self, v, where: str) -> bool:
        if not isinstance(v, bool):
            raise Invalid(where, f"must be true or false, got {_kind(v)} {short(v)}")
        return v


class Str:
    """A string of at most ``max_len`` characters, one of ``choices`` when given."""

    def __init__(self, choices: tuple[str, ...] | None = None, max_len: int = 100_000):
        self.choices, self.max_len = choices, max_len

    def __call__(self, v, where: str) -> str:
        if not isinstance(v, str):
            raise Invalid(where, f"must be a string, got {_kind(v)} {short(v)}")
        if self.choices is not None and v not in self.choices:
            raise Invalid(where, f"must be one of {self.choices}, got {short(v)}")
        if len(v) > self.max_len:
            raise Invalid(where, f"has {len(v)} characters, more than {self.max_len}")
        return v


class Nullable:
    """``null`` (None) or what ``spec`` takes."""

    def __init__(self, spec):
        self.spec = spec

    def __call__(self, v, where: str):
        return None if v is None else self.spec(v, where)


class List:
    """A list of ``item``s (each checked, named ``where[i]``), ``min_len`` to ``max_len`` long."""

    def __init__(self, item, *, min_len: int = 0, max_len: int = 1_000_000):
        self.item, self.min_len, self.max_len = item, min_len, max_len

    def __call__(self, v, where: str) -> list:
        if not isinstance(v, list):
            raise Invalid(where, f"must be a list, got {_kind(v)} {short(v)}")
        if not self.min_len <= len(v) <= self.max_len:
            raise Invalid(
                where, f"must have {self.min_len} to {self.max_len} entries, got {len(v)}"
            )
        return [self.item(x, f"{where}[{i}]") for i, x in enumerate(v)]


class Row:
    """A fixed-length list whose entries have their own checkers (``[x, y, radius]``)."""

    def __init__(self, *items):
        self.items = items

    def __call__(self, v, where: str) -> list:
        if not isinstance(v, list) or len(v) != len(self.items):
            raise Invalid(where, f"must be a list of {len(self.items)} numbers, got {short(v)}")
        return [
            spec(x, f"{where}[{i}]") for i, (spec, x) in enumerate(zip(self.items, v, strict=True))
        ]


def point(**kw) -> Row:
    """``[x, y]``, two finite numbers (m)."""
    return Row(Real(**kw), Real(**kw))


class Json:
    """Free JSON (an annotation) nested at most ``max_depth`` levels (a deeper one would make
    every later ``json.dumps`` or ``repr`` of it recurse without bound)."""

    def __init__(self, max_depth: int = 32):
        self.max_depth = max_depth

    def __call__(self, v, where: str):
        stack = [(v, 0)]
        while stack:  # iterative: the depth is what is being checked
            x, depth = stack.pop()
            if depth > self.max_depth:
                raise Invalid(where, f"is nested more than {self.max_depth} levels deep")
            if isinstance(x, dict):
                stack.extend((y, depth + 1) for y in x.values())
            elif isinstance(x, list):
                stack.extend((y, depth + 1) for y in x)
            elif not (x is None or isinstance(x, bool | int | float | str)):
                raise Invalid(where, f"holds a {_kind(x)}, not JSON")
        return v


class Record:
    """A JSON object with the keys of ``fields`` (each required, checked by its spec) and of
    ``optional`` (checked when present); other keys are refused,
    unless ``extra`` is a spec (their values are then checked by it and kept)."""

    def __init__(self, fields: dict, optional: dict | None = None, extra=None):
        self.fields, self.optional, self.extra = fields, optional or {}, extra

    def __call__(self, v, where: str = "") -> dict:
        if not isinstance(v, dict):
            raise Invalid(where, f"must be an object, got {_kind(v)} {short(v)}")
        dot = f"{where}." if where else ""
        missing = [k for k in self.fields if k not in v]
        if missing:
            raise Invalid(f"{dot}{missing[0]}", "is missing")
        out = {}
        for k, x in v.items():
            spec = self.fields.get(k) or self.optional.get(k) or self.extra
            if spec is None:
                raise Invalid(f"{dot}{str(k)[:40]}", "is an unknown key")
            out[k] = spec(x, f"{dot}{k}")
        return out


def dims(claimed: dict, expected: dict) -> None:
    """Checks that each ``claimed[name]`` (a shape tuple) has ``expected[name]`` dimensions;
    raises :class:`Invalid` naming the first that has not."""
    for name, nd in expected.items():
        if len(claimed[name]) != nd:
            raise Invalid(name, f"must be {nd}-D, got shape {tuple(claimed[name])}")


def shapes(claimed: dict, expected: dict) -> None:
    """Checks that each ``claimed[name]`` (a shape tuple) of ``expected`` is
    ``expected[name]`` (names absent from ``claimed`` are skipped); raises :class:`Invalid`
    naming the first that is not."""
    for name, shape in expected.items():
        if name in claimed and tuple(claimed[name]) != tuple(shape):
            raise Invalid(name, f"has shape {tuple(claimed[name])}, expected {tuple(shape)}")


def arrays(data: dict, shapes: dict, prefix: str = "") -> None:
    """Checks that each array ``data[name]`` has the shape ``shapes[name]`` and is finite;
    raises :class:`Invalid` naming the first that is not."""
    for name, shape in shapes.items():
        a = data[name]
        if a.shape != tuple(shape):
            raise Invalid(f"{prefix}{name}", f"has shape {a.shape}, expected {tuple(shape)}")
        if not np.all(np.isfinite(a)):
            raise Invalid(f"{prefix}{name}", "contains NaN or inf")
