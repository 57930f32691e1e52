"""Closed-loop tracking of a plan: :func:`track` returns a :class:`Run`.

The whole loop — controller at the control rate, RK4 plant at the same rate, sensor noise,
measurement delay, pushes — runs in the Rust core with the GIL released (no Python call per
step). See ``rust/control/runner.rs`` for the order of operations within a step.
"""

from __future__ import annotations

import dataclasses
import math
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from brachiation import _core, io, validate
from brachiation import replan as _replan_module
from brachiation._core import Bar, BodyTrajectory, ContactEvent, Robot
from brachiation.catching import Catch
from brachiation.control import MPC, Controller, reference_samples
from brachiation.errors import ParameterError, RunFileError
from brachiation.planning import Plan
from brachiation.planning.trajectory import ARRAYS as PLAN_ARRAYS
from brachiation.replan import Replan, Replanner

__all__ = ["Push", "Run", "track"]


@dataclass(frozen=True)
class Push:
    """An external force on the robot: ``force = (fx, fy)`` N in the world frame on link
    ``link`` (**0-based**: link 0 hangs from the grip, link n−1 carries the tip) at ``s`` m
    from its proximal joint (``None``: the link's centre of mass), during
    ``[t, t + duration)`` s (``duration``, here and in :func:`track`, is always the length
    of a time interval in s: of the push, of the simulated run). The impulse is
    ``force·duration`` (N·s), exact whatever the control period (a step partly covered gets
    the force scaled by the overlap)."""

    t: float
    link: int
    force: tuple[float, float]
    duration: float = 0.01
    s: float | None = None

    def __post_init__(self):
        t, link, force, duration, s = validate.push(
            self.t, self.link, self.force, self.duration, self.s
        )
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "link", link)
        object.__setattr__(self, "force", force)
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "s", s)

    @property
    def impulse(self) -> tuple[float, float]:
        """``force·duration``, N·s."""
        return (self.force[0] * self.duration, self.force[1] * self.duration)


@dataclass(eq=False)
class Run:
    """One closed-loop run (time-major arrays, SI units), ``K`` control steps of ``dt``:

    - ``t (K+1,)`` s; ``q``, ``qd (K+1, n)`` the true plant state (rad, rad/s);
    - ``tau (K, n−1)`` N·m, ``tau[k]`` held over ``[t_k, t_{k+1})``;
    - ``tip (K+1, 2)`` m; ``tip_ref`` the reference tip; ``tip_error = tip − tip_ref``;
    - ``q_ref``, ``qd_ref (K+1, n)``, ``tau_ref (K, n−1)``: the reference at the same times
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
        arrays = {k: getattr(self, k) for k in _ARRAYS}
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
        raises :class:`~brachiation.errors.RunFileError` naming the file and the problem."""
        data, info = io.read(path, FORMAT, _ARRAYS, RunFileError, optional=_KNOWN_ARRAY.fullmatch)
        run = io.decode(path, info, lambda m: _from_file(cls, data, m), RunFileError)
        n, k1 = run.robot.n, run.t.size
        shapes = {"q": (k1, n), "qd": (k1, n), "tau": (k1 - 1, n - 1), "tip": (k1, 2)}
        shapes.update(tip_ref=(k1, 2), q_ref=(k1, n), qd_ref=(k1, n), tau_ref=(k1 - 1, n - 1))
        for name, shape in shapes.items():
            a = getattr(run, name)
            if a.shape != shape:
                raise RunFileError(f"`{name}` has shape {a.shape}, expected {shape}", path=path)
            if not np.all(np.isfinite(a)):
                raise RunFileError(f"`{name}` contains NaN or inf", path=path)
        if run.t.ndim != 1 or not np.all(np.isfinite(run.t)) or np.any(np.diff(run.t) <= 0.0):
            raise RunFileError("`t` must be finite and strictly increasing", path=path)
        return run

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


