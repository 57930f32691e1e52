"""Closed-loop tracking of a plan: :func:`track` (with :class:`Push` forces) returns a
:class:`~brachiation.Run` (:mod:`brachiation.runs`).

The whole loop — controller at the control rate, RK4 plant at the same rate, sensor noise,
measurement delay, pushes — runs in the Rust core with the GIL released (no Python call per
step). See ``rust/control/runner.rs`` for the order of operations within a step; the loop with
re-planning is :func:`brachiation.replan.replanning_loop`.
"""

from __future__ import annotations

from dataclasses import dataclass

from brachiation import _core, runs, validate
from brachiation._core import Bar, Robot
from brachiation.catching import Catch
from brachiation.control import MPC, NMPC, Controller, reference_samples
from brachiation.errors import ParameterError
from brachiation.replan import Replanner, replanning_loop

# Run, its file format and the miss rule live in brachiation.runs; imported here so that the
# paths from before the split keep working.
from brachiation.runs import FORMAT, MISS_TOLERANCE, Run, run_status
from brachiation.sensing import Actuators, Sensors, loop_options

__all__ = ["FORMAT", "MISS_TOLERANCE", "Pulse", "Push", "Run", "track"]


@dataclass(frozen=True)
class Push:
    """An external force on the robot: ``force = (fx, fy)`` N in the world frame on link
    ``link`` (**0-based**: link 0 hangs from the grip, link n−1 carries the tip) at ``s`` m
    from its proximal joint along its bone (towards the next joint, or the tip; ``None``: the
    link's centre of mass projected onto the bone), during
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


@dataclass(frozen=True)
class Pulse:
    """An external torque ``torque`` N·m on joint ``joint`` (**0-based**: joint 0 is the
    grip, passive) during ``[t, t + duration)`` s: the double-pendulum benchmark's torque
    perturbation. On a motor's joint it adds to that motor's torque (unsaturated); on a
    passive joint it is a torque no motor could give."""

    t: float
    joint: int
    torque: float
    duration: float = 0.01

    def __post_init__(self):
        object.__setattr__(self, "t", validate.nonnegative(self.t, "pulse.t"))
        object.__setattr__(self, "joint", validate.count(self.joint, "pulse.joint", 0))
        object.__setattr__(self, "torque", validate.finite(self.torque, "pulse.torque"))
        object.__setattr__(self, "duration", validate.positive(self.duration, "pulse.duration"))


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
    sensors: Sensors | None = None,
    actuators: Actuators | None = None,
    compensate: bool = True,
    pulses=(),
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
    - ``delay``: the controller sees the measurement from ``delay`` steps earlier, and does
      not know it (no compensation).
    - ``sensors``, ``actuators``: what a real robot measures and applies
      (:class:`~brachiation.Sensors`: delay in s, control rate, encoders, speed filter, IMU;
      :class:`~brachiation.Actuators`: lag, torque response, torque noise;
      ``brachiation.sensing``). Default: ideal. With ``compensate`` (default) the
      controller predicts the state over the sensors' known delay with its own model and
      commands (and the motors' known lag and response); ``compensate=False`` feeds it the
      stale measurement. ``dt`` stays the plant's RK4 step; the sensors sample it.
    - ``pushes``: :class:`Push` forces on the links; ``pulses``: :class:`Pulse` torques on
      the joints.
    - ``bodies``: :class:`~brachiation.FreeBody` discs the robot can hit and knock away;
      ``obstacles``: :class:`~brachiation.Obstacle` walls it can touch (fixed, infinite mass).
      Impacts are impulses with Newton ``restitution`` e ∈ [0, 1] and Coulomb ``friction``
      μ ≥ 0 (``None``: the defaults of :class:`~brachiation.ContactModel`, kept in the core);
      ``Run.contacts`` lists them and ``Run.bodies`` holds each body's ``position``,
      ``velocity`` ``(K+1, 2)`` and ``spin``.

    - ``replan``: a :class:`~brachiation.Replanner`: re-plans inside the loop when its
      measurement-only monitor fires (:mod:`brachiation.replan`); ``Run.replans`` lists the
      re-plans, and with ``duration=None`` the run lasts until the last plan ends. Not with
      the :class:`~brachiation.NMPC`, which re-plans the rest of the swing itself (with
      ``duration=None`` its run lasts until its own swing end).

    The robot starts at the plan's initial state. Errors: bad arguments raise ``ValueError``
    subclasses naming the argument (a plan for another robot included); the run itself never
    raises on numerical trouble — see ``Run.status`` and ``Run.fallbacks``.
    """
    robot = validate.robot(robot)
    if controller is None:
        controller = MPC(robot)
    if not isinstance(controller, Controller):
        raise ParameterError(
            "`controller` must be a brachiation controller (MPC, NMPC, TVLQR, PDFeedforward, "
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
    if list(plant.actuated) != list(robot.actuated):
        raise ParameterError(
            f"`plant` actuates joints {_joint_list(plant)} but `robot` joints "
            f"{_joint_list(robot)}: the controller's torques would drive other joints"
        )
    until_plan_end = duration is None
    if duration is not None:
        duration = validate.positive(duration, "duration")
        validate.sample_count(duration, dt, "`duration` / `dt`")  # before any reference
    t, q, qd, tau = reference_samples(robot, plan, dt)
    big_t = float(t[-1])
    duration = big_t if duration is None else duration
    steps = max(1, round(duration / dt))
    sq, sqd = validate.noise(noise)
    delay = validate.count(delay, "delay", 0)
    seed = validate.seed(seed)
    known_delay, hardware = loop_options(robot, sensors, actuators, dt, bool(compensate))
    if delay and known_delay:
        raise ParameterError(
            "give the measurement delay once: `delay` (steps, unknown to the controller) or "
            "`sensors.delay` (s, known and compensated)"
        )
    delay = delay or known_delay
    push_list = validate.items(pushes, "pushes", Push)
    raw = [(p.t, p.link, p.force[0], p.force[1], p.duration, p.s) for p in push_list]
    pulse_list = validate.items(pulses, "pulses", Pulse)
    for p in pulse_list:
        if p.joint >= robot.n:
            raise ParameterError(
                f"pulse.joint {p.joint} does not exist: joints are 0-based, 0…{robot.n - 1}"
            )
    # Validates bodies, obstacles, restitution and friction; used only if there is something.
    given = {"restitution": restitution, "friction": friction}
    obstacles = list(validate.obstacles(obstacles))
    contact = _core.ContactModel(
        plant, bodies, obstacles, **{k: v for k, v in given.items() if v is not None}
    )
    if not (contact.body_states() or contact.obstacles):
        contact = None
    if grasp is not None and not isinstance(grasp, Bar):
        raise ParameterError(f"`grasp` must be a brachiation.Bar, got {type(grasp).__name__}")
    hook = None if grasp is None else _core.Grasp(grasp)
    opts = {"noise_q": sq, "noise_qd": sqd, "delay": delay, "pushes": raw, "seed": seed}
    opts |= hardware
    if pulse_list:
        opts["pulses"] = [(p.t, p.duration, p.joint, p.torque) for p in pulse_list]
    ref = (t, q, qd, tau)
    if replan is None:
        loop = _core.ClosedLoop(plant, controller._core, *ref, dt, steps, **opts)
        ended = loop.advance(controller._core, steps, contact=contact, grasp=hook)
        swing_end = getattr(controller, "swing_end", None)
        if until_plan_end and swing_end is not None:
            # The NMPC chooses its own swing time: the run lasts until its last solution ends.
            while ended is None and round(controller.swing_end / dt) > loop.step_index:
                ended = loop.advance(
                    controller._core, round(controller.swing_end / dt), contact=contact, grasp=hook
                )
            big_t = max(big_t, controller.swing_end)
        r = loop.finish()
    else:
        if not isinstance(replan, Replanner):
            raise ParameterError(
                f"`replan` must be a brachiation.Replanner, got {type(replan).__name__}"
            )
        if isinstance(controller, NMPC):
            raise ParameterError(
                "`replan` with the NMPC: it re-plans the rest of the swing itself at every "
                "update; pass replan=None (or track with an MPC or a TVLQR to re-plan)"
            )
        if replan.robot != robot:
            raise ParameterError("`replan` plans for another robot than `robot`")
        r = replanning_loop(
            replan, plan, plant, controller, ref, dt, steps, until_plan_end, opts, contact, hook
        )
        big_t = replan.t_origin + replan.plan.T
    catch = None if hook is None else Catch._from_hook(hook)
    bar = replan.target if replan is not None else None if grasp is None else grasp.position
    return Run(
        **{k: getattr(r, k) for k in runs.ARRAYS},
        energy=r.energy,
        energy_abs=r.energy_abs,
        fallbacks=r.fallbacks,
        status=run_status(r.status, r, big_t, dt, bar=bar, catch=catch),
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
        grasp=catch,
    )


def _joint_list(robot) -> list[int]:
    """The actuated joints of ``robot``, 1-based (as in messages)."""
    return [i + 1 for i, a in enumerate(robot.actuated) if a]


def _target(plan) -> tuple[float, float] | None:
    target = getattr(plan, "target", None)
    return None if target is None else (float(target[0]), float(target[1]))
