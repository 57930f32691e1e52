"""Files, the bottom layer: one ``.npz`` of float64 arrays plus a JSON header, and the
serialisation of obstacles (the robot's is the core's ``Robot.to_dict``/``Robot.from_dict``,
shared by plan files, run files and configurations). :meth:`brachiation.Plan.save`/``load``
and :meth:`brachiation.Run.save`/``load`` are built on :func:`write` and :func:`read`; this
module imports no data class above it.

JSON floats are written with Python's shortest round-trip ``repr`` and arrays as float64, so a
file restores its object bit for bit.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import tempfile
import zipfile
import zlib
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from brachiation._core import Obstacle
from brachiation.errors import BrachiationError, FileFormatError, ParameterError

HEADER = "info_json"
"""Name of the array holding the JSON header (UTF-8 bytes) in every file."""


def obstacles_to_list(obstacles) -> list[list[float]]:
    """``[[x, y, radius], …]`` (m) of a sequence of :class:`~brachiation.Obstacle`."""
    return [[*map(float, o.center), float(o.radius)] for o in obstacles]


def obstacles_from_list(rows) -> list[Obstacle]:
    """The obstacles of :func:`obstacles_to_list`."""
    return [Obstacle(center=(r[0], r[1]), radius=r[2]) for r in rows]


@contextlib.contextmanager
def atomic(path: str | Path, suffix: str = ".tmp") -> Iterator[Path]:
    """A temporary path beside ``path`` to write to; on leaving the block without an error it
    replaces ``path`` in one ``os.replace`` (a write cut off — disk full, ``ulimit -f``, a
    signal — leaves the previous file intact and no partial one). Parent folders are created;
    the file gets the usual permissions (``0666`` less the umask). ``suffix`` ends the
    temporary name, for writers that pick the format from it (``.tmp.gif``).

    The temporary name carries the writer's pid: one left behind by a writer killed outright
    (``kill -9``) is removed by the next write of ``path`` once that process is gone."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_orphans(path, suffix)
    prefix = f".{path.name}.{os.getpid()}."
    fd, tmp = tempfile.mkstemp(prefix=prefix, suffix=suffix, dir=path.parent)
    os.close(fd)
    try:
        yield Path(tmp)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_text(path: str | Path, text: str) -> Path:
    """Writes ``text`` (UTF-8) to ``path`` atomically (:func:`atomic`). Returns the path."""
    path = Path(path)
    with atomic(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def write(path: str | Path, fmt: str, arrays: dict, info: dict) -> Path:
    """Writes ``arrays`` (float64) and ``info`` (JSON, tagged ``format = fmt``) to ``path``
    (compressed ``.npz``, written atomically: :func:`atomic`). Returns the path."""
    path = Path(path)
    out = {k: np.asarray(v, dtype=float) for k, v in arrays.items()}
    header = json.dumps({"format": fmt, **info})
    out[HEADER] = np.frombuffer(header.encode(), dtype=np.uint8)
    with atomic(path) as tmp, tmp.open("wb") as f:
        np.savez_compressed(f, **out)
    return path


def read(
    path: str | Path, fmt: str, required, error=FileFormatError, optional=None
) -> tuple[dict, dict]:
    """``(arrays, info)`` of a file written by :func:`write` with format ``fmt``; raises
    ``error`` (a :class:`~brachiation.errors.FileFormatError`) naming the file and the problem
    when it is missing, empty, not an ``.npz``, damaged, of another format or lacks an array of
    ``required``. Only the members it knows are read (``required``, and the names for which
    ``optional(name)`` is true): a foreign extra member, however large, is never loaded."""
    path = Path(path)
    if not path.is_file():
        raise error("file not found", path=path)
    if path.stat().st_size == 0:
        raise error("empty file (0 bytes)", path=path)
    known = set(required) | {HEADER}
    try:
        with path.open("rb") as fh, np.load(fh, allow_pickle=False) as z:  # numpy leaks fh
            if not isinstance(z, np.lib.npyio.NpzFile):
                raise ParameterError("a single .npy array, not an .npz archive")
            names = [k for k in z.files if k in known or (optional is not None and optional(k))]
            data = {k: z[k] for k in names}
    except (zipfile.BadZipFile, zlib.error, OSError, ValueError, EOFError) as e:
        reason = str(e)
        if "pickled" in reason or "allow_pickle" in reason:
            reason = "not an .npz archive"
        raise error(f"not a readable .npz file ({reason})", path=path) from None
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


@contextlib.contextmanager
def exclusive(path: str | Path, what: str) -> Iterator[Path]:
    """Holds the lock file ``path`` while a ``what`` (e.g. a sweep) writes to its folder: a
    second one is refused with an error naming the owner's pid (which the file holds).

    The lock is the kernel's (``fcntl.flock``), so a process killed by any signal releases it
    and taking over a stale lock cannot race: reading the pid, checking it and unlinking let
    two processes both hold a stale lock in 30–49 of 100 trials. After the lock is taken, the
    path must still name the locked file (an owner that finished may have unlinked it; then
    the lock is taken anew). Removed on exit."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for _ in range(100):
        fd = os.open(path, os.O_CREAT | os.O_RDWR, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            owner = os.read(fd, 32).decode("ascii", "replace").strip()
            os.close(fd)
            pid = f"process {owner}" if owner.isdigit() else "another process"
            raise ParameterError(
                f"another {what} ({pid}) is writing to {path.parent}; wait for it to finish or "
                "use another --out"
            ) from None
        try:
            same = os.stat(path).st_ino == os.fstat(fd).st_ino
        except FileNotFoundError:
            same = False
        if same:
            break
        os.close(fd)  # locked a file its owner had just unlinked: take the new one
    else:
        raise ParameterError(f"cannot take the {what} lock {path}")
    try:
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode())
        yield path
    finally:
        path.unlink(missing_ok=True)
        os.close(fd)


def _remove_orphans(path: Path, suffix: str) -> None:
    """Removes the temporaries of ``path`` (named ``.NAME.PID.<random><suffix>`` by
    :func:`atomic`) whose writer process is gone."""
    head = f".{path.name}."
    for p in path.parent.iterdir():
        name = p.name
        if not (name.startswith(head) and name.endswith(suffix)):
            continue
        pid = name[len(head) :].split(".", 1)[0]
        if pid.isdigit() and len(pid) < 10 and not _alive(int(pid)):
            p.unlink(missing_ok=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True
