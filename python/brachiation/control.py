"""Tracking controllers: the paper's linear MPC, the nonlinear MPC and three baselines, one
interface. (Over 500 lines because the five are thin faces of one :class:`Controller` base —
reset, step, hold, reference — and read best beside it; their laws live in the Rust core.)

Every controller tracks a plan (anything with ``t (N+1,)``, ``q``, ``qd (N+1, n)`` and
``tau (N+1, n_actuated)``, the actuated joints' torques in chain order; a
:class:`~brachiation.Plan` or a duck-typed object) and is driven
either by :func:`brachiation.track` (the closed loop in Rust, no Python per step) or by hand,
for hardware or another simulator::

    ctrl.reset(plan, t0=sim_time)     # once per swing; t0: the clock time of the plan's start
    tau = ctrl.step(t, q, qd)         # every control period: (n_actuated,) N·m
    ctrl.step(t, q, qd, applied=tau_clipped)   # ... telling it what the actuators really did
    q_ref, qd_ref, tau_ref, tip_ref = ctrl.reference(t)   # at any t, the holding pose past T
    ctrl.finished(t), ctrl.T, ctrl.last_fallback, ctrl.fallbacks, ctrl.steps

State mapping for a MuJoCo model from :meth:`brachiation.Robot.to_mjcf`: ``qpos`` = ``q``
(``qpos[0]`` the absolute angle q1 of link 1, the others relative), ``qvel`` = ``q̇``,
``ctrl`` = ``τ`` of the actuated joints in chain order (motors with gear 1, one per
actuated joint). MuJoCo's sites (the tip) are computed
in ``mj_kinematics`` inside the step, so right after ``mj_step`` with the Euler integrator
they are one step stale: call ``mujoco.mj_kinematics`` or read the tip from
``robot.tip(q)``.

The law itself runs in the Rust core, and so does its state: the settings (the core's
``MPCSettings`` / ``TVLQRSettings`` own the fields, defaults and checks) and what the controller
did since its last reset (``steps``, ``fallbacks``, the plan and its ``T``), whoever drove it
(``step`` or :func:`brachiation.track`). This module documents the defaults, turns a plan into
the reference the core tracks (:func:`reference_samples`) and reads the rest from the core.
"""

from __future__ import annotations

import numpy as np
from scipy.interpolate import CubicHermiteSpline, CubicSpline

from brachiation import _core, validate
from brachiation._core import Robot
from brachiation.errors import NonFiniteError, NotResetError, ParameterError

__all__ = [
    "MPC",
    "NMPC",
    "TVLQR",
    "Controller",
    "OpenLoop",
    "PDFeedforward",
    "reference_samples",
]

#: Grid of the reference built by ``reset(plan)`` when no control period is given, s.
DEFAULT_REFERENCE_DT = 0.001
#: What ``step`` does past the plan's end ``T`` (see :meth:`Controller.reset`).
AFTER_END = ("hold", "passive", "raise")


# ------------------------------------------------------------------------------ plans
def _plan_arrays(plan, robot: Robot):
    """The plan's ``t, q, qd, tau`` as float arrays (:func:`brachiation.validate.plan_arrays`),
    refused when the plan carries another robot."""
    other = getattr(plan, "robot", None)
    if other is not None and other != robot:
        raise ParameterError(
            "the plan was made for another robot (plan.robot differs from robot); plan for "
            "this robot, or pass the plan's robot and use `plant=` for model mismatch"
        )
    return validate.plan_arrays(plan, robot)


