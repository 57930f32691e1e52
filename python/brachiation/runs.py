"""One closed-loop run (:class:`Run`, what :func:`brachiation.track` returns): its arrays,
the rule that judges its ``status`` at the grasp time (:data:`MISS_TOLERANCE`), and its file
(:meth:`Run.save`/:meth:`Run.load`: one ``.npz`` through :mod:`brachiation.io`; a re-plan's
plan is stored in the plan's own encoding, :meth:`brachiation.Plan.to_arrays`)."""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brachiation import io, schema, validate
from brachiation._core import BodyTrajectory, ContactEvent, Robot
from brachiation.catching import Catch
from brachiation.errors import ParameterError, RunFileError
from brachiation.planning import Plan
from brachiation.planning.trajectory import ARRAYS as PLAN_ARRAYS
from brachiation.planning.trajectory import HEADER as PLAN_HEADER
from brachiation.replan import Replan

__all__ = ["FORMAT", "MISS_TOLERANCE", "Run", "run_status"]

MISS_TOLERANCE = 0.02
"""Largest tip distance from the bar at the grasp time ``T`` for a run to be ``"ok"``, m (the
paper's 2 cm)."""


@dataclass(eq=False)
class Run:
    """One closed-loop run (time-major arrays, SI units), ``K`` control steps of ``dt``:

    - ``t (K+1,)`` s; ``q``, ``qd (K+1, n)`` the true plant state (rad, rad/s);
    - ``tau (K, n_actuated)`` N·m (the actuated joints in chain order), ``tau[k]`` held over
      ``[t_k, t_{k+1})``;
    - ``tip (K+1, 2)`` m; ``tip_ref`` the reference tip; ``tip_error = tip − tip_ref``;
    - ``q_ref``, ``qd_ref (K+1, n)``, ``tau_ref (K, n_actuated)``: the reference at the same times
      (the plan, then its final pose at rest with the grasp-holding torque after ``T``);
    - ``energy`` = ``Σ_k τ_k·(q_{k+1} − q_k)`` over the actuated joints, ``energy_abs`` with
      absolute values per term, J (CONVENTIONS.md);
    - ``solve_times (K,)`` wall time of each controller step, s; ``fallbacks`` steps whose
      torque fell back to the saturated reference (a failed QP or a non-finite measurement);
      ``status`` ``"ok"`` or what went wrong (an early stop, fallbacks, or ``"missed the bar:
      …"`` when the tip is more than ``MISS_TOLERANCE`` = 2 cm from the reference at ``T``);
    - ``contacts``: :class:`~brachiation.ContactEvent` list, ``bodies``: one
      :class:`~brachiation.BodyTrajectory` per free body (empty without bodies);
    - ``grasp``: the :class:`Catch` of a run tracked with ``grasp=`` (else None);
    - ``robot``, ``target`` (m), ``obstacles``: what the run was simulated with; ``meta``
      free JSON annotations (the player reads ``label`` and a ladder swing's world ``origin``);
    - ``replans``: the :class:`~brachiation.Replan` records of ``track(replan=…)``, in order
      (the reference switches to ``replan.plan`` at ``replan.t_applied``).

    ``run.save(path)`` writes it losslessly, ``Run.load(path)`` reads it back.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    tip: np.ndarray
    tip_ref: np.ndarray
    q_ref: np.ndarray
    qd_ref: np.ndarray
    tau_ref: np.ndarray
    solve_times: np.ndarray
    energy: float
    energy_abs: float
    fallbacks: int
    status: str
    controller: str
    dt: float
    T: float
    completed: bool = True
    contacts: list = field(default_factory=list)
    bodies: list = field(default_factory=list)
    robot: Robot | None = None
    target: tuple[float, float] | None = None
    obstacles: list = field(default_factory=list)
    meta: dict = field(default_factory=dict)
    replans: list = field(default_factory=list)
    grasp: Catch | None = None

    def save(self, path) -> Path:
        """Writes the run to ``path`` (``.npz`` of float64 arrays + JSON header): every field
        round-trips through :meth:`load` (arrays bit for bit, contacts, bodies with spin, robot,
        target, obstacles, controller, status, fallbacks, dt, T). Returns the path."""
        if self.robot is None:
            raise ParameterError("`Run.robot` is None: a run file needs the robot")
        arrays = {k: getattr(self, k) for k in ARRAYS}
        for i, b in enumerate(self.bodies):
            for k in ("position", "velocity", "spin"):
                arrays[f"body{i}_{k}"] = getattr(b, k)
        replans = []
        for i, r in enumerate(self.replans):
            replans.append(_replan_to_dict(r))
            if r.plan is not None:
                plan_arrays, replans[-1]["plan"] = r.plan.to_arrays()
                arrays.update({f"replan{i}_{k}": v for k, v in plan_arrays.items()})
        info = {
            "robot": self.robot.to_dict(),
            "target": None if self.target is None else [float(x) for x in self.target],
            "obstacles": io.obstacles_to_list(self.obstacles),
            "bodies": [{"radius": float(b.radius), "mass": float(b.mass)} for b in self.bodies],
            "contacts": [_contact_to_dict(c) for c in self.contacts],
            "meta": self.meta,
            "replans": replans,
            "grasp": None if self.grasp is None else self.grasp.to_dict(),
            **{k: _plain(getattr(self, k)) for k in _SCALARS},
        }
        return io.write(path, FORMAT, arrays, info)

    @classmethod
    def load(cls, path) -> Run:
        """Reads a run written by :meth:`save` (the same types as a run from :func:`track`);
        raises :class:`~brachiation.errors.RunFileError` naming the file and the problem:
        every header field is checked for type and range (:data:`HEADER`) and every array for
        shape and finiteness before any object is built."""
        data, info = io.read(
            path, FORMAT, ARRAYS, RunFileError, optional=_listed_arrays, shapes=_array_shapes
        )
        return io.decode(path, info, lambda m: _from_file(cls, data, m), RunFileError, HEADER)

    @property
    def tip_error(self) -> np.ndarray:
        """Tip minus reference tip ``(K+1, 2)``, m."""
        return self.tip - self.tip_ref

    @property
    def final_tip_error(self) -> np.ndarray:
        """``tip_error[-1]`` ``(2,)``, m."""
        return self.tip_error[-1]

    @property
    def x(self) -> np.ndarray:
        """States ``[q, qd]`` ``(K+1, 2n)``."""
        return np.hstack([self.q, self.qd])

    def __repr__(self) -> str:
        e = 1e3 * self.final_tip_error
        return (
            f"Run(controller={self.controller!r}, steps={self.tau.shape[0]}, "
            f"final tip error=({e[0]:+.2f}, {e[1]:+.2f}) mm, E={self.energy:.3f} J, "
            f"status={self.status!r})"
        )


def run_status(core: str, r, big_t: float, dt: float, *, bar=None, catch=None) -> str:
    """The core's status ``core``, with the miss added: a run that reaches the grasp time
    ``big_t`` s with the tip farther than :data:`MISS_TOLERANCE` from the bar is not ``"ok"``.
    The run is judged at its first sample at or after ``big_t`` (with a control period longer
    than the swing, that is the run's end, not its start). The bar is ``bar`` ``(2,)`` m when
    the run was given one (a re-planner's target), else the reference's end; a ``catch``
    (:class:`~brachiation.Catch`) that did not close is a miss whatever the tracking did.
    ``r`` is the core's run result (its ``t``, ``tip``, ``tip_ref``), ``dt`` its control period,
    s."""
    k = math.ceil(big_t / dt * (1.0 - 1e-9))
    if k >= len(r.t):
        return core  # stopped (or asked to stop) before the grasp: nothing to judge
    goal = np.asarray(r.tip_ref[k]) if bar is None else np.asarray(bar, dtype=float)
    err = float(np.linalg.norm(np.asarray(r.tip[k]) - goal))
    if catch is not None and not catch.caught:
        missed = f"missed the bar: the gripper did not close ({catch.reason})"
    elif not err <= MISS_TOLERANCE:  # NaN too: a state that blew up missed the bar
        missed = (
            f"missed the bar: the tip is {1e3 * err:.1f} mm from it at t = {r.t[k]:.3f} s "
            f"(T = {big_t:.3f} s, tolerance {1e3 * MISS_TOLERANCE:.0f} mm)"
        )
    else:
        return core
    return missed if core == "ok" else f"{core}; {missed}"


FORMAT = "brachiation.run/3"
"""Tag of run files (``/1`` lacked the reference, contact geometry and body spin; ``/2`` kept
of a re-plan's plan only its arrays, method and margin)."""
ARRAYS = ("t", "q", "qd", "tau", "tip", "tip_ref", "q_ref", "qd_ref", "tau_ref", "solve_times")
"""The run's arrays (:class:`Run`'s first fields), stored as they are."""
_SCALARS = ("energy", "energy_abs", "fallbacks", "status", "controller", "dt", "T", "completed")


def _listed_arrays(info: dict) -> list[str]:
    """The per-body and per-re-plan arrays the header ``info`` lists (the only other members
    of a run file that are read; ``info`` is not checked yet: a malformed list lists none)."""
    bodies, replans = info.get("bodies"), info.get("replans")
    names = []
    if isinstance(bodies, list):
        names += [f"body{i}_{k}" for i in range(len(bodies)) for k in _BODY]
    if isinstance(replans, list):
        for i, r in enumerate(replans):
            if isinstance(r, dict) and r.get("plan") is not None:
                names += [f"replan{i}_{k}" for k in PLAN_ARRAYS]
    return names


_BODY = ("position", "velocity", "spin")


def _array_shapes(claimed: dict) -> None:
    """Refuses, before any data is read, array shapes of a run file (name → shape, from the
    ``.npy`` headers) that disagree with ``t (K+1,)`` and ``q (K+1, n)``: the states
    ``(K+1, n)``, torques ``(K, m)`` (``m`` actuated joints: whether ``m`` is the robot's is
    checked once the robot is built), tips ``(K+1, 2)``, ``solve_times (K,)``, each body's
    ``(K+1, 2)`` and ``(K+1,)``, each re-plan's plan arrays (:meth:`Plan.array_shapes`)."""
    schema.dims(claimed, {"t": 1, "q": 2, "tau": 2})
    k1, n, m = claimed["t"][0], claimed["q"][1], claimed["tau"][1]
    if k1 < 1:
        raise schema.Invalid("t", "holds no sample")
    want = {"q": (k1, n), "qd": (k1, n), "q_ref": (k1, n), "qd_ref": (k1, n), "tip": (k1, 2)}
    want |= {"tip_ref": (k1, 2), "tau": (k1 - 1, m), "tau_ref": (k1 - 1, m)}
    want |= {"solve_times": (k1 - 1,)}
    for name in claimed:
        body = re.fullmatch(r"body\d+_(position|velocity|spin)", name)
        if body:
            want[name] = (k1,) if body.group(1) == "spin" else (k1, 2)
    schema.shapes(claimed, want)
    for i in sorted({int(m.group(1)) for m in map(_REPLAN_ARRAY.match, claimed) if m}):
        Plan.array_shapes(claimed, prefix=f"replan{i}_")


_REPLAN_ARRAY = re.compile(r"replan(\d+)_t$")
_CONTACT = ("t", "link", "body", "obstacle", "other_body", "impulse", "point", "normal", "gap")
_REPLAN = tuple(f.name for f in dataclasses.fields(Replan) if f.name != "plan")
"""A re-plan's fields in the run file's header (its plan: :meth:`Plan.to_arrays`)."""

_S = schema
_TIME = _S.Real()
_M = validate.MAX_COORDINATE  # positions in a scene, m: beyond it nothing is physical
_POINT = _S.point(lo=-_M, hi=_M)
_OBSTACLE = _S.Row(_S.Real(lo=-_M, hi=_M), _S.Real(lo=-_M, hi=_M), _S.Real(gt=0.0, hi=_M))
_INDEX = _S.Nullable(_S.Int(0, 1_000_000))
_CATCH = _S.Record(
    {"caught": _S.Bool()},
    {
        "t": _S.Nullable(_TIME),
        "speed": _S.Nullable(_S.Real(lo=0.0)),
        "energy_lost": _S.Nullable(_S.Real()),
        "distance": _S.Nullable(_S.Real(lo=0.0)),
        "reason": _S.Nullable(_S.Str()),
        "max_drift": _S.Real(lo=0.0),
    },
)
_GRIP = _S.Record(
    {"t0": _TIME, "t1": _TIME, "origin": _POINT, "reversed": _S.Bool()},
)
_META = _S.Record(
    {},
    {
        "label": _S.Str(max_len=200),
        "controller": _S.Str(max_len=200),
        "origin": _POINT,
        "grips": _S.List(_GRIP, min_len=1),
        "catches": _S.List(_CATCH),
        "ladder": _S.Bool(),
        "swing": _S.Int(),
    },
    extra=_S.Json(),
)
"""A run's ``meta``: free JSON annotations (32 levels at most), with the keys the player and
the ladder read typed."""
_REPLAN_HEADER = _S.Record(
    {
        "t_detect": _TIME,
        "t_trigger": _TIME,
        "t_start": _TIME,
        "reason": _S.Str(max_len=200),
        "value": _S.Real(nan=True, inf=True),
        "solve_time": _S.Real(lo=0.0),
        "success": _S.Bool(),
        "status": _S.Str(),
        "plan": _S.Nullable(PLAN_HEADER),
        "t_applied": _S.Nullable(_TIME),
        "overrun": _S.Bool(),
        "check_time": _S.Real(lo=0.0),
    }
)
_CONTACT_HEADER = _S.Record(
    {
        "t": _TIME,
        "link": _INDEX,
        "body": _INDEX,
        "obstacle": _INDEX,
        "other_body": _INDEX,
        "impulse": _S.point(),
        "point": _S.point(),
        "normal": _S.point(),
        "gap": _S.Real(),
    }
)
HEADER = _S.Record(
    {
        "format": _S.Str(),
        "robot": _S.Record({}, extra=_S.Json(4)),  # its values are the core's to check
        "target": _S.Nullable(_POINT),
        "obstacles": _S.List(_OBSTACLE),
        "bodies": _S.List(_S.Record({"radius": _S.Real(gt=0.0), "mass": _S.Real(gt=0.0)})),
        "contacts": _S.List(_CONTACT_HEADER),
        "meta": _META,
        "replans": _S.List(_REPLAN_HEADER),
        "energy": _S.Real(),
        "energy_abs": _S.Real(lo=0.0),
        "fallbacks": _S.Int(),
        "status": _S.Str(),
        "controller": _S.Str(max_len=200),
        "dt": _S.Real(gt=0.0),
        "T": _S.Real(gt=0.0),
        "completed": _S.Bool(),
    },
    {"grasp": _S.Nullable(_CATCH)},
)
"""What a run file's header may hold (:mod:`brachiation.schema`): every field typed, times
and positions finite, sizes and counts non-negative, ``dt`` and ``T`` positive."""


def _plain(v):
    """``v`` as a JSON value (numpy scalars and arrays to Python floats and lists)."""
    if isinstance(v, np.ndarray):
        return v.tolist()
    if isinstance(v, np.generic):
        return v.item()
    return v


def _contact_to_dict(c) -> dict:
    return {k: _plain(getattr(c, k)) for k in _CONTACT}


def _replan_to_dict(r: Replan) -> dict:
    """The header of ``r`` without its plan (``"plan": None``; :meth:`Run.save` adds it)."""
    return {**{k: _plain(getattr(r, k)) for k in _REPLAN}, "plan": None}


def _replan_from_file(i: int, d: dict, data: dict) -> Replan:
    plan = None
    if d["plan"] is not None:
        missing = [k for k in PLAN_ARRAYS if f"replan{i}_{k}" not in data]
        if missing:
            raise schema.Invalid(f"replan{i}_{missing[0]}", "is missing (the header lists it)")
        arrays = {k: data[f"replan{i}_{k}"] for k in PLAN_ARRAYS}
        plan = Plan.from_arrays(arrays, d["plan"])
    return Replan(**{k: d[k] for k in _REPLAN}, plan=plan)


def _from_file(cls, data: dict, m: dict) -> Run:
    """The run of a checked header ``m`` and its arrays ``data``: every array's shape and
    finiteness is checked against the robot and ``t`` (:func:`brachiation.schema.arrays`)
    before an object is built."""
    robot = Robot.from_dict(m["robot"])
    t = data["t"]
    if t.ndim != 1 or t.size < 1:
        raise schema.Invalid("t", f"must be a non-empty 1-D array, got shape {t.shape}")
    n, nu, k1 = robot.n, robot.n_actuated, t.size
    shapes = {"t": (k1,), "q": (k1, n), "qd": (k1, n), "tau": (k1 - 1, nu), "tip": (k1, 2)}
    shapes |= {"tip_ref": (k1, 2), "q_ref": (k1, n), "qd_ref": (k1, n), "tau_ref": (k1 - 1, nu)}
    shapes |= {"solve_times": (k1 - 1,)}
    schema.arrays(data, shapes)
    if np.any(np.diff(t) <= 0.0):
        raise schema.Invalid("t", "must be finite and strictly increasing")
    if np.any(data["solve_times"] < 0.0):
        raise schema.Invalid("solve_times", "must be ≥ 0 s")
    if m["fallbacks"] > k1 - 1:
        raise schema.Invalid("fallbacks", f"is {m['fallbacks']}, more than the {k1 - 1} steps")
    for i in range(len(m["bodies"])):
        for k, shape in (("position", (k1, 2)), ("velocity", (k1, 2)), ("spin", (k1,))):
            if f"body{i}_{k}" not in data:
                raise schema.Invalid(f"body{i}_{k}", "is missing (the header lists the body)")
            schema.arrays(data, {f"body{i}_{k}": shape})
    bodies = [
        BodyTrajectory(
            position=data[f"body{i}_position"],
            velocity=data[f"body{i}_velocity"],
            spin=data[f"body{i}_spin"],
            radius=b["radius"],
            mass=b["mass"],
        )
        for i, b in enumerate(m["bodies"])
    ]
    for i, c in enumerate(m["contacts"]):
        if c["link"] is not None and c["link"] >= n:
            raise schema.Invalid(f"contacts[{i}].link", f"is {c['link']}: the robot has {n} links")
        for key, count in (("body", len(bodies)), ("other_body", len(bodies))):
            if c[key] is not None and c[key] >= count:
                raise schema.Invalid(f"contacts[{i}].{key}", f"is {c[key]}: {count} bodies")
        if c["obstacle"] is not None and c["obstacle"] >= len(m["obstacles"]):
            raise schema.Invalid(
                f"contacts[{i}].obstacle", f"is {c['obstacle']}: {len(m['obstacles'])} obstacles"
            )
    grips = m["meta"].get("grips") or []
    for i, g in enumerate(grips):
        first = t[0] if i == 0 else grips[i - 1]["t1"]
        tol = 1e-9 * max(1.0, abs(float(t[-1])))
        if not (abs(g["t0"] - first) <= tol and g["t0"] < g["t1"] <= t[-1] + tol):
            raise schema.Invalid(
                f"meta.grips[{i}]",
                f"must run on from t = {first:.6g} s to a later time within the run "
                f"(≤ {t[-1]:.6g} s), got [{g['t0']:.6g}, {g['t1']:.6g}] s",
            )
        if not np.any((t > g["t0"] + tol) & (t <= g["t1"] + tol)):
            raise schema.Invalid(f"meta.grips[{i}]", "holds no sample of the run")
    obstacles = io.obstacles_from_list(m["obstacles"])
    replans = [_replan_from_file(i, d, data) for i, d in enumerate(m["replans"])]
    return cls(
        **{k: data[k] for k in ARRAYS},
        **{k: m[k] for k in _SCALARS},
        contacts=[ContactEvent(**c) for c in m["contacts"]],
        bodies=bodies,
        robot=robot,
        target=None if m["target"] is None else tuple(m["target"]),
        obstacles=obstacles,
        meta=m["meta"],
        replans=replans,
        grasp=None if m.get("grasp") is None else Catch.from_dict(m["grasp"]),
    )
