# Over 500 lines on purpose: the Log's readers (CSV, npz, Run) and its checks share one way of
# naming the column and row of a bad value; kept together so that every reader reports alike.
"""Recorded joint logs (:class:`Log`): read them (CSV, ``.npz``, a :class:`~brachiation.Run`),
check them, resample and cut them, and estimate joint speeds and accelerations by a
Savitzky–Golay filter (:meth:`Log.derivatives`).

Every check names what it refuses: :class:`~brachiation.errors.LogError` carries the file, the
column and the row (CSV rows count from 1 after the header line; array rows from 0).
"""

from __future__ import annotations

import csv
import itertools
import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.signal import savgol_filter

from brachiation import io
from brachiation.errors import LogError

__all__ = [
    "DEFAULT_ORDER",
    "DEFAULT_WINDOW",
    "DEGREES_LIMIT",
    "FORMAT",
    "Log",
]

FORMAT = "brachiation-log/1"
"""Format tag of the files :meth:`Log.to_npz` writes."""

DEFAULT_WINDOW = 0.1
"""Savitzky–Golay window of :meth:`Log.derivatives`, s (51 samples at 1 kHz): long enough that
4096-count encoders give accelerations within about 1 rad/s² of noise, short against a swing's
0.3–1 s motions."""

DEFAULT_ORDER = 3
"""Polynomial order of the Savitzky–Golay fit (a cubic: the acceleration is a local line)."""

DEGREES_LIMIT = 4 * math.pi
"""A joint column whose magnitude exceeds this (two full turns, rad), or that spans more than a
full turn (2π), is refused as probably in degrees: no brachiation swing turns a joint that far."""


def window_samples(window: float, dt: float, order: int) -> int:
    """The Savitzky–Golay window in samples: ``window`` s at step ``dt`` s, rounded to an odd
    number, at least ``order + 2`` (the fewest that smooth at all)."""
    w = round(window / dt) if math.isfinite(window) and window > 0 else 0
    least = order + 2 + (order % 2 == 0)
    return max(w | 1, least)


def _cols(spec, what: str) -> list[str]:
    if spec is None:
        return []
    if isinstance(spec, str):
        return [spec]
    cols = list(spec)
    if not all(isinstance(c, str) for c in cols):
        raise LogError(f"`{what}` must name columns (strings), got {cols!r}")
    return cols