def reference_samples(robot: Robot, plan, dt: float = DEFAULT_REFERENCE_DT):
    """The plan evaluated at the control times ``t_k = k·dt`` (``t`` shifted to start at 0),
    plus the swing end ``T`` if it is not on the grid: ``(t, q, qd, tau)``.

    The values come from the plan's own interpolant when it has one (``plan.at``: the
    planner's cubic Hermite spline through ``(q_k, q̇_k)``, torques as transcribed); for other
    plan-like objects ``q`` is the cubic Hermite spline through ``(q_k, q̇_k)``, ``qd`` its
    derivative and ``tau`` a cubic spline (the paper's "10 ms → 1 ms by cubic spline"). A plan
    already on the grid is used as it is. The last torque sample is set to the one before it
    (see :func:`_last_torque`).
    """
    robot = validate.robot(robot)
    dt = validate.positive(dt, "dt")
    t, q, qd, tau = _plan_arrays(plan, robot)
    t0 = t[0]
    tt = t - t0
    big_t = tt[-1]
    validate.sample_count(big_t, dt, "the reference grid")
    steps = np.diff(tt)
    if np.all(np.abs(steps - dt) <= 1e-9 * dt):
        return tt.copy(), q.copy(), qd.copy(), _last_torque(tau.copy())
    k = int(np.floor(big_t / dt + 1e-9))
    times = np.arange(k + 1) * dt
    if k == 0 or big_t - times[-1] > 1e-9 * dt:  # k = 0: a step longer than the swing
        times = np.append(times, big_t)
    else:
        times[-1] = big_t
    if callable(getattr(plan, "at", None)):
        rq, rqd, rtau = plan.at(times + t0)
    else:
        spline = CubicHermiteSpline(tt, q, qd, axis=0)
        rq, rqd = spline(times), spline.derivative()(times)
        rtau = CubicSpline(tt, tau, axis=0)(times)
    return (
        times,
        np.asarray(rq, float),
        np.asarray(rqd, float),
        _last_torque(np.asarray(rtau, float)),
    )


def _last_torque(tau: np.ndarray) -> np.ndarray:
    """The plan's final torque is a transcription convention (``tau[N] = 0``: nothing acts
    after ``T``); the reference holds the last acting torque up to ``T`` instead, so that
    interpolation and the MPC's preview do not see an artificial drop to zero."""
    tau[-1] = tau[-2]
    return tau


