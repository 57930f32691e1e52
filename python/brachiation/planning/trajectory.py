"""The planned swing (:class:`Plan`): knot arrays, derived quantities, the transcription's
own interpolant, re-simulation, and its file (``Plan.save``/``Plan.load``)."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicHermiteSpline

from brachiation import io, schema, validate
from brachiation._core import Robot, simulate
from brachiation.chain import actuated_joints
from brachiation.errors import ParameterError, PlanFileError, ShapeError
from brachiation.planning.limits import DEFAULT_MARGIN

METHODS = ("paper", "trapezoidal", "rk4")
"""Available transcriptions (see :mod:`brachiation.planning.transcription`)."""
HELD = ("paper", "rk4")
"""The transcriptions whose torque is held over each step (``tau[N] = 0``)."""
DEFAULT_METHOD = "trapezoidal"
"""The transcription of :class:`~brachiation.Planner`, :func:`~brachiation.plan` and
:func:`~brachiation.traverse` unless ``method`` says otherwise. Chosen by
``benchmarks/bench_transcription.py`` over 2-, 3-, 4- and 5-link robots and swing times of
1, 1.5 and 2 × the default: on the same knots the trapezoidal plans replay far closer to
the dynamics and end tracked nearer the bar, on every robot, for no more planning time
(``benchmarks/results/transcription.json``, summarised in the README). The paper's scenarios
(:class:`~brachiation.config.Scenario`) keep the paper's ``"paper"``, as they reproduce it."""
FORMAT = "brachiation.plan/2"
"""Tag of plan files (``/1`` stored the header under another key)."""
ARRAYS = ("t", "q", "qd", "tau", "target", "Q1", "R1")
"""The arrays of a plan's encoding (:meth:`Plan.to_arrays`), float64."""
_META = {
    "method": str,
    "success": bool,
    "status": str,
    "cost": float,
    "solve_time": float,
    "iterations": int,
    "replay_error": float,
    "margin": float,
}
"""The header's scalar fields and their JSON types (a numpy scalar is written as its Python
value)."""
HEADER = schema.Record(
    {
        "robot": schema.Record({}, extra=schema.Json(4)),  # its values are the core's to check
        "obstacles": schema.List(
            schema.Row(
                schema.Real(lo=-validate.MAX_COORDINATE, hi=validate.MAX_COORDINATE),
                schema.Real(lo=-validate.MAX_COORDINATE, hi=validate.MAX_COORDINATE),
                schema.Real(gt=0.0, hi=validate.MAX_COORDINATE),
            )
        ),
        "failures": schema.List(schema.Str()),
        "method": schema.Str(METHODS),
        "success": schema.Bool(),
        "status": schema.Str(),
        "cost": schema.Real(nan=True, inf=True),
        "solve_time": schema.Real(lo=0.0, nan=True),
        "iterations": schema.Int(),
        "replay_error": schema.Real(lo=0.0, nan=True, inf=True),
        "margin": schema.Real(lo=0.0),
    },
    {"format": schema.Str()},
)
"""What a plan's header may hold (:mod:`brachiation.schema`), in a plan file and in a run
file's re-plans: every field typed, ``margin`` finite and ≥ 0 m, times and counts ≥ 0 (NaN
where the solver reported none)."""


def _hermite(t_knots, y, dy, t):
    """Cubic Hermite interpolation of ``y`` (slopes ``dy``) at ``t`` (scipy), its derivative,
    and for each time the knot interval ``k`` and the fraction ``u ∈ [0, 1]`` within it."""
    spline = CubicHermiteSpline(t_knots, y, dy, axis=0)
    k = np.clip(np.searchsorted(t_knots, t, side="right") - 1, 0, len(t_knots) - 2)
    u = (t - t_knots[k]) / (t_knots[k + 1] - t_knots[k])
    val, der = spline(t), spline.derivative()(t)
    # Knot times give the knot values bit for bit (polynomial evaluation may round).
    for end in (k, k + 1):
        hit = t == t_knots[end]
        val[hit], der[hit] = y[end[hit]], dy[end[hit]]
    return val, der, k, u