def track(
    robot: Robot,
    plan,
    controller: Controller | None = None,
    dt: float | None = None,
    duration: float | None = None,
    plant: Robot | None = None,
    noise=0.0,
    delay: int = 0,
    pushes=(),
    seed: int = 0,
    bodies=(),
    obstacles=(),
    restitution: float | None = None,
    friction: float | None = None,
    replan: Replanner | None = None,
    grasp: Bar | None = None,
) -> Run:
    """Tracks ``plan`` with ``controller`` in closed loop and returns the :class:`Run`.

    - ``robot``: the model the plan and the controller were made for; ``plant`` (default
      ``robot``) is the robot actually simulated (model mismatch), same number of links.
    - ``controller``: an :class:`~brachiation.control.MPC` (default ``MPC(robot)``),
      :class:`~brachiation.control.TVLQR`, :class:`~brachiation.control.PDFeedforward` or
      :class:`~brachiation.control.OpenLoop`; it is ``reset`` on the plan first.
    - ``dt``: control period = plant RK4 step, s (``None``: the controller's
      ``control_period``, 1 ms by default: one setting for the controller and the loop). The
      reference is the plan evaluated at the control times
      (:func:`~brachiation.control.reference_samples`).
    - ``duration``: simulated time, s; ``None`` → the plan's swing time ``T`` (``round(T/dt)``
      steps): the grasp happens at ``T``, so the final tip error is the paper's measure. Beyond
      ``T`` the reference holds the final pose at rest with the grasp-holding torque (see
      ``Run``). Without ``grasp=`` the catch is not simulated, and since that pose is no
      equilibrium of the chain hanging from one bar, the MPC keeps the tip on the bar for
      about 0.1 s (within 0.5 mm on the tracking swing) before the robot falls away.
    - ``grasp``: a :class:`~brachiation.Bar` (in the plan's frame): the gripper closes on it
      at the first plant step where the tip is within ``capture_radius`` and slower than
      ``capture_speed`` (an inelastic impulse pins the tip), after which the chain hangs from
      the grip and the bar (the tip is a holonomic constraint) to the end of the run;
      ``Run.grasp`` is the :class:`Catch` (``caught`` False on a miss: nothing closes and
      the swing goes on). ``rust/grasp.rs`` documents the model and its defaults.
    - ``noise``: Gaussian sensor noise, σ (rad on ``q``, rad/s on ``qd``) or ``(σ_q, σ_qd)``,
      from a PCG stream seeded by ``seed``.
    - ``delay``: the controller sees the measurement from ``delay`` steps earlier.
    - ``pushes``: :class:`Push` forces on the links.
    - ``bodies``: :class:`~brachiation.FreeBody` discs the robot can hit and knock away;
      ``obstacles``: :class:`~brachiation.Obstacle` walls it can touch (fixed, infinite mass).
      Impacts are impulses with Newton ``restitution`` e ∈ [0, 1] and Coulomb ``friction``
      μ ≥ 0 (``None``: the defaults of :class:`~brachiation.ContactModel`, kept in the core);
      ``Run.contacts`` lists them and ``Run.bodies`` holds each body's ``position``,
      ``velocity`` ``(K+1, 2)`` and ``spin``.

    - ``replan``: a :class:`~brachiation.Replanner`: re-plans inside the loop when its
      measurement-only monitor fires (:mod:`brachiation.replan`); ``Run.replans`` lists the
      re-plans, and with ``duration=None`` the run lasts until the last plan ends.

    The robot starts at the plan's initial state. Errors: bad arguments raise ``ValueError``
    subclasses naming the argument (a plan for another robot included); the run itself never
    raises on numerical trouble — see ``Run.status`` and ``Run.fallbacks``.
    """
    robot = validate.robot(robot)
    if controller is None:
        controller = MPC(robot)
    if not isinstance(controller, Controller):
        raise ParameterError(
            "`controller` must be a brachiation controller (MPC, TVLQR, PDFeedforward, "
            f"OpenLoop), got {type(controller).__name__}"
        )
    if controller.robot is not None and controller.robot != robot:
        raise ParameterError(
            "`controller` was built for another robot; build it for `robot` and pass the "
            "mismatched model as `plant=`"
        )
    dt = controller.control_period if dt is None else validate.positive(dt, "dt")
    plant = robot if plant is None else validate.robot(plant, "plant")
    if plant.n != robot.n:
        raise ParameterError(f"`plant` has {plant.n} links but `robot` has {robot.n}")
    t, q, qd, tau = reference_samples(robot, plan, dt)
    big_t = float(t[-1])
    until_plan_end = duration is None
    duration = big_t if duration is None else validate.positive(duration, "duration")
    steps = max(1, round(duration / dt))
    if steps > 10_000_000:
        raise ParameterError(
            f"`duration` / `dt` = {steps} control steps exceed the limit of 10 000 000"
        )
    sq, sqd = validate.noise(noise)
    delay = validate.count(delay, "delay", 0)
    seed = validate.seed(seed)
    try:
        push_list = list(pushes)
    except TypeError:
        raise ParameterError("`pushes` must be a sequence of brachiation.Push") from None
    for p in push_list:
        if not isinstance(p, Push):
            raise ParameterError(f"`pushes` must hold brachiation.Push objects, got {p!r}")
    raw = [(p.t, p.link, p.force[0], p.force[1], p.duration, p.s) for p in push_list]
    # Validates bodies, obstacles, restitution and friction; used only if there is something.
    given = {"restitution": restitution, "friction": friction}
    contact = _core.ContactModel(
        plant, bodies, obstacles, **{k: v for k, v in given.items() if v is not None}
    )
    if not (contact.body_states() or contact.obstacles):
        contact = None
    if grasp is not None and not isinstance(grasp, Bar):
        raise ParameterError(f"`grasp` must be a brachiation.Bar, got {type(grasp).__name__}")
    hook = None if grasp is None else _core.Grasp(grasp)
    opts = {"noise_q": sq, "noise_qd": sqd, "delay": delay, "pushes": raw, "seed": seed}
    ref = (t, q, qd, tau)
    if replan is None:
        loop = _core.ClosedLoop(plant, controller._core, *ref, dt, steps, **opts)
        loop.advance(controller._core, steps, contact=contact, grasp=hook)
        r = loop.finish()
    else:
        if not isinstance(replan, Replanner):
            raise ParameterError(
                f"`replan` must be a brachiation.Replanner, got {type(replan).__name__}"
            )
        if replan.robot != robot:
            raise ParameterError("`replan` plans for another robot than `robot`")
        r = _replanning_loop(
            replan, plan, plant, controller, ref, dt, steps, until_plan_end, opts, contact, hook
        )
        big_t = replan.t_origin + replan.plan.T
    return Run(
        **{k: getattr(r, k) for k in _ARRAYS},
        energy=r.energy,
        energy_abs=r.energy_abs,
        fallbacks=r.fallbacks,
        status=_status(r.status, r, big_t, dt),
        controller=controller.name,
        dt=dt,
        T=big_t,
        completed=r.failure is None,
        contacts=[] if contact is None else contact.contacts,
        bodies=[] if contact is None else contact.trajectories(r.steps + 1),
        robot=robot,
        target=_target(plan),
        obstacles=list(obstacles),
        replans=[] if replan is None else list(replan.replans),
        grasp=None if hook is None else Catch._from_hook(hook),
    )