# ------------------------------------------------------------------------ controllers
class Controller:
    """Base of the tracking controllers: ``reset(plan)`` then ``step(t, q, qd)``.

    Counters since the last reset, kept by the Rust controller whoever drives it (``step``,
    :func:`brachiation.track`, the re-planner, which counts across its re-plans): ``steps``,
    ``fallbacks`` (steps whose torque fell back to the saturated reference: a failed QP or a
    non-finite measurement) and ``last_fallback``.
    """

    name = "controller"
    _core: object
    robot: Robot | None = None
    after_end = "hold"

    steps = property(lambda self: self._core.steps, doc="Control updates since the last reset.")
    fallbacks = property(
        lambda self: self._core.fallbacks,
        doc="Steps since the last reset whose torque fell back to the saturated reference.",
    )
    last_fallback = property(
        lambda self: self._core.last_fallback, doc="Whether the last step fell back."
    )
    _ref = property(lambda self: self._core.reference)
    _t0 = property(lambda self: self._core.t0)

    @property
    def control_period(self) -> float:
        """The one control-period setting, s: the reference grid of :meth:`reset` and the
        default ``dt`` of :func:`brachiation.track` (the MPC's prediction step ``dt``, the
        TVLQR's ``dt``, else ``DEFAULT_REFERENCE_DT`` = 1 ms)."""
        return DEFAULT_REFERENCE_DT

    def reset(
        self, plan, dt: float | None = None, *, t0: float = 0.0, after_end: str = "hold"
    ) -> None:
        """Tracks ``plan`` from now on; its reference is sampled every ``dt`` seconds
        (:func:`reference_samples`; ``None``: :attr:`control_period`) and interpolated
        linearly in between.

        - ``t0``: the time (s, on the caller's clock, e.g. the simulator's) at which the plan
          starts: ``step(t, …)`` and ``reference(t)`` then take that clock's ``t``.
        - ``after_end``: what :meth:`step` does past the plan's end ``t0 + T``: ``"hold"``
          (default) keeps tracking the final pose at rest with the grasp-holding torque (the
          reference past ``T``); ``"passive"`` returns zero torque; ``"raise"`` raises
          :class:`~brachiation.errors.ParameterError` naming ``t``.
        """
        if self.robot is None:
            robot = validate.robot(getattr(plan, "robot", None), "plan.robot")
        else:
            robot = self.robot
        t0 = float(t0)
        if not np.isfinite(t0):
            raise NonFiniteError(f"`t0` must be finite, got {t0}")
        if after_end not in AFTER_END:
            raise ParameterError(f"`after_end` must be one of {AFTER_END}, got {after_end!r}")
        dt = self.control_period if dt is None else dt
        self._core.reset(robot, *reference_samples(robot, plan, dt), t0)
        self.after_end = after_end
        self.holding = False

    holding = False
    """Whether :meth:`hold` switched the controller to the hold after a catch."""

    def hold(self, on: bool = True) -> None:
        """Switches :meth:`step` to the hold after a catch (``on=False`` back to tracking).

        Call it when the gripper closes on the bar in your own simulator (e.g. when a MuJoCo
        loop switches the ``catch`` connect equality of :meth:`Robot.to_mjcf` on): from then
        on ``step`` returns the law :func:`brachiation.track` applies with ``grasp=`` once it
        has caught — a joint PD about the reference pose with the reference torque as
        feedforward (past ``T``: the final pose with the grasp-holding torque), saturated —
        instead of the swing controller, whose model (the chain hanging from one bar) no longer
        holds. :meth:`reset` ends the hold.
        """
        if self._ref is None:
            raise NotResetError("`hold` before `reset(plan)`: the controller has no plan")
        self.holding = bool(on)

    def _local(self, t, what: str) -> float:
        if self._ref is None:
            raise NotResetError(f"{what} before `reset(plan)`: the controller has no plan")
        try:
            t = float(t)
        except (TypeError, ValueError):
            raise ParameterError(f"`t` must be a number (s), got {t!r}") from None
        if not np.isfinite(t):
            raise NonFiniteError(f"`t` must be finite, got {t}")
        return t - self._t0

    @property
    def T(self) -> float:
        """The plan's swing time, s (raises :class:`NotResetError` before a reset)."""
        return self._core.T

    def finished(self, t: float) -> bool:
        """Whether ``t`` (s, the caller's clock) is at or past the plan's end ``t0 + T``."""
        return self._local(t, "`finished`") >= self.T

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The reference at ``t`` (s, the caller's clock): ``(q (n,) rad, qd (n,) rad/s,
        tau (n_actuated,) N·m, tip (2,) m)``; before the start the initial sample, past ``T`` the
        final pose at rest with the grasp-holding torque (what ``after_end="hold"`` tracks).
        For the :class:`NMPC` it is its latest solution's, the reference it tracks now."""
        local = max(self._local(t, "`reference`"), 0.0)
        ref, start = self._core.current_reference
        return ref.at(max(local - start, 0.0))

    def step(self, t: float, q, qd, *, applied=None) -> np.ndarray:
        """Torque ``(n_actuated,)`` N·m to hold from time ``t`` (s, the caller's clock, see
        ``reset(t0=)``) given the measured ``q``, ``qd`` ``(n,)``. ``applied`` ``(n_actuated,)``
        N·m: the torque the actuators really applied since the last step (e.g. clipped); the
        MPC and the NMPC linearise about it (the other controllers are stateless and ignore
        it). A
        non-finite measurement or a failed QP never raises: the controller returns the
        planned torque, saturated, and counts a fallback. A non-finite ``t`` raises
        :class:`~brachiation.errors.NonFiniteError`, a step before :meth:`reset`
        :class:`~brachiation.errors.NotResetError`."""
        tl = self._local(t, "`step`")
        if applied is not None:
            self._applied(applied)
        if self.holding:
            return self._core.hold_step(max(tl, 0.0), q, qd)
        if tl > self.T and self.after_end != "hold":
            if self.after_end == "raise":
                raise ParameterError(
                    f"`t` = {t} s is past the plan's end {self._t0 + self.T} s "
                    '(reset with after_end="hold" or "passive" to keep stepping)'
                )
            self._core.count_passive_step()
            return np.zeros(len(self._ref.at(0.0)[2]))
        return self._core.step(tl, q, qd)

    def _applied(self, applied) -> None:
        """Stateless laws do not use the applied torque."""

    def __repr__(self) -> str:
        return f"{type(self).__name__}()"