@dataclass(eq=False)
class Log:
    """A recorded joint log, time-major, SI units, ``K`` samples of an ``n``-joint robot:

    - ``t (K,)`` s, strictly increasing;
    - ``q (K, n)`` joint positions, rad (the paper's coordinates: ``q1`` absolute, the others
      relative);
    - ``qd (K, n)`` measured joint speeds, rad/s, or None (then estimated from ``q``:
      :meth:`derivatives`);
    - ``tau (K, n_actuated)`` applied torques of the actuated joints in chain order, N·m (a
      passive joint has none), or None; ``tau[k]`` is taken as held over ``[t_k, t_{k+1})``;
    - ``names`` the joints' names (``n``; a CSV's position columns by default);
    - ``columns``: which source column (or array) each field came from, for error messages;
    - ``source``: the file it was read from, if any;
    - ``first_row``: the source's row number of sample 0, for error messages (0 for arrays, 1
      for a CSV: the first line after the header);
    - ``check_degrees``: refuse angle columns that look like degrees (:data:`DEGREES_LIMIT`);
      set False for a joint that really turns more than a full turn.

    The constructor checks everything (shapes, finite values, monotonic time, degrees) and
    raises :class:`~brachiation.errors.LogError` naming the column and row.
    """

    t: np.ndarray
    q: np.ndarray
    tau: np.ndarray | None = None
    qd: np.ndarray | None = None
    names: tuple[str, ...] | None = None
    columns: dict = field(default_factory=dict)
    source: str | None = None
    first_row: int = 0
    check_degrees: bool = True

    def __post_init__(self):
        src = self.source
        self.t = self._array("t", self.t, 1)
        k = len(self.t)
        if k < 2:
            raise LogError(f"a log needs at least 2 samples, got {k}", path=src, column="t")
        self.q = self._array("q", self.q, 2, rows=k)
        n = self.q.shape[1]
        if n < 2:
            raise LogError(
                f"`q` has {n} column(s): a brachiation robot has at least 2 joints",
                path=src,
                column="q",
            )
        if self.qd is not None:
            self.qd = self._array("qd", self.qd, 2, rows=k, cols=n)
        if self.tau is not None:
            self.tau = self._array("tau", self.tau, 2, rows=k)
        if self.names is None:
            cols = self.columns.get("q", [])
            self.names = tuple(cols if len(cols) == n else [f"q{i + 1}" for i in range(n)])
        self.names = tuple(str(s) for s in self.names)
        if len(self.names) != n:
            raise LogError(f"{len(self.names)} names for {n} joints", path=src, column="names")
        self._check_time()
        if self.check_degrees:
            self._check_degrees()

    def _column_name(self, what: str, j: int) -> str:
        cols = self.columns.get(what)
        return cols[j] if cols and j < len(cols) else f"{what}[:, {j}]"

    def _array(self, what: str, v, ndim: int, rows=None, cols=None) -> np.ndarray:
        try:
            a = np.array(v, dtype=float)
        except (TypeError, ValueError) as e:
            problem = f"`{what}` is not numeric ({e})"
            raise LogError(problem, path=self.source, column=what) from None
        if a.ndim == 1 and ndim == 2 and what == "tau":
            a = a[:, None]  # one actuated joint
        if a.ndim != ndim:
            want = "(K,)" if ndim == 1 else "(K, columns)"
            raise LogError(
                f"`{what}` must have shape {want}, got {a.shape}", path=self.source, column=what
            )
        if rows is not None and a.shape[0] != rows:
            raise LogError(
                f"`{what}` has {a.shape[0]} rows but `t` has {rows}", path=self.source, column=what
            )
        if cols is not None and a.shape[1] != cols:
            raise LogError(
                f"`{what}` has {a.shape[1]} columns but `q` has {cols}",
                path=self.source,
                column=what,
            )
        bad = ~np.isfinite(a if a.ndim == 2 else a[:, None])
        if bad.any():
            j = int(np.argmax(bad.any(axis=0)))
            rows_bad = np.flatnonzero(bad[:, j])
            first = int(rows_bad[0])
            last = first
            while last + 1 < len(a) and bad[last + 1, j]:
                last += 1
            name = self._column_name(what, j) if a.ndim == 2 else self.columns.get(what, [what])[0]
            count = last - first + 1
            first, last = first + self.first_row, last + self.first_row
            run = f"row {first}" if last == first else f"rows {first}–{last}"
            raise LogError(
                f"column `{name}` has a run of {count} NaN/inf value(s) at {run} "
                f"({len(rows_bad)} non-finite in all): fill or cut them (Log.segments) first",
                path=self.source,
                column=name,
                row=first,
            )
        return a

    def _check_time(self) -> None:
        dt = np.diff(self.t)
        bad = np.flatnonzero(dt <= 0)
        if bad.size:
            r = int(bad[0]) + 1
            name = self.columns.get("t", ["t"])[0]
            raise LogError(
                f"time column `{name}` is not strictly increasing at row {r + self.first_row} "
                f"({float(self.t[r - 1])!r} s, then {float(self.t[r])!r} s)",
                path=self.source,
                column=name,
                row=r + self.first_row,
            )

    def _check_degrees(self) -> None:
        for j in range(self.q.shape[1]):
            c = self.q[:, j]
            top, span = float(np.abs(c).max()), float(c.max() - c.min())
            if top > DEGREES_LIMIT or span > 2 * math.pi:
                name = self._column_name("q", j)
                r = int(np.argmax(np.abs(c)))
                raise LogError(
                    f"column `{name}` reaches {c[r]:.4g} at row {r + self.first_row} and spans "
                    f"{span:.4g}: that looks like degrees (joint angles are in rad; use "
                    f"np.deg2rad)",
                    path=self.source,
                    column=name,
                    row=r + self.first_row,
                )

    # ------------------------------------------------------------------ sizes and checks
    @property
    def n(self) -> int:
        """Number of joints."""
        return self.q.shape[1]

    def __len__(self) -> int:
        return len(self.t)

    @property
    def duration(self) -> float:
        """``t[-1] − t[0]``, s."""
        return float(self.t[-1] - self.t[0])

    def check(self, robot) -> Log:
        """This log, after checking it fits ``robot``: ``n`` position columns and
        ``n_actuated`` torque columns (and ``n`` speed columns if any). Raises
        :class:`~brachiation.errors.LogError` naming the columns otherwise."""
        cols = self.columns
        if self.n != robot.n:
            raise LogError(
                f"the log has {self.n} position columns {list(self.names)} but the robot has "
                f"{robot.n} joints",
                path=self.source,
                column=",".join(cols.get("q", self.names)),
            )
        if self.tau is not None and self.tau.shape[1] != robot.n_actuated:
            have = cols.get("tau", [f"tau[:, {j}]" for j in range(self.tau.shape[1])])
            act = [i + 1 for i, a in enumerate(robot.actuated) if a]
            raise LogError(
                f"the log has {self.tau.shape[1]} torque columns {list(have)} but the robot "
                f"has {robot.n_actuated} actuated joints (joints {act}); a passive joint has "
                f"no torque column",
                path=self.source,
                column=",".join(have),
            )
        return self

    # ------------------------------------------------------------------ readers and writers
    @classmethod
    def from_csv(cls, path, *, time: str, q, qd=None, tau, names=None, delimiter: str = ",") -> Log:
        """Reads a CSV file with a header line; each keyword names the column(s) to read,
        e.g. ``time="t", q=["shoulder_pos", "elbow_pos"], tau=["elbow_torque"]``.

        ``q`` in rad (n columns, chain order), ``qd`` in rad/s (n columns) or None, ``tau`` in
        N·m (the actuated joints only, chain order; None for a log without torques), ``time``
        in s. Other columns are ignored. An empty cell reads as NaN (and is refused as a NaN
        run). Raises :class:`~brachiation.errors.LogError` naming the file, the column and the
        row (1 = the first line after the header) for a missing column, a non-numeric cell and
        every check of :class:`Log`.
        """
        path = Path(path)
        if not path.is_file():
            raise LogError("file not found", path=path)
        size = path.stat().st_size
        if size > io.MAX_READ_BYTES:
            raise LogError(
                f"{size:.3g} bytes, more than io.MAX_READ_BYTES = {io.MAX_READ_BYTES:.3g}; "
                f"raise it to read larger files",
                path=path,
            )
        spec = {"t": _cols(time, "time"), "q": _cols(q, "q")}
        spec["qd"] = _cols(qd, "qd")
        spec["tau"] = _cols(tau, "tau")
        if len(spec["t"]) != 1:
            raise LogError("`time` must name one column", path=path, column="time")
        try:
            with path.open(newline="", encoding="utf-8-sig") as f:
                reader = csv.reader(f, delimiter=delimiter)
                header = next(reader, None)
                if header is None:
                    raise LogError("empty file (no header line)", path=path)
                header = [h.strip() for h in header]
                index = {}
                for what, names_ in spec.items():
                    for c in names_:
                        if c not in header:
                            raise LogError(
                                f"no column `{c}` (for `{what}`); the header has "
                                f"{header[:20]}{' …' if len(header) > 20 else ''}",
                                path=path,
                                column=c,
                            )
                        index[c] = header.index(c)
                wanted = list(dict.fromkeys(c for v in spec.values() for c in v))
                data = {c: [] for c in wanted}
                for r, row in enumerate(reader, start=1):
                    if not row:
                        continue
                    for c in wanted:
                        i = index[c]
                        cell = row[i].strip() if i < len(row) else ""
                        try:
                            data[c].append(float(cell) if cell else math.nan)
                        except ValueError:
                            raise LogError(
                                f"column `{c}` row {r}: {cell[:40]!r} is not a number",
                                path=path,
                                column=c,
                                row=r,
                            ) from None
        except UnicodeDecodeError as e:
            raise LogError(f"not a text (UTF-8) CSV file ({e.reason})", path=path) from None
        except csv.Error as e:
            raise LogError(f"malformed CSV ({e})", path=path) from None

        def stack(what):
            if not spec[what]:
                return None
            return np.column_stack([data[c] for c in spec[what]])

        t = np.asarray(data[spec["t"][0]], dtype=float)
        if len(t) < 2:
            raise LogError(f"{len(t)} data rows: a log needs at least 2", path=path)
        # Rows count from 1 after the header in a CSV.
        return cls(
            t=t,
            q=stack("q"),
            qd=stack("qd"),
            tau=stack("tau"),
            names=names,
            columns={k: v for k, v in spec.items() if v},
            source=str(path),
            first_row=1,
        )

    def to_npz(self, path) -> Path:
        """Writes the log (``.npz`` of :mod:`brachiation.io`, format :data:`FORMAT`) so that
        :meth:`from_npz` restores it exactly. Returns the path."""
        arrays = {"t": self.t, "q": self.q}
        if self.qd is not None:
            arrays["qd"] = self.qd
        if self.tau is not None:
            arrays["tau"] = self.tau
        info = {"names": list(self.names), "columns": self.columns}
        return io.write(path, FORMAT, arrays, info)

    @classmethod
    def from_npz(cls, path, *, time: str = "t", q: str = "q", qd=None, tau="tau") -> Log:
        """Reads a log written by :meth:`to_npz`, or any ``.npz`` whose arrays hold ``time``
        (K,) s, ``q`` (K, n) rad, ``qd`` (K, n) rad/s (optional) and ``tau`` (K, n_actuated)
        N·m (keywords name the arrays). Pickled (object) arrays are refused, and arrays that
        would decompress beyond ``io.MAX_READ_BYTES``. Raises
        :class:`~brachiation.errors.LogError` naming the file and the array."""
        path = Path(path)
        if not path.is_file():
            raise LogError("file not found", path=path)
        try:
            with zipfile.ZipFile(path) as z:
                members = {i.filename.removesuffix(".npy"): i for i in z.infolist()}
                ours = io.HEADER in members
        except (zipfile.BadZipFile, OSError) as e:
            raise LogError(f"not a readable .npz file ({e})", path=path) from None
        if ours:
            data, info = io.read(
                path, FORMAT, ["t", "q"], error=LogError, optional=lambda _: ["qd", "tau"]
            )
            names = info.get("names")
            columns = info.get("columns") if isinstance(info.get("columns"), dict) else {}
            return cls(
                t=data["t"],
                q=data["q"],
                qd=data.get("qd"),
                tau=data.get("tau"),
                names=tuple(names) if isinstance(names, list) else None,
                columns=columns,
                source=str(path),
            )
        total = sum(i.file_size for i in members.values())
        if total > io.MAX_READ_BYTES:
            raise LogError(
                f"its arrays hold {total:.3g} bytes, more than io.MAX_READ_BYTES", path=path
            )
        keys = {"t": time, "q": q, "qd": qd, "tau": tau}
        out = {}
        try:
            with np.load(path, allow_pickle=False) as z:
                for what, key in keys.items():
                    if key is None:
                        out[what] = None
                        continue
                    if key not in z.files:
                        raise LogError(
                            f"no array `{key}` (for `{what}`); the file has {sorted(z.files)}",
                            path=path,
                            column=key,
                        )
                    out[what] = z[key]
        except (ValueError, OSError, zipfile.BadZipFile) as e:
            if isinstance(e, LogError):
                raise
            raise LogError(f"not a readable .npz file ({e})", path=path) from None
        return cls(**out, columns={k: [v] for k, v in keys.items() if v}, source=str(path))

    @classmethod
    def from_run(cls, run) -> Log:
        """The log of a closed-loop :class:`~brachiation.Run`: its ``K`` control steps
        (``t[:-1]``, ``q[:-1]``, ``qd[:-1]`` and ``tau``, each torque held over its step; the
        final state has no torque and is dropped)."""
        for a in ("t", "q", "qd", "tau"):
            if not hasattr(run, a):
                raise LogError(f"from_run needs a Run (with `{a}`), got {type(run).__name__}")
        k = len(run.tau)
        return cls(t=run.t[:k], q=run.q[:k], qd=run.qd[:k], tau=run.tau)

    # ------------------------------------------------------------------ processing
    def dt(self) -> float:
        """The sample step, s, if the log is uniformly sampled (every step within 1 % of the
        median); else :class:`~brachiation.errors.LogError` (use :meth:`resample`)."""
        d = np.diff(self.t)
        med = float(np.median(d))
        worst = int(np.argmax(np.abs(d - med)))
        if abs(d[worst] - med) > 0.01 * med:
            raise LogError(
                f"not uniformly sampled: step {d[worst]:.4g} s at row "
                f"{worst + 1 + self.first_row} against a median of {med:.4g} s; call "
                f".resample(dt) first",
                path=self.source,
                column=self.columns.get("t", ["t"])[0],
                row=worst + 1 + self.first_row,
            )
        return med

    def resample(self, dt: float) -> Log:
        """The log on the uniform grid ``t[0] + k·dt`` (s) within its span: positions and
        speeds interpolated linearly, torques held (zero-order hold: the value of the last
        sample at or before each time, as a motor command is)."""
        if not (math.isfinite(dt) and dt > 0):
            raise LogError(f"`dt` must be finite and positive, got {dt}")
        k = math.floor(self.duration / dt + 1e-9) + 1
        if k < 2:
            raise LogError(f"dt = {dt} s leaves fewer than 2 samples of a {self.duration} s log")
        t = self.t[0] + dt * np.arange(k)

        def lin(a):
            return None if a is None else np.column_stack([np.interp(t, self.t, c) for c in a.T])

        tau = None
        if self.tau is not None:
            idx = np.clip(np.searchsorted(self.t, t, side="right") - 1, 0, len(self.t) - 1)
            tau = self.tau[idx]
        return Log(
            t=t,
            q=lin(self.q),
            qd=lin(self.qd),
            tau=tau,
            names=self.names,
            columns=self.columns,
            source=self.source,
        )

    def slice(self, start: int, stop: int) -> Log:
        """Samples ``start:stop`` (array rows) as a new log."""
        return Log(
            first_row=self.first_row + start,
            t=self.t[start:stop],
            q=self.q[start:stop],
            qd=None if self.qd is None else self.qd[start:stop],
            tau=None if self.tau is None else self.tau[start:stop],
            names=self.names,
            columns=self.columns,
            source=self.source,
        )

    def segments(self, at=None, *, gap: float | None = None, jump: float = 0.5) -> list[Log]:
        """The log cut into pieces.

        ``at``: times (s) to cut at; each piece starts at the first sample at or after a cut.
        Without ``at``, the log is cut where a recording of several swings separates them:
        at pauses in time longer than ``gap`` (s; default 10 × the median step) and at
        position jumps larger than ``jump`` (rad between neighbouring samples, default 0.5:
        500 rad/s at 1 kHz, no swing moves that fast) — a catch, where the robot is re-rooted
        at its other gripper and the angles restart in the new chain's coordinates. Pieces of
        fewer than 2 samples are dropped.
        """
        if at is not None:
            cuts = np.searchsorted(self.t, np.sort(np.asarray(at, dtype=float)), side="left")
        else:
            d = np.diff(self.t)
            gap = 10 * float(np.median(d)) if gap is None else gap
            big = (d > gap) | (np.abs(np.diff(self.q, axis=0)).max(axis=1) > jump)
            cuts = np.flatnonzero(big) + 1
        bounds = [0, *[int(c) for c in cuts if 0 < c < len(self)], len(self)]
        bounds = sorted(set(bounds))
        return [self.slice(a, b) for a, b in itertools.pairwise(bounds) if b - a >= 2]

    def derivatives(
        self, window: float = DEFAULT_WINDOW, order: int = DEFAULT_ORDER
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Smoothed positions, speed and acceleration estimates ``(q, qd, qdd)``, each
        ``(K, n)`` in rad, rad/s, rad/s², by a Savitzky–Golay filter
        (:func:`scipy.signal.savgol_filter`): a least-squares polynomial of ``order`` fitted
        over a centred window of ``window`` s (rounded to an odd number of samples, at least
        ``order + 2``) and differentiated.

        **Lag: none.** The window is centred (non-causal: each estimate uses ``window/2`` s of
        later samples), so the estimates are not delayed; a causal filter of the same window
        would lag by ``window/2``. Within ``window/2`` of either end the polynomial of the end
        window is used (``mode="interp"``). The log must be uniformly sampled (:meth:`dt`).
        """
        dt = self.dt()
        if not (isinstance(order, int) and 2 <= order <= 6):
            raise LogError(f"`order` must be an integer in 2…6, got {order!r}")
        w = window_samples(window, dt, order)
        if w > len(self):
            raise LogError(
                f"the Savitzky–Golay window ({w} samples, {w * dt:.3g} s) is longer than the "
                f"log ({len(self)} samples)",
                path=self.source,
            )

        def sg(deriv):
            return savgol_filter(self.q, w, order, deriv=deriv, delta=dt, axis=0, mode="interp")

        return sg(0), sg(1), sg(2)
