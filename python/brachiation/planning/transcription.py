"""The NLP of one swing (the paper's Section III) on CasADi, for a fixed knot count.

The swing from ``q0`` to a tip ``target`` in time ``T`` is transcribed on ``N + 1`` knots
``t_k = k·h`` with ``N = round(T/dt)`` and ``h = T/N`` (so the step is close to, not exactly,
the nominal ``dt``). The NLP (CONVENTIONS.md, "Planner"):

    min  Σ_{k=0}^{N} ‖q̇_k‖²_{Q1} + ‖τ_k‖²_{R1}                 (Q1 = I, R1 = 10·I by default)
    s.t. transcription of M q̈ + C q̇ + G = Bτ between the knots (``method``)
         q_0 = q0, q̇_0 = q̇0,   tip(q_N) = target,   J(q_N) q̇_N = 0
         robot.q_min ≤ q ≤ robot.q_max, |q̇| ≤ robot.qd_max, |τ_k| ≤ robot.torque_limit[k]
         dist(link_i, centre) ≥ r + link_radius + margin       every knot, link and obstacle
         dist(link_i, link_j) ≥ 2·link_radius                   non-adjacent links, every knot

with exact, continuously differentiable segment distances (:mod:`brachiation.symbolic`).

Transcriptions (``method``):

- ``"paper"`` (the paper's, and its scenarios'): forward dynamics ``q̈_k = f(q_k, q̇_k, τ_k)``
  at each knot, ``q̇_{k+1} = q̇_k + q̈_k h`` and the corrected
  ``q_{k+1} = q_k + q̇_k h + ½ q̈_k h²`` (CONVENTIONS.md: the paper prints the position update
  without ``q̇_k h``, which is infeasible), ``τ_N = 0``. It is the paper's method, and it is
  explicit (``x_{k+1} = F(x_k, u_k)``): each step is exactly a constant-acceleration motion
  under a held torque, and the NLP has the stage structure that the ``fatrop`` solver exploits
  (the fastest re-plans, see ``benchmarks/bench_plan.py``). Its weakness is first-order
  accuracy: the acceleration is frozen over each 10 ms step, so re-simulating the torques
  drifts (``Plan.replay_error`` ≈ 0.09 rad at the end of the tracking swing).
- ``"trapezoidal"`` (the default, :data:`~brachiation.planning.DEFAULT_METHOD`):
  ``q_{k+1} = q_k + h/2 (q̇_k + q̇_{k+1})``, ``q̇_{k+1} = q̇_k + h/2 (q̈_k + q̈_{k+1})``
  with piecewise-linear torque (``τ_N`` free).
  Second order: on the same knots its plans replay about 20× closer (≈ 0.004 rad), at the
  price of an implicit transcription (IPOPT only). Over robots of 2–8 links and swing times
  up to twice the default it is the better plan to track (``benchmarks/bench_transcription.py``):
  the default for every robot.
- ``"rk4"``: one step of the plant's own integrator per knot step,
  ``x_{k+1} = RK4(x_k, τ_k, h)`` (forward dynamics in its four stages, the torque held,
  ``τ_N = 0``; ``dynamics`` does not apply). Fourth order: re-simulating the torques with the
  plant's step reproduces the knots. It is the transcription of the Rust swing solver
  (``_core.SwingSolver``), so the two solve the same problem and their costs compare.

Obstacle rows act at the knots; where the 1 ms interpolant dips below the margin between two
knots (≈ 0.1 mm in the paper's scenario), the rows at those knots are tightened by the dip and
the NLP re-solved warm, so the plan keeps the margin on the 1 ms trajectory the check (and the
MPC) uses. Self-collision rows are added only when a solution without them violates them.

The accelerations ``q̈_k`` are decision variables tied to the torques by the inverse-dynamics
residual (``dynamics="implicit"``, default) — the same feasible set as substituting the forward
dynamics (``dynamics="explicit"``), with far smaller derivative expressions.

"""