class MPC(Controller):
    """The paper's linear MPC (Section IV), solved by Clarabel at every step.

    At every step the dynamics are linearised about the measured state and the last applied
    torque (exact analytic Jacobians), discretised over the prediction step ``dt``, the tip
    output linearised, and the condensed QP

    ``min ‖X − X_d‖²_Q + ‖Y − Y_d‖²_W + ‖U − U_d‖²_R  s.t. |u_k| ≤ robot.torque_limit[k]``

    solved over ``horizon`` prediction steps, the torque deviations ``U − U_d`` held constant
    over ``blocks``; the first torque is applied (receding horizon).

    Defaults, measured on the tracking scenario (``benchmarks/bench_mpc.py``):

    - ``horizon = 20`` prediction steps of ``dt = 0.001`` s (20 ms look-ahead): longer
      look-aheads (40 ms) track as well nominally but lost a trial in the Monte-Carlo;
    - ``blocks = (2, 6, 12)``: 3 input blocks, ``3·n_actuated`` QP variables (9 for the paper's
      four links),
      ~20 µs per Clarabel solve against ~0.5 ms unblocked (60 variables), tracking unchanged;
    - ``Q = diag(10·I_n, 1·I_n)`` on ``[q − q_d, q̇ − q̇_d]`` (rad, rad/s),
      ``W = 1e6·I₂`` on the tip (m), ``R = 1e-2·I`` on ``τ − τ_plan`` (N·m): ``W = 1e5``
      left twice the mid-swing tip error, ``1e7`` saturated the torque and doubled ``E_abs``;
    - ``discretization = "exact"`` (zero-order hold of the linear model; ``"euler"`` is the
      paper's forward Euler — equivalent at 1 ms, twice the final error at 8–10 ms steps);
    - ``prediction = "nonlinear"``: deviations around the model's own RK4 prediction under the
      plan torques (``"linear"``: the paper's affine model all along the horizon, which drifts
      on an exactly feasible plan); see ``rust/mpc/mod.rs``.

    Prediction steps past the plan's end carry no joint-state cost while the swing is on, but
    keep the tip cost if the plan ends with the tip at rest (every verified plan), holding it on
    the bar; after the swing the reference holds the final pose (``brachiation.Run``).

    Obstacle-aware tracking (off by default; ``rust/mpc/clearance.rs``): with ``obstacles``
    (:class:`~brachiation.Obstacle` discs) the QP also keeps, at the prediction steps
    ``clearance_steps`` (1-based; default the ends of the horizon's quarters, 5, 10, 15, 20),
    the linearised clearance of each link capsule (radius ``robot.link_radius``) from each disc,
    ``c(q̄_k) + ∇c(q̄_k)·δq_k(v) ≥ −s``, ``s ≥ 0``, with ``c = distance(segment, centre) −
    radius − link_radius − clearance_margin`` (m; default the planner's ``DEFAULT_MARGIN`` =
    0.01 m), ``q̄_k`` the predicted nominal and ``δq_k`` its linear response to the QP
    variables; one slack ``s`` (m) shared by the rows costs ``slack_weight·s`` (linear: an
    exact penalty on the largest violation; default 1e7 per metre, in the cost's units). Only
    pairs whose nominal clearance is below ``activation_distance`` (m, default 0.05) get a row,
    at most ``max_clearance_rows`` (default 8, the closest); the QP always has that many rows
    and one slack, so its dimensions never change. Without obstacles the QP is exactly the
    plain one.
    A weight is a scalar (times identity), a vector (diagonal) or a full matrix, symmetric
    positive semidefinite (``None``: the default). Unset options keep the core's defaults
    (``brachiation._core.MPCSettings``, which owns and checks every option; ``settings=`` an
    ``MPCSettings`` to start from, the other arguments override it); a new ``horizon`` without
    ``blocks`` gets the core's blocking of it:

    >>> from brachiation import MPC, Robot
    >>> MPC(Robot.paper(), horizon=10).blocks
    (1, 3, 6)
    >>> MPC(Robot.paper()).settings.horizon
    20
    """

    name = "mpc"

    def __init__(
        self,
        robot: Robot,
        horizon: int | None = None,
        dt: float | None = None,
        Q=None,
        W=None,
        R=None,
        *,
        blocks=None,
        discretization: str | None = None,
        prediction: str | None = None,
        linearize_about: str | None = None,
        tol: float | None = None,
        max_iter: int | None = None,
        obstacles=None,
        clearance_margin: float | None = None,
        slack_weight: float | None = None,
        clearance_steps=None,
        activation_distance: float | None = None,
        max_clearance_rows: int | None = None,
        settings: _core.MPCSettings | None = None,
    ):
        self.robot = validate.robot(robot)
        given = {k: v for k, v in locals().items() if k in _MPC_FIELDS and v is not None}
        self._core = _core.MpcCore(robot, _settings(_core.MPCSettings, settings, given))

    settings = property(
        lambda self: self._core.settings, doc="Every option in effect (``MPCSettings``)."
    )
    horizon = property(lambda self: self.settings.horizon, doc="Prediction steps N.")
    dt = property(lambda self: self.settings.dt, doc="Prediction step, s.")
    control_period = property(
        lambda self: self.settings.dt,
        doc="The control period, s: the prediction step ``dt`` (see :class:`Controller`).",
    )
    blocks = property(lambda self: tuple(self.settings.blocks), doc="Input block lengths (steps).")
    Q = property(lambda self: self.settings.Q, doc="State weight (2n, 2n).")
    W = property(lambda self: self.settings.W, doc="Tip weight (2, 2), 1/m².")
    R = property(
        lambda self: self.settings.R, doc="Input weight (n_actuated, n_actuated) on τ − τ_plan."
    )
    discretization = property(lambda self: self.settings.discretization)
    prediction = property(lambda self: self.settings.prediction)
    obstacles = property(
        lambda self: tuple(self.settings.obstacles),
        doc="Obstacle discs kept clear by the QP's clearance rows (empty: none).",
    )
    n_variables = property(lambda self: self._core.n_variables, doc="QP variables.")
    last_status = property(
        lambda self: self._core.last_status, doc="Clarabel's status of the last step."
    )
    last_times = property(
        lambda self: self._core.last_times,
        doc="Wall times (s) of the last step: (linearise + discretise + condense, QP solve).",
    )

    def _applied(self, applied) -> None:
        self._core.set_applied(applied)

    def qp(self, t: float, q, qd) -> _core.QPSnapshot:
        """The condensed QP of a step at ``(t, q, qd)`` without applying it:
        ``min ½ vᵀ P v + qᵀ v`` s.t. ``lb ≤ v ≤ ub``, as a ``QPSnapshot`` with ``P, q, lb, ub``
        and Clarabel's ``x``, duals ``z_upper``, ``z_lower``, ``status`` and ``iterations``.
        ``v`` stacks the input blocks, ``n_actuated`` torques each."""
        return self._core.qp(float(t), q, qd)

    def __repr__(self) -> str:
        return (
            f"MPC(horizon={self.horizon}, dt={self.dt}, blocks={self.blocks}, "
            f"discretization={self.discretization!r})"
        )