@dataclass(eq=False)
class Plan:
    """A planned swing. Time-major arrays on the knots ``t_k = k·dt``:

    - ``t: (N+1,)`` s, ``q: (N+1, n)`` rad, ``qd: (N+1, n)`` rad/s,
    - ``tau: (N+1, n_actuated)`` N·m, the actuated joints' torques in chain order
      (``robot.actuated``): ``tau[k]`` acts from knot k (held to knot k+1 for
      ``method="paper"`` and ``"rk4"``, where ``tau[N] = 0``; linear to ``tau[k+1]`` for
      ``"trapezoidal"``).

    ``cost`` is the NLP objective at the knots; ``energy``/``energy_abs`` (J) the signed and
    absolute actuator work of this trajectory (CONVENTIONS.md); ``replay_error`` (rad) the
    largest joint-angle gap between the 1 ms resampled plan and a Rust RK4 re-simulation of its
    torques; ``solve_time`` (s) the wall time of :meth:`Planner.solve` (all guesses and checks,
    not the NLP build); ``iterations`` IPOPT's count for the returned solution.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    tau: np.ndarray
    robot: Robot
    target: np.ndarray
    obstacles: tuple = ()
    method: str = DEFAULT_METHOD
    success: bool = False
    status: str = ""
    cost: float = math.nan
    solve_time: float = math.nan
    iterations: int = 0
    replay_error: float = math.nan
    margin: float = DEFAULT_MARGIN
    Q1: np.ndarray | None = None
    R1: np.ndarray | None = None
    failures: tuple = ()
    """Which checks failed (empty for a successful plan)."""
    _solver_state: dict | None = field(default=None, repr=False)

    def __post_init__(self):
        self.robot = validate.robot(self.robot)
        n = self.robot.n
        self.t, self.q, self.qd, self.tau = validate.plan_arrays(self, self.robot, "Plan")
        self.target = validate.vector(self.target, "target", 2)
        self.obstacles = validate.obstacles(self.obstacles)
        self.method = validate.choice(self.method, "method", METHODS)
        self.Q1 = validate.weight(self.Q1, "Q1", n, 1.0)
        self.R1 = validate.weight(self.R1, "R1", self.robot.n_actuated, 10.0)
        self.failures = tuple(self.failures)

    # ---------------------------------------------------------------------- derived values
    @property
    def n(self) -> int:
        """Number of links."""
        return self.robot.n

    @property
    def N(self) -> int:
        """Number of steps (knots − 1)."""
        return self.t.size - 1

    @property
    def T(self) -> float:
        """Swing time, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def dt(self) -> float:
        """Knot step ``T/N``, s (the nominal ``dt`` rounded so that ``N·dt = T``)."""
        return self.T / self.N

    @property
    def tip(self) -> np.ndarray:
        """Tip positions ``(N+1, 2)``, m (Rust ``robot.tip`` at every knot)."""
        return np.array([self.robot.tip(qk) for qk in self.q])

    @property
    def tip_velocity(self) -> np.ndarray:
        """Tip velocities ``J(q)·q̇`` ``(N+1, 2)``, m/s."""
        return np.array(
            [self.robot.tip_velocity(a, b) for a, b in zip(self.q, self.qd, strict=True)]
        )

    @property
    def qdd(self) -> np.ndarray:
        """Joint accelerations at the knots from the Rust forward dynamics ``(N+1, n)``, rad/s²."""
        return np.array(
            [
                self.robot.forward_dynamics(a, b, c)
                for a, b, c in zip(self.q, self.qd, self.tau, strict=True)
            ]
        )

    def _step_work(self) -> np.ndarray:
        """Work of each actuated joint over each step ``(N, n_actuated)``, J, exact for the
        interpolant."""
        act = actuated_joints(self.robot)
        dq = np.diff(self.q[:, act], axis=0)
        if self.method in HELD:
            return self.tau[:-1] * dq
        # Linear torque times the linear velocity of the quadratic q(t): ∫ τ q̇ dt exactly.
        h = np.diff(self.t)[:, None]
        a, b = self.tau[:-1], np.diff(self.tau, axis=0)
        c, d = self.qd[:-1, act], np.diff(self.qd[:, act], axis=0)
        return h * (a * c + 0.5 * (a * d + b * c) + b * d / 3.0)

    @property
    def energy(self) -> float:
        """Signed actuator work ``E = Σ_i ∫ q̇_i τ_i dt``, J (the paper's energy)."""
        return float(self._step_work().sum())

    @property
    def energy_abs(self) -> float:
        """Absolute actuator work ``Σ |τ_i Δq_i|`` per step and joint, J (no regeneration)."""
        return float(np.abs(self._step_work()).sum())

    def objective(self) -> float:
        """``Σ_k ‖q̇_k‖²_{Q1} + ‖τ_k‖²_{R1}`` of these arrays (the NLP cost on the knots)."""
        return float(
            np.einsum("ki,ij,kj->", self.qd, self.Q1, self.qd)
            + np.einsum("ki,ij,kj->", self.tau, self.R1, self.tau)
        )

    # ------------------------------------------------------------------------ interpolation
    def at(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, qd, tau)`` at times ``t: (K,)`` s within ``[0, T]`` (the plan's interpolant).

        ``q`` is the cubic Hermite spline through ``(q_k, q̇_k)`` (for both transcriptions the
        exact quadratic they assume between knots), ``qd`` its derivative, ``tau`` held from knot
        k (paper, rk4) or linear (trapezoidal). Knot times return the knot values exactly (for
        ``"rk4"`` the spline between knots is an interpolant of the RK4 step, not its exact
        motion: within the 1e-5 rad of the check on 20–50 ms steps).
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.ndim != 1 or not np.all(np.isfinite(t)):
            raise ShapeError("`t` must be a finite 1-D array of times")
        if t.size and (t.min() < self.t[0] - 1e-12 or t.max() > self.t[-1] + 1e-12):
            raise ParameterError(f"`t` must lie within [{self.t[0]}, {self.t[-1]}] s")
        q, qd, k, u = _hermite(self.t, self.q, self.qd, t)
        if self.method in HELD:
            at_end = u >= 1.0
            tau = np.where(at_end[:, None], self.tau[k + 1], self.tau[k])
        else:
            tau = self.tau[k] + u[:, None] * (self.tau[k + 1] - self.tau[k])
        return q, qd, tau

    def resample(self, dt: float) -> Plan:
        """The same plan on a finer (or coarser) uniform grid; a new :class:`Plan`.

        Each knot step is divided into ``m = max(1, round(self.dt / dt))`` equal sub-steps, so
        every knot is a sample and reproduced exactly, and the new step is ``self.dt / m``
        (1.0043 ms for ``dt = 0.001`` when the knot step is 10.043 ms). Values between knots
        come from :meth:`at`. Solver metadata (status, cost, …) is carried over.
        """
        dt = validate.positive(dt, "dt")
        validate.sample_count(self.T, dt, "plan.resample")
        m = max(1, round(self.dt / dt))
        frac = np.arange(m) / m
        t = (self.t[:-1, None] + frac[None, :] * np.diff(self.t)[:, None]).ravel()
        t = np.append(t, self.t[-1])
        q, qd, tau = self.at(t)
        # Exact knot values (the Hermite form already returns them; this removes rounding).
        q[::m], qd[::m], tau[::m] = self.q, self.qd, self.tau
        return dataclasses.replace(self, t=t, q=q, qd=qd, tau=tau, _solver_state=None)

    def replay(self, dt: float = 1e-3) -> tuple[Plan, np.ndarray]:
        """Re-simulates the torques with the Rust RK4 on the ``resample(dt)`` grid.

        Returns the resampled plan and the simulated states ``(K+1, 2n)``; the torque of each
        fine step is the interpolant's mean over it (held, or the midpoint of a linear ramp).
        """
        fine = self.resample(dt)
        tau = fine.tau[:-1] if self.method in HELD else 0.5 * (fine.tau[:-1] + fine.tau[1:])
        x0 = np.concatenate([fine.q[0], fine.qd[0]])
        return fine, np.asarray(simulate(self.robot, x0, tau, fine.dt))

    def compute_replay_error(self, dt: float = 1e-3) -> float:
        """Largest joint-angle gap (rad) between the resampled plan and its RK4 re-simulation."""
        fine, x = self.replay(dt)
        return float(np.abs(x[:, : self.n] - fine.q).max())

    # ---------------------------------------------------------------------------------- I/O
    def to_arrays(self) -> tuple[dict[str, np.ndarray], dict]:
        """The plan's one encoding, used by plan files (:meth:`save`) and by the re-plans in
        run files (:meth:`brachiation.Run.save`): ``(arrays, header)``, the arrays of
        :data:`ARRAYS` as float64 and a JSON-ready header (robot, obstacles, method, solver
        metadata, margin, failures). :meth:`from_arrays` restores every field but the
        solver's warm-start state, which only means something to the process that solved."""
        arrays = {k: np.asarray(getattr(self, k), dtype=float) for k in ARRAYS}
        header = {
            "robot": self.robot.to_dict(),
            "obstacles": io.obstacles_to_list(self.obstacles),
            "failures": [str(f) for f in self.failures],
            **{k: cast(getattr(self, k)) for k, cast in _META.items()},
        }
        return arrays, header

    @classmethod
    def from_arrays(cls, arrays: dict, header: dict) -> Plan:
        """The plan of :meth:`to_arrays`' ``(arrays, header)``; a missing key raises
        ``KeyError``, a bad value the ``ValueError`` subclass of the field's check."""
        return cls(
            robot=Robot.from_dict(header["robot"]),
            obstacles=tuple(io.obstacles_from_list(header["obstacles"])),
            failures=tuple(header["failures"]),
            **{k: header[k] for k in _META},
            **{k: arrays[k] for k in ARRAYS},
        )

    @staticmethod
    def array_shapes(claimed: dict, prefix: str = "") -> None:
        """Refuses (``brachiation.schema.Invalid``, naming the array) shapes of the
        plan arrays ``claimed`` (name → shape, names prefixed by ``prefix``) that do not agree
        with each other: ``t (N+1,)``, ``q``, ``qd (N+1, n)``, ``tau (N+1, m)``, ``target
        (2,)``, ``Q1 (n, n)``, ``R1 (m, m)``; checked on the files' ``.npy`` headers, before
        any data is read (whether ``n`` and ``m`` are the robot's: when the plan is built)."""
        for name in ARRAYS:
            if f"{prefix}{name}" not in claimed:
                raise schema.Invalid(f"{prefix}{name}", "is missing")
        schema.dims(claimed, {f"{prefix}t": 1, f"{prefix}q": 2, f"{prefix}tau": 2})
        k, n, m = (claimed[f"{prefix}{a}"][i] for a, i in (("t", 0), ("q", 1), ("tau", 1)))
        want = {"q": (k, n), "qd": (k, n), "tau": (k, m), "target": (2,)}
        want |= {"Q1": (n, n), "R1": (m, m)}
        schema.shapes(claimed, {f"{prefix}{a}": b for a, b in want.items()})

    def save(self, path) -> Path:
        """Writes the plan to ``path`` (``.npz`` appended if missing): arrays exact float64,
        everything else in the JSON header (:meth:`to_arrays`), so that :meth:`load` restores
        it field by field. Returns the path."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_name(path.name + ".npz")
        arrays, header = self.to_arrays()
        return io.write(path, FORMAT, arrays, header)

    @classmethod
    def load(cls, path) -> Plan:
        """Reads a plan written by :meth:`save`; raises
        :class:`~brachiation.errors.PlanFileError` naming the file and the problem."""
        arrays, header = io.read(path, FORMAT, ARRAYS, PlanFileError, shapes=cls.array_shapes)
        build = lambda h: cls.from_arrays(arrays, h)  # noqa: E731
        return io.decode(path, header, build, PlanFileError, HEADER)

    def __repr__(self) -> str:
        return (
            f"Plan(method={self.method!r}, n={self.n}, N={self.N}, T={self.T:.4f} s, "
            f"success={self.success}, status={self.status!r}, cost={self.cost:.2f}, "
            f"energy={self.energy:.3f} J, energy_abs={self.energy_abs:.3f} J, "
            f"replay_error={self.replay_error:.2e} rad)"
        )


__all__ = ["ARRAYS", "HEADER", "HELD", "METHODS", "Plan"]
