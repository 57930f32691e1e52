# Over 500 lines on purpose: the fit, its physical-consistency step, the table and the open-loop
# validation are one method read top to bottom (the module docstring's five steps).
"""Identification of a robot's dynamic parameters from joint logs (:func:`identify`), and the
open-loop check of the result on a held-out log (:meth:`Identification.validate`).

The method, step by step (the identification guide has the details):

1. Each log's positions are smoothed and differentiated by the Savitzky–Golay filter of
   :meth:`brachiation.Log.derivatives`; the torques go through the same filter (so that both
   sides of ``τ = Y·π`` are filtered alike), and ``window/2`` at each end of a log is dropped.
2. The regressor ``Y(q, q̇, q̈)`` (:meth:`brachiation.Robot.regressor`) of every sample is
   stacked; a passive joint contributes its equation with zero torque.
3. The unknown is the change ``δ`` from the prior ``π₀`` (``robot.parameters()``): rows are
   weighted per joint by ``1/σ_j`` (the residual RMS of a first, unweighted fit), columns are
   scaled to unit norm, and the parameters the logs cannot tell apart are found by a rank test
   (:data:`RANK_RTOL`): in the order of :data:`PREFERENCE`, a column enters the base set when
   the part of it outside the span of those before has at least ``RANK_RTOL`` of its norm.
   The others keep their prior value, and their effect is absorbed by the base parameters
   (reported as base combinations).
4. ``min ‖W(Y_B δ_B − (τ − Y π₀))‖`` is solved with bounds (:func:`scipy.optimize.lsq_linear`):
   masses > 0, armature, damping and friction ≥ 0. The inertia about the COM (``I − |m·c|²/m``)
   is made positive afterwards by a projection: a link whose fitted ``I`` falls below
   ``|m·c|²/m + ε`` (``ε`` = :data:`MIN_INERTIA_FRACTION` of its prior inertia about the COM)
   gets that bound, and is listed in ``projected``.
5. Standard errors: ``σ̂² (A_Bᵀ A_B)⁻¹`` of the weighted, scaled problem, mapped back to the
   parameters' units (``σ̂²`` the weighted residual variance, ``N − p_B`` degrees of freedom).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import lsq_linear, minimize
from scipy.signal import savgol_filter

from brachiation._core import Robot, simulate
from brachiation.errors import IdentificationError, LogError, ParameterError
from brachiation.logs import DEFAULT_ORDER, DEFAULT_WINDOW, Log, window_samples

__all__ = [
    "GROUPS",
    "MIN_INERTIA_FRACTION",
    "PREFERENCE",
    "RANK_RTOL",
    "UNEXCITED_RTOL",
    "Identification",
    "ParameterRow",
    "Validation",
    "identify",
]

GROUPS: dict[str, tuple[str, ...]] = {
    "inertial": ("m", "mcx", "mcy", "I"),
    "armature": ("armature",),
    "damping": ("damping",),
    "coulomb": ("friction",),
    "friction": ("damping", "friction"),
    "all": ("m", "mcx", "mcy", "I", "armature", "damping", "friction"),
}
"""The groups ``params=`` accepts, by the kinds of parameter they hold (names as in
:meth:`brachiation.Robot.parameter_names`: ``friction_i`` is the Coulomb friction)."""

PREFERENCE = ("damping", "friction", "mcx", "mcy", "I", "armature", "m")
"""The order in which parameters enter the base set: of dependent parameters, the later one
keeps its prior. A planar chain's link masses come last, as its joint torques never tell
them apart from the first moments and inertias they regroup into; joint 1's armature
(identical to link 1's inertia ``I_1``) keeps its prior."""

RANK_RTOL = 1e-3
"""Rank-test threshold: a (unit-norm, weighted) regressor column whose part outside the span
of the base columns before it is below this fraction of its norm is not identifiable."""

UNEXCITED_RTOL = 1e-9
"""A regressor column whose (weighted) norm is below this fraction of the largest column's is
not excited at all (rounding noise of a joint that never moves): its parameter keeps its
prior and is reported as not identifiable."""

MIN_INERTIA_FRACTION = 1e-2
"""Smallest inertia about the COM the projection leaves, as a fraction of the prior's."""


def _kind(name: str) -> str:
    return name.rsplit("_", 1)[0]


def _free(names: list[str], params) -> list[int]:
    """Indices of the parameters ``params`` selects (groups or names)."""
    if isinstance(params, str):
        params = [params]
    try:
        params = list(params)
    except TypeError:
        problem = f"`params` must be group names or parameter names, got {params!r}"
        raise ParameterError(problem) from None
    chosen = set()
    for p in params:
        if p in GROUPS:
            chosen |= {i for i, n in enumerate(names) if _kind(n) in GROUPS[p]}
        elif p in names:
            chosen.add(names.index(p))
        else:
            raise ParameterError(
                f"`params`: unknown group or parameter {p!r}; groups are {sorted(GROUPS)}, "
                f"names as Robot.parameter_names() gives them (e.g. {names[:4]})"
            )
    if not chosen:
        raise ParameterError("`params` selects no parameter")
    return sorted(chosen)


@dataclass(frozen=True)
class ParameterRow:
    """One row of ``Identification.parameters``, in the parameter's unit (kg, kg·m, kg·m²,
    N·m·s/rad, N·m): ``prior`` (the robot passed in), ``value`` (identified), ``std_error``
    (of the value, or of its combination ``base`` when it has one; NaN where not fitted),
    ``identifiable`` (the logs determine it on its own), ``fitted`` (selected by ``params=``
    and in the base set), ``base`` (for a fitted parameter determined only in combination
    with parameters that keep their prior: that combination, else ""). A parameter neither
    fitted nor identifiable keeps its prior value, unless the physical-consistency step moved
    it along a direction the logs cannot see (a planar chain's link masses)."""

    name: str
    prior: float
    value: float
    std_error: float
    identifiable: bool
    fitted: bool
    base: str = ""


@dataclass
class Validation:
    """Open-loop prediction errors on a held-out log: ``identified`` and ``prior`` are
    ``(len(horizons), n)``, the median over windows of the RMS angle error (rad) over each
    horizon (s), simulating from the measured state with the measured torques; ``windows``
    the number of windows per horizon."""

    horizons: tuple[float, ...]
    identified: np.ndarray
    prior: np.ndarray
    windows: list[int]

    def __str__(self) -> str:
        lines = ["horizon [s]   median RMS angle error [mrad], identified / prior (per joint)"]
        for h, a, b in zip(self.horizons, self.identified, self.prior, strict=True):
            cells = "  ".join(f"{1e3 * x:7.2f}/{1e3 * y:7.2f}" for x, y in zip(a, b, strict=True))
            lines.append(f"{h:10.3f}   {cells}")
        return "\n".join(lines)


@dataclass
class Identification:
    """What :func:`identify` returns.

    - ``robot``: the prior robot with the identified parameters;
    - ``prior``: the robot passed in;
    - ``parameters``: one :class:`~brachiation.identification.ParameterRow` per parameter
      (``print`` shows the table);
    - ``residual_rms`` ``(n,)``: RMS of ``τ − Y·π`` per joint over the fitted samples, N·m
      (the passive joints' entries: their zero torque's misfit);
    - ``base``: the identifiable combinations of dependent parameters, as text;
    - ``projected``: the links whose inertia about the COM was projected (step 4);
    - ``samples``: samples used; ``window``, ``order``: the Savitzky–Golay settings.
    """

    robot: Robot
    prior: Robot
    parameters: list[ParameterRow]
    residual_rms: np.ndarray
    base: list[str]
    projected: list[int]
    samples: int
    window: float
    order: int
    covariance: np.ndarray = field(repr=False, default=None)
    combinations: dict = field(repr=False, default_factory=dict)

    def base_parameters(self, pi=None) -> dict[str, float]:
        """The values the logs determine: for each fitted parameter, its base combination
        (``ParameterRow.base``; the parameter itself when identifiable on its own) evaluated
        at ``pi`` ((7n,), default the identified parameters), keyed by the parameter's name.
        ``base_parameters(true_robot.parameters())`` gives the true values to compare."""
        pi = np.asarray(self.robot.parameters() if pi is None else pi, dtype=float)
        names = [r.name for r in self.parameters]
        out = {}
        for r in self.parameters:
            if r.fitted:
                c = names.index(r.name)
                terms = self.combinations.get(r.name, [])
                out[r.name] = float(pi[c] + sum(k * pi[names.index(d)] for k, d in terms))
        return out

    def row(self, name: str) -> ParameterRow:
        """The table row of parameter ``name``."""
        for r in self.parameters:
            if r.name == name:
                return r
        raise ParameterError(f"no parameter {name!r}")

    def __str__(self) -> str:
        head = f"{'parameter':<13}{'prior':>12}{'value':>12}{'std err':>11}  status"
        lines = [head, "-" * len(head)]
        for r in self.parameters:
            if r.fitted and r.identifiable:
                status = "identified"
            elif r.fitted:
                status = f"in combination: {r.base}"
            elif r.value != r.prior:
                status = "not identifiable: moved along the unseen direction to be physical"
            else:
                status = "prior (not identifiable or not fitted)"
            se = "" if math.isnan(r.std_error) else f"{r.std_error:.3g}"
            lines.append(f"{r.name:<13}{r.prior:>12.5g}{r.value:>12.5g}{se:>11}  {status}")
        lines.append(
            "residual RMS per joint [N·m]: "
            + ", ".join(f"{x:.3g}" for x in self.residual_rms)
            + f"  ({self.samples} samples)"
        )
        return "\n".join(lines)

    def validate(self, log: Log, horizons=(0.05, 0.1, 0.2, 0.5), windows: int = 20) -> Validation:
        """Open-loop prediction error on ``log`` (held out: not one of the fitted logs).

        For each horizon (s), ``windows`` start samples are spread evenly along the log; from
        each, the identified robot and the prior are simulated (the core's RK4, the log's step)
        from the measured state (Savitzky–Golay positions and speeds at the start) with the
        measured torques, and the RMS over the horizon of the angle error against the logged
        positions is taken per joint. Returns the medians over windows
        (:class:`~brachiation.identification.Validation`).
        """
        log.check(self.robot)
        if log.tau is None:
            raise LogError("validate needs a log with torques", path=log.source, column="tau")
        dt = log.dt()
        qs, qd, _ = log.derivatives(self.window, self.order)
        if log.qd is not None:
            qd = log.qd
        n, k = log.n, len(log)
        edge = window_samples(self.window, dt, self.order) // 2
        horizons = tuple(float(h) for h in horizons)
        ident = np.full((len(horizons), n), np.nan)
        prior = np.full((len(horizons), n), np.nan)
        used = []
        for a, h in enumerate(horizons):
            steps = round(h / dt)
            last = k - 1 - steps - edge
            if steps < 1 or last < edge:
                raise LogError(
                    f"the log ({log.duration:.3g} s) is too short for a {h} s horizon",
                    path=log.source,
                )
            starts = np.unique(np.linspace(edge, last, windows).round().astype(int))
            errs = {0: [], 1: []}
            for s in starts:
                x0 = np.concatenate([qs[s], qd[s]])
                tau = log.tau[s : s + steps]
                for b, robot in enumerate((self.robot, self.prior)):
                    x = simulate(robot, x0, tau, dt)
                    e = x[1:, :n] - log.q[s + 1 : s + steps + 1]
                    errs[b].append(np.sqrt(np.mean(e**2, axis=0)))
            ident[a] = np.median(errs[0], axis=0)
            prior[a] = np.median(errs[1], axis=0)
            used.append(len(starts))
        return Validation(horizons=horizons, identified=ident, prior=prior, windows=used)


def _stack(robot: Robot, logs: list[Log], window: float, order: int):
    """``(Y (N·n, p), τ (N·n,), joint index of each row)`` over all logs."""
    ys, taus = [], []
    act = np.flatnonzero(robot.actuated)
    for log in logs:
        log.check(robot)
        if log.tau is None:
            raise LogError("identification needs torques", path=log.source, column="tau")
        dt = log.dt()
        qs, qd, qdd = log.derivatives(window, order)
        if log.qd is not None:
            qd = log.qd
        w = window_samples(window, dt, order)
        tau = savgol_filter(log.tau, w, order, axis=0, mode="interp")
        edge = w // 2
        sl = slice(edge, len(log) - edge)
        if sl.stop - sl.start < 2:
            continue
        full = np.zeros((len(log), robot.n))
        full[:, act] = tau
        ys.append(robot.regressor(qs[sl], qd[sl], qdd[sl]).reshape(-1, 7 * robot.n))
        taus.append(full[sl].reshape(-1))
    if not ys:
        raise IdentificationError("the logs are too short for the Savitzky–Golay window")
    y = np.concatenate(ys)
    return y, np.concatenate(taus), np.tile(np.arange(robot.n), len(y) // robot.n)


def _base_set(r: np.ndarray, order: list[int], rtol: float) -> list[int]:
    """Columns of ``r`` (a square root of the scaled Gram matrix: unit-norm columns) entering
    the base set, tried in ``order``: by modified Gram–Schmidt (twice, for accuracy) against
    those accepted."""
    basis: list[np.ndarray] = []
    chosen = []
    for c in order:
        v = r[:, c].copy()
        norm = np.linalg.norm(v)
        if norm == 0:
            continue
        for _ in range(2):
            for b in basis:
                v -= (b @ v) * b
        rest = np.linalg.norm(v)
        if rest > rtol * norm:
            basis.append(v / rest)
            chosen.append(c)
    return chosen


def _bounds_ok(pi: np.ndarray, pi0: np.ndarray, n: int) -> np.ndarray:
    """The physical-consistency margins of ``pi`` (all ≥ 0 when it is physical): masses above
    1e-3 of the prior's, inertias about the COM above :data:`MIN_INERTIA_FRACTION` of the
    prior's (scaled by the prior's), armature, damping, friction ≥ 0."""
    out = []
    for i in range(n):
        m, hx, hy, inertia = pi[4 * i : 4 * i + 4]
        m0, hx0, hy0, i0 = pi0[4 * i : 4 * i + 4]
        ic0 = i0 - (hx0 * hx0 + hy0 * hy0) / m0
        out.append((m - 1e-3 * m0) / m0)
        out.append((inertia * m - hx * hx - hy * hy - MIN_INERTIA_FRACTION * ic0 * m) / (ic0 * m0))
    return np.asarray(out)


def _bounds_jac(pi: np.ndarray, pi0: np.ndarray, n: int) -> np.ndarray:
    """∂ :func:`_bounds_ok` / ∂π, (2n, len(π))."""
    jac = np.zeros((2 * n, len(pi)))
    for i in range(n):
        m, hx, hy, inertia = pi[4 * i : 4 * i + 4]
        m0, hx0, hy0, i0 = pi0[4 * i : 4 * i + 4]
        ic0 = i0 - (hx0 * hx0 + hy0 * hy0) / m0
        d = ic0 * m0
        jac[2 * i, 4 * i] = 1.0 / m0
        jac[2 * i + 1, 4 * i : 4 * i + 4] = [
            (inertia - MIN_INERTIA_FRACTION * ic0) / d,
            -2 * hx / d,
            -2 * hy / d,
            m / d,
        ]
    return jac


def _physical(pi, pi0, base, dependent, coupling, n):
    """``pi`` moved along the directions the logs cannot see (the dependent parameters, with
    the base ones compensating so that every base combination keeps its value) to the
    physical point nearest the prior (relative changes of the dependent parameters, SLSQP);
    if none is found, each link's inertia about the joint is raised to
    ``|m·c|²/m + MIN_INERTIA_FRACTION·I_c,prior`` (the links listed as projected)."""
    pi = pi.copy()
    if (_bounds_ok(pi, pi0, n) >= 0).all():
        return pi, []
    if dependent:
        ref = np.array([abs(pi0[d]) for d in dependent])
        ref[ref == 0] = np.maximum(np.abs(pi0[base]).max(), 1e-6)
        nonneg = [k for k, d in enumerate(dependent) if d >= 4 * n]

        def at(z):
            out = pi.copy()
            dz = z - pi0[dependent]
            out[dependent] = z
            out[base] = pi[base] - coupling @ dz
            return out

        # π(z) = π + E (z − z₀): E maps the dependent parameters' changes to all parameters.
        e = np.zeros((len(pi), len(dependent)))
        e[dependent, np.arange(len(dependent))] = 1.0
        e[base] = -coupling
        eye = np.eye(len(dependent))
        cons = [
            {
                "type": "ineq",
                "fun": lambda z: _bounds_ok(at(z), pi0, n),
                "jac": lambda z: _bounds_jac(at(z), pi0, n) @ e,
            }
        ]
        cons += [
            {"type": "ineq", "fun": (lambda z, k=k: z[k]), "jac": (lambda z, k=k: eye[k])}
            for k in nonneg
        ]
        joint_base = [b for b in base if b >= 4 * n]
        if joint_base:
            cons.append(
                {"type": "ineq", "fun": lambda z: at(z)[joint_base], "jac": lambda z: e[joint_base]}
            )
        z0 = pi0[dependent]
        sol = minimize(
            lambda z: float(np.sum(((z - z0) / ref) ** 2)),
            z0,
            jac=lambda z: 2 * (z - z0) / ref**2,
            constraints=cons,
            method="SLSQP",
            options={"maxiter": 200, "ftol": 1e-12},
        )
        # A dependent parameter SLSQP left within rounding of its prior keeps the prior exactly.
        cand = at(np.where(np.abs(sol.x - z0) <= 1e-9 * ref, z0, sol.x))
        if (_bounds_ok(cand, pi0, n) >= -1e-9).all():
            return cand, []
    projected = []
    for i in range(n):
        m, hx, hy, inertia = pi[4 * i : 4 * i + 4]
        m0, hx0, hy0, i0 = pi0[4 * i : 4 * i + 4]
        floor = (hx * hx + hy * hy) / m + MIN_INERTIA_FRACTION * (i0 - (hx0 * hx0 + hy0 * hy0) / m0)
        if inertia < floor:
            pi[4 * i + 3] = floor * (1 + 1e-9)
            projected.append(i + 1)
    return pi, projected


def identify(
    robot: Robot,
    logs,
    *,
    params="all",
    window: float = DEFAULT_WINDOW,
    order: int = DEFAULT_ORDER,
    rtol: float = RANK_RTOL,
) -> Identification:
    """Fits ``robot``'s dynamic parameters to joint logs by linear least squares on the
    inverse-dynamics regressor (the module docs give the method).

    Args:
        robot: the prior (its parameters start the fit and are kept where the logs say
            nothing); the identified robot keeps its geometry, limits and actuation.
        logs: a :class:`~brachiation.Log` or a list of them, uniformly sampled, with torques.
        params: what to fit: a group of :data:`GROUPS` (``"all"``, ``"inertial"``,
            ``"armature"``, ``"damping"``, ``"coulomb"``, ``"friction"`` = damping and
            Coulomb) or parameter names (``"damping_2"``), or a list of them; the rest keeps
            the prior.
        window, order: the Savitzky–Golay filter (s, polynomial order) for speeds and
            accelerations (:meth:`brachiation.Log.derivatives`).
        rtol: the rank-test threshold (:data:`RANK_RTOL`).

    Raises:
        LogError: a log that does not fit the robot, or lacks torques.
        ParameterError: an unknown name in ``params``.
        IdentificationError: no log, fewer equations than parameters, or an identified robot
            that is not physical.
    """
    if isinstance(logs, Log):
        logs = [logs]
    logs = list(logs)
    if not logs or not all(isinstance(g, Log) for g in logs):
        raise IdentificationError("`logs` must be a Log or a non-empty list of Logs")
    names = list(robot.parameter_names())
    free = _free(names, params)
    pi0 = np.asarray(robot.parameters())
    y, tau, joint = _stack(robot, logs, window, order)
    b0 = tau - y @ pi0
    n, p = robot.n, len(names)
    rank_of = {k: i for i, k in enumerate(PREFERENCE)}
    # Lower bounds of each parameter (the upper ones are +inf).
    lower = np.full(p, -np.inf)
    for i, nm in enumerate(names):
        kind = _kind(nm)
        if kind == "m":
            lower[i] = 1e-6 * pi0[i]
        elif kind in ("armature", "damping", "friction"):
            lower[i] = 0.0

    def solve(weights):
        rw = weights[joint]
        a = y[:, free] * rw[:, None]
        b = b0 * rw
        scale = np.linalg.norm(a, axis=0)
        # Not excited: a column at rounding level (a joint that never moves).
        excited = scale > UNEXCITED_RTOL * scale.max()
        scale[~excited] = 1.0
        a = a / scale
        # A square root R of the Gram matrix (RᵀR = AᵀA, from its eigenvectors: exact
        # dependencies make it singular) stands in for A: ‖Rx − r_b‖² = ‖Ax − b‖² − `outside`.
        # One BLAS product over the samples instead of a QR of the tall matrix (5× faster).
        pf = a.shape[1]
        g = a.T @ a
        gab = a.T @ b
        lam, vec = np.linalg.eigh(g)
        lam = np.maximum(lam, 0.0)
        keep = lam > 1e-14 * lam.max()
        r_ = np.sqrt(lam)[:, None] * vec.T
        qb = np.zeros(pf)
        qb[keep] = (vec.T @ gab)[keep] / np.sqrt(lam[keep])
        outside = max(float(b @ b - qb @ qb), 0.0)
        order_ = sorted(
            [j for j in range(len(free)) if excited[j]],
            key=lambda j: (rank_of[_kind(names[free[j]])], free[j]),
        )
        base = sorted(_base_set(r_, order_, rtol))
        if len(y) <= len(base):
            raise IdentificationError(
                f"{len(y)} equations for {len(base)} parameters: record longer logs"
            )
        rb = r_[:, base]
        lo = (lower[[free[j] for j in base]] - pi0[[free[j] for j in base]]) * scale[base]
        lo = np.minimum(lo, 0.0)  # a prior already below its bound stays feasible
        sol = lsq_linear(rb, qb, bounds=(lo, np.inf), method="bvls", tol=1e-12)
        return dict(r=r_, qb=qb, outside=outside, scale=scale, base=base, x=sol.x, excited=excited)

    # First pass unweighted, then rows weighted by each joint's residual RMS.
    weights = np.ones(n)
    for _ in range(2):
        s = solve(weights)
        delta = np.zeros(p)
        for j, x in zip(s["base"], s["x"], strict=True):
            delta[free[j]] = x / s["scale"][j]
        res = (b0 - y @ delta).reshape(-1, n)
        rms = np.sqrt(np.mean(res**2, axis=0))
        floor = 1e-6 * max(float(rms.max()), 1e-12)
        weights = 1.0 / np.maximum(rms, floor)
    pi = pi0 + delta
    base, scale, r_ = s["base"], s["scale"], s["r"]
    rb = r_[:, base]
    dependent = [j for j in range(len(free)) if j not in base and s["excited"][j]]
    # A_D = A_B K: in the parameters' units Y_D = Y_B K', and β = π_B + K' π_D is what the
    # logs determine.
    coupling = np.zeros((len(base), len(dependent)))
    k_rel = np.zeros((len(base), len(dependent)))
    if dependent:
        k_s = np.linalg.lstsq(rb, r_[:, dependent], rcond=None)[0]
        k_rel = np.abs(k_s)
        coupling = k_s / scale[base][:, None] * scale[dependent][None, :]
        coupling[k_rel <= 1e-6] = 0.0
    pi, projected = _physical(
        pi, pi0, [free[j] for j in base], [free[j] for j in dependent], coupling, n
    )
    pi[4 * n :] = np.maximum(pi[4 * n :], 0.0)  # rounding of the null-space step
    try:
        identified = robot.with_parameters(pi)
    except (ParameterError, ValueError) as e:
        raise IdentificationError(f"the identified parameters are not physical: {e}") from None
    # Residuals, standard errors, identifiability.
    res_full = (tau - y @ pi).reshape(-1, n)
    residual_rms = np.sqrt(np.mean(res_full**2, axis=0))
    fit_res = float(np.sum((rb @ s["x"] - s["qb"]) ** 2)) + s["outside"]
    dof = max(len(y) - len(base), 1)
    sigma2 = fit_res / dof
    cov_s = sigma2 * np.linalg.inv(rb.T @ rb)
    cov = np.full((p, p), np.nan)
    idx = [free[j] for j in base]
    cov[np.ix_(idx, idx)] = cov_s / np.outer(scale[base], scale[base])
    rows, combos, terms_of = [], [], {}
    base_pos = {free[j]: a for a, j in enumerate(base)}
    for i, nm in enumerate(names):
        fitted = i in base_pos
        combo = ""
        ident = fitted
        if fitted and dependent:
            a = base_pos[i]
            terms = [
                (coupling[a, d], names[free[dj]])
                for d, dj in enumerate(dependent)
                if k_rel[a, d] > 1e-6
            ]
            if terms:
                terms_of[nm] = [(float(c), dn) for c, dn in terms]
                ident = False
                combo = nm + "".join(
                    f" {'+' if c > 0 else '−'} {abs(c):.4g}·{dn}" for c, dn in terms
                )
                combos.append(combo)
        se = math.sqrt(cov[i, i]) if fitted and np.isfinite(cov[i, i]) else math.nan
        rows.append(
            ParameterRow(
                name=nm,
                prior=float(pi0[i]),
                value=float(pi[i]),
                std_error=se,
                identifiable=bool(ident),
                fitted=bool(fitted),
                base=combo,
            )
        )
    return Identification(
        robot=identified,
        prior=robot,
        parameters=rows,
        residual_rms=residual_rms,
        base=combos,
        projected=projected,
        samples=len(y) // n,
        window=window,
        order=order,
        covariance=cov,
        combinations=terms_of,
    )
