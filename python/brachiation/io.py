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
import math
import os
import tempfile
import zipfile
import zlib
from collections.abc import Iterator
from pathlib import Path

import numpy as np

from brachiation._core import Obstacle
from brachiation.errors import BrachiationError, FileFormatError, ParameterError
from brachiation.schema import Invalid, clip, short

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

    An ``OSError`` without a file name (a full disk: ``ENOSPC``) is raised again naming
    ``path``, so every message says which write failed.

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
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        if e.filename is not None or e.errno is None:
            raise
        # A write cut off (ENOSPC, EDQUOT, EFBIG) names no file: name the one being written.
        raise type(e)(e.errno, f"{e.strerror} (writing {path})", str(path)) from e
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


MAX_READ_BYTES = 2**30
"""Most bytes of arrays one file may make a reader allocate (1 GiB: a run of a million samples
of the paper's robot takes about 230 MB). The sizes the arrays' ``.npy`` headers claim are
summed and checked against it, and each against the archive's own record of the member's
size, before anything is decompressed; raise it to read larger files."""


def read(
    path: str | Path, fmt: str, required, error=FileFormatError, optional=None, shapes=None
) -> tuple[dict, dict]:
    """``(arrays, info)`` of a file written by :func:`write` with format ``fmt``; raises
    ``error`` (a :class:`~brachiation.errors.FileFormatError`) naming the file and the problem
    when it is missing, empty, not an ``.npz``, damaged, of another format or lacks an array of
    ``required``. Only the members it knows are read: ``required``, and those of
    ``optional(info)`` (names the header lists, e.g. one body's arrays per body it lists); a
    member the header does not list, however large, is never opened.

    Every member's ``.npy`` header is read before any data: an array that is not float64, or
    whose claimed size disagrees with the member's, or arrays that together claim more than
    :data:`MAX_READ_BYTES`, are refused, and so are shapes that ``shapes(claimed)`` (the
    loader's check: name → shape tuple) refuses with :class:`brachiation.schema.Invalid`, so
    an inconsistent array is never decompressed. A JSON header nested too deep for the parser
    is refused like any other damage (never a ``RecursionError``)."""
    path = Path(path)
    if not path.is_file():
        raise error("file not found", path=path)
    if path.stat().st_size == 0:
        raise error("empty file (0 bytes)", path=path)
    try:
        with zipfile.ZipFile(path) as z:
            members = {i.filename[:-4]: i for i in z.infolist() if i.filename.endswith(".npy")}
            if HEADER not in members:
                problem = f"an .npz file but not a brachiation file (no header; expected {fmt})"
                raise error(problem, path=path)
            info = _header(path, _member(z, members[HEADER], True), fmt, error)
            known = set(required) | set(() if optional is None else optional(info))
            names = [k for k in members if k in known]
            missing = sorted(set(required) - set(names))
            if missing:
                raise error(f"missing arrays {missing}", path=path)
            claims = {k: _claim(z, members[k], False) for k in names}
            total = sum(math.prod(c[0]) * 8 for c in claims.values())
            if total > MAX_READ_BYTES:
                raise _Refused(
                    f"its arrays claim {total:.3g} bytes, more than io.MAX_READ_BYTES = "
                    f"{MAX_READ_BYTES:.3g}; raise it to read larger files"
                )
            if shapes is not None:
                try:
                    shapes({k: c[0] for k, c in claims.items()})
                except Invalid as e:
                    raise _Refused(f"array {e}") from None
            data = {k: _member(z, members[k], False, claims[k]) for k in names}
    except _Refused as e:
        raise error(str(e), path=path) from None
    except MemoryError:  # arrays within the limit, but more than this machine has free
        raise error("its arrays are too large for the memory available", path=path) from None
    except (zipfile.BadZipFile, zlib.error, OSError, ValueError, EOFError) as e:
        if isinstance(e, FileFormatError):
            raise
        reason = str(e) or type(e).__name__
        if isinstance(e, zipfile.BadZipFile) and "not a zip file" in reason:
            reason = "not an .npz archive" + (" (a lone .npy array)" if _is_npy(path) else "")
        raise error(f"not a readable .npz file ({clip(reason)})", path=path) from None
    return data, info


def _header(path: Path, raw: np.ndarray, fmt: str, error) -> dict:
    """The JSON header of format ``fmt`` in the bytes ``raw``."""
    try:
        info = json.loads(raw.tobytes().decode())
    except (UnicodeDecodeError, json.JSONDecodeError) as e:
        raise error(f"corrupt header ({clip(str(e))})", path=path) from None
    except RecursionError:
        raise error("corrupt header (JSON nested too deep)", path=path) from None
    except ValueError as e:  # an integer of more digits than Python converts
        raise error(f"corrupt header ({clip(str(e))})", path=path) from None
    if not isinstance(info, dict) or info.get("format") != fmt:
        got = info.get("format") if isinstance(info, dict) else None
        raise error(f"unknown format {short(got)}, expected {fmt}", path=path)
    return info