from __future__ import annotations

import math
import time

import casadi as ca
import numpy as np

from brachiation.planning.limits import fold_sine, link_reach, obstacle_gap, state_bounds
from brachiation.planning.verify import (
    CHECK_CLEARANCE,
    CHECK_DT,
    approach_window,
    link_clearances,
)
from brachiation.symbolic import segment_point_distance_sq, segment_segment_distance_sq_terms


def solver_status(backend: str, stats: dict) -> str:
    """IPOPT's return status, or fatrop's mapped onto CasADi's unified status."""
    if backend == "ipopt":
        return str(stats.get("return_status", "unknown"))
    unified = stats.get("unified_return_status", "unknown")
    return f"fatrop: {unified} (flag {stats.get('return_status')})"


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


def solver_options(planner, backend: str, equality, warm: bool = False) -> dict:
    """CasADi ``nlpsol`` options of ``backend`` for ``planner`` (verbosity, its per-backend
    extra options); ``equality`` flags the equality rows (fatrop), ``warm`` the IPOPT warm
    start."""
    if backend == "ipopt":
        ipopt = {
            "print_level": 5 if planner.verbose else 0,
            "sb": "yes",
            "max_iter": 1000,
            "tol": 1e-8,
            "linear_solver": "mumps",
            "mu_strategy": "adaptive",
        }
        if warm:
            ipopt.update(WARM_START_IPOPT)
        ipopt.update(planner.solver_options.get("ipopt", {}))
        return {"ipopt": ipopt, "print_time": planner.verbose, "expand": True}
    # Under "auto" a failing fatrop solve only delays the IPOPT fallback: give it fewer
    # iterations (a converging fatrop solve here takes 5–30).
    max_iter = 200 if planner.solver == "auto" else 1000
    fatrop = {"print_level": 5 if planner.verbose else 0, "max_iter": max_iter, "tol": 1e-8}
    fatrop.update(planner.solver_options.get("fatrop", {}))
    return {
        "fatrop": fatrop,
        "structure_detection": "auto",
        "equality": list(equality),
        "print_time": planner.verbose,
        "expand": True,
    }


class IterationLimit(ca.Callback):
    """IPOPT iteration callback that stops the solve after ``limit`` iterations (``None``: no
    limit), once ``time.perf_counter()`` passes ``deadline`` (s; ``None``: none), or once a
    constraint multiplier exceeds ``max_multiplier`` in magnitude (``None``: never). Unlike
    ``max_iter`` all three can change between solves of one built solver; ``stopped`` says why
    the last solve was stopped (``None``: it was not).

    A Ctrl-C during an IPOPT solve surfaces as a ``KeyboardInterrupt`` inside this callback
    (the first Python code to run), where CasADi would print it and count a failed iteration:
    it is caught here, stops the solve, and sets ``interrupted`` for the caller to re-raise."""

    def __init__(self, nx: int, ng: int, np_: int):
        ca.Callback.__init__(self)
        self.sizes = {"x": nx, "f": 1, "g": ng, "lam_x": nx, "lam_g": ng, "lam_p": np_}
        self.limit: int | None = None
        self.deadline: float | None = None  # a time.perf_counter() value
        self.max_multiplier: float | None = None
        self.count = 0
        self.stopped: str | None = None
        self.interrupted = False
        self.construct("brachiation_iteration_limit", {})

    def start(self, limit: int | None, deadline: float | None, max_multiplier: float | None):
        """Arms the callback for one solve."""
        self.limit, self.deadline, self.max_multiplier = limit, deadline, max_multiplier
        self.count, self.stopped, self.interrupted = 0, None, False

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
        try:
            return self._check(arg)
        except KeyboardInterrupt:
            self.interrupted, self.stopped = True, "interrupted"
            return [1]

    def _check(self, arg):
        self.count += 1
        if self.limit is not None and self.count > self.limit:
            self.stopped = f"iteration limit {self.limit}"
        elif self.deadline is not None and time.perf_counter() > self.deadline:
            self.stopped = "time limit"
        elif self.max_multiplier is not None:
            lam_g = arg[ca.nlpsol_out().index("lam_g")]
            lam = float(ca.mmax(ca.fabs(lam_g))) if self.sizes["lam_g"] else 0.0
            if lam > self.max_multiplier:
                self.stopped = (
                    f"multipliers diverging (|λ| = {lam:.1e} > {self.max_multiplier:.0e}): "
                    "most likely infeasible from this start"
                )
        return [1 if self.stopped else 0]