class NMPC(Controller):
    """Nonlinear MPC: the rest of the swing re-optimised from the robot's state every update
    period, tracked in between by the linear :class:`MPC` (``rust/control/nmpc.rs``).

    Every ``period`` s (default 0.005: 200 Hz), while more than ``min_remaining`` s (0.25:
    later updates amplify sensor noise, ``NmpcConfig::min_remaining``) of the swing is left,
    the last solution is shifted to start now (cubic Hermite between its
    knots, torques held), the measured state becomes knot 0 (or, with
    ``estimate_time_constant`` τ > 0 s, an estimate: the model's prediction under the
    commanded torques, pulled toward each measurement by ``1 − exp(−Δt/τ)``; a trade between
    sensor noise and lag after a hit, measured in ``NmpcConfig::estimate_time_constant``), and
    ``iterations`` (1)
    box-FDDP iterations of the swing problem improve it — the problem of
    :class:`brachiation._core.SwingSolver` (the paper's cost with ``Q1``, ``R1``; the tip
    on ``target`` at rest; torques within ``torque_headroom`` (0.8) of the limits; joint
    bounds; ``obstacles`` kept ``margin`` clear), swing time free in ``[rest/2,
    T + t_extra − t]`` (``t_extra`` 0.6 s). This is real-time iteration: one Newton-type
    step per update, warm from the last one, so that the update fits in the period; the
    iterates converge as the swing goes on. The knots (``N = ⌈T/h⌉``, ``h`` the smaller of
    ``knot_step`` 0.05 s and ``1.5/ω``, ``ω`` the robot's fastest linear mode along the plan,
    so that one RK4 step per knot follows a many-link chain; kept for the whole swing) become
    the reference of the linear MPC, which runs at every control step.

    Why hand the solution to the linear MPC rather than apply its torques: the knots are 20–50
    ms apart with the torque held between them; the linear MPC closes the loop at 1 kHz with
    the torque bounds in its QP and corrects what one iteration has not yet converged. The
    NMPC adds what the linear MPC cannot do alone: a new swing from a state far from the plan
    (a hit, a push), with no monitor deciding when to re-plan.

    ``mpc``: the tracking MPC, an :class:`MPC` or ``MPCSettings`` (default ``MPCSettings()``).
    Same use as :class:`MPC` (``reset(plan)``, ``step``, ``reference``, :func:`brachiation.track`
    with ``grasp=``, sensors and motors). :attr:`updates` records every update.
    """

    name = "nmpc"

    def __init__(
        self,
        robot: Robot,
        target,
        *,
        period: float | None = None,
        iterations: int | None = None,
        knot_step: float | None = None,
        min_remaining: float | None = None,
        estimate_time_constant: float | None = None,
        t_extra: float | None = None,
        torque_headroom: float | None = None,
        Q1=None,
        R1=None,
        obstacles=None,
        margin: float | None = None,
        mpc=None,
    ):
        self.robot = validate.robot(robot)
        if isinstance(mpc, MPC):
            mpc = mpc.settings
        if mpc is not None and not isinstance(mpc, _core.MPCSettings):
            raise ParameterError(
                f"`mpc` must be a brachiation.MPC or MPCSettings, got {type(mpc).__name__}"
            )
        self._core = _core.NmpcCore(
            robot,
            target,
            period=period,
            iterations=iterations,
            knot_step=knot_step,
            min_remaining=min_remaining,
            estimate_time_constant=estimate_time_constant,
            t_extra=t_extra,
            torque_headroom=torque_headroom,
            Q1=Q1,
            R1=R1,
            obstacles=obstacles,
            margin=margin,
            mpc=mpc,
        )

    options = property(
        lambda self: self._core.options,
        doc="The NMPC's own settings in effect (dict, SI units).",
    )
    mpc_settings = property(
        lambda self: self._core.mpc_settings, doc="The tracking MPC's ``MPCSettings``."
    )
    control_period = property(
        lambda self: self.mpc_settings.dt,
        doc="The control period, s: the tracking MPC's step ``dt`` (see :class:`Controller`).",
    )
    updates = property(
        lambda self: self._core.updates,
        doc="Updates since the reset, (K, 5): run time (s, the plan's clock), wall time (s), "
        "the adopted solution's largest constraint violation (NaN: not adopted), 1.0 if "
        "adopted, and the swing end after the update (s, the plan's clock).",
    )
    solution = property(
        lambda self: self._core.solution,
        doc="The latest solution ``(t0, h, xs (N+1, 2n), us (N, n_actuated))``: start (s, the "
        "plan's clock), knot step (s), knots ``[q, qd]`` and held torques.",
    )

    def _applied(self, applied) -> None:
        self._core.set_applied(applied)

    @property
    def T(self) -> float:
        """The swing's end, s after the plan's start: :attr:`swing_end`, the NMPC's own swing
        time (``finished``, ``after_end`` and :func:`brachiation.track` go by it); raises
        :class:`NotResetError` before a reset."""
        self._core.T  # noqa: B018 (raises NotResetError before a reset)
        return self.swing_end

    swing_end = property(
        lambda self: self._core.swing_end,
        doc="End of the latest solution, s on the plan's clock (the NMPC's own swing time: the "
        "plan's ``T`` until the first update); :func:`brachiation.track` runs until it.",
    )

    def __repr__(self) -> str:
        o = self.options
        return (
            f"NMPC(target={o['target']}, period={o['period']}, iterations={o['iterations']}, "
            f"knot_step={o['knot_step']})"
        )


