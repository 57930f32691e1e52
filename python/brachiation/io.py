"""Files, the bottom layer: one ``.npz`` of float64 arrays plus a JSON header, and the
serialisation of obstacles (the robot's is the core's ``Robot.to_dict``/``Robot.from_dict``,
shared by plan files, run files and configurations). :meth:`brachiation.Plan.save`/``load``
and :meth:`brachiation.Run.save`/``load`` are built on :func:`write` and :func:`read`; this
module imports no data class above it.

JSON floats are written with Python's shortest round-trip ``repr`` and arrays as float64, so a
file restores its object bit for bit.
"""

from __future__ import annotations

import json
import zipfile
import zlib
from pathlib import Path

import numpy as np

from brachiation._core import Obstacle
from brachiation.errors import BrachiationError, FileFormatError

HEADER = "info_json"
"""Name of the array holding the JSON header (UTF-8 bytes) in every file."""


def obstacles_to_list(obstacles) -> list[list[float]]:
    """``[[x, y, radius], …]`` (m) of a sequence of :class:`~brachiation.Obstacle`."""
    return [[*map(float, o.center), float(o.radius)] for o in obstacles]


def obstacles_from_list(rows) -> list[Obstacle]:
    """The obstacles of :func:`obstacles_to_list`."""
    return [Obstacle(center=(r[0], r[1]), radius=r[2]) for r in rows]


def write(path: str | Path, fmt: str, arrays: dict, info: dict) -> Path:
    """Writes ``arrays`` (float64) and ``info`` (JSON, tagged ``format = fmt``) to ``path``
    (compressed ``.npz``; parent directories are created). Returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = {k: np.asarray(v, dtype=float) for k, v in arrays.items()}
    header = json.dumps({"format": fmt, **info})
    out[HEADER] = np.frombuffer(header.encode(), dtype=np.uint8)
    with path.open("wb") as f:
        np.savez_compressed(f, **out)
    return path


def read(path: str | Path, fmt: str, required, error=FileFormatError) -> tuple[dict, dict]:
    """``(arrays, info)`` of a file written by :func:`write` with format ``fmt``; raises
    ``error`` (a :class:`~brachiation.errors.FileFormatError`) naming the file and the problem
    when it is missing, not an ``.npz``, of another format or lacks an array of ``required``."""
    path = Path(path)
    if not path.is_file():
        raise error("file not found", path=path)
    try:
        with path.open("rb") as fh, np.load(fh, allow_pickle=False) as z:  # numpy leaks fh
            data = {k: z[k] for k in z.files}
    except (zipfile.BadZipFile, zlib.error, OSError, ValueError, EOFError) as e:
        raise error(f"not a readable .npz file ({e})", path=path) from None
    if HEADER not in data:
        problem = f"an .npz file but not a brachiation file (no header; expected {fmt})"
        raise error(problem, path=path)
    try:
        info = json.loads(bytes(data.pop(HEADER)).decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise error(f"corrupt header ({e})", path=path) from None
    if not isinstance(info, dict) or info.get("format") != fmt:
        got = info.get("format") if isinstance(info, dict) else None
        raise error(f"unknown format {got!r}, expected {fmt}", path=path)
    missing = sorted(set(required) - set(data))
    if missing:
        raise error(f"missing arrays {missing}", path=path)
    return data, info


def decode(path, info: dict, build, error=FileFormatError):
    """``build(info)``, with a header that lacks a key or holds a wrong value reported as
    ``error`` naming the file (a bad robot in a file is a bad file)."""
    try:
        return build(info)
    except (KeyError, TypeError, IndexError, ValueError) as e:
        if isinstance(e, BrachiationError) and not isinstance(e, ValueError):
            raise
        raise error(f"malformed header ({type(e).__name__}: {e})", path=path) from None