class Transcription:
    """One NLP for a fixed knot count N (parameters: q0, qd0, target, T), built for
    ``planner`` (a :class:`~brachiation.Planner`: robot, method, dynamics, weights,
    obstacles, margin and solver options are read from it).

    With ``free_time`` the swing time is the last decision variable instead (within bounds given
    at solve time as ``lbx[-1], ubx[-1]``; the parameter T is then unused), and ``cost="integral"``
    multiplies the stage cost by the step ``h = T/N``.
    """

    def __init__(
        self,
        planner,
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
        nu = robot.n_actuated
        # Stage k holds x_k = (q_k, q̇_k) and u_k = (τ_k[, q̈_k]): with implicit dynamics the
        # accelerations are variables tied to the torques by the inverse-dynamics residual.
        self.implicit = planner.dynamics == "implicit" and planner.method != "rk4"
        self.n, self.nu = n, nu
        self.nw = 2 * n + nu + (n if self.implicit else 0)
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
        U = [s[2 * n : 2 * n + nu] for s in stage]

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
            acc = [s[2 * n + nu :] for s in stage]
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
        if method == "rk4":
            hs = ca.SX.sym("h")
            xs_ = ca.vertcat(qs, qds)

            def f(x):
                return ca.vertcat(x[n:], fd(x[:n], x[n:], us))

            k1 = f(xs_)
            k2 = f(xs_ + 0.5 * hs * k1)
            k3 = f(xs_ + 0.5 * hs * k2)
            k4 = f(xs_ + hs * k3)
            rk4 = ca.Function(
                "rk4", [qs, qds, us, hs], [xs_ + hs / 6 * (k1 + 2 * k2 + 2 * k3 + k4)]
            )
        path_rows, path_lo, path_tags = self._path_rows()

        def add_path(k, qk):
            # One knot's obstacle and self-collision rows (the start, k = 0, is checked before).
            if not path_lo:
                return
            for j, tag in enumerate(path_tags):
                if tag is not None:
                    self.obstacle_row[(k, *tag)] = len(lbg) + j
            g.append(path_rows(qk))
            lbg.extend(path_lo)
            ubg.extend([math.inf] * len(path_lo))
            eq.extend([False] * len(path_lo))

        approach_knots = approach_window(planner.approach, planner.dt)
        self.obstacle_row = {}  # (knot, obstacle, link) → row index in g
        for k in range(N):
            # Gap-closing rows x_{k+1} − F(x_k, u_k), the stage structure fatrop requires.
            if method == "rk4":
                add(ca.vertcat(Q[k + 1], QD[k + 1]) - rk4(Q[k], QD[k], U[k], h), 0.0, 0.0)
            elif method == "paper":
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
            if k >= 1:
                add_path(k, Q[k])
            if k >= N - approach_knots:
                v = sym.tip_velocity(Q[k], QD[k])
                add(ca.dot(v, v), -math.inf, planner.approach[1] ** 2)
        if dyn_rows[N] is not None:
            add(dyn_rows[N], 0.0, 0.0)
        add_path(N, Q[N])
        add(sym.tip(Q[N]) - target, 0.0, 0.0)
        add(sym.tip_velocity(Q[N], QD[N]) - ca.DM(planner.arrival_velocity), 0.0, 0.0)

        Q1, R1 = planner.Q1, planner.R1
        f = 0
        for k in range(N + 1):
            f = f + ca.bilin(ca.DM(Q1), QD[k], QD[k]) + ca.bilin(ca.DM(R1), U[k], U[k])
        if cost == "integral":
            f = h * f

        self.lbg, self.ubg = np.array(lbg), np.array(ubg)
        q_lo, q_hi, qd_max, tau_max = state_bounds(robot)
        tau_max = planner.torque_headroom * tau_max
        acc_free = np.full(n if self.implicit else 0, math.inf)
        stage_lo = np.concatenate([q_lo, -qd_max, -tau_max, -acc_free])
        stage_hi = np.concatenate([q_hi, qd_max, tau_max, acc_free])
        self.lbx = np.tile(stage_lo, N + 1)
        self.ubx = np.tile(stage_hi, N + 1)
        if method in ("paper", "rk4"):  # τ_N = 0 (the paper fixes the last torque), q̈_N (above)
            self.lbx[N * self.nw + 2 * n : (N + 1) * self.nw] = 0.0
            self.ubx[N * self.nw + 2 * n : (N + 1) * self.nw] = 0.0
        if free_time:  # placeholders; the solve sets the T bounds
            self.lbx = np.append(self.lbx, 0.0)
            self.ubx = np.append(self.ubx, math.inf)
        self._nlp = {"x": w, "p": p, "f": f, "g": ca.vertcat(*g)}
        self.iteration_limit = IterationLimit(w.numel(), len(lbg), p.numel())
        self._equality = eq
        self._solvers: dict[tuple[str, bool], ca.Function] = {}
        self.solver(planner._backends(free_time, self_collision)[0], warm=False)
        self.build_time = time.perf_counter() - t_build

    def solver(self, backend: str, warm: bool) -> ca.Function:
        """The NLP solver of ``backend`` (built on first use). For IPOPT, ``warm=True`` is a
        second instance that starts from the given primal *and* dual point with a small
        barrier parameter; fatrop takes a warm start in its one instance."""
        warm = warm and backend == "ipopt"
        if (backend, warm) not in self._solvers:
            opts = solver_options(self.planner, backend, self._equality, warm)
            if backend == "ipopt":
                opts["iteration_callback"] = self.iteration_limit
            self._solvers[backend, warm] = ca.nlpsol("brachiation_plan", backend, self._nlp, opts)
        return self._solvers[backend, warm]

    def _obstacle_rows(self, qk):
        """(squared distance, its lower bound, tag ``(obstacle, link)``) of every link to every
        obstacle at ``qk`` that the link can reach.

        Link ``i`` lies within ``L_1 + … + L_i`` of the grip whatever ``q``: a disc farther than
        that (less its radius, the link radius and the margin) can never be touched by it, and
        its rows are left out. They would cost the NLP ~N rows each, with their Jacobian and
        Hessian terms, for nothing (20 discs out of reach took 17 s and 600 MB to plan against
        0.6 s and 130 MB without them); the independent check still sees every disc."""
        planner, sym = self.planner, self.planner._sym
        robot = planner.robot
        pts = sym.joint_positions(qk)
        reach = link_reach(robot)
        rows = []
        for o_idx, o in enumerate(planner.obstacles):
            c = ca.DM(list(o.center))
            r_min = o.radius + robot.link_radius + planner.margin
            gap = obstacle_gap(robot, o, planner.margin)
            for i in range(robot.n):
                if gap > reach[i]:
                    continue
                d2 = segment_point_distance_sq(pts[:, i], pts[:, i + 1], c, sym.lengths[i] ** 2)
                # Dimensionless (d/r_min)² ≥ 1: rows of order one, whatever the obstacle size.
                rows.append((d2 / r_min**2, 1.0, (o_idx, i)))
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
                fold = min(fold_sine(robot, i + 1), fold_sine(robot, i + 2))
                if j == i + 2 and sym.lengths[i + 1] * fold >= d_min:
                    # Joint i+1 to link i+2 and joint i+2 to link i are ≥ L_{i+1}·sin(π − 2.8)
                    # apart by the (default) joint bounds alone; only the outer endpoints touch.
                    terms = [terms[0], terms[3]]
                rows.extend((t, d_min**2) for t in terms)
        return rows

    def _path_rows(self):
        """The obstacle and self-collision rows of one knot as an SX Function of its ``q``, with
        their lower bounds and tags (``(obstacle, link)`` or ``None``). Built once and inlined
        per knot, so that the per-knot graph is made in CasADi, not in Python (a 4× faster
        build of the self-collision NLP); obstacle rows are tagged so that the solve can
        tighten single rows (see :meth:`Planner._attempt`)."""
        q = ca.SX.sym("q", self.n)
        rows = []
        if self.planner.obstacles:
            rows += self._obstacle_rows(q)
        if self.self_collision:
            rows += [(e, lo, None) for e, lo in self._self_rows(q)]
        fn = ca.Function("path_rows", [q], [ca.vertcat(*[e for e, _, _ in rows])])
        return fn, [float(lo) for _, lo, _ in rows], [tag for _, _, tag in rows]

    def pack(self, q, qd, tau, T: float | None = None) -> np.ndarray:
        """Decision vector of knot arrays (and of the swing time ``T`` s for free time)."""
        cols = [q, qd, tau]
        if self.implicit:
            robot = self.planner.robot
            acc = np.array(
                [robot.forward_dynamics(a, b, c) for a, b, c in zip(q, qd, tau, strict=True)]
            )
            if self.planner.method in ("paper", "rk4"):
                acc[-1] = 0.0
            cols.append(acc)
        w = np.concatenate(cols, axis=1).ravel()
        return np.append(w, T) if self.free_time else w

    def unpack(self, w):
        w = np.asarray(w, dtype=float).ravel()[: (self.N + 1) * self.nw]
        w = w.reshape(self.N + 1, self.nw)
        n, nu = self.n, self.nu
        return w[:, :n].copy(), w[:, n : 2 * n].copy(), w[:, 2 * n : 2 * n + nu].copy()

    def tighten(self, plan, lbg: np.ndarray):
        """Lower bounds with the knot rows around every sub-margin dip of the 1 ms trajectory
        raised by the dip, or ``None`` if the trajectory keeps the margin everywhere."""
        fine = plan.resample(CHECK_DT)
        m = (fine.t.size - 1) // plan.N
        robot, obstacles, margin = self.planner.robot, self.planner.obstacles, self.planner.margin
        clear = link_clearances(robot, fine.q, obstacles)  # (K, links, obstacles)
        # Least clearance over each knot step (both ends included), per link and obstacle.
        idx = np.arange(plan.N)[:, None] * m + np.arange(m + 1)[None, :]
        worst = clear[idx].min(axis=1)  # (N, links, obstacles)
        short = margin - worst
        if short.max() <= 0.1 * CHECK_CLEARANCE:
            return None
        lbg = lbg.copy()
        for k, i, o in zip(*np.nonzero(short > 0.1 * CHECK_CLEARANCE), strict=True):
            for kk in (k, k + 1):
                row = self.obstacle_row.get((int(kk), int(o), int(i)))
                if row is not None:
                    # Rows read (d / r_min)² ≥ lbg: raise the distance bound by the dip.
                    obs = obstacles[int(o)]
                    r_min = obs.radius + robot.link_radius + margin
                    bound = r_min * math.sqrt(lbg[row])
                    bound += 1.2 * short[k, i, o] + 0.1 * CHECK_CLEARANCE
                    lbg[row] = max(lbg[row], (bound / r_min) ** 2)
        return lbg


__all__ = ["WARM_START_IPOPT", "IterationLimit", "Transcription", "solver_options", "solver_status"]