_MPC_FIELDS = frozenset(name for name, _ in _core.MPCSettings.FIELDS)
_TVLQR_FIELDS = frozenset(name for name, _ in _core.TVLQRSettings.FIELDS)


def _settings(cls, base, given: dict):
    """``cls(**given)`` on top of the settings ``base`` (``None``: the core's defaults): the
    core converts and checks every value."""
    if base is None:
        return cls(**given)
    if not isinstance(base, cls):
        raise ParameterError(
            f"`settings` must be a brachiation.{cls.__name__}, got {type(base).__name__}"
        )
    return cls(**{**base.to_dict(), **given})


class OpenLoop(Controller):
    """Replays the planned torques whatever the state (the no-feedback baseline)."""

    name = "open_loop"

    def __init__(self):
        self._core = _core.OpenLoopCore()


class PDFeedforward(Controller):
    """PD on the actuated joints plus the planned torque:
    ``τ = τ_plan + kp·(q_plan − q)[a] + kd·(q̇_plan − q̇)[a]``, saturated, ``a`` the actuated
    joints (``robot.actuated``) in chain order.

    ``kp`` (N·m/rad) and ``kd`` (N·m·s/rad): a scalar or one per actuated joint ``(n_actuated,)``.
    Defaults ``kp = 30``, ``kd = 3`` (stiff enough to follow the plan's joint angles, still
    well damped for the arm's ~0.1 kg·m² link inertias). The passive joints get no feedback.
    """

    name = "pd_feedforward"

    def __init__(self, robot: Robot, kp=30.0, kd=3.0):
        self.robot = validate.robot(robot)
        self._core = _core.PdCore(robot, np.atleast_1d(kp), np.atleast_1d(kd))

    kp = property(lambda self: self._core.kp)
    kd = property(lambda self: self._core.kd)

    def __repr__(self) -> str:
        return f"PDFeedforward(kp={self.kp.tolist()}, kd={self.kd.tolist()})"