def _replanning_loop(
    rp, plan, plant, controller, ref, dt, steps, until_plan_end, opts, contact, grasp=None
):
    """The closed loop in pieces (see :mod:`brachiation.replan`): advance until the monitor
    fires, predict the state at the expected latency, re-plan from it, keep tracking the old
    plan until the solve is done, switch; repeat while the re-planner allows."""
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
        # A slow divergence (no impact): does the current plan, tracked on, still reach the bar?
        # (The prediction's wall time delays the re-plan's start like the solve's own.)
        check = 0.0
        if rp.check_outcome and ev.reason == "tip_deviation":
            c0 = _replan_module._clock()
            k_end = round((rp.t_origin + rp.plan.T) / dt)
            ahead = max(k_end - k_trigger, 1)
            qf, qdf = loop.predict(rp.robot, controller._core, q, qd, ev.t, ahead)
            check = _replan_module._clock() - c0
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


MISS_TOLERANCE = 0.02
"""Largest tip distance from the bar at the grasp time ``T`` for a run to be ``"ok"``, m (the
paper's 2 cm)."""
FORMAT = "brachiation.run/3"
"""Tag of run files (``/1`` lacked the reference, contact geometry and body spin; ``/2`` kept
of a re-plan's plan only its arrays, method and margin)."""
_ARRAYS = ("t", "q", "qd", "tau", "tip", "tip_ref", "q_ref", "qd_ref", "tau_ref", "solve_times")
_SCALARS = ("energy", "energy_abs", "fallbacks", "status", "controller", "dt", "T", "completed")
_KNOWN_ARRAY = re.compile(rf"body\d+_(position|velocity|spin)|replan\d+_({'|'.join(PLAN_ARRAYS)})")
"""The per-body and per-re-plan arrays of a run file (the only other members read)."""
_CONTACT = ("t", "link", "body", "obstacle", "other_body", "impulse", "point", "normal", "gap")
_REPLAN = tuple(f.name for f in dataclasses.fields(Replan) if f.name != "plan")
"""A re-plan's fields in the run file's header (its plan: :meth:`Plan.to_arrays`)."""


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
        arrays = {k: data[f"replan{i}_{k}"] for k in PLAN_ARRAYS}
        plan = Plan.from_arrays(arrays, d["plan"])
    return Replan(**{k: d[k] for k in _REPLAN}, plan=plan)


def _from_file(cls, data: dict, m: dict) -> Run:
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
    robot = Robot.from_dict(m["robot"])
    obstacles = io.obstacles_from_list(m["obstacles"])
    replans = [_replan_from_file(i, d, data) for i, d in enumerate(m["replans"])]
    return cls(
        **{k: data[k] for k in _ARRAYS},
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


def _status(core: str, r, big_t: float, dt: float) -> str:
    """The core's status, with the miss added: a run that reaches the grasp time ``T`` with
    the tip farther than ``MISS_TOLERANCE`` from the reference (the bar) is not ``"ok"``."""
    k = round(big_t / dt)
    if k >= len(r.t):
        return core  # stopped (or asked to stop) before the grasp: nothing to judge
    err = float(np.linalg.norm(np.asarray(r.tip[k]) - np.asarray(r.tip_ref[k])))
    if err <= MISS_TOLERANCE:
        return core
    missed = (
        f"missed the bar: the tip is {1e3 * err:.1f} mm from it at T = {big_t:.3f} s "
        f"(tolerance {1e3 * MISS_TOLERANCE:.0f} mm)"
    )
    return missed if core == "ok" else f"{core}; {missed}"


def _target(plan) -> tuple[float, float] | None:
    target = getattr(plan, "target", None)
    return None if target is None else (float(target[0]), float(target[1]))
