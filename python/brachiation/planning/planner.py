# Over 500 lines: Planner.solve and Planner._attempt share one solve's state (deadline, lazy
# self-collision rows, obstacle-row tightening); split apart they would pass it all around.
"""The multi-start planner (:class:`Planner`, :func:`plan`): validates a swing, builds and
caches the NLP per knot count (:mod:`~brachiation.planning.transcription`), solves it from the
initial guesses (:mod:`~brachiation.planning.guesses`) and keeps the verified plan of least cost
(:mod:`~brachiation.planning.verify`).

The transcription itself (methods, obstacle-row tightening, implicit dynamics) is described in
:mod:`brachiation.planning.transcription`.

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

import math
import time

import numpy as np

from brachiation import validate
from brachiation.errors import ParameterError, PlanningError
from brachiation.planning import limits, verify
from brachiation.planning.freefall import freefall_time
from brachiation.planning.guesses import GUESSES, guess_names, initial_guess, warm_guess
from brachiation.planning.limits import DEFAULT_KNOT_DT, DEFAULT_MARGIN
from brachiation.planning.trajectory import DEFAULT_METHOD, METHODS, Plan
from brachiation.planning.transcription import Transcription, solver_status
from brachiation.symbolic import SymbolicRobot

SOLVERS = ("auto", "ipopt", "fatrop")
COSTS = ("sum", "integral")
"""Objectives: the paper's sum over the knots, or that sum times the step (a time integral)."""
EXPLORE_ITERATIONS = 150
"""IPOPT iteration budget of the guesses tried after a first verified plan (they can only
improve on it; in the obstacle scenario the worse optima take 90–500 iterations)."""
MAX_TIGHTENING = 6  # rounds of obstacle-row tightening against inter-knot dips
DEFAULT_TIME_RANGE = (0.5, 4.0)
"""With ``T=None``, the bounds of the free-time retry as multiples of the default swing time
``2·freefall_time``: a robot whose motors cannot bring the tip to the bar in that time (the
2-link brachiators: 0.314 m links, 3 N·m) often can in a longer or a shorter swing."""
SATURATED = 0.99
"""Fraction of the torque limit from which a knot's torque counts as saturated (diagnosis)."""


