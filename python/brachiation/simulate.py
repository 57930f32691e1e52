"""Closed-loop tracking of a plan: :func:`track` returns a :class:`Run`.

The whole loop — controller at the control rate, RK4 plant at the same rate, sensor noise,
measurement delay, pushes — runs in the Rust core with the GIL released (no Python call per
step). See ``rust/control/runner.rs`` for the order of operations within a step.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field

import numpy as np

from brachiation import _core
from brachiation._core import Robot
from brachiation.control import MPC, Controller, _count, _positive, _robot, reference_samples
from brachiation.errors import ParameterError

__all__ = ["Push", "Run", "track"]


@dataclass(frozen=True)
class Push:
    """An external force on the robot: ``force = (fx, fy)`` N in the world frame on link
    ``link`` (**0-based**: link 0 hangs from the grip, link n−1 carries the tip) at ``s`` m
    from its proximal joint (``None``: the link's centre of mass), during
    ``[t, t + duration)`` s. The impulse is ``force·duration`` (N·s), exact whatever the
    control period (a step partly covered gets the force scaled by the overlap)."""

    t: float
    link: int
    force: tuple[float, float]
    duration: float = 0.01
    s: float | None = None

    def __post_init__(self):
        try:
            t = float(self.t)
        except (TypeError, ValueError):
            raise ParameterError(f"`Push.t` must be a number, got {self.t!r}") from None
        if not (np.isfinite(t) and t >= 0):
            raise ParameterError(f"`Push.t` must be finite and ≥ 0, got {self.t!r}")
        link = _count(self.link, "Push.link", 0)
        f = np.asarray(self.force, dtype=float)
        if f.shape != (2,) or not np.all(np.isfinite(f)):
            raise ParameterError(
                f"`Push.force` must be two finite numbers (fx, fy), got {self.force!r}"
            )
        d = _positive(self.duration, "Push.duration")
        s = None if self.s is None else float(self.s)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "link", link)
        object.__setattr__(self, "force", (float(f[0]), float(f[1])))
        object.__setattr__(self, "duration", d)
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
    - ``solve_times (K,)`` wall time of each controller step, s; ``qp_failures`` steps that fell
      back to the saturated reference torque; ``status`` ``"ok"`` or what went wrong;
    - ``contacts``, ``bodies``: contact events and free-body histories (empty without bodies).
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
    qp_failures: int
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

    def save(self, path, *, meta: dict | None = None):
        """Writes the run (arrays, robot, target, obstacles, bodies, contacts) to ``path``
        (.npz + JSON metadata, lossless; :func:`brachiation.io.load_run` reads it back)."""
        from brachiation.io import save_run

        return save_run(self, path, meta={"controller": self.controller, **(meta or {})})

    def to_html(self, path, **kw):
        """A self-contained replay page of this run (see :func:`brachiation.player.write_html`)."""
        from brachiation.player import write_html

        return write_html(self, path, **kw)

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


def _noise(noise) -> tuple[float, float]:
    a = np.atleast_1d(np.asarray(noise, dtype=float))
    if a.shape == (1,):
        a = np.array([a[0], a[0]])
    if a.shape != (2,) or not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ParameterError(
            "`noise` must be a standard deviation ≥ 0 (rad on q and rad/s on qd) or a pair "
            f"(σ_q, σ_qd), got {noise!r}"
        )
    return float(a[0]), float(a[1])


def track(
    robot: Robot,
    plan,
    controller: Controller | None = None,
    dt: float = 0.001,
    duration: float | None = None,
    plant: Robot | None = None,
    noise=0.0,
    delay: int = 0,
    pushes=(),
    seed: int = 0,
    bodies=(),
    obstacles=(),
    restitution: float = 0.5,
    friction: float = 0.3,
) -> Run:
    """Tracks ``plan`` with ``controller`` in closed loop and returns the :class:`Run`.

    - ``robot``: the model the plan and the controller were made for; ``plant`` (default
      ``robot``) is the robot actually simulated (model mismatch), same number of links.
    - ``controller``: an :class:`~brachiation.control.MPC` (default ``MPC(robot)``),
      :class:`~brachiation.control.TVLQR`, :class:`~brachiation.control.PDFeedforward` or
      :class:`~brachiation.control.OpenLoop`; it is ``reset`` on the plan first.
    - ``dt``: control period = plant RK4 step, s. The reference is the plan evaluated at the
      control times (:func:`~brachiation.control.reference_samples`).
    - ``duration``: simulated time, s; ``None`` → the plan's swing time ``T`` (``round(T/dt)``
      steps): the grasp happens at ``T``, so the final tip error is the paper's measure. Beyond
      ``T`` the reference holds the final pose at rest with the grasp-holding torque (see
      ``Run``); the grasp itself is not simulated, and since that pose is no equilibrium of the
      chain hanging from one bar, the MPC keeps the tip on the bar for about 0.1 s (within
      0.5 mm on the tracking swing) before the robot falls away.
    - ``noise``: Gaussian sensor noise, σ (rad on ``q``, rad/s on ``qd``) or ``(σ_q, σ_qd)``,
      from a PCG stream seeded by ``seed``.
    - ``delay``: the controller sees the measurement from ``delay`` steps earlier.
    - ``pushes``: :class:`Push` forces on the links.
    - ``bodies``: :class:`~brachiation.FreeBody` discs the robot can hit and knock away;
      ``obstacles``: :class:`~brachiation.Obstacle` walls it can touch (fixed, infinite mass).
      Impacts are impulses with Newton ``restitution`` e ∈ [0, 1] and Coulomb ``friction``
      μ ≥ 0 (:class:`~brachiation.ContactModel`); ``Run.contacts`` lists them and
      ``Run.bodies`` holds each body's ``position``/``velocity`` ``(K+1, 2)``.

    The robot starts at the plan's initial state. Errors: bad arguments raise ``ValueError``
    subclasses naming the argument (a plan for another robot included); the run itself never
    raises on numerical trouble — see ``Run.status`` and ``Run.qp_failures``.
    """
    robot = _robot(robot)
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
    dt = _positive(dt, "dt")
    plant = robot if plant is None else _robot(plant, "plant")
    if plant.n != robot.n:
        raise ParameterError(f"`plant` has {plant.n} links but `robot` has {robot.n}")
    t, q, qd, tau = reference_samples(robot, plan, dt)
    big_t = float(t[-1])
    duration = big_t if duration is None else _positive(duration, "duration")
    steps = max(1, round(duration / dt))
    if steps > 10_000_000:
        raise ParameterError(
            f"`duration` / `dt` = {steps} control steps exceed the limit of 10 000 000"
        )
    sq, sqd = _noise(noise)
    delay = _count(delay, "delay", 0)
    if isinstance(seed, bool) or not isinstance(seed, numbers.Integral) or not 0 <= seed < 2**64:
        raise ParameterError(f"`seed` must be an integer in [0, 2**64), got {seed!r}")
    try:
        push_list = list(pushes)
    except TypeError:
        raise ParameterError("`pushes` must be a sequence of brachiation.Push") from None
    for p in push_list:
        if not isinstance(p, Push):
            raise ParameterError(f"`pushes` must hold brachiation.Push objects, got {p!r}")
    raw = [(p.t, p.link, p.force[0], p.force[1], p.duration, p.s) for p in push_list]
    # Validates bodies, obstacles, restitution and friction; used only if there is something.
    contact = _core.ContactModel(
        plant, bodies, obstacles, restitution=restitution, friction=friction
    )
    if not (contact.body_states() or contact.obstacles):
        contact = None
    r = _core.run_closed_loop(
        plant,
        controller._core,
        t,
        q,
        qd,
        tau,
        dt,
        steps,
        noise_q=sq,
        noise_qd=sqd,
        delay=delay,
        pushes=raw,
        seed=int(seed),
        contact=contact,
    )
    return Run(
        t=r["t"],
        q=r["q"],
        qd=r["qd"],
        tau=r["tau"],
        tip=r["tip"],
        tip_ref=r["tip_ref"],
        q_ref=r["q_ref"],
        qd_ref=r["qd_ref"],
        tau_ref=r["tau_ref"],
        solve_times=r["solve_times"],
        energy=float(r["energy"]),
        energy_abs=float(r["energy_abs"]),
        qp_failures=int(r["fallbacks"]),
        status=str(r["status"]),
        controller=controller.name,
        dt=dt,
        T=big_t,
        completed=r["failure"] is None,
        contacts=[] if contact is None else contact.contacts,
        bodies=[] if contact is None else contact.trajectories(len(r["t"])),
        robot=robot,
        target=_target(plan),
        obstacles=list(obstacles),
    )


def _target(plan) -> tuple[float, float] | None:
    target = getattr(plan, "target", None)
    return None if target is None else (float(target[0]), float(target[1]))
