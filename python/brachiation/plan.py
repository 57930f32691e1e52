"""Energy-optimal swing planning by direct collocation (the paper's Section III), on CasADi.

The swing from ``q0`` to a tip ``target`` in time ``T`` is transcribed on ``N + 1`` knots
``t_k = k·h`` with ``N = round(T/dt)`` and ``h = T/N`` (so the step is close to, not exactly,
the nominal ``dt``). The NLP (CONVENTIONS.md, "Planner"):

    min  Σ_{k=0}^{N} ‖q̇_k‖²_{Q1} + ‖τ_k‖²_{R1}                 (Q1 = I, R1 = 10·I by default)
    s.t. transcription of M q̈ + C q̇ + G = Bτ between the knots (``method``)
         q_0 = q0, q̇_0 = q̇0,   tip(q_N) = target,   J(q_N) q̇_N = 0
         q1 ∈ [−3π/2, π/2], |q2…qn| ≤ 2.8 rad, |q̇| ≤ 15 rad/s, |τ| ≤ robot.torque_limit
         dist(link_i, centre) ≥ r + link_radius + margin       every knot, link and obstacle
         dist(link_i, link_j) ≥ 2·link_radius                   non-adjacent links, every knot

with exact, continuously differentiable segment distances (:mod:`brachiation.symbolic`).

Transcriptions (``method``):

- ``"paper"`` (the default): forward dynamics ``q̈_k = f(q_k, q̇_k, τ_k)`` at each knot,
  ``q̇_{k+1} = q̇_k + q̈_k h`` and the corrected ``q_{k+1} = q_k + q̇_k h + ½ q̈_k h²``
  (CONVENTIONS.md: the paper prints the position update without ``q̇_k h``, which is
  infeasible), ``τ_N = 0``. It is the default because it is the paper's method, and because it
  is explicit (``x_{k+1} = F(x_k, u_k)``): each step is exactly a constant-acceleration motion
  under a held torque, and the NLP has the stage structure that the ``fatrop`` solver exploits
  (the fastest re-plans, see ``benchmarks/bench_plan.py``). Its weakness is first-order
  accuracy: the acceleration is frozen over each 10 ms step, so re-simulating the torques
  drifts (``Plan.replay_error`` ≈ 0.09 rad at the end of the tracking swing).
- ``"trapezoidal"``: ``q_{k+1} = q_k + h/2 (q̇_k + q̇_{k+1})``,
  ``q̇_{k+1} = q̇_k + h/2 (q̈_k + q̈_{k+1})`` with piecewise-linear torque (``τ_N`` free).
  Second order: on the same knots its plans replay about 20× closer (≈ 0.004 rad), at the
  price of an implicit transcription (IPOPT only). Prefer it when the plan is executed open
  loop or tracked with small feedback.

Obstacle rows act at the knots; where the 1 ms interpolant dips below the margin between two
knots (≈ 0.1 mm in the paper's scenario), the rows at those knots are tightened by the dip and
the NLP re-solved warm, so the plan keeps the margin on the 1 ms trajectory the check (and the
MPC) uses. Self-collision rows are added only when a solution without them violates them.

The accelerations ``q̈_k`` are decision variables tied to the torques by the inverse-dynamics
residual (``dynamics="implicit"``, default) — the same feasible set as substituting the forward
dynamics (``dynamics="explicit"``), with far smaller derivative expressions.

Between knots a plan is its transcription's own interpolant: ``q`` is the cubic Hermite spline
through ``(q_k, q̇_k)`` — for both methods that cubic is exactly the quadratic the transcription
assumes — ``q̇`` its derivative, ``τ`` held (paper) or linear (trapezoidal).

Local optima: the problem has several (MEASUREMENTS.md: a straight joint-space interpolation and
a passive-swing guess land at different ones). Without a warm start, :meth:`Planner.solve` solves
from several initial guesses (``GUESSES``: the passive swing; the passive swing blended into an
inverse-kinematics pose at the target; straight interpolation to that pose) and keeps the
verified plan of least cost. On the tracking scenario all three reach cost 2401.1; on the
obstacle scenario the passive swing reaches 3671 and the other two ≈ 11 600, and on off-nominal
swing times (the parameter study) the best guess varies.

Every plan is checked independently of CasADi (Rust dynamics, kinematics and collision
queries; see :meth:`Planner.solve`): ``success`` means the solver converged *and* the check
holds, otherwise :class:`~brachiation.errors.PlanningError` is raised.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import casadi as ca
import numpy as np
from scipy.interpolate import CubicHermiteSpline

from brachiation._core import Obstacle, Robot, simulate
from brachiation.errors import (
    NonFiniteError,
    ParameterError,
    PlanningError,
    ShapeError,
    UnreachableTargetError,
)
from brachiation.symbolic import (
    SymbolicRobot,
    segment_point_distance_sq,
    segment_segment_distance_sq_terms,
)
from brachiation.validate import positive as _positive
from brachiation.validate import robot as _robot
from brachiation.validate import vector as _vector

METHODS = ("paper", "trapezoidal")
"""Available transcriptions; see the module docstring."""
SOLVERS = ("auto", "ipopt", "fatrop")
COSTS = ("sum", "integral")
"""Objectives: the paper's sum over the knots, or that sum times the step (a time integral)."""
GUESSES = ("passive", "passive-ik", "interpolation")
"""Initial guesses tried (in this order) when no warm start is given."""

Q1_MIN, Q1_MAX = -1.5 * math.pi, 0.5 * math.pi
"""Bounds of the absolute grip angle q1, rad (CONVENTIONS.md)."""
Q_REL_MAX = 2.8
"""Bound on the relative joint angles |q2…qn|, rad."""
QD_MAX = 15.0
"""Bound on every joint velocity, rad/s."""
DEFAULT_MARGIN = 0.01
"""Extra clearance kept from obstacles, m."""
_FOLD_SIN = math.sin(math.pi - Q_REL_MAX)
"""Least sine of the angle between two adjacent links allowed by |q_i| ≤ Q_REL_MAX."""

# Tolerances of the independent check (SI units). IPOPT solves to 1e-8 (scaled); these leave
# room for its scaling and bound relaxation while still catching any wrong plan.
CHECK_TRANSCRIPTION = 1e-6  # max residual of the transcription, rad and rad/s
CHECK_TIP = 1e-6  # final tip position error, m
CHECK_TIP_VELOCITY = 1e-6  # final tip speed, m/s
CHECK_BOUNDS = 1e-6  # bound violation, rad, rad/s, N·m
CHECK_CLEARANCE = 1e-6  # clearance shortfall at the knots, m
CHECK_DT = 1e-3  # step of the resampled trajectory the check inspects, s
WARM_START_IPOPT = {
    "warm_start_init_point": "yes",
    "mu_init": 1e-5,
    "warm_start_bound_push": 1e-7,
    "warm_start_bound_frac": 1e-7,
    "warm_start_slack_bound_push": 1e-7,
    "warm_start_slack_bound_frac": 1e-7,
    "warm_start_mult_bound_push": 1e-7,
}
"""IPOPT options of the warm-start solver (primal-dual start close to the solution)."""
EXPLORE_ITERATIONS = 150
"""IPOPT iteration budget of the guesses tried after a first verified plan (they can only
improve on it; in the obstacle scenario the worse optima take 90–500 iterations)."""
MAX_TIGHTENING = 6  # rounds of obstacle-row tightening against inter-knot dips
FREEFALL_T_MAX = 10.0  # longest passive swing searched for the x_mid crossing, s
FREEFALL_DT = 1e-3  # RK4 step of that search, s


