# Over 500 lines on purpose: the re-planner and the loop that runs it inside track() are one
# concern, and the docstrings of its defaults hold the measurements that chose them.
"""Re-planning inside the closed loop: recover from hits that tracking alone cannot absorb.

A :class:`Replanner` watches what a real robot has — the measured state, the torque it
applied, its own model's one-step prediction and the reference tip — through the Rust
:class:`~brachiation._core.Monitor` (never the simulator's contact list). When the monitor fires
(a joint-rate jump no smooth model error explains, or the tip drifting from the reference) it
re-plans to the same bar, with the same obstacles and final conditions (tip on the bar at zero
speed), the remaining swing time free within bounds, warm-started from the rest of the current
plan (time-shifted and blended into the new start state).

Where the new plan starts: from a **prediction of the state when it takes effect**, not the
stale measurement. At the trigger (measurement time ``t_trigger``) the expected latency ``L``
(the fixed ``latency``, or the 90th percentile of this re-planner's recent solve times) gives
the start time ``t_start = t_trigger + ceil((C + L)/dt)·dt`` (``C``: the wall time of the
outcome check that a tip-deviation trigger runs first, see ``check_outcome``; 0 otherwise);
the state there is predicted by
simulating the controller's *model* from the measurement, in closed loop with a duplicate of
the controller tracking the old plan (``_core.ClosedLoop.predict``) — what the robot will do
meanwhile, as far as it can know. The new plan's time 0 is ``t_start``.

Honest latency: the plan takes effect at
``t_applied = max(t_start, t_trigger + ceil((C + S)/dt)·dt)``
with ``S`` the measured wall time of the solve — never before the solve is done; a solve longer
than the fixed latency is an ``overrun`` (counted, applied late, tracked from its own time
``t_applied − t_start``). Until then the controller keeps tracking the old plan. A re-plan that
fails its verification is recorded and the old plan stays; so does one that, when it is
ready, finds the measured tip farther than the monitor's ``tip_deviation`` from where it
expects it and nearer to the old plan (a late plan for a state the robot has left:
:meth:`Replanner.stale`).

How re-plans are solved: with a twin of the given planner (same robot, obstacles, margin and
weights) that uses the trapezoidal transcription (second order: on coarse knots its plans stay
near enough to the dynamics for the MPC to track them onto the bar, where the paper's
first-order update drifts by tenths of a radian),
a slow final approach of the tip (:data:`APPROACH`, which a tracking controller can follow) and
torque headroom (:data:`TORQUE_HEADROOM` of the limit, the rest left to tracking).

Speed: the knot count of a re-plan is fixed by the longest swing time it allows (steps of at
most :data:`REPLAN_DT`, the count a multiple of :data:`KNOT_BUCKET`), and the free-time NLPs are
built once per count before the run, so a re-plan is a warm IPOPT solve of a built NLP.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from brachiation import _core, validate
from brachiation._core import Monitor, MonitorSettings
from brachiation.control import reference_samples
from brachiation.errors import BrachiationError, NonFiniteError, NotResetError, ParameterError
from brachiation.planning import Plan, Planner, freefall_time
from brachiation.validate import count as _count
from brachiation.validate import finite as _finite
from brachiation.validate import positive as _positive
from brachiation.validate import vector as _vector

__all__ = ["KNOT_BUCKET", "SOLVERS", "MonitorSettings", "Replan", "Replanner"]

KNOT_BUCKET = 5
"""Re-plans use knot counts that are multiples of this (NLPs are built once per count)."""
MAX_REPLANS = 6
"""Default bound on re-plans per run: a disc pinched between two links hits several times
(over the hit map up to five contacts in 150 ms), and a plan finished after a later contact is
refused (stale), so one hit can need several re-plans."""
T_MIN = 0.2
"""Shortest re-planned swing, s."""
T_EXTRA = 0.6
"""A re-planned swing may last this much longer than the rest of the current plan, s."""
MAX_ITERATIONS = 60
"""IPOPT iterations of one re-plan at most: over the hit map the median re-plan converges in 13
and 95 % in fewer than 50; one that needs more is rarely worth waiting for."""
TIME_LIMIT = 0.25
"""Wall-time limit of one re-plan, s: a later plan would arrive too late to help. (Over five
hit-map runs each, limits of 80, 120 and 250 ms recovered 21–24, 20–23 and 21–23 of the 24 hits:
no difference beyond the run-to-run spread; the shorter limits fail more of the benchmark's
re-plans, 20 of 24 verified at 80 ms against 22 at 250 ms.)"""
APPROACH = (0.1, 0.05)
"""Re-planned swings: over their last 0.1 s the tip moves at most at 0.05 m/s (over the hit
map this halves the tip speed the tracked swing ends with against a 0.05 s window)."""
MAX_KNOTS = 100
"""Most knots of the longest re-plan NLP (5 s at :data:`REPLAN_DT`; the paper's swing needs
35). :meth:`Replanner.reset` builds one NLP per multiple of :data:`KNOT_BUCKET` up to it, so
their total grows with its square: ``T_extra = 20`` s asked for 84 NLPs, 96 s and 2.5 GB.
``Replanner(max_knots=…)`` raises it."""
TORQUE_HEADROOM = 0.8
"""Re-planned swings use at most this fraction of the torque limit."""
MAX_MULTIPLIER = 1e7
"""A re-plan stops once a constraint multiplier passes this: over the hit map's post-impact
states those of converging solves stay below 2e5, and those of the infeasible one (the tip hit
at 65 %) pass 1e7 at iteration 39 of the 60 it ran to."""
REPLAN_DT = 0.05
"""Longest knot step of re-plans, s, reached only if the swing takes the longest time allowed:
the knot count is that of the upper time bound, so the step stays at most this whatever the
optimal time (a count taken from the time guess left 70 ms steps where the optimum was twice
the guess, and the README's tip hit ended 73 mm off). Against 20 ms steps counted from the
guess, over the hit map's post-impact states the median re-plan takes 21 ms instead of 32 and
the p95 40 instead of 64 (with the halfway time guess of :meth:`Replanner.swing_time`), and the
hit map recovers 23 hits in each of 3 runs instead of 22–24. Tracked by the MPC from their start
states, those re-plans end within 0.3 mm of the bar below 0.02 m/s; their torques replayed open
loop drift by up to 0.09 rad over the swing, which the tracking absorbs."""
LATENCY_GUESS = 0.05
"""Expected solve time before any re-plan was measured, and the least one expected after, s:
the warm-up solve of :meth:`Replanner.reset` (from the plan's own state, 21–26 ms) is faster
than the slow re-plans after a hit (up to 50 ms over the hit map's post-impact states), and a
first trigger that predicted across the warm-up's time started its plan too early: the README's
tip hit ended < 2 cm from the bar in 4 of 8 runs, in 13 of 14 with this floor (20 ms knots);
with a floor of 30 ms it ended 465 mm off in 1 of 3 runs, with 50 ms in none of 3."""
SOLVERS = ("ipopt", "rust")
"""Re-plan solvers: the twin planner's warm IPOPT solve, or the Rust swing solver."""
RUST_TOLERANCE = 5e-7
"""Constraint tolerance of a Rust re-plan: below the independent check's 1e-6 on the tip."""
RUST_APPROACH = None
"""The Rust re-planner's default final approach: none. The tip-speed bound over the last knots is
an active state constraint over several knots, which the augmented Lagrangian builds up slowly:
on the paper's swing (40 knots, 1 s) 353 DDP iterations with APPROACH against 29 without, to
IPOPT's cost on the same NLP. ``Replanner(solver="rust", approach=APPROACH)`` asks for it."""
RUST_MAX_ITERATIONS = 200
"""DDP iterations of one Rust re-plan at most."""
_clock = time.perf_counter
"""The wall clock solves are timed with (the tests replace it to make latencies exact)."""
MISS_ERROR = 0.01
"""A trigger starts a re-plan only if the model predicts the current plan, tracked on, ends with
the tip farther than this from the bar (m: half the paper's 2 cm) …"""
MISS_SPEED = 0.1
"""… or faster than this (m/s: slow enough to close a gripper on the bar; the hit map judges a
recovery by the same speed)."""
MIN_REMAINING = 0.05
"""No re-plan is started with less than this left of the current plan (the bar is reached), s."""


@dataclass(frozen=True)
class Replan:
    """One re-plan (run time in s):

    - ``t_detect``: first threshold crossing; ``t_trigger``: the measurement the monitor fired
      on (``t_detect`` + its ``settle``); ``t_start``: the new plan's time 0, whose state was
      predicted from that measurement;
    - ``reason`` (``"rate_jump"``/``"tip_deviation"``) and ``value`` (rad/s or m) at detection;
    - ``solve_time``: wall time of the re-plan (time guess, warm start, IPOPT, check), s;
      ``t_applied``: when the new plan took effect (``None`` if it did not: failed, or the run
      ended first); ``overrun``: the solve took longer than the fixed latency;
    - ``success``, ``status`` (the solver's status or the failed checks), ``plan`` (the verified
      new plan, or the last iterate when it failed, or ``None``);
    - ``check_time``: wall time of the outcome prediction that preceded the solve (s; 0 when
      none ran, see ``Replanner(check_outcome=)``): ``t_start`` and ``t_applied`` count it
      like the solve time.
    """

    t_detect: float
    t_trigger: float
    t_start: float
    reason: str
    value: float
    solve_time: float
    success: bool
    status: str
    plan: Plan | None
    t_applied: float | None = None
    overrun: bool = False
    check_time: float = 0.0

    def applied_at(self, t: float | None) -> Replan:
        """This re-plan with ``t_applied`` set."""
        return Replan(**{**self.__dict__, "t_applied": t})


class Replanner:
    """Event-triggered re-planning for :func:`brachiation.track` (``replan=``) or any control
    loop (:meth:`step`).

    Parameters (SI units):
        planner: the :class:`~brachiation.Planner` whose robot, obstacles, margin and weights
            re-plans keep (solved by a twin planner, see the module documentation; its NLPs
            are built once, in :meth:`reset`).
        target: the bar, ``(2,)`` m.
        settings: the monitor's thresholds (:class:`~brachiation.MonitorSettings`; defaults
            from the Rust core).
        latency: ``None`` (default): a new plan takes effect after its measured solve time;
            a number (s): after exactly that (reproducible), unless the solve overran it.
        method, dt, approach, torque_headroom: the twin planner's transcription, longest
            knot step (s), final approach ``(duration s, speed m/s)`` and torque fraction (defaults
            ``"trapezoidal"``, :data:`REPLAN_DT`, :data:`APPROACH`, :data:`TORQUE_HEADROOM`).
        max_replans: re-plans per run at most (default :data:`MAX_REPLANS`).
        T_min, T_extra: the re-planned swing time is free in
            ``[max(T_min, T_rest/2), max(T_rest, T_min) + T_extra]`` (``T_rest``: what is left of
            the current plan), and never longer than the plan of :meth:`reset` plus ``T_extra``
            (see :meth:`swing_time`).
        time_limit, max_iterations: wall-time (s) and IPOPT-iteration limits of one re-plan
            (defaults :data:`TIME_LIMIT`, :data:`MAX_ITERATIONS`): a solve that has not
            converged by then fails and the current plan stays.
        check_outcome: in :func:`~brachiation.track`, a trigger first predicts the current
            plan's outcome (the controller's model in closed loop with a duplicate of the
            controller, to the plan's end) and re-plans only if that misses the bar
            (:meth:`predicts_miss`); the prediction's wall time counts into the latency.
            Under large model error the tip can stray past the monitor's threshold while the
            tracking still recovers, and a re-plan from the same wrong model does not help.
        max_knots: knots of the longest re-plan NLP at most (default :data:`MAX_KNOTS`);
            :meth:`reset` refuses a plan whose ``T + T_extra`` needs more, before building any.
        solver: ``"ipopt"`` (default: the twin planner's warm IPOPT solve) or ``"rust"``: the
            Rust swing solver (``_core.SwingSolver``, box-FDDP in an augmented Lagrangian) on
            the RK4 transcription (``method="rk4"``), with the same knots, free time, bounds,
            obstacles and independent checks, and no approach window by default
            (:data:`RUST_APPROACH`); ``time_limit`` does not apply, its budget is
            :data:`RUST_MAX_ITERATIONS` DDP iterations. Over the re-plan benchmark's 24
            post-impact states it is about 4x faster (``benchmarks/results/replan.json``);
            IPOPT stays the default because without the approach window the Rust plans are
            tracked onto the bar at 0.10-0.13 m/s, just over the hit map's 0.1 m/s.

    Before :meth:`reset`, :attr:`monitor`, :meth:`swing_time`, :meth:`solve`, :meth:`tip_ref`
    and :meth:`step` raise :class:`~brachiation.NotResetError`.
    """

    def __init__(
        self,
        planner: Planner,
        target,
        *,
        settings: MonitorSettings | None = None,
        latency: float | None = None,
        max_replans: int = MAX_REPLANS,
        T_min: float = T_MIN,
        T_extra: float = T_EXTRA,
        time_limit: float = TIME_LIMIT,
        max_iterations: int = MAX_ITERATIONS,
        method: str = "trapezoidal",
        dt: float = REPLAN_DT,
        approach=APPROACH,
        torque_headroom: float = TORQUE_HEADROOM,
        check_outcome: bool = True,
        max_knots: int = MAX_KNOTS,
        solver: str = "ipopt",
    ):
        self.solver = validate.choice(solver, "solver", SOLVERS)
        if self.solver == "rust":
            # The Rust solver's problem: RK4 knots, held torques; no approach window (with one
            # its solves need about 10x the DDP iterations: see RUST_APPROACH).
            method = "rk4"
            if approach is APPROACH:
                approach = RUST_APPROACH
        if not isinstance(planner, Planner):
            raise ParameterError(
                f"`planner` must be a brachiation.Planner, got {type(planner).__name__}"
            )
        self.base_planner = planner
        self.planner = Planner(
            planner.robot,
            method=method,
            dt=dt,
            obstacles=planner.obstacles,
            Q1=planner.Q1,
            R1=planner.R1,
            margin=planner.margin,
            self_collision=planner.self_collision,
            solver="ipopt",
            approach=approach,
            torque_headroom=torque_headroom,
            max_multiplier=MAX_MULTIPLIER,
            max_obstacles=planner.max_obstacles,
        )
        self.max_knots = _count(max_knots, "max_knots", KNOT_BUCKET)
        self.robot = planner.robot
        self.target = _vector(target, "target", 2)
        if settings is None:
            settings = MonitorSettings()
        if not isinstance(settings, MonitorSettings):
            raise ParameterError(
                f"`settings` must be a brachiation.MonitorSettings, got {type(settings).__name__}"
            )
        self.settings = settings
        self.latency = None if latency is None else _positive(latency, "latency")
        self.max_replans = _count(max_replans, "max_replans", 0)
        self.T_min = _positive(T_min, "T_min")
        self.T_extra = _positive(T_extra, "T_extra")
        self.time_limit = _positive(time_limit, "time_limit")
        self.max_iterations = _count(max_iterations, "max_iterations", 1)
        self.check_outcome = bool(check_outcome)
        self._swing = _core.SwingSolver() if self.solver == "rust" else None
        self.replans: list[Replan] = []
        self._history: list[Replan] = []
        self._plan: Plan | None = None
        self._origin = 0.0
        self._T_max = math.inf
        self._monitor: Monitor | None = None

    # ------------------------------------------------------------------ state of one run
    def reset(self, plan: Plan, t0: float = 0.0) -> None:
        """Starts a run on ``plan`` whose time 0 is run time ``t0`` s: clears the re-plan list
        and the monitor, builds the NLPs re-plans of this swing can need and, the first time,
        times one re-plan from the plan's own mid-swing state, so that the first trigger
        predicts across a measured latency (a first solve in a process is also the slowest)."""
        if not isinstance(plan, Plan):
            raise ParameterError(f"`plan` must be a brachiation.Plan, got {type(plan).__name__}")
        if plan.robot != self.robot:
            raise ParameterError("`plan` was made for another robot than the planner's")
        t0 = _finite(t0, "t0")
        T_max = plan.T + self.T_extra
        if self.T_min >= T_max:
            raise ParameterError(
                f"`T_min` = {self.T_min:g} s is not shorter than the longest re-plan, the plan's "
                f"T + T_extra = {T_max:g} s: lower T_min or raise T_extra"
            )
        N = self._knots(T_max)
        if N > self.max_knots:
            raise ParameterError(
                f"re-plans of this swing may last up to T + T_extra = {T_max:g} s: {N} knots at "
                f"dt = {self.planner.dt:g} s, more than the limit max_knots = {self.max_knots} "
                "(one NLP is built per 5 knots up to it): lower T_extra, raise dt, or raise "
                "the limit with Replanner(max_knots=…)"
            )
        self._plan, self._origin = plan, t0
        # Every re-plan of this run stays within the NLPs built here (none is built mid-run).
        self._T_max = T_max
        self.replans = []
        self._monitor = Monitor(self.robot, self.settings)
        if self._swing is None:
            for N in range(KNOT_BUCKET, self._knots(self._T_max) + 1, KNOT_BUCKET):
                self.planner.nlp(N, free_time=True)
        if not self._history:
            q, qd, _ = plan.at(0.5 * plan.T)
            self.solve(self._origin + 0.5 * plan.T, np.ravel(q), np.ravel(qd), reason="warm-up")
            self.replans = []

    @property
    def plan(self) -> Plan | None:
        """The plan being tracked now (the last applied re-plan, or the plan of ``reset``)."""
        return self._plan

    @property
    def t_origin(self) -> float:
        """Run time at which :attr:`plan` starts, s."""
        return self._origin

    @property
    def monitor(self) -> Monitor:
        """The run's event monitor (after :meth:`reset`)."""
        if self._monitor is None:
            raise NotResetError("call Replanner.reset(plan) before using the monitor")
        return self._monitor

    def can_replan(self, t: float) -> bool:
        """Whether a trigger at run time ``t`` s would start a re-plan (budget left and enough
        of the current plan ahead)."""
        if self._plan is None or len(self.replans) >= self.max_replans:
            return False
        return self._origin + self._plan.T - t >= MIN_REMAINING

    def predicts_miss(self, q_end, qd_end) -> bool:
        """Whether the predicted end state ``q_end``, ``qd_end`` ``(n,)`` (rad, rad/s) of the
        current plan misses the bar: the tip farther than :data:`MISS_ERROR` from it or faster
        than :data:`MISS_SPEED`."""
        q_end = _vector(q_end, "q_end", self.robot.n)
        qd_end = _vector(qd_end, "qd_end", self.robot.n)
        err = float(np.linalg.norm(np.asarray(self.robot.tip(q_end)) - self.target))
        speed = float(np.linalg.norm(self.robot.tip_velocity(q_end, qd_end)))
        return err > MISS_ERROR or speed > MISS_SPEED

    def _knots(self, T: float) -> int:
        """The knot count (a multiple of :data:`KNOT_BUCKET`) whose step over ``T`` s is at most
        the twin planner's ``dt``."""
        n = max(1, math.ceil(T / self.planner.dt / KNOT_BUCKET - 1e-9))
        return n * KNOT_BUCKET

    # ------------------------------------------------------------------------ one re-plan
    def expected_latency(self) -> float:
        """The fixed latency, or the 90th percentile of the last 20 verified solves' times, at
        least :data:`LATENCY_GUESS`, s: a plan that arrives after its start time was predicted
        from a state the robot has already left, so the estimate errs long. A failed solve is
        never applied, so its time (often the time limit) says nothing about when plans
        arrive; counted, it delayed the later starts of a hit-map run."""
        if self.latency is not None:
            return self.latency
        times = [r.solve_time for r in self._history if r.success][-20:]
        return max(float(np.percentile(times, 90)), LATENCY_GUESS) if times else LATENCY_GUESS

    def swing_time(self, t: float, q) -> tuple[float, float, float]:
        """The bounds and the guess ``(T_lo, T_guess, T_hi)`` (s) of the swing time of a re-plan
        from ``q`` ``(n,)`` rad at run time ``t`` s: free in
        ``[max(T_min, T_rest/2), max(T_rest, T_min) + T_extra]`` (``T_rest``: what is left of the
        current plan, never past the plan of :meth:`reset` plus ``T_extra``); the guess is
        ``T_rest``, or — when the passive swing from ``q`` takes longer (a hit that took energy
        out) — halfway between the two. Over the hit map's post-impact states with a longer
        passive swing the optimum lies between them (9 of 9, a median 0.47 of the way), and the
        passive time as the guess cost the slowest re-plans 31 IPOPT iterations instead of 20.
        The passive swing is searched only as far as the upper bound (one that never reaches
        the bar cost up to 7 ms of a 10 s search)."""
        if self._plan is None:
            raise NotResetError("call Replanner.reset(plan) first")
        q = _vector(q, "q", self.robot.n)
        rest = max(self._origin + self._plan.T - t, 0.0)
        T_lo = max(self.T_min, 0.5 * rest)
        T_hi = min(max(rest, self.T_min) + self.T_extra, max(self._T_max, T_lo))
        try:
            passive = 2.0 * freefall_time(self.robot, q, self.target, t_max=0.5 * T_hi)
        except BrachiationError:
            passive = rest
        T_guess = min(max(rest + 0.5 * max(passive - rest, 0.0), T_lo), T_hi)
        return T_lo, T_guess, T_hi

    def solve(
        self,
        t: float,
        q,
        qd,
        *,
        t_trigger: float | None = None,
        t_detect: float | None = None,
        reason="",
        value=0.0,
        check_time=0.0,
    ):
        """Re-plans from ``q``, ``qd`` ``(n,)`` (rad, rad/s), the (predicted) state at run time
        ``t`` s, which becomes the new plan's time 0; returns the :class:`Replan` (not yet
        applied) and records it in :attr:`replans`."""
        if self._plan is None:
            raise NotResetError("call Replanner.reset(plan) before re-planning")
        t = _finite(t, "t")
        q = _vector(q, "q", self.robot.n)
        qd = _vector(qd, "qd", self.robot.n)
        t_trigger = t if t_trigger is None else float(t_trigger)
        # The solve time counts everything after the trigger: the time guess and the warm
        # start are part of the latency, not only IPOPT.
        start = _clock()
        T_lo, T_guess, T_hi = self.swing_time(t, q)
        N = self._knots(T_hi)
        warm = self._shifted(t - self._origin, q, qd, T_guess, N)
        if self._swing is not None:
            new, ok, status = self._solve_rust(q, qd, warm, (T_lo, T_guess, T_hi), N, start)
        else:
            new, ok, status = self._solve_ipopt(q, qd, warm, (T_lo, T_guess, T_hi), N)
        solve_time = _clock() - start
        r = Replan(
            t_detect=t_trigger if t_detect is None else float(t_detect),
            t_trigger=t_trigger,
            t_start=float(t),
            reason=str(reason),
            value=float(value),
            solve_time=solve_time,
            success=ok,
            status=status,
            plan=new,
            check_time=float(check_time),
        )
        self.replans.append(r)
        self._history.append(r)
        return r

    def _solve_ipopt(self, q, qd, warm: Plan, times, N: int):
        """``(plan, verified, status)`` of a warm IPOPT re-plan (the twin planner)."""
        T_lo, T_guess, T_hi = times
        try:
            new = self.planner.solve(
                q,
                self.target,
                T="free",
                T_bounds=(T_lo, T_hi),
                T_guess=T_guess,
                knots=N,
                warm_start=warm,
                qd0=qd,
                guesses=(),
                time_limit=self.time_limit,
                max_iterations=self.max_iterations,
            )
            return new, True, new.status
        except BrachiationError as e:
            return getattr(e, "plan", None), False, str(e)

    def _solve_rust(self, q, qd, warm: Plan, times, N: int, start: float):
        """``(plan, verified, status)`` of a Rust re-plan (``_core.SwingSolver``: box-FDDP in an
        augmented Lagrangian on the RK4 knots, the swing time free), warm-started from ``warm``;
        the plan passes the twin planner's independent checks like an IPOPT one."""
        T_lo, T_guess, T_hi = times
        p = self.planner
        limits = p.torque_headroom * np.asarray(self.robot.torque_limit, dtype=float)
        try:
            sol = self._swing.solve(
                self.robot,
                np.concatenate([q, qd]),
                self.target,
                N,
                T_guess,
                T_bounds=(T_lo, T_hi),
                obstacles=list(p.obstacles),
                margin=p.margin,
                Q1=p.Q1,
                R1=p.R1,
                torque_limits=limits,
                warm_xs=np.concatenate([warm.q, warm.qd], axis=1),
                warm_us=warm.tau[:-1],
                approach=p.approach,
                tol_constraint=RUST_TOLERANCE,
                max_iterations=RUST_MAX_ITERATIONS,
            )
        except BrachiationError as e:
            return None, False, str(e)
        xs, n = np.asarray(sol.xs), self.robot.n
        new = Plan(
            t=np.linspace(0.0, sol.T, N + 1),
            q=xs[:, :n],
            qd=xs[:, n:],
            tau=np.vstack([sol.us, np.zeros((1, self.robot.n_actuated))]),
            robot=self.robot,
            target=self.target,
            obstacles=p.obstacles,
            method="rk4",
            status=sol.status,
            cost=sol.cost,
            iterations=sol.iterations,
            margin=p.margin,
            Q1=p.Q1,
            R1=p.R1,
        )
        failures = p.check(new, q0=q, qd0=qd, converged=sol.status == "converged")
        new.failures = tuple(failures)
        new.success = not failures
        new.solve_time = _clock() - start
        new.replay_error = new.compute_replay_error()
        if failures:
            return new, False, f"rust solver: {sol.status}; failed checks: {'; '.join(failures)}"
        return new, True, sol.status

    def adopt(self, r: Replan, t_applied: float) -> Replan:
        """Marks ``r`` applied at run time ``t_applied`` s: it becomes the current plan."""
        if not any(r is mine for mine in self.replans):
            raise ParameterError(
                "`r` is not a re-plan of this Replanner's current run (adopt what solve returned)"
            )
        t_applied = _finite(t_applied, "t_applied")
        done = Replan(**{**r.__dict__, "t_applied": float(t_applied), "overrun": self._overran(r)})
        self.replans[self.replans.index(r)] = done
        if r.success:
            self._plan, self._origin = r.plan, r.t_start
            if self._monitor is not None:
                self._monitor.reset()
        return done

    def stale(self, r: Replan, t: float, q) -> float | None:
        """How far (m) the measured tip at run time ``t`` s is from where ``r``'s plan has it,
        if that is farther than the monitor's ``tip_deviation`` *and* farther than from where
        the plan being tracked has it (else ``None``): a plan that became ready after its start
        (an overrun) may find the robot elsewhere, and tracking a plan the robot is not on is
        worse than keeping the old one — unless the robot has left the old one further still,
        as after a hit (keeping it there turned a 31 mm gap into a 451 mm miss)."""
        gap = self._tip_gap(r.plan, t - r.t_start, q)
        if gap <= self.settings.tip_deviation:
            return None
        if self._plan is not None and self._tip_gap(self._plan, t - self._origin, q) >= gap:
            return None
        return gap

    def _tip_gap(self, plan: Plan, t_local: float, q) -> float:
        """Distance (m) of the tip at ``q`` from ``plan``'s tip at its time ``t_local`` s."""
        q_plan, _, _ = plan.at(float(np.clip(t_local, 0.0, plan.T)))
        tip_plan = np.asarray(self.robot.tip(np.ravel(q_plan)))
        return float(np.linalg.norm(np.asarray(self.robot.tip(q)) - tip_plan))

    def reject(self, r: Replan, reason: str) -> Replan:
        """Records that the verified ``r`` was not applied, and why."""
        done = Replan(**{**r.__dict__, "status": f"{r.status}; not applied: {reason}"})
        done = Replan(**{**done.__dict__, "overrun": self._overran(r)})
        self.replans[self.replans.index(r)] = done
        if self._monitor is not None:
            self._monitor.reset()
        return done

    def _overran(self, r: Replan) -> bool:
        return self.latency is not None and r.solve_time > self.latency

    def _shifted(self, t_local: float, q, qd, T: float, N: int) -> Plan:
        """The rest of the current plan from ``t_local`` stretched over ``T`` s on ``N`` knots,
        its start blended into the measured state with the weight ``(1 − s)²`` over the swing
        fraction ``s``: the warm start. (Against a linear blend this cut the iterations of the
        slowest converging re-plans over the hit map's post-impact states from 31–34 to
        24–28.)"""
        p = self._plan
        s = np.linspace(0.0, 1.0, N + 1)
        rest = max(p.T - t_local, 1e-6)
        tq, tqd, ttau = p.at(np.clip(t_local + s * rest, 0.0, p.T))
        tqd = tqd * (rest / T)
        w = ((1.0 - s) ** 2)[:, None]
        tq = tq + w * (q - tq[0])
        tqd = tqd + w * (qd - tqd[0])
        if self.planner.method in ("paper", "rk4"):  # held torques: τ_N = 0
            ttau[-1] = 0.0
        return Plan(
            t=s * T,
            q=tq,
            qd=tqd,
            tau=ttau,
            robot=self.robot,
            target=self.target,
            obstacles=self.planner.obstacles,
            method=self.planner.method,
            status="warm start",
        )

    # ------------------------------------------------------- a loop of someone else's
    def tip_ref(self, t: float) -> np.ndarray:
        """The current plan's tip at run time ``t`` s (its final tip after it ends), m."""
        p = self._plan
        if p is None:
            raise NotResetError("call Replanner.reset(plan) first")
        q, _, _ = p.at(float(np.clip(t - self._origin, 0.0, p.T)))
        return np.asarray(self.robot.tip(np.ravel(q)))

    def step(self, t: float, q, qd, applied) -> Replan | None:
        """The hook for another loop (hardware, MuJoCo): call once per control period with the
        measurement ``q``, ``qd`` ``(n,)`` at run time ``t`` s and the torque ``applied``
        ``(n_actuated,)`` N·m from then on. Returns ``None``, or — when the monitor fired — the
        :class:`Replan`, solved here (blocking) from the measured state and, if successful,
        already adopted: reset the controller on ``replan.plan`` and step it with
        ``t − replan.t_start`` from now on (``t_start`` is ``t``: a blocking loop has no
        latency to predict across). The outcome check (``check_outcome``) needs the controller
        and its model in closed loop, which this hook does not have: here every trigger
        re-plans; call :meth:`predicts_miss` on your own prediction to skip one."""
        if not (isinstance(t, int | float) and math.isfinite(t)):
            raise ParameterError(f"`t` must be a finite time in s, got {t!r}")
        ev = self.monitor.update(t, q, qd, applied, self.tip_ref(t))
        if ev is None or not self.can_replan(ev.t):
            return None
        r = self.solve(ev.t, q, qd, t_detect=ev.t_detect, reason=ev.reason, value=ev.value)
        return self.adopt(r, t) if r.success else r


def _unplannable(rp, ev, spent: float, t: float, e: Exception) -> None:
    """Records in ``rp`` the failed re-plan of the trigger ``ev``, whose measured state could
    not be predicted or planned from (``e`` says why; ``spent`` s of wall time)."""
    r = Replan(
        t_detect=float(ev.t_detect),
        t_trigger=float(ev.t),
        t_start=float(t),
        reason=str(ev.reason),
        value=float(ev.value),
        solve_time=spent,
        success=False,
        status=f"no re-plan from the measured state: {e}",
        plan=None,
    )
    rp.replans.append(r)
    rp._history.append(r)


def replanning_loop(
    rp, plan, plant, controller, ref, dt, steps, until_plan_end, opts, contact, grasp=None
):
    """The closed loop of :func:`brachiation.track` with ``replan=rp``, in pieces (see this
    module's documentation): advance until the monitor fires, predict the state at the expected
    latency, re-plan from it, keep tracking the old plan until the solve is done, switch;
    repeat while the re-planner allows. ``ref`` is the first plan's ``(t, q, qd, tau)`` at the
    control times, ``opts`` the loop's noise, delay, pushes and seed, ``steps`` the run's
    length (extended to the last plan's end if ``until_plan_end``); ``contact`` and ``grasp``
    the plant hooks or ``None``. Returns the core's run result (``ClosedLoop.finish``)."""
    rp.reset(plan)
    loop = _core.ClosedLoop(plant, controller._core, *ref, dt, steps, **opts)
    end = steps
    while True:
        watch = rp.monitor if rp.can_replan(loop.time) else None
        ev = loop.advance(controller._core, end, contact=contact, monitor=watch, grasp=grasp)
        if ev is None or isinstance(ev, str):  # the end, or the plant failed
            break
        if not rp.can_replan(ev.t):
            continue
        q, qd = loop.last_measurement()
        k_trigger = round(ev.t / dt)
        # A slow divergence (not an impact): would the current plan, tracked on, still reach
        # the bar? (The model in closed loop with a duplicate of the controller, to the plan's
        # end.) The prediction's wall time delays the re-plan's start like the solve's own.
        check = 0.0
        c0 = _clock()
        try:
            if rp.check_outcome and ev.reason == "tip_deviation":
                k_end = round((rp.t_origin + rp.plan.T) / dt)
                ahead = max(k_end - k_trigger, 1)
                qf, qdf = loop.predict(rp.robot, controller._core, q, qd, ev.t, ahead)
                check = _clock() - c0
                if not rp.predicts_miss(qf, qdf):
                    rp.monitor.reset()
                    continue
            k_start = k_trigger + max(1, math.ceil((check + rp.expected_latency()) / dt - 1e-9))
            q, qd = loop.predict(rp.robot, controller._core, q, qd, ev.t, k_start - k_trigger)
            r = rp.solve(
                k_start * dt,
                q,
                qd,
                t_trigger=ev.t,
                t_detect=ev.t_detect,
                reason=ev.reason,
                value=ev.value,
                check_time=check,
            )
        except (NonFiniteError, ParameterError) as e:
            # A measurement no model state follows (noise of 1e3 rad): the prediction blows up
            # or the state is not one to plan from. A failed re-plan, not a failed run.
            _unplannable(rp, ev, _clock() - c0, loop.time, e)
            rp.monitor.reset()
            continue
        if not r.success:
            rp.monitor.reset()
            continue
        # Never before the solve is done (its wall time, rounded up to the control period).
        k_apply = max(k_start, k_trigger + math.ceil((check + r.solve_time) / dt - 1e-9))
        if until_plan_end:
            end = max(end, k_apply)
        if (
            loop.advance(controller._core, min(k_apply, end), contact=contact, grasp=grasp)
            is not None
        ):
            break
        if loop.step_index < k_apply:  # the run ended before the plan was ready
            break
        gap = rp.stale(r, k_apply * dt, loop.last_measurement()[0])
        if gap is not None:
            rp.reject(r, f"when ready the tip was {1e3 * gap:.0f} mm from the plan's")
            continue
        rt, rq, rqd, rtau = reference_samples(rp.robot, r.plan, dt)
        loop.switch_reference(controller._core, rt, rq, rqd, rtau, k_start * dt)
        rp.adopt(r, k_apply * dt)
        if until_plan_end:
            end = max(k_apply, k_start + round(r.plan.T / dt))
    return loop.finish()