class TVLQR(Controller):
    """Time-varying LQR along the plan (the AcroMonk / Drake baseline): a discrete Riccati
    backward pass on the exact linearisation along the plan sampled every ``dt`` seconds.

    Stage cost ``x̃ᵀ(Q + CᵀWC)x̃ + ũᵀRũ``, by default ``Q =
    diag(10·I, I)``, ``W = 1e5·I₂`` on the tip through ``C = [J_tip, 0]`` (a tenth of the
    MPC's: larger Riccati gains amplify sensor noise), ``R = 1e-2·I``,
    terminal weight ``Qf`` (default ``terminal_scale = 100`` stage weights at the end).
    ``settings=``: a ``TVLQRSettings`` to start from (the other arguments override it).
    ``reset(plan)`` recomputes the gains for a new plan.
    """

    name = "tvlqr"

    def __init__(
        self,
        robot: Robot,
        plan,
        Q=None,
        R=None,
        W=None,
        Qf=None,
        *,
        terminal_scale: float | None = None,
        discretization: str | None = None,
        dt: float = DEFAULT_REFERENCE_DT,
        settings: _core.TVLQRSettings | None = None,
    ):
        self.robot = validate.robot(robot)
        given = {k: v for k, v in locals().items() if k in _TVLQR_FIELDS and v is not None}
        self._core = _core.TvlqrCore(robot, _settings(_core.TVLQRSettings, settings, given))
        self._dt = validate.positive(dt, "dt")
        self.reset(plan)

    @property
    def control_period(self) -> float:
        """The control period, s: the gains' grid ``dt`` (see :class:`Controller`)."""
        return self._dt

    settings = property(
        lambda self: self._core.settings, doc="Every option in effect (``TVLQRSettings``)."
    )

    def gain(self, k: int):
        """Gain ``K_k`` ``(n_actuated, 2n)`` of reference interval ``k``."""
        return self._core.gain(validate.count(k, "k", 0))