class Planner:
    """Reusable collocation planner: the NLP is built once per knot count and re-solved.

    ``q0``, ``qd0``, ``target`` and ``T`` are CasADi parameters of the NLP, so a new swing
    (another start, target or duration) re-solves without rebuilding. The knot count is
    ``N = round(T/dt)``: a ``T`` that rounds to a new ``N`` builds (and caches) one more NLP;
    ``T`` values with the same ``N`` share it (the step is then ``T/N``). Robot, method, weights,
    obstacles and margin are fixed per Planner. Arguments are in SI units.

    Args:
        robot: the :class:`~brachiation.Robot` to plan for.
        method: ``"trapezoidal"`` (default, :data:`~brachiation.planning.DEFAULT_METHOD`),
            ``"paper"`` or ``"rk4"`` (the Rust swing solver's); see
            :mod:`~brachiation.planning.transcription`.
        dt: nominal knot step, s (``DEFAULT_KNOT_DT`` = 0.01, the paper's).
        obstacles: discs to avoid (``brachiation.Obstacle``).
        Q1, R1: cost weights, (n, n) and (n_actuated, n_actuated) symmetric PSD (or their
            diagonals; ``R1`` weighs the actuated joints' torques in chain order); defaults
            ``I`` and ``10·I``.
        margin: extra obstacle clearance, m (``DEFAULT_MARGIN`` = 0.01).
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
        approach: ``None``, or ``(duration, speed)`` (s, m/s): at the knots of the last
            ``duration`` the tip is at most that fast — the gripper arrives slowly instead of
            braking within the last knot step, which a tracking controller cannot follow.
        torque_headroom: plans use at most this fraction of each actuated joint's
            ``robot.torque_limit`` (default 1), the rest is left to the tracking controller.
        arrival_velocity: the tip's velocity at the bar, ``(vx, vy)`` m/s (default at rest,
            the paper's): a hook that latches at 1–2 m/s need not brake the swing to a stop.
            The catch then costs energy: :class:`~brachiation.Bar`'s ``capture_speed`` must
            admit the speed, and the closed loop's catch reports the impulse's loss
            (``run.grasp.energy_lost``). Not with ``approach``.
        max_knots, max_wall_time: caps of a solve (``limits.MAX_KNOTS``, ``MAX_WALL_TIME``):
            more knots raise ``ParameterError``; past the time, ``PlanningError`` names it.
        max_multiplier: ``None`` (default), or a magnitude past which a constraint multiplier
            stops an IPOPT solve, as a failed attempt whose status says so; the re-planner's
            twin planner uses ``replan.MAX_MULTIPLIER``, so that a solve from an infeasible
            start ends early.
        max_obstacles: most discs within the robot's reach (``limits.MAX_OBSTACLES`` = 16);
            more raise ``ParameterError``. Discs out of reach add nothing to the NLP and are
            not counted (the independent check still sees them).
    """

    def __init__(
        self,
        robot,
        method: str = DEFAULT_METHOD,
        dt: float = DEFAULT_KNOT_DT,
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
        approach=None,
        torque_headroom: float = 1.0,
        arrival_velocity=(0.0, 0.0),
        max_knots: int = limits.MAX_KNOTS,
        max_wall_time: float = limits.MAX_WALL_TIME,
        max_multiplier: float | None = None,
        max_obstacles: int = limits.MAX_OBSTACLES,
    ):
        self.robot = validate.robot(robot)
        n = self.robot.n
        self.method = validate.choice(method, "method", METHODS)
        self.dt = validate.positive(dt, "dt")
        self.obstacles = validate.obstacles(obstacles)
        self.Q1 = validate.weight(Q1, "Q1", n, 1.0)
        self.R1 = validate.weight(R1, "R1", self.robot.n_actuated, 10.0)
        self.margin = validate.nonnegative(margin, "margin")
        self.self_collision = bool(self_collision)
        self.lazy_self_collision = bool(lazy_self_collision)
        solver = validate.choice(solver, "solver", SOLVERS)
        if solver == "fatrop" and method != "paper":
            raise ParameterError("`solver='fatrop'` needs the explicit method='paper'")
        self.solver = solver
        self.dynamics = validate.choice(dynamics, "dynamics", ("implicit", "explicit"))
        self.guesses = guess_names(guesses, allow_empty=False)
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
        self.approach = validate.approach(approach)
        self.arrival_velocity = validate.vector(arrival_velocity, "arrival_velocity", 2)
        if self.approach is not None and np.any(self.arrival_velocity):
            raise ParameterError(
                "`arrival_velocity` and `approach` contradict each other: an approach speed "
                "limit brakes the arrival that arrival_velocity asks for"
            )
        self.torque_headroom = validate.fraction(torque_headroom, "torque_headroom")
        self._deadline: float | None = None  # time.perf_counter() value, set per solve
        self.max_multiplier = (
            None if max_multiplier is None else validate.positive(max_multiplier, "max_multiplier")
        )
        self.max_knots = validate.count(max_knots, "max_knots", 1)
        self.max_obstacles = validate.count(max_obstacles, "max_obstacles", 0)
        limits.check_obstacle_count(self.robot, self.obstacles, self.margin, self.max_obstacles)
        self.max_wall_time = validate.positive(max_wall_time, "max_wall_time")
        self._sym = SymbolicRobot(self.robot)
        self._nlps: dict[tuple[int, bool], Transcription] = {}

    def _backends(self, free_time: bool = False, self_collision: bool = False) -> tuple[str, ...]:
        """Solvers tried in order: ``"auto"`` is fatrop, then IPOPT if fatrop fails. A free
        swing time couples every stage (it is not a stage variable): IPOPT only. With the
        self-collision rows ``"auto"`` is IPOPT only too: fatrop converged in 1 of 11 such
        solves of the 5 × 5 sweep, so trying it first only cost its failures and its build
        (about a third of the sweep's time)."""
        if free_time:
            return ("ipopt",)
        if self.solver == "auto":
            fatrop_first = self.method == "paper" and not self_collision
            return ("fatrop", "ipopt") if fatrop_first else ("ipopt",)
        return (self.solver,)

    def knots(self, T: float) -> int:
        """Number of steps N used for swing time ``T`` (s); at most ``max_knots``."""
        return limits.knot_count(validate.positive(T, "T"), self.dt, self.max_knots)

    def _knot_count(self, knots) -> int:
        """A given step count, at most ``max_knots`` (checked before any NLP is built)."""
        N = validate.count(knots, "knots", 1)
        if N > self.max_knots:
            raise ParameterError(
                f"`knots` = {N} is more than the limit max_knots = {self.max_knots}: use fewer, "
                "or raise the limit with Planner(max_knots=…) / plan(..., max_knots=…)"
            )
        return N

    def nlp(
        self,
        N: int,
        self_collision: bool | None = None,
        free_time: bool = False,
        cost: str = "sum",
    ) -> Transcription:
        """The (cached) NLP with ``N`` steps, with or without the self-collision rows (default:
        what a first solve uses), with a fixed or free swing time and the cost ``cost``
        (``"sum"`` or ``"integral"``, see :meth:`solve`); builds it on first use."""
        if self_collision is None:
            self_collision = self._needs_self_collision() and not self.lazy_self_collision
        key = (N, bool(self_collision), bool(free_time), validate.choice(cost, "cost", COSTS))
        if key not in self._nlps:
            self._nlps[key] = Transcription(self, N, bool(self_collision), bool(free_time), cost)
        return self._nlps[key]

    def _swing(self, q0, target, T, qd0):
        """Checked ``(q0, qd0, target, T)`` of a swing (see :func:`verify.check_swing`)."""
        return verify.check_swing(
            self.robot, self.obstacles, self.margin, self.self_collision, q0, target, T, qd0
        )

    def _solve_once(
        self, nlp: Transcription, params, x0, lam=None, lbg=None, limit=None, time_bounds=None
    ):
        """Solves with the first backend that converges; returns (solution, stats, backend).
        ``limit`` caps IPOPT's iterations (see ``EXPLORE_ITERATIONS``); ``time_bounds``
        ``(T_min, T_max)`` s bound the swing time of a free-time NLP."""
        # The start state is given (equality rows fix it): the velocity bound holds from knot 1
        # on, so that a re-plan may start from a state faster than the bound.
        n = self.robot.n
        lbx, ubx = nlp.lbx.copy(), nlp.ubx.copy()
        lbx[n : 2 * n], ubx[n : 2 * n] = -math.inf, math.inf
        if nlp.free_time:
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
        for backend in self._backends(nlp.free_time, nlp.self_collision):
            solver = nlp.solver(backend, warm=lam is not None)
            nlp.iteration_limit.start(limit, self._deadline, self.max_multiplier)
            sol = solver(**args)
            if nlp.iteration_limit.interrupted:
                raise KeyboardInterrupt
            stats = solver.stats()
            if backend == "ipopt" and nlp.iteration_limit.stopped:
                stats = {**stats, "return_status": f"stopped: {nlp.iteration_limit.stopped}"}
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
        T_guess=None,
        knots=None,
        guesses=None,
        time_limit=None,
        max_iterations=None,
        explore: bool = False,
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
        ``T_bounds`` only goes with ``T="free"``, and so does ``T_guess`` (s), which replaces
        the free-fall guess, and ``knots`` (the step count N, default ``round(T_guess/dt)``):
        a re-planner re-solves NLPs it has built.

        With ``warm_start`` (a previous :class:`Plan` of this robot, any ``T``), that plan —
        mapped onto the new knots by normalised time — is the only initial guess (and its
        solver multipliers are reused when the knot count matches); if it fails, the standard
        guesses follow (``guesses`` overrides ``self.guesses``; ``()`` with a warm start tries
        it alone; ``explore=True``: they follow anyway, capped at ``EXPLORE_ITERATIONS``, and
        the best verified plan is kept; without a warm start every guess is solved and the
        least-cost verified plan kept). ``time_limit`` (s, capped by ``max_wall_time``) and
        ``max_iterations`` bound the solver: an attempt stopped by them fails its checks, and no
        further guess is tried after the time limit.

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
        ``2·freefall_time(robot, q0, target, qd0=qd0)`` (the passive robot released with
        ``qd0``); if no verified plan exists for that time, the swing time is freed within
        ``DEFAULT_TIME_RANGE`` times it (IPOPT) before a :class:`PlanningError` says what
        limits the swing (torque, the time bounds or the reach). A ``warm_start`` planned at
        another time in that range (a free-time plan) is re-solved free first, from its own
        ``T`` and knot count, before the default time is tried.
        """
        args = dict(
            warm_start=warm_start,
            qd0=qd0,
            T_bounds=T_bounds,
            cost=cost,
            T_guess=T_guess,
            knots=knots,
            guesses=guesses,
            time_limit=time_limit,
            max_iterations=max_iterations,
            explore=explore,
        )
        if T is not None:
            return self._solve(q0, target, T, **args)
        warm_free = self._warm_free_time(q0, target, qd0, warm_start, T_bounds, T_guess, knots)
        if warm_free is not None:
            # The warm start was planned at another time than the default one (a free-time
            # plan): the default time failed for it, so re-plan at its time first.
            try:
                return self._solve(q0, target, "free", **{**args, **warm_free})
            except PlanningError as e:
                if e.status == "wall-time limit":
                    raise
        try:
            return self._solve(q0, target, None, **args)
        except PlanningError as fixed:
            if fixed.status == "wall-time limit" or self.solver == "fatrop" or fixed.plan is None:
                raise
            t0 = float(fixed.plan.T)
            bounds = (DEFAULT_TIME_RANGE[0] * t0, DEFAULT_TIME_RANGE[1] * t0)
            try:
                return self._solve(q0, target, "free", **{**args, "T_bounds": bounds})
            except PlanningError as free:
                raise _diagnosis(self.robot, target, t0, bounds, fixed, free) from free

    def _warm_free_time(self, q0, target, qd0, warm_start, T_bounds, T_guess, knots):
        """The free-time arguments that re-plan ``T=None`` from ``warm_start`` at its own time,
        or ``None`` when the default time applies (no warm start, one planned at the default
        time ``t0``, or one outside ``DEFAULT_TIME_RANGE·t0``)."""
        if (
            not isinstance(warm_start, Plan)
            or self.solver == "fatrop"
            or T_bounds is not None
            or T_guess is not None
            or knots is not None
        ):
            return None
        t0 = float(self._swing(q0, target, None, qd0)[3])
        bounds = (DEFAULT_TIME_RANGE[0] * t0, DEFAULT_TIME_RANGE[1] * t0)
        Tw = float(warm_start.T)
        if abs(Tw - t0) <= 1e-6 * t0 or not bounds[0] <= Tw <= bounds[1]:
            return None
        return {"T_bounds": bounds, "T_guess": Tw, "knots": len(warm_start.t) - 1}

    def _solve(
        self,
        q0,
        target,
        T,
        *,
        warm_start,
        qd0,
        T_bounds,
        cost,
        T_guess,
        knots,
        guesses,
        time_limit,
        max_iterations,
        explore,
    ) -> Plan:
        """:meth:`solve` for one swing time (``T`` s, ``None`` or ``"free"``), no retry."""
        t_start = time.perf_counter()
        deadline = t_start + self.max_wall_time
        if time_limit is not None:
            deadline = min(deadline, t_start + validate.positive(time_limit, "time_limit"))
        self._deadline = deadline
        if max_iterations is not None:
            max_iterations = validate.count(max_iterations, "max_iterations", 1)
        cost = validate.choice(cost, "cost", COSTS)
        time_bounds = None
        if isinstance(T, str):
            if T != "free":
                raise ParameterError(f"`T` must be a time in s, None or 'free', got {T!r}")
            time_bounds = validate.time_bounds(T_bounds)
            if self.solver == "fatrop":
                raise ParameterError("`T='free'` needs IPOPT (solver 'auto' or 'ipopt')")
            q0, qd0, target, _ = self._swing(q0, target, time_bounds[1], qd0)
            if T_guess is not None:
                T = validate.positive(T_guess, "T_guess")
            else:
                try:
                    T = 2.0 * freefall_time(self.robot, q0, target)
                except ParameterError:
                    T = math.sqrt(time_bounds[0] * time_bounds[1])
            T = min(max(T, time_bounds[0]), time_bounds[1])
        else:
            if T_bounds is not None or T_guess is not None or knots is not None:
                raise ParameterError("`T_bounds`, `T_guess`, `knots` only go with T='free'")
            q0, qd0, target, T = self._swing(q0, target, T, qd0)
        N = self.knots(T) if knots is None else self._knot_count(knots)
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
        if guesses is None:
            guesses = self.guesses
        attempts.extend(guess_names(guesses, allow_empty=warm_start is not None))
        best, best_bad = None, None
        tried = 0
        sc_known = False
        for name in attempts:
            if tried and time.perf_counter() > self._deadline:
                break
            tried += 1
            if name == "warm start":
                guess = warm_guess(warm_start, self.method, N, T)
            else:
                guess = (
                    *initial_guess(
                        name, self.robot, self.obstacles, self.margin, q0, qd0, target, T, N
                    ),
                    None,
                )
            # Once a verified plan exists, further guesses only explore for a better optimum:
            # a guess that needs more than EXPLORE_ITERATIONS IPOPT iterations is dropped.
            limit = max_iterations if best is None else EXPLORE_ITERATIONS
            plan = self._attempt(
                name, guess, params, N, T, q0, qd0, target, limit, time_bounds, cost, sc_known
            )
            # Once one attempt needed the self-collision rows, the later ones start with them.
            sc_known = sc_known or bool(plan._solver_state["key"][1])
            if plan.success:
                # Ties (the same optimum from two guesses) keep the earlier guess.
                if best is None or plan.cost < best.cost - 1e-9 * abs(best.cost):
                    best = plan
                if name == "warm start" and not explore:
                    break
            elif best_bad is None or len(plan.failures) < len(best_bad.failures):
                best_bad = plan
        chosen = best if best is not None else best_bad
        chosen.replay_error = chosen.compute_replay_error()
        chosen.solve_time = time.perf_counter() - t_start
        if best is None and chosen.solve_time > self.max_wall_time:
            raise limits.wall_time_error(self.max_wall_time, tried, len(attempts), chosen)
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
        sc_known=False,
    ) -> Plan:
        """One solve from ``guess = (q, qd, tau, lam)``, then the independent check.

        ``T`` is the swing time (s), or with ``time_bounds`` the initial guess of a free one.

        Self-collision rows are added lazily: the NLP without them is solved first; if its
        solution keeps every non-adjacent pair apart at the knots, it is a KKT point of the
        full problem as well (the omitted constraints are inactive, with zero multipliers);
        only otherwise is the NLP with them solved, from the same guess. ``sc_known``: an
        earlier attempt of this swing needed them, so this one starts with them (its optimum
        without them would most likely violate them too, and the NLP without them, often
        failing from those guesses, cost a sixth of the sweep's time).

        Obstacle rows hold at the knots; between two knots the 1 ms interpolant can dip below
        the margin (by ≈ 0.1 mm in the paper's obstacle scenario). Where it does, the rows of
        that link and obstacle at the two bracketing knots are tightened by the shortfall (their
        lower bounds are solve-time numbers, so nothing is rebuilt) and the NLP is re-solved
        warm-started, until the 1 ms trajectory keeps the margin (at most
        ``MAX_TIGHTENING`` rounds).
        """
        q, qd, tau, lam = guess
        full_sc = self._needs_self_collision()
        with_sc = full_sc and (sc_known or not self.lazy_self_collision)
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
                status=solver_status(backend, stats),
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
            slack = verify.CHECK_BOUNDS
            if free and not (time_bounds[0] - slack <= T_sol <= time_bounds[1] + slack):
                failures.append(f"swing time {T_sol:.6f} s outside T_bounds {time_bounds}")
            plan.failures = tuple(failures)
            plan.success = not plan.failures
            if not converged:
                return plan
            if full_sc and not with_sc and verify.self_clearance(self.robot, plan.q).min() < 0.0:
                with_sc = True  # re-solve from the same guess with the self-collision rows
                nlp = self.nlp(N, self_collision=True, free_time=free, cost=cost)
                lbg, lam = nlp.lbg, None
                continue
            tightened = nlp.tighten(plan, lbg) if self.obstacles else None
            if tightened is None or rounds >= MAX_TIGHTENING:
                return plan
            rounds += 1
            lbg = tightened
            q, qd, tau, lam, T = qs, qds, taus, (key, lam_x, lam_g), T_sol

    def check(self, plan: Plan, *, q0=None, qd0=None, converged: bool = True) -> list[str]:
        """Independent verification of ``plan`` (Rust dynamics, kinematics and collision):
        the list of failed checks, empty if the plan is valid
        (:func:`brachiation.planning.verify.check`; see :meth:`solve`)."""
        return verify.check(
            plan,
            self_collision=self.self_collision,
            q0=q0,
            qd0=qd0,
            converged=converged,
            approach=self.approach,
            dt=self.dt,
            torque_headroom=self.torque_headroom,
            arrival_velocity=self.arrival_velocity,
        )


def _diagnosis(robot, target, t0, bounds, fixed: PlanningError, free: PlanningError):
    """The error of a default-time swing that neither ``T = 2·freefall_time`` nor a free time
    within ``bounds`` could plan: what limits it, measured on the free-time attempt."""
    p = free.plan if free.plan is not None else fixed.plan
    limits_hit = []
    tau = np.asarray(p.tau, dtype=float)
    lim = np.asarray(robot.torque_limit, dtype=float)
    if tau.size:
        saturated = float(np.mean(np.any(np.abs(tau[:-1]) >= SATURATED * lim, axis=1)))
        if saturated >= 0.2:
            limits_hit.append(
                f"torque: the motors saturate on {100 * saturated:.0f} % of the best attempt's "
                f"knots (limit {np.array2string(lim, precision=3)} N·m)"
            )
    if abs(p.T - bounds[1]) <= 1e-3 * bounds[1] or abs(p.T - bounds[0]) <= 1e-3 * bounds[0]:
        limits_hit.append(f"time bound: the swing time ends at its bound {p.T:.3f} s")
    distance = float(np.hypot(*np.asarray(target, dtype=float)))
    if distance >= 0.95 * robot.reach:
        limits_hit.append(
            f"reach: the bar is {distance:.3f} m from the grip, "
            f"{100 * distance / robot.reach:.0f} % of the stretched chain's {robot.reach:.3f} m"
        )
    what = "; ".join(limits_hit) if limits_hit else "no single limit is active (a local optimum?)"
    return PlanningError(
        f"no verified swing with T = 2·freefall_time = {t0:.3f} s (status {fixed.status}) nor "
        f"with a free swing time in [{bounds[0]:.3f}, {bounds[1]:.3f}] s (status "
        f"{free.status}). Limiting: {what}. Pass T, T='free' with wider T_bounds, a higher "
        "torque limit, or plan a back swing first.",
        status=free.status,
        plan=p,
    )


def plan(
    robot,
    q0,
    target,
    T=None,
    qd0=None,
    obstacles=(),
    dt: float = DEFAULT_KNOT_DT,
    method: str = DEFAULT_METHOD,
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


__all__ = ["COSTS", "SOLVERS", "Planner", "plan"]