class _Refused(Exception):
    """A member refused on its header (the message says why)."""


def _is_npy(path: Path) -> bool:
    with path.open("rb") as f:
        return f.read(6) == b"\x93NUMPY"


def _claim(z: zipfile.ZipFile, info: zipfile.ZipInfo, header: bool, f=None) -> tuple:
    """``(shape, fortran_order, dtype)`` of member ``info`` from its ``.npy`` header alone,
    checked: dtype float64 (uint8 for the JSON ``header``), the claimed size within
    :data:`MAX_READ_BYTES` and equal to the member's. Reads from the open member ``f`` if
    given (left at the data's start), else opens it for the header only."""
    if f is None:
        with z.open(info) as f:
            return _claim(z, info, header, f)
    name = info.filename[:-4]
    version = np.lib.format.read_magic(f)
    if version == (1, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_1_0(f)
    elif version == (2, 0):
        shape, fortran, dtype = np.lib.format.read_array_header_2_0(f)
    else:
        raise _Refused(f"array `{name}` has an unsupported .npy version {version}")
    want = "u" if header else "f"
    if dtype.kind != want or dtype.itemsize != (1 if header else 8) or dtype.hasobject:
        expected = "uint8" if header else "float64"
        raise _Refused(f"array `{name}` has dtype {dtype}, expected {expected}")
    if header and len(shape) != 1:
        raise _Refused(f"array `{name}` must be 1-D, got shape {shape}")
    nbytes = math.prod(shape) * dtype.itemsize
    if nbytes > MAX_READ_BYTES:
        raise _Refused(
            f"array `{name}` claims shape {shape} ({nbytes:.3g} bytes), more than "
            f"io.MAX_READ_BYTES = {MAX_READ_BYTES:.3g}; raise it to read larger files"
        )
    if f.tell() + nbytes != info.file_size:
        raise _Refused(
            f"array `{name}` claims shape {shape} ({nbytes} bytes) but the member holds "
            f"{info.file_size - f.tell()} bytes of data"
        )
    return shape, fortran, dtype


def _member(z: zipfile.ZipFile, info: zipfile.ZipInfo, header: bool, claim=None) -> np.ndarray:
    """The array of member ``info`` (its header checked by :func:`_claim` first, or agreeing
    with ``claim``): exactly the claimed bytes decompressed, into one buffer, native order."""
    name = info.filename[:-4]
    with z.open(info) as f:
        got = _claim(z, info, header, f)
        if claim is not None and got != claim:
            raise _Refused(f"array `{name}` changed while it was read")
        shape, fortran, dtype = got
        buf = bytearray(math.prod(shape) * dtype.itemsize)
        view, pos = memoryview(buf), 0
        while pos < len(buf):  # in pieces: one f.read(all) would hold a second copy
            piece = f.read(min(1 << 24, len(buf) - pos))
            if not piece:
                raise _Refused(f"array `{name}` is truncated")
            view[pos : pos + len(piece)] = piece
            pos += len(piece)
        if f.read(1):  # reading to the end checks the CRC too
            raise _Refused(f"array `{name}` is longer than its header says")
    a = np.frombuffer(buf, dtype=dtype).reshape(shape, order="F" if fortran else "C")
    return a if dtype.isnative else a.astype(dtype.newbyteorder("="))


def decode(path, info: dict, build, error=FileFormatError, schema=None):
    """``build(schema(info))``: the header checked by ``schema`` (a
    :class:`brachiation.schema.Record`; a refused field is reported as ``error`` naming the
    file and the field), then built. A header that lacks a key or holds a value the
    constructors refuse is ``error`` too (a bad robot in a file is a bad file), and so is
    anything else a hostile header can provoke in them (``RecursionError``, ``OverflowError``,
    ``MemoryError``, ``AttributeError``): the file boundary lets only ``error`` out."""
    try:
        return build(info if schema is None else schema(info))
    except Invalid as e:
        raise error(f"header field {e}", path=path) from None
    except (KeyError, TypeError, IndexError, ValueError, AttributeError) as e:
        if isinstance(e, BrachiationError) and not isinstance(e, ValueError):
            raise
        if isinstance(e, FileFormatError):
            raise error(e.problem, path=path) from None
        raise error(f"malformed header ({type(e).__name__}: {clip(str(e))})", path=path) from None
    except (RecursionError, OverflowError, MemoryError) as e:
        raise error(f"malformed header ({type(e).__name__})", path=path) from None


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