# ------------------------------------------------------------------------------ validation
def _weight(w, name: str, size: int, default: float) -> np.ndarray:
    """A symmetric positive semidefinite (size×size) weight; a (size,) input is its diagonal."""
    if w is None:
        return default * np.eye(size)
    try:
        a = np.asarray(w, dtype=float)
    except (TypeError, ValueError) as e:
        raise ShapeError(f"`{name}` is not a numeric array: {e}") from None
    if a.ndim == 0:
        a = float(a) * np.eye(size)
    elif a.shape == (size,):
        a = np.diag(a)
    if a.shape != (size, size):
        raise ShapeError(f"`{name}` has the wrong shape: expected ({size}, {size}), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise NonFiniteError(f"`{name}` contains NaN or inf")
    if not np.allclose(a, a.T, rtol=0.0, atol=1e-12 * max(1.0, np.abs(a).max())):
        raise ParameterError(f"`{name}` must be symmetric")
    lo = np.linalg.eigvalsh(0.5 * (a + a.T)).min()
    if lo < -1e-12 * max(1.0, np.abs(a).max()):
        raise ParameterError(f"`{name}` must be positive semidefinite (least eigenvalue {lo:.3g})")
    return 0.5 * (a + a.T)


def _obstacles(obstacles) -> tuple[Obstacle, ...]:
    if obstacles is None:
        return ()
    if isinstance(obstacles, Obstacle):
        return (obstacles,)
    try:
        obs = tuple(obstacles)
    except TypeError:
        raise ParameterError("`obstacles` must be a sequence of brachiation.Obstacle") from None
    for i, o in enumerate(obs):
        if not isinstance(o, Obstacle):
            raise ParameterError(
                f"`obstacles[{i}]` must be a brachiation.Obstacle, got {type(o).__name__}"
            )
    return obs


def _cost(cost) -> str:
    if cost not in COSTS:
        raise ParameterError(f"`cost` must be one of {COSTS}, got {cost!r}")
    return cost


def _time_bounds(T_bounds) -> tuple[float, float]:
    """``(T_min, T_max)`` s of a free swing time: finite, ``0 < T_min < T_max``."""
    if T_bounds is None:
        raise ParameterError("`T_bounds` = (T_min, T_max) in s is required with T='free'")
    try:
        lo, hi = (float(v) for v in T_bounds)
    except (TypeError, ValueError):
        raise ParameterError(
            f"`T_bounds` must be a pair (T_min, T_max) of numbers in s, got {T_bounds!r}"
        ) from None
    if not (math.isfinite(lo) and math.isfinite(hi)):
        raise NonFiniteError(f"`T_bounds` must be finite, got ({lo}, {hi})")
    if not 0.0 < lo < hi:
        raise ParameterError(f"`T_bounds` must satisfy 0 < T_min < T_max, got ({lo}, {hi})")
    return lo, hi


def _method(method) -> str:
    if method not in METHODS:
        raise ParameterError(f"`method` must be one of {METHODS}, got {method!r}")
    return method


def state_bounds(robot: Robot) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``(q_lo, q_hi, qd_max, tau_max)`` of the planner (rad, rad, rad/s, N·m)."""
    n = robot.n
    q_hi = np.full(n, Q_REL_MAX)
    q_lo = -q_hi
    q_lo[0], q_hi[0] = Q1_MIN, Q1_MAX
    return q_lo, q_hi, np.full(n, QD_MAX), np.full(n - 1, robot.torque_limit)


# ------------------------------------------------------------------------ numpy kinematics
def _tip_state(lengths: np.ndarray, q: np.ndarray, qd: np.ndarray):
    """Tip position and velocity ``(K, 2)`` each of batches ``q, qd: (K, n)``."""
    th = np.cumsum(q, axis=-1)
    thd = np.cumsum(qd, axis=-1)
    c, s = np.cos(th), np.sin(th)
    pos = np.stack([(lengths * c).sum(-1), (lengths * s).sum(-1)], axis=-1)
    vel = np.stack([-(lengths * s * thd).sum(-1), (lengths * c * thd).sum(-1)], axis=-1)
    return pos, vel


def _obstacle_clearance(robot: Robot, q: np.ndarray, obstacles) -> np.ndarray:
    """Least signed surface distance link–obstacle per state ``(K,)``, m (Rust capsule queries;
    +inf without obstacles)."""
    q = np.atleast_2d(q)
    if not obstacles:
        return np.full(q.shape[0], np.inf)
    return np.atleast_1d(np.asarray(robot.clearance(q, list(obstacles)), dtype=float))


def _link_clearances(robot: Robot, q: np.ndarray, obstacles) -> np.ndarray:
    """Signed distance of every link to every obstacle ``(K, n, obstacles)``, m (Rust)."""
    return np.asarray(robot.distances(np.atleast_2d(q), list(obstacles)), dtype=float)


def _self_clearance(robot: Robot, q: np.ndarray) -> np.ndarray:
    """Least axis distance minus ``2·link_radius`` over non-adjacent link pairs ``(K,)``, m
    (Rust; +inf for two links)."""
    return np.atleast_1d(np.asarray(robot.self_clearance(np.atleast_2d(q)), dtype=float))


# ------------------------------------------------------------------------------------ Plan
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
    - ``tau: (N+1, n−1)`` N·m: ``tau[k]`` acts from knot k (held to knot k+1 for
      ``method="paper"``, where ``tau[N] = 0``; linear to ``tau[k+1]`` for ``"trapezoidal"``).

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
    method: str = "paper"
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
        self.robot = _robot(self.robot)
        n = self.robot.n
        self.t = np.asarray(self.t, dtype=float)
        if self.t.ndim != 1 or self.t.size < 2:
            raise ShapeError(f"`t` must have shape (N+1,) with N ≥ 1, got {self.t.shape}")
        k = self.t.size
        self.q = np.asarray(self.q, dtype=float)
        self.qd = np.asarray(self.qd, dtype=float)
        self.tau = np.asarray(self.tau, dtype=float)
        for name, a, cols in (("q", self.q, n), ("qd", self.qd, n), ("tau", self.tau, n - 1)):
            if a.shape != (k, cols):
                raise ShapeError(
                    f"`{name}` has the wrong shape: expected ({k}, {cols}), got {a.shape}"
                )
        for name in ("t", "q", "qd", "tau"):
            if not np.all(np.isfinite(getattr(self, name))):
                raise NonFiniteError(f"`{name}` contains NaN or inf")
        if np.any(np.diff(self.t) <= 0):
            raise ParameterError("`t` must be strictly increasing")
        self.target = _vector(self.target, "target", 2)
        self.obstacles = _obstacles(self.obstacles)
        self.method = _method(self.method)
        self.Q1 = _weight(self.Q1, "Q1", n, 1.0)
        self.R1 = _weight(self.R1, "R1", n - 1, 10.0)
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
    def duration(self) -> float:
        """Swing time, s (alias of ``T``)."""
        return self.T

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
        """Work of each actuated joint over each step ``(N, n−1)``, J, exact for the interpolant."""
        dq = np.diff(self.q[:, 1:], axis=0)
        if self.method == "paper":
            return self.tau[:-1] * dq
        # Linear torque times the linear velocity of the quadratic q(t): ∫ τ q̇ dt exactly.
        h = np.diff(self.t)[:, None]
        a, b = self.tau[:-1], np.diff(self.tau, axis=0)
        c, d = self.qd[:-1, 1:], np.diff(self.qd[:, 1:], axis=0)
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
        k (paper) or linear (trapezoidal). Knot times return the knot values exactly.
        """
        t = np.atleast_1d(np.asarray(t, dtype=float))
        if t.ndim != 1 or not np.all(np.isfinite(t)):
            raise ShapeError("`t` must be a finite 1-D array of times")
        if t.size and (t.min() < self.t[0] - 1e-12 or t.max() > self.t[-1] + 1e-12):
            raise ParameterError(f"`t` must lie within [{self.t[0]}, {self.t[-1]}] s")
        q, qd, k, u = _hermite(self.t, self.q, self.qd, t)
        if self.method == "paper":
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
        dt = _positive(dt, "dt")
        m = max(1, round(self.dt / dt))
        frac = np.arange(m) / m
        t = (self.t[:-1, None] + frac[None, :] * np.diff(self.t)[:, None]).ravel()
        t = np.append(t, self.t[-1])
        q, qd, tau = self.at(t)
        # Exact knot values (the Hermite form already returns them; this removes rounding).
        q[::m], qd[::m], tau[::m] = self.q, self.qd, self.tau
        return Plan(
            t=t,
            q=q,
            qd=qd,
            tau=tau,
            robot=self.robot,
            target=self.target,
            obstacles=self.obstacles,
            method=self.method,
            success=self.success,
            status=self.status,
            cost=self.cost,
            solve_time=self.solve_time,
            iterations=self.iterations,
            replay_error=self.replay_error,
            margin=self.margin,
            Q1=self.Q1,
            R1=self.R1,
            failures=self.failures,
        )

    def replay(self, dt: float = 1e-3) -> tuple[Plan, np.ndarray]:
        """Re-simulates the torques with the Rust RK4 on the ``resample(dt)`` grid.

        Returns the resampled plan and the simulated states ``(K+1, 2n)``; the torque of each
        fine step is the interpolant's mean over it (held, or the midpoint of a linear ramp).
        """
        fine = self.resample(dt)
        tau = fine.tau[:-1] if self.method == "paper" else 0.5 * (fine.tau[:-1] + fine.tau[1:])
        x0 = np.concatenate([fine.q[0], fine.qd[0]])
        return fine, np.asarray(simulate(self.robot, x0, tau, fine.dt))

    def compute_replay_error(self, dt: float = 1e-3) -> float:
        """Largest joint-angle gap (rad) between the resampled plan and its RK4 re-simulation."""
        fine, x = self.replay(dt)
        return float(np.abs(x[:, : self.n] - fine.q).max())

    # ---------------------------------------------------------------------------------- I/O
    def _metadata(self) -> dict:
        r = self.robot
        return {
            "format": "brachiation.Plan/1",
            "robot": {
                "lengths": [float(v) for v in r.lengths],
                "masses": [float(v) for v in r.masses],
                "coms": [float(v) for v in r.coms],
                "inertias": [float(v) for v in r.inertias],
                "link_radius": float(r.link_radius),
                "torque_limit": float(r.torque_limit),
            },
            "obstacles": [[*map(float, o.center), float(o.radius)] for o in self.obstacles],
            "method": self.method,
            "success": bool(self.success),
            "status": str(self.status),
            "cost": float(self.cost),
            "solve_time": float(self.solve_time),
            "iterations": int(self.iterations),
            "replay_error": float(self.replay_error),
            "margin": float(self.margin),
            "failures": list(self.failures),
        }

    def save(self, path) -> Path:
        """Writes arrays to an ``.npz`` (exact float64) with the metadata as a JSON string.

        Floats in the JSON are written with Python's shortest round-trip ``repr``, so
        :meth:`load` restores the plan bit for bit.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = (
                path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
            )
        np.savez(
            path,
            t=self.t,
            q=self.q,
            qd=self.qd,
            tau=self.tau,
            target=self.target,
            Q1=self.Q1,
            R1=self.R1,
            metadata=np.array(json.dumps(self._metadata())),
        )
        return path

    @classmethod
    def load(cls, path) -> Plan:
        """Reads a plan written by :meth:`save`."""
        with np.load(Path(path), allow_pickle=False) as z:
            missing = {"t", "q", "qd", "tau", "target", "Q1", "R1", "metadata"} - set(z.files)
            if missing:
                raise ParameterError(f"`path` is not a saved Plan (missing {sorted(missing)})")
            meta = json.loads(str(z["metadata"]))
            arrays = {k: z[k].copy() for k in ("t", "q", "qd", "tau", "target", "Q1", "R1")}
        if meta.get("format") != "brachiation.Plan/1":
            raise ParameterError(f"`path` has an unknown plan format {meta.get('format')!r}")
        rp = meta["robot"]
        robot = Robot(
            rp["lengths"],
            rp["masses"],
            rp["coms"],
            rp["inertias"],
            rp["link_radius"],
            rp["torque_limit"],
        )
        obstacles = tuple(Obstacle(center=(o[0], o[1]), radius=o[2]) for o in meta["obstacles"])
        return cls(
            robot=robot,
            obstacles=obstacles,
            method=meta["method"],
            success=meta["success"],
            status=meta["status"],
            cost=meta["cost"],
            solve_time=meta["solve_time"],
            iterations=meta["iterations"],
            replay_error=meta["replay_error"],
            margin=meta["margin"],
            failures=tuple(meta["failures"]),
            **arrays,
        )

    def __repr__(self) -> str:
        return (
            f"Plan(method={self.method!r}, n={self.n}, N={self.N}, T={self.T:.4f} s, "
            f"success={self.success}, status={self.status!r}, cost={self.cost:.2f}, "
            f"energy={self.energy:.3f} J, energy_abs={self.energy_abs:.3f} J, "
            f"replay_error={self.replay_error:.2e} rad)"
        )


# ----------------------------------------------------------------------------- free fall
def freefall_time(robot, q0, target, *, t_max: float = FREEFALL_T_MAX) -> float:
    """Time (s) the passive robot, released from rest at ``q0``, needs to bring its tip to
    ``x_mid = (x_tip(q0) + x_target)/2`` (CONVENTIONS.md: the swing time is ``2·T_freefall``).

    Every joint is passive (``τ = 0``). The Rust RK4 runs at 1 ms; the crossing is located
    inside the bracketing step by the root of the cubic Hermite interpolant of ``x_tip`` built
    from the positions and the exact tip velocities at both ends (error O(dt⁴), far below the
    step). Raises ``ValueError`` when the target has the start's x or the tip does not reach
    ``x_mid`` within ``t_max``.
    """
    robot = _robot(robot)
    n = robot.n
    q0 = _vector(q0, "q0", n)
    target = _vector(target, "target", 2)
    t_max = _positive(t_max, "t_max")
    lengths = np.asarray(robot.lengths)
    x0 = float(robot.tip(q0)[0])
    x_mid = 0.5 * (x0 + target[0])
    direction = math.copysign(1.0, target[0] - x0)
    if abs(target[0] - x0) < 1e-9:
        raise ParameterError(
            f"`target` has the start tip's x = {x0:.6g} m: the swing direction is undefined"
        )
    dt = FREEFALL_DT
    chunk = 250
    state = np.concatenate([q0, np.zeros(n)])
    t0 = 0.0
    zeros = np.zeros((chunk, n - 1))
    while t0 < t_max:
        xs = np.asarray(simulate(robot, state, zeros, dt))
        pos, vel = _tip_state(lengths, xs[:, :n], xs[:, n:])
        g = direction * (pos[:, 0] - x_mid)
        hit = np.nonzero(g[1:] >= 0.0)[0]
        if hit.size:
            j = int(hit[0])
            p0, p1 = g[j], g[j + 1]
            m0, m1 = direction * vel[j, 0] * dt, direction * vel[j + 1, 0] * dt
            # Cubic Hermite on u ∈ [0, 1]; bisection + Newton-safe root by numpy's roots.
            coef = [2 * p0 + m0 - 2 * p1 + m1, -3 * p0 - 2 * m0 + 3 * p1 - m1, m0, p0]
            roots = np.roots(coef)
            real = roots[np.abs(roots.imag) < 1e-9].real
            real = real[(real >= -1e-9) & (real <= 1 + 1e-9)]
            u = float(real.min()) if real.size else p0 / (p0 - p1)
            return t0 + (j + min(max(u, 0.0), 1.0)) * dt
        state = xs[-1]
        t0 += chunk * dt
    raise ParameterError(
        f"the passive robot's tip does not reach x_mid = {x_mid:.4f} m within {t_max} s "
        "(target unreachable by a passive swing): pass T explicitly"
    )


# --------------------------------------------------------------------------- the NLP
def _status(backend: str, stats: dict) -> str:
    """IPOPT's return status, or fatrop's mapped onto CasADi's unified status."""
    if backend == "ipopt":
        return str(stats.get("return_status", "unknown"))
    unified = stats.get("unified_return_status", "unknown")
    return f"fatrop: {unified} (flag {stats.get('return_status')})"


class _IterationLimit(ca.Callback):
    """IPOPT iteration callback that stops the solve after ``limit`` iterations (``None``: no
    limit). Unlike ``max_iter`` the limit can change between solves of one built solver."""

    def __init__(self, nx: int, ng: int, np_: int):
        ca.Callback.__init__(self)
        self.sizes = {"x": nx, "f": 1, "g": ng, "lam_x": nx, "lam_g": ng, "lam_p": np_}
        self.limit: int | None = None
        self.count = 0
        self.construct("brachiation_iteration_limit", {})

    def get_n_in(self):
        return ca.nlpsol_n_out()

    def get_n_out(self):
        return 1

    def get_name_in(self, i):
        return ca.nlpsol_out(i)

    def get_name_out(self, i):
        return "ret"

    def get_sparsity_in(self, i):
        return ca.Sparsity.dense(self.sizes[ca.nlpsol_out(i)], 1)

    def eval(self, arg):
        self.count += 1
        return [1 if self.limit is not None and self.count > self.limit else 0]


class _Transcription:
    """One NLP for a fixed knot count N (parameters: q0, qd0, target, T).

    With ``free_time`` the swing time is the last decision variable instead (within bounds given
    at solve time as ``lbx[-1], ubx[-1]``; the parameter T is then unused), and ``cost="integral"``
    multiplies the stage cost by the step ``h = T/N``.
    """

    def __init__(
        self,
        planner: Planner,
        N: int,
        self_collision: bool,
        free_time: bool = False,
        cost: str = "sum",
    ):
        t_build = time.perf_counter()
        self.N = N
        self.self_collision = self_collision
        self.free_time = free_time
        self.cost = cost
        self.planner = planner
        robot, sym, n = planner.robot, planner._sym, planner.robot.n
        nu = n - 1
        # Stage k holds x_k = (q_k, q̇_k) and u_k = (τ_k[, q̈_k]): with implicit dynamics the
        # accelerations are variables tied to the torques by the inverse-dynamics residual.
        self.implicit = planner.dynamics == "implicit"
        self.n, self.nu = n, nu
        self.nw = 3 * n - 1 + (n if self.implicit else 0)
        method = planner.method
        w = ca.SX.sym("w", self.nw * (N + 1) + (1 if free_time else 0))
        p = ca.SX.sym("p", 2 * n + 3)
        q0, qd0, target, T = p[:n], p[n : 2 * n], p[2 * n : 2 * n + 2], p[2 * n + 2]
        if free_time:
            T = w[-1]
        h = T / N
        stage = [w[k * self.nw : (k + 1) * self.nw] for k in range(N + 1)]
        Q = [s[:n] for s in stage]
        QD = [s[n : 2 * n] for s in stage]
        U = [s[2 * n : 3 * n - 1] for s in stage]

        g, lbg, ubg, eq = [], [], [], []

        def add(expr, lo, hi):
            expr = ca.vec(expr)
            m = expr.numel()
            g.append(expr)
            lbg.extend([lo] * m)
            ubg.extend([hi] * m)
            eq.extend([lo == hi] * m)

        qs, qds, us = ca.SX.sym("q", n), ca.SX.sym("qd", n), ca.SX.sym("u", nu)
        if self.implicit:
            acc = [s[3 * n - 1 :] for s in stage]
            a_s = ca.SX.sym("a", n)
            res = ca.Function("id", [qs, qds, a_s, us], [sym.dynamics_residual(qs, qds, a_s, us)])
            dyn_rows = [res(Q[k], QD[k], acc[k], U[k]) for k in range(N + 1)]
            if method == "paper":
                # q̈_N enters no paper constraint: fixed to 0 by its bounds, no residual (this also
                # keeps the last stage free of equalities that fatrop would read as a gap).
                dyn_rows[N] = None
        else:
            # Forward dynamics at every knot (an SX Function inlined per knot).
            fd = ca.Function("fd", [qs, qds, us], [sym.forward_dynamics(qs, qds, us)])
            acc = [fd(Q[k], QD[k], U[k]) for k in range(N + 1)]
            dyn_rows = [None] * (N + 1)
        path = self._path_constraints(Q)
        self.obstacle_row = {}  # (knot, obstacle, link) → row index in g
        for k in range(N):
            # Gap-closing rows x_{k+1} − F(x_k, u_k), the stage structure fatrop requires.
            if method == "paper":
                add(Q[k + 1] - (Q[k] + h * QD[k] + 0.5 * h * h * acc[k]), 0.0, 0.0)
                add(QD[k + 1] - (QD[k] + h * acc[k]), 0.0, 0.0)
            else:
                add(Q[k + 1] - (Q[k] + 0.5 * h * (QD[k] + QD[k + 1])), 0.0, 0.0)
                add(QD[k + 1] - (QD[k] + 0.5 * h * (acc[k] + acc[k + 1])), 0.0, 0.0)
            if dyn_rows[k] is not None:
                add(dyn_rows[k], 0.0, 0.0)
            if k == 0:
                add(Q[0] - q0, 0.0, 0.0)
                add(QD[0] - qd0, 0.0, 0.0)
            for expr, lo, tag in path[k]:
                if tag is not None:
                    self.obstacle_row[tag] = len(lbg)
                add(expr, lo, math.inf)
        if dyn_rows[N] is not None:
            add(dyn_rows[N], 0.0, 0.0)
        for expr, lo, tag in path[N]:
            if tag is not None:
                self.obstacle_row[tag] = len(lbg)
            add(expr, lo, math.inf)
        add(sym.tip(Q[N]) - target, 0.0, 0.0)
        add(sym.tip_velocity(Q[N], QD[N]), 0.0, 0.0)

        Q1, R1 = planner.Q1, planner.R1
        f = 0
        for k in range(N + 1):
            f = f + ca.bilin(ca.DM(Q1), QD[k], QD[k]) + ca.bilin(ca.DM(R1), U[k], U[k])
        if cost == "integral":
            f = h * f

        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        q_lo, q_hi, qd_max, tau_max = state_bounds(robot)
        acc_free = np.full(n if self.implicit else 0, math.inf)
        stage_lo = np.concatenate([q_lo, -qd_max, -tau_max, -acc_free])
        stage_hi = np.concatenate([q_hi, qd_max, tau_max, acc_free])
        self.lbx = np.tile(stage_lo, N + 1)
        self.ubx = np.tile(stage_hi, N + 1)
        if method == "paper":  # τ_N = 0 (the paper fixes the last torque), and q̈_N (see above)
            self.lbx[N * self.nw + 2 * n : (N + 1) * self.nw] = 0.0
            self.ubx[N * self.nw + 2 * n : (N + 1) * self.nw] = 0.0
        if free_time:  # placeholders; the solve sets the T bounds
            self.lbx = np.append(self.lbx, 0.0)
            self.ubx = np.append(self.ubx, math.inf)
        self._nlp = {"x": w, "p": p, "f": f, "g": ca.vertcat(*g)}
        self.iteration_limit = _IterationLimit(w.numel(), len(lbg), p.numel())
        self._equality = eq
        self._solvers: dict[tuple[str, bool], ca.Function] = {}
        self.solver(planner._backends(free_time)[0], warm=False)
        self.build_time = time.perf_counter() - t_build

    def solver(self, backend: str, warm: bool) -> ca.Function:
        """The NLP solver of ``backend`` (built on first use). For IPOPT, ``warm=True`` is a
        second instance that starts from the given primal *and* dual point with a small
        barrier parameter; fatrop takes a warm start in its one instance."""
        warm = warm and backend == "ipopt"
        if (backend, warm) not in self._solvers:
            opts = self.planner._solver_options(backend, self._equality, warm)
            if backend == "ipopt":
                opts["iteration_callback"] = self.iteration_limit
            self._solvers[backend, warm] = ca.nlpsol("brachiation_plan", backend, self._nlp, opts)
        return self._solvers[backend, warm]

    def _obstacle_rows(self, qk, k):
        """(squared distance, its lower bound, tag) of every link to every obstacle at ``qk``."""
        planner, sym = self.planner, self.planner._sym
        robot = planner.robot
        pts = sym.joint_positions(qk)
        rows = []
        for o_idx, o in enumerate(planner.obstacles):
            c = ca.DM(list(o.center))
            r_min = o.radius + robot.link_radius + planner.margin
            for i in range(robot.n):
                d2 = segment_point_distance_sq(pts[:, i], pts[:, i + 1], c, sym.lengths[i] ** 2)
                # Dimensionless (d/r_min)² ≥ 1: rows of order one, whatever the obstacle size.
                rows.append((d2 / r_min**2, 1.0, (k, o_idx, i)))
        return rows

    def _self_rows(self, qk):
        """(squared distance, bound) rows keeping non-adjacent link axes ≥ 2·link_radius apart."""
        sym = self.planner._sym
        robot = self.planner.robot
        pts = sym.joint_positions(qk)
        d_min = 2.0 * robot.link_radius
        rows = []
        for i in range(robot.n):
            for j in range(i + 2, robot.n):
                terms = segment_segment_distance_sq_terms(
                    pts[:, i],
                    pts[:, i + 1],
                    pts[:, j],
                    pts[:, j + 1],
                    sym.lengths[i] ** 2,
                    sym.lengths[j] ** 2,
                )
                if j == i + 2 and sym.lengths[i + 1] * _FOLD_SIN >= d_min:
                    # Joint i+1 to link i+2 and joint i+2 to link i are ≥ L_{i+1}·sin(π − 2.8)
                    # apart by the joint bounds alone; only the outer endpoints can touch.
                    terms = [terms[0], terms[3]]
                rows.extend((t, d_min**2) for t in terms)
        return rows

    def _path_constraints(self, Q):
        """Per knot k: (expression, lower bound, tag) rows; the start (k = 0) is given and
        checked beforehand. Obstacle rows are tagged ``(k, obstacle, link)`` so that the solve
        can tighten single rows (see :meth:`Planner._attempt`)."""
        rows = []
        for k, qk in enumerate(Q):
            rk = []
            if k >= 1:
                if self.planner.obstacles:
                    rk += self._obstacle_rows(qk, k)
                if self.self_collision:
                    rk += [(e, lo, None) for e, lo in self._self_rows(qk)]
            rows.append(rk)
        return rows

    def pack(self, q, qd, tau, T: float | None = None) -> np.ndarray:
        """Decision vector of knot arrays (and of the swing time ``T`` s for free time)."""
        cols = [q, qd, tau]
        if self.implicit:
            robot = self.planner.robot
            acc = np.array(
                [robot.forward_dynamics(a, b, c) for a, b, c in zip(q, qd, tau, strict=True)]
            )
            if self.planner.method == "paper":
                acc[-1] = 0.0
            cols.append(acc)
        w = np.concatenate(cols, axis=1).ravel()
        return np.append(w, T) if self.free_time else w

    def unpack(self, w):
        w = np.asarray(w, dtype=float).ravel()[: (self.N + 1) * self.nw]
        w = w.reshape(self.N + 1, self.nw)
        n = self.n
        return w[:, :n].copy(), w[:, n : 2 * n].copy(), w[:, 2 * n : 3 * n - 1].copy()


# ------------------------------------------------------------------------------ Planner
class Planner:
    """Reusable collocation planner: the NLP is built once per knot count and re-solved.

    ``q0``, ``qd0``, ``target`` and ``T`` are CasADi parameters of the NLP, so a new swing
    (another start, target or duration) re-solves without rebuilding. The knot count is
    ``N = round(T/dt)``: a ``T`` that rounds to a new ``N`` builds (and caches) one more NLP;
    ``T`` values with the same ``N`` share it (the step is then ``T/N``). Robot, method, weights,
    obstacles and margin are fixed per Planner.

    Parameters (SI units):
        robot: the :class:`~brachiation.Robot` to plan for.
        method: ``"paper"`` (default) or ``"trapezoidal"``; see the module docstring.
        dt: nominal knot step, s (0.01 as in the paper).
        obstacles: discs to avoid (``brachiation.Obstacle``).
        Q1, R1: cost weights, (n, n) and (n−1, n−1) symmetric PSD (or their diagonals);
            defaults ``I`` and ``10·I``.
        margin: extra obstacle clearance, m (0.01).
        self_collision: keep non-adjacent links ≥ 2·link_radius apart (axis distance).
        lazy_self_collision: add those rows only when a solution without them violates them
            (exact, see :meth:`_attempt`); ``False`` always includes them.
        solver: ``"auto"`` (default: fatrop for ``"paper"``, falling back to IPOPT whenever
            fatrop does not converge; IPOPT for ``"trapezoidal"``), ``"ipopt"`` (MUMPS) or
            ``"fatrop"`` (``"paper"`` only).
        dynamics: ``"implicit"`` (default) or ``"explicit"``, see the module docstring.
        guesses: initial guesses tried without a warm start (non-empty subset of ``GUESSES``).
        verbose: print the solvers' iterations and timings (silent by default).
        solver_options: extra options per backend, ``{"ipopt": {...}, "fatrop": {...}}``.
    """

    def __init__(
        self,
        robot,
        method: str = "paper",
        dt: float = 0.01,
        obstacles=(),
        *,
        Q1=None,
        R1=None,
        margin: float = DEFAULT_MARGIN,
        self_collision: bool = True,
        lazy_self_collision: bool = True,
        solver: str = "auto",
        dynamics: str = "implicit",
        guesses=GUESSES,
        verbose: bool = False,
        solver_options: dict | None = None,
    ):
        self.robot = _robot(robot)
        n = self.robot.n
        self.method = _method(method)
        self.dt = _positive(dt, "dt")
        self.obstacles = _obstacles(obstacles)
        self.Q1 = _weight(Q1, "Q1", n, 1.0)
        self.R1 = _weight(R1, "R1", n - 1, 10.0)
        try:
            margin = float(margin)
        except (TypeError, ValueError):
            raise ParameterError(f"`margin` must be a number, got {margin!r}") from None
        if not (math.isfinite(margin) and margin >= 0.0):
            raise ParameterError(f"`margin` must be finite and non-negative, got {margin}")
        self.margin = margin
        self.self_collision = bool(self_collision)
        self.lazy_self_collision = bool(lazy_self_collision)
        if solver not in SOLVERS:
            raise ParameterError(f"`solver` must be one of {SOLVERS}, got {solver!r}")
        if solver == "fatrop" and method != "paper":
            raise ParameterError("`solver='fatrop'` needs the explicit method='paper'")
        self.solver = solver
        if dynamics not in ("implicit", "explicit"):
            raise ParameterError(f"`dynamics` must be 'implicit' or 'explicit', got {dynamics!r}")
        self.dynamics = dynamics
        guesses = (guesses,) if isinstance(guesses, str) else tuple(guesses)
        if not guesses or any(g not in GUESSES for g in guesses):
            raise ParameterError(
                f"`guesses` must be a non-empty subset of {GUESSES}, got {guesses}"
            )
        self.guesses = guesses
        self.verbose = bool(verbose)
        solver_options = dict(solver_options or {})
        if not set(solver_options) <= {"ipopt", "fatrop"} or not all(
            isinstance(v, dict) for v in solver_options.values()
        ):
            raise ParameterError(
                "`solver_options` must map 'ipopt' and/or 'fatrop' to option dicts, got "
                f"{solver_options!r}"
            )
        self.solver_options = solver_options
        self._sym = SymbolicRobot(self.robot)
        self._nlps: dict[tuple[int, bool], _Transcription] = {}
        self._lengths = np.asarray(self.robot.lengths)

    def _backends(self, free_time: bool = False) -> tuple[str, ...]:
        """Solvers tried in order: ``"auto"`` is fatrop, then IPOPT if fatrop fails. A free
        swing time couples every stage (it is not a stage variable): IPOPT only."""
        if free_time:
            return ("ipopt",)
        if self.solver == "auto":
            return ("fatrop", "ipopt") if self.method == "paper" else ("ipopt",)
        return (self.solver,)

    def _solver_options(self, backend: str, equality, warm: bool = False) -> dict:
        if backend == "ipopt":
            ipopt = {
                "print_level": 5 if self.verbose else 0,
                "sb": "yes",
                "max_iter": 1000,
                "tol": 1e-8,
                "linear_solver": "mumps",
                "mu_strategy": "adaptive",
            }
            if warm:
                ipopt.update(WARM_START_IPOPT)
            ipopt.update(self.solver_options.get("ipopt", {}))
            return {"ipopt": ipopt, "print_time": self.verbose, "expand": True}
        # Under "auto" a failing fatrop solve only delays the IPOPT fallback: give it fewer
        # iterations (a converging fatrop solve here takes 5–30).
        max_iter = 200 if self.solver == "auto" else 1000
        fatrop = {"print_level": 5 if self.verbose else 0, "max_iter": max_iter, "tol": 1e-8}
        fatrop.update(self.solver_options.get("fatrop", {}))
        return {
            "fatrop": fatrop,
            "structure_detection": "auto",
            "equality": list(equality),
            "print_time": self.verbose,
            "expand": True,
        }

    def knots(self, T: float) -> int:
        """Number of steps N used for swing time ``T`` (s)."""
        return max(1, round(_positive(T, "T") / self.dt))

    def nlp(
        self,
        N: int,
        self_collision: bool | None = None,
        free_time: bool = False,
        cost: str = "sum",
    ) -> _Transcription:
        """The (cached) NLP with ``N`` steps, with or without the self-collision rows (default:
        what a first solve uses), with a fixed or free swing time and the cost ``cost``
        (``"sum"`` or ``"integral"``, see :meth:`solve`); builds it on first use."""
        if self_collision is None:
            self_collision = self._needs_self_collision() and not self.lazy_self_collision
        key = (N, bool(self_collision), bool(free_time), _cost(cost))
        if key not in self._nlps:
            self._nlps[key] = _Transcription(self, N, bool(self_collision), bool(free_time), cost)
        return self._nlps[key]

    # ------------------------------------------------------------------------ validation
    def _validate_swing(self, q0, target, T, qd0):
        robot = self.robot
        n = robot.n
        q0 = _vector(q0, "q0", n)
        qd0 = np.zeros(n) if qd0 is None else _vector(qd0, "qd0", n)
        target = _vector(target, "target", 2)
        q_lo, q_hi, qd_max, _ = state_bounds(robot)
        if np.any(q0 < q_lo) or np.any(q0 > q_hi):
            raise ParameterError(
                f"`q0` = {q0} lies outside the joint bounds "
                f"(q1 ∈ [−3π/2, π/2], |q2…| ≤ {Q_REL_MAX})"
            )
        if np.any(np.abs(qd0) > qd_max):
            raise ParameterError(f"`qd0` exceeds the velocity bound {QD_MAX} rad/s")
        dist = float(np.linalg.norm(target))
        reach = float(robot.reach)
        if dist > reach:
            raise UnreachableTargetError(
                f"`target` ({target[0]:g}, {target[1]:g}) is {dist:.4f} m from the grip, "
                f"beyond the robot's reach {reach:.4f} m"
            )
        inner = max(0.0, 2.0 * float(np.max(self._lengths)) - reach)
        if dist < inner:
            raise UnreachableTargetError(
                f"`target` ({target[0]:g}, {target[1]:g}) is {dist:.4f} m from the grip, "
                f"inside the unreachable disc of radius {inner:.4f} m"
            )
        for i, o in enumerate(self.obstacles):
            r_min = o.radius + robot.link_radius + self.margin
            if np.linalg.norm(target - np.asarray(o.center)) < r_min:
                raise UnreachableTargetError(
                    f"`target` ({target[0]:g}, {target[1]:g}) lies inside obstacle {i} inflated "
                    f"by the link radius and margin ({r_min:.4f} m around {o.center})"
                )
        c0 = float(_obstacle_clearance(robot, q0[None], self.obstacles)[0])
        if c0 < self.margin:
            raise ParameterError(
                f"`q0` is only {c0:.4f} m from an obstacle (margin {self.margin} m): the start "
                "pose collides"
            )
        if self.self_collision and robot.link_radius > 0:
            s0 = float(_self_clearance(robot, q0[None])[0])
            if s0 < 0:
                raise ParameterError(f"`q0` is in self-collision (clearance {s0:.4f} m)")
        if T is None:
            T = 2.0 * freefall_time(robot, q0, target)
        else:
            T = _positive(T, "T")
        return q0, qd0, target, T

    # ----------------------------------------------------------------------------- guesses
    def _ik(self, target: np.ndarray, seed: np.ndarray) -> tuple[np.ndarray, float]:
        """Pose nearest ``seed`` with the tip at ``target`` (Gauss–Newton, minimum norm)."""
        robot = self.robot
        q_lo, q_hi, _, _ = state_bounds(robot)
        q = seed.copy()
        for _ in range(100):
            pos, _ = _tip_state(self._lengths, q[None], np.zeros((1, robot.n)))
            err = target - pos[0]
            if np.linalg.norm(err) < 1e-12:
                break
            jac = np.asarray(robot.tip_jacobian(q))
            step = seed - q
            # Newton on the constraint, least change from the seed in the null space.
            q = q + step + np.linalg.lstsq(jac, err - jac @ step, rcond=None)[0]
            q = np.clip(q, q_lo + 1e-6, q_hi - 1e-6)
        pos, _ = _tip_state(self._lengths, q[None], np.zeros((1, robot.n)))
        return q, float(np.linalg.norm(target - pos[0]))

    def _final_pose(self, q0: np.ndarray, target: np.ndarray) -> np.ndarray:
        """A collision-free IK pose at the target, seeded with the mirror image of ``q0``."""
        mirror = -q0.copy()
        mirror[0] = math.pi - q0[0]
        mirror[0] = (mirror[0] - Q1_MIN) % (2 * math.pi) + Q1_MIN
        best, best_err = None, math.inf
        for seed in (mirror, q0):
            q, err = self._ik(target, seed)
            ok = _obstacle_clearance(self.robot, q[None], self.obstacles)[0] >= self.margin
            if err < 1e-9 and ok:
                return q
            if err < best_err:
                best, best_err = q, err
        return best

    def _guess(self, kind: str, q0, qd0, target, T, N):
        t = np.linspace(0.0, T, N + 1)
        u = t / T
        q_f = self._final_pose(q0, target)
        n = self.robot.n
        if kind == "interpolation":
            q = q0 + u[:, None] * (q_f - q0)
            qd = np.tile((q_f - q0) / T, (N + 1, 1))
        else:
            sub = 10
            xs = np.asarray(
                simulate(self.robot, np.r_[q0, qd0], np.zeros((sub * N, n - 1)), T / N / sub)
            )
            q, qd = xs[::sub, :n].copy(), xs[::sub, n:].copy()
            if kind == "passive-ik":
                s = 3 * u**2 - 2 * u**3  # smooth step 0 → 1, zero slope at both ends
                ds = (6 * u - 6 * u**2) / T
                q = q + s[:, None] * (q_f - q[-1])
                qd = qd * (1 - s[:, None]) + ds[:, None] * (q_f - q[-1])
        q_lo, q_hi, qd_max, _ = state_bounds(self.robot)
        q = np.clip(q, q_lo, q_hi)
        qd = np.clip(qd, -qd_max, qd_max)
        q[0], qd[0] = q0, qd0
        return q, qd, np.zeros((N + 1, n - 1))

    # ------------------------------------------------------------------------------ solving
    def _solve_once(
        self, nlp: _Transcription, params, x0, lam=None, lbg=None, limit=None, time_bounds=None
    ):
        """Solves with the first backend that converges; returns (solution, stats, backend).
        ``limit`` caps IPOPT's iterations (see ``EXPLORE_ITERATIONS``); ``time_bounds``
        ``(T_min, T_max)`` s bound the swing time of a free-time NLP."""
        lbx, ubx = nlp.lbx, nlp.ubx
        if nlp.free_time:
            lbx, ubx = lbx.copy(), ubx.copy()
            lbx[-1], ubx[-1] = time_bounds
        args = {
            "x0": x0,
            "p": params,
            "lbx": lbx,
            "ubx": ubx,
            "lbg": nlp.lbg if lbg is None else lbg,
            "ubg": nlp.ubg,
        }
        if lam is not None:
            args["lam_x0"], args["lam_g0"] = lam
        for backend in self._backends(nlp.free_time):
            solver = nlp.solver(backend, warm=lam is not None)
            nlp.iteration_limit.limit, nlp.iteration_limit.count = limit, 0
            sol = solver(**args)
            stats = solver.stats()
            if stats.get("success"):
                break
        return sol, stats, backend

    def solve(
        self,
        q0,
        target,
        T=None,
        warm_start=None,
        *,
        qd0=None,
        T_bounds=None,
        cost: str = "sum",
    ) -> Plan:
        """Plans the swing from ``q0: (n,)`` rad (at rest unless ``qd0: (n,)`` rad/s) to the
        tip at ``target: (2,)`` m in ``T`` s (``None``: ``2·freefall_time``).

        Free final time: ``T="free"`` with ``T_bounds=(T_min, T_max)`` s makes the swing time a
        decision variable in those bounds (IPOPT; fatrop needs stage-wise variables). The knot
        count stays fixed at ``N = round(T_guess/dt)``, ``T_guess = 2·freefall_time`` clipped
        into the bounds (their geometric mean if the passive swing never reaches ``x_mid``),
        the step is ``T/N`` and the initial guesses are built for ``T_guess``; the returned
        plan has ``t = linspace(0, T_opt, N+1)`` and passes the same check. The objective
        ``cost`` decides what "optimal time" means:

        - ``"sum"`` (the paper's, default): ``Σ_k ‖q̇_k‖²_{Q1} + ‖τ_k‖²_{R1}`` over the N+1
          knots — a sum, not a time integral. With N fixed it does not scale with T, so a
          longer swing is not charged for lasting longer (slower velocities lower it); and
          its values for fixed T are not comparable across T with different N.
        - ``"integral"``: that sum times the step ``h = T/N`` (rectangle rule of
          ``∫ ‖q̇‖²_{Q1} + ‖τ‖²_{R1} dt``, (rad²/s + 10·N²·m²)·s with the default weights), a
          cost per unit time whose free-time optimum is the effort-optimal swing time. For a
          fixed T it is the sum scaled by a constant: the same optimal plan.

        ``plan.cost`` is the objective in use; ``plan.objective()`` always returns the sum.
        ``T_bounds`` only goes with ``T="free"``.

        With ``warm_start`` (a previous :class:`Plan` of this robot, any ``T``), that plan —
        mapped onto the new knots by normalised time — is the only initial guess (and its
        solver multipliers are reused when the knot count matches); if it fails, the standard
        guesses follow. Without it every guess in ``self.guesses`` is solved and the verified
        plan of least cost is kept.

        Success means the solver converged *and* an independent check holds (:meth:`check`):
        transcription residuals recomputed with the Rust forward dynamics, initial state, final
        tip error and tip speed (Rust kinematics), bounds at the knots, obstacle clearance
        ≥ margin at the knots *and* on the ``resample(0.001)`` trajectory (Rust capsule
        queries), self-clearance ≥ 0 likewise. Otherwise raises
        :class:`~brachiation.errors.PlanningError` with the solver status and the best last
        iterate as ``plan`` (``success=False``, ``failures`` listing the failed checks).
        Raises :class:`~brachiation.errors.UnreachableTargetError` (a ``ValueError``) before
        solving when the target is farther than ``robot.reach``, inside the chain's inner
        unreachable disc, or inside an obstacle inflated by link radius and margin; other bad
        arguments raise ``ValueError`` subclasses naming them. ``T=None`` uses
        ``2·freefall_time(robot, q0, target)`` (released from rest, whatever ``qd0``).
        """
        t_start = time.perf_counter()
        cost = _cost(cost)
        time_bounds = None
        if isinstance(T, str):
            if T != "free":
                raise ParameterError(f"`T` must be a time in s, None or 'free', got {T!r}")
            time_bounds = _time_bounds(T_bounds)
            if self.solver == "fatrop":
                raise ParameterError("`T='free'` needs IPOPT (solver 'auto' or 'ipopt')")
            q0, qd0, target, _ = self._validate_swing(q0, target, time_bounds[1], qd0)
            try:
                T = 2.0 * freefall_time(self.robot, q0, target)
            except ParameterError:
                T = math.sqrt(time_bounds[0] * time_bounds[1])
            T = min(max(T, time_bounds[0]), time_bounds[1])
        else:
            if T_bounds is not None:
                raise ParameterError("`T_bounds` is only used with T='free'")
            q0, qd0, target, T = self._validate_swing(q0, target, T, qd0)
        N = self.knots(T)
        params = np.concatenate([q0, qd0, target, [T]])
        attempts = []
        if warm_start is not None:
            if not isinstance(warm_start, Plan):
                raise ParameterError(
                    f"`warm_start` must be a Plan, got {type(warm_start).__name__}"
                )
            if warm_start.robot != self.robot:
                raise ParameterError("`warm_start` was planned for another robot")
            attempts.append("warm start")
        attempts.extend(self.guesses)
        best, best_bad = None, None
        for name in attempts:
            if name == "warm start":
                guess = self._warm_guess(warm_start, N, T)
            else:
                guess = (*self._guess(name, q0, qd0, target, T, N), None)
            # Once a verified plan exists, further guesses only explore for a better optimum:
            # a guess that needs more than EXPLORE_ITERATIONS IPOPT iterations is dropped.
            limit = None if best is None else EXPLORE_ITERATIONS
            plan = self._attempt(
                name, guess, params, N, T, q0, qd0, target, limit, time_bounds, cost
            )
            if plan.success:
                # Ties (the same optimum from two guesses) keep the earlier guess.
                if best is None or plan.cost < best.cost - 1e-9 * abs(best.cost):
                    best = plan
                if name == "warm start":
                    break
            elif best_bad is None or len(plan.failures) < len(best_bad.failures):
                best_bad = plan
        chosen = best if best is not None else best_bad
        chosen.replay_error = chosen.compute_replay_error()
        chosen.solve_time = time.perf_counter() - t_start
        if best is None:
            raise PlanningError(
                f"no verified plan ({len(attempts)} initial guesses); best attempt "
                f"'{chosen._solver_state['guess']}': status {chosen.status}, failed checks: "
                + "; ".join(chosen.failures),
                status=chosen.status,
                plan=chosen,
            )
        return chosen

    def _needs_self_collision(self) -> bool:
        r = self.robot
        return self.self_collision and r.n >= 3 and r.link_radius > 0

    def _attempt(
        self,
        name,
        guess,
        params,
        N,
        T,
        q0,
        qd0,
        target,
        limit=None,
        time_bounds=None,
        cost="sum",
    ) -> Plan:
        """One solve from ``guess = (q, qd, tau, lam)``, then the independent check.

        ``T`` is the swing time (s), or with ``time_bounds`` the initial guess of a free one.

        Self-collision rows are added lazily: the NLP without them is solved first; if its
        solution keeps every non-adjacent pair apart at the knots, it is a KKT point of the
        full problem as well (the omitted constraints are inactive, with zero multipliers);
        only otherwise is the NLP with them solved, from the same guess.

        Obstacle rows hold at the knots; between two knots the 1 ms interpolant can dip below
        the margin (by ≈ 0.1 mm in the paper's obstacle scenario). Where it does, the rows of
        that link and obstacle at the two bracketing knots are tightened by the shortfall (their
        lower bounds are solve-time numbers, so nothing is rebuilt) and the NLP is re-solved
        warm-started, until the 1 ms trajectory keeps the margin (at most
        ``MAX_TIGHTENING`` rounds).
        """
        q, qd, tau, lam = guess
        full_sc = self._needs_self_collision()
        with_sc = full_sc and not self.lazy_self_collision
        free = time_bounds is not None
        nlp = self.nlp(N, self_collision=with_sc, free_time=free, cost=cost)
        lbg = nlp.lbg
        rounds = iterations = 0
        while True:
            key = (N, with_sc, free, cost)
            lam_ok = lam is not None and lam[0] == key and lam[2].size == nlp.lbg.size
            sol, stats, backend = self._solve_once(
                nlp,
                params,
                nlp.pack(q, qd, tau, T),
                (lam[1], lam[2]) if lam_ok else None,
                lbg,
                limit,
                time_bounds,
            )
            iterations += int(stats.get("iter_count", 0))
            qs, qds, taus = nlp.unpack(sol["x"])
            T_sol = float(sol["x"][-1]) if free else T
            lam_x = np.asarray(sol["lam_x"]).ravel()
            lam_g = np.asarray(sol["lam_g"]).ravel()
            plan = Plan(
                t=np.linspace(0.0, T_sol, N + 1),
                q=qs,
                qd=qds,
                tau=taus,
                robot=self.robot,
                target=target,
                obstacles=self.obstacles,
                method=self.method,
                status=_status(backend, stats),
                cost=float(sol["f"]),
                iterations=iterations,
                margin=self.margin,
                Q1=self.Q1,
                R1=self.R1,
                _solver_state={
                    "key": key,
                    "lam_x": lam_x,
                    "lam_g": lam_g,
                    "guess": name,
                    "backend": backend,
                    "cost": cost,
                    "T_bounds": time_bounds,
                },
            )
            converged = bool(stats.get("success"))
            failures = self.check(plan, q0=q0, qd0=qd0, converged=converged)
            if free and not (
                time_bounds[0] - CHECK_BOUNDS <= T_sol <= time_bounds[1] + CHECK_BOUNDS
            ):
                failures.append(f"swing time {T_sol:.6f} s outside T_bounds {time_bounds}")
            plan.failures = tuple(failures)
            plan.success = not plan.failures
            if not converged:
                return plan
            if full_sc and not with_sc and _self_clearance(self.robot, plan.q).min() < 0.0:
                with_sc = True  # re-solve from the same guess with the self-collision rows
                nlp = self.nlp(N, self_collision=True, free_time=free, cost=cost)
                lbg, lam = nlp.lbg, None
                continue
            tightened = self._tighten(plan, nlp, lbg) if self.obstacles else None
            if tightened is None or rounds >= MAX_TIGHTENING:
                return plan
            rounds += 1
            lbg = tightened
            q, qd, tau, lam, T = qs, qds, taus, (key, lam_x, lam_g), T_sol

    def _tighten(self, plan: Plan, nlp: _Transcription, lbg: np.ndarray):
        """Lower bounds with the knot rows around every sub-margin dip of the 1 ms trajectory
        raised by the dip, or ``None`` if the trajectory keeps the margin everywhere."""
        fine = plan.resample(CHECK_DT)
        m = (fine.t.size - 1) // plan.N
        clear = _link_clearances(self.robot, fine.q, self.obstacles)  # (K, links, obstacles)
        # Least clearance over each knot step (both ends included), per link and obstacle.
        idx = np.arange(plan.N)[:, None] * m + np.arange(m + 1)[None, :]
        worst = clear[idx].min(axis=1)  # (N, links, obstacles)
        short = self.margin - worst
        if short.max() <= 0.1 * CHECK_CLEARANCE:
            return None
        lbg = lbg.copy()
        for k, i, o in zip(*np.nonzero(short > 0.1 * CHECK_CLEARANCE), strict=True):
            for kk in (k, k + 1):
                row = nlp.obstacle_row.get((int(kk), int(o), int(i)))
                if row is not None:
                    # Rows read (d / r_min)² ≥ lbg: raise the distance bound by the dip.
                    obs = self.obstacles[int(o)]
                    r_min = obs.radius + self.robot.link_radius + self.margin
                    bound = r_min * math.sqrt(lbg[row])
                    bound += 1.2 * short[k, i, o] + 0.1 * CHECK_CLEARANCE
                    lbg[row] = max(lbg[row], (bound / r_min) ** 2)
        return lbg

    def _warm_guess(self, prev: Plan, N: int, T: float):
        s = prev.T / T
        t = np.linspace(0.0, T, N + 1)
        q, qd, tau = prev.at(np.clip(t * s, 0.0, prev.T))
        qd = qd * s  # time scaling of velocities
        if self.method == "paper":
            tau[-1] = 0.0
        st = prev._solver_state
        lam = None if st is None else (st["key"], st["lam_x"], st["lam_g"])
        return q, qd, tau, lam

    # --------------------------------------------------------------------------- the check
    def check(self, plan: Plan, *, q0=None, qd0=None, converged: bool = True) -> list[str]:
        """Independent verification of ``plan`` (Rust dynamics, kinematics and collision):
        the list of failed checks, empty if the plan is valid. See :meth:`solve`."""
        robot = self.robot
        failures = [] if converged else [f"solver did not converge ({plan.status})"]
        h = np.diff(plan.t)[:, None]
        acc = plan.qdd
        if plan.method == "paper":
            r_q = plan.q[1:] - plan.q[:-1] - h * plan.qd[:-1] - 0.5 * h * h * acc[:-1]
            r_qd = plan.qd[1:] - plan.qd[:-1] - h * acc[:-1]
        else:
            r_q = plan.q[1:] - plan.q[:-1] - 0.5 * h * (plan.qd[:-1] + plan.qd[1:])
            r_qd = plan.qd[1:] - plan.qd[:-1] - 0.5 * h * (acc[:-1] + acc[1:])
        res = max(np.abs(r_q / h).max(), np.abs(r_qd).max())
        if res > CHECK_TRANSCRIPTION:
            failures.append(f"transcription residual {res:.2e} > {CHECK_TRANSCRIPTION:g}")
        if q0 is not None and np.abs(plan.q[0] - q0).max() > CHECK_BOUNDS:
            failures.append("initial pose differs from q0")
        if qd0 is not None and np.abs(plan.qd[0] - qd0).max() > CHECK_BOUNDS:
            failures.append("initial velocity differs from qd0")
        tip_err = float(np.linalg.norm(np.asarray(robot.tip(plan.q[-1])) - plan.target))
        if tip_err > CHECK_TIP:
            failures.append(f"final tip error {tip_err:.2e} m > {CHECK_TIP:g}")
        tip_v = float(np.linalg.norm(robot.tip_velocity(plan.q[-1], plan.qd[-1])))
        if tip_v > CHECK_TIP_VELOCITY:
            failures.append(f"final tip speed {tip_v:.2e} m/s > {CHECK_TIP_VELOCITY:g}")
        q_lo, q_hi, qd_max, tau_max = state_bounds(robot)
        viol = max(
            (q_lo - plan.q).max(),
            (plan.q - q_hi).max(),
            (np.abs(plan.qd) - qd_max).max(),
            (np.abs(plan.tau) - tau_max).max(),
        )
        if viol > CHECK_BOUNDS:
            failures.append(f"bounds violated by {viol:.2e}")
        if plan.method == "paper" and np.abs(plan.tau[-1]).max() > 0:
            failures.append("tau[N] is not 0")
        fine = plan.resample(CHECK_DT)
        if plan.obstacles:
            c_knots = _obstacle_clearance(robot, plan.q, plan.obstacles).min()
            c_fine = _obstacle_clearance(robot, fine.q, plan.obstacles).min()
            if c_knots < plan.margin - CHECK_CLEARANCE:
                failures.append(f"obstacle clearance {c_knots:.4f} m < margin at a knot")
            if c_fine < plan.margin - CHECK_CLEARANCE:
                failures.append(
                    f"obstacle clearance {c_fine:.4f} m < margin {plan.margin} m on the 1 ms grid"
                )
        if self.self_collision and robot.n >= 3 and robot.link_radius > 0:
            s_knots = _self_clearance(robot, plan.q).min()
            s_fine = _self_clearance(robot, fine.q).min()
            if s_knots < -CHECK_CLEARANCE or s_fine < -CHECK_CLEARANCE:
                failures.append(f"self-collision (clearance {min(s_knots, s_fine):.4f} m)")
        return failures


def plan(
    robot,
    q0,
    target,
    T=None,
    qd0=None,
    obstacles=(),
    dt: float = 0.01,
    method: str = "paper",
    Q1=None,
    R1=None,
    T_bounds=None,
    cost: str = "sum",
    **planner_options,
) -> Plan:
    """Plans one swing (builds a :class:`Planner` and solves once); see :meth:`Planner.solve`.

    ``robot``: the Robot; ``q0: (n,)`` rad; ``target: (2,)`` m; ``T`` s (``None``:
    ``2·freefall_time``); ``qd0: (n,)`` rad/s (``None``: at rest); ``obstacles``: Obstacles;
    ``dt`` s; ``method`` ``"paper"``/``"trapezoidal"``; ``Q1``/``R1`` cost weights;
    ``T="free"`` with ``T_bounds=(T_min, T_max)`` s and ``cost`` plan the swing time too. Further
    keyword arguments go to :class:`Planner` (``margin``, ``solver``, ``verbose``, …).
    """
    planner = Planner(
        robot, method=method, dt=dt, obstacles=obstacles, Q1=Q1, R1=R1, **planner_options
    )
    return planner.solve(q0, target, T=T, qd0=qd0, T_bounds=T_bounds, cost=cost)


__all__ = [
    "GUESSES",
    "METHODS",
    "Plan",
    "Planner",
    "freefall_time",
    "plan",
    "state_bounds",
]
