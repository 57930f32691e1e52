"""Type stubs of the compiled core ``brachiation._core`` (Rust, PyO3).

Conventions (``shared/CONVENTIONS.md``): a planar chain of ``n ≥ 2`` links hanging from a grip
joint at the origin; joint angles are relative, counter-clockwise positive (rad), link ``i``'s
frame at the absolute angle ``Σ_{k≤i} (α_k + q_k)`` (for the paper's rods ``α = 0``: ``q[0]`` is
the absolute angle of link 1 from +x); gravity is (0, −g) m/s² (``g = 9.81`` by default);
``tau`` holds the ``n_actuated`` torques (N·m) of the actuated joints (``Robot.actuated``) in
chain order — for rods joints 2…n. State ``x = [q, qd]`` has ``2n`` entries.

Every array argument accepts any array-like convertible to float64 and is checked at the boundary:
a wrong shape raises :class:`ShapeError`, NaN/inf raises :class:`NonFiniteError`, a non-physical
parameter raises :class:`ParameterError` (all ``ValueError``); each message names the argument.
Arrays returned are fresh C-order float64 arrays.

Stub sections follow the binding files in ``rust/python/``; a binding file that adds methods to
``Robot`` (``#[pymethods] impl PyRobot``) adds them inside the class under a comment naming it.
"""

import os
from collections.abc import Mapping, Sequence
from typing import Any, final

import numpy as np
from numpy.typing import ArrayLike, NDArray

_F = NDArray[np.float64]

__all__ = [
    "DEFAULT_MARGIN",
    "FRICTION_SMOOTHING",
    "MAX_COORDINATE",
    "Bar",
    "BodyTrajectory",
    "BrachiationError",
    "ClosedLoop",
    "ContactEvent",
    "ContactModel",
    "FreeBody",
    "Grasp",
    "MPCSettings",
    "ModelFileError",
    "Monitor",
    "MonitorSettings",
    "MpcCore",
    "NmpcCore",
    "NonFiniteError",
    "NotResetError",
    "Obstacle",
    "OpenLoopCore",
    "ParameterError",
    "PdCore",
    "QPSnapshot",
    "ReferenceCore",
    "Robot",
    "RunResult",
    "ShapeError",
    "SolverError",
    "StateError",
    "SwingSolution",
    "SwingSolver",
    "TVLQRSettings",
    "Trigger",
    "TvlqrCore",
    "UnreachableTargetError",
    "simulate",
]

DEFAULT_MARGIN: float
"""Extra clearance kept from obstacle discs, m (0.01): the planner's and the MPC's."""

# --- errors (rust/python/convert.rs) -----------------------------------------------------------

class BrachiationError(Exception):
    """Base class of every error raised by brachiation."""

class ShapeError(BrachiationError, ValueError):
    """An array argument has the wrong shape or length (or is not numeric)."""

class NonFiniteError(BrachiationError, ValueError):
    """An array argument contains NaN or inf (or the state made the mass matrix singular)."""

class ParameterError(BrachiationError, ValueError):
    """A model or controller parameter is non-physical (non-positive, non-finite, out of
    range) or of the wrong type.
    """

class SolverError(BrachiationError, RuntimeError):
    """A numerical solver failed; the message carries its status."""

class StateError(BrachiationError, RuntimeError):
    """An object was called in a state that does not allow the call (e.g. a finished
    ``ClosedLoop``).
    """

class ModelFileError(ParameterError):
    """A URDF or MJCF file that cannot be read as a planar chain: malformed XML, an
    unsupported joint or element, a missing or non-physical inertial, non-parallel axes.
    The message names the element (joint, link, body) and, where there is one, the fix.
    """

class UnreachableTargetError(ParameterError):
    """The target cannot be reached by the robot (too far, or inside an obstacle)."""

class NotResetError(StateError):
    """A controller or a ``Replanner`` was used before ``reset(plan)``: stepped, or asked
    for its reference, its monitor or a re-plan.
    """

# --- robot and simulation (rust/python/robot.rs) -----------------------------------------------

@final
class Robot:
    """A planar chain of n ≥ 2 rigid links hanging from a grip joint (SI units).

    Two ways to describe it. **Rods** (the paper's): ``lengths`` and COM distances — link ``i``
    runs from joint ``i`` to joint ``i+1`` along its frame's +x, its COM at ``coms[i]`` (m) from
    joint ``i``. **General chain**: ``placements`` and ``tip_offset`` — joint ``i`` sits at
    ``placements[i] = (x, y, α)`` in link ``i−1``'s frame (m, m, rad; row 0 in the plane, with
    x = y = 0: the grip is the origin), link ``i``'s frame is that placement turned by ``q_i``, and
    the tip (the swinging gripper) is ``tip_offset`` in the last link's frame. Either way the
    absolute angle of link ``i``'s frame is ``Σ_{k≤i} (α_k + q_k)``, gravity acts along −y, and
    ``inertias[i]`` is the planar moment about the COM (kg·m²). Immutable, compared by value
    (``==``), unhashable, picklable.

    Args:
        lengths: (n,) link lengths, m, > 0 (rods; not with ``placements``).
        masses: (n,) link masses, kg, > 0.
        coms: (n,) COM distances along each link frame's x, m, within ``[0, lengths[i]]``
            for rods; or (n, 2) COMs ``(x, y)`` in the link frames, m.
        inertias: (n,) planar inertias about the COM, kg·m², > 0.
        link_radius: capsule radius of every link, m, ≥ 0 (default 0.02, the core's
            ``DEFAULT_LINK_RADIUS``). Capsules run from joint to joint, the last to the tip.
        torque_limit: symmetric actuator limit, N·m, > 0: one value for every motor, or
            (n_actuated,) in chain order (default 5, the core's ``DEFAULT_TORQUE_LIMIT``).
        q_min: (n,) lower joint bounds, rad, finite (default, CONVENTIONS.md: q1 ≥ −3π/2,
            q2…qn ≥ −2.8).
        q_max: (n,) upper joint bounds, rad, each > ``q_min[i]`` (default q1 ≤ π/2,
            q2…qn ≤ 2.8).
        qd_max: (n,) joint speed bounds ``|qd_i| ≤ qd_max[i]``, rad/s, > 0 (default 15).
        damping: (n,) viscous joint damping ``b_i ≥ 0``, N·m·s/rad (default 0): joint i
            feels the generalised force ``−b_i·q̇_i``; entry 0 is the grip's bearing.
        friction: (n,) Coulomb joint friction ``c_i ≥ 0``, N·m (default 0): joint i feels
            ``−c_i·tanh(q̇_i/ε)``, ε = ``FRICTION_SMOOTHING`` rad/s; entry 0 is the grip's.
        placements: (n, 3) joint placements ``(x, y, α)`` in the parent frames (general chain).
        tip_offset: (2,) the tip in the last link's frame, m (general chain; rods: the end of
            the last link).
        armature: (n,) rotor inertia reflected to each joint, kg·m², ≥ 0 (default 0); adds to
            the mass matrix's diagonal.
        actuated: (n,) bools, which joints have a motor (default: all but joint 1, the grip).
            Torque arrays hold the actuated joints in chain order, (n_actuated,).
        g: gravity along −y of the plane, m/s², ≥ 0 (default 9.81).
        plane: (3, 3) where the plane sits in a 3-D world (a model file's): rows origin (the
            grip), x axis, y axis, m (default: the world's x–y plane). Only ``plane_point`` and
            ``world_point`` use it.

    Raises:
        ParameterError: a non-positive or non-finite entry, a COM outside its rod, fewer than
            two links, arrays of different lengths, ``q_max ≤ q_min``, both or neither of
            ``lengths`` and ``placements``, a grip placed off the origin, or no actuated joint
            (the message names the field).
        ShapeError: an argument that is not a numeric array of the documented shape.
    """

    def __new__(
        cls,
        lengths: ArrayLike | None = None,
        masses: ArrayLike | None = None,
        coms: ArrayLike | None = None,
        inertias: ArrayLike | None = None,
        link_radius: float = ...,
        torque_limit: float | ArrayLike | None = None,
        q_min: ArrayLike | None = None,
        q_max: ArrayLike | None = None,
        qd_max: ArrayLike | None = None,
        damping: ArrayLike | None = None,
        friction: ArrayLike | None = None,
        *,
        placements: ArrayLike | None = None,
        tip_offset: ArrayLike | None = None,
        armature: ArrayLike | None = None,
        actuated: Sequence[bool] | None = None,
        g: float = ...,
        plane: ArrayLike | None = None,
    ) -> Robot: ...
    def to_dict(self) -> dict[str, Any]:
        """Every parameter as floats and lists of floats (JSON-ready); inverse of ``from_dict``.

        Keys (the general chain's, always): ``n``, ``placements``, ``tip_offset``,
        ``masses``, ``coms`` ((n, 2) lists), ``inertias``, ``armature``, ``actuated``,
        ``link_radius``, ``torque_limit`` ((n_actuated,) list), ``q_min``, ``q_max``,
        ``qd_max``, ``damping``, ``friction``, ``g``.
        """

    @staticmethod
    def from_dict(d: Mapping[str, Any]) -> Robot:
        """The robot a ``to_dict`` dict describes; keys as the constructor's arguments.

        ``masses``, ``coms``, ``inertias`` and either ``lengths`` (rods) or ``placements`` and
        ``tip_offset`` are required, the others default as in the constructor (``n``, if
        present, must match). Raises ``ParameterError`` naming a missing or unknown key, a
        non-dict ``d``, a non-string key, or an invalid value.
        """

    @staticmethod
    def paper() -> Robot:
        """The paper's four-link robot (Table I; inertia I_yy about the COM), radius 2 cm."""

    @staticmethod
    def paper_with_ratio(r2: float) -> Robot:
        """The arm-length study robot for ``r2 = L1/(L1+L2)`` in (0, 1), each arm 0.71 m.

        ``L4 = L1``, ``L3 = L2``; mass ∝ length, COM fraction constant, inertia ∝ m·L²;
        ``r2 = 0.5`` is Table I. Raises ``ParameterError`` naming ``r2`` outside (0, 1).
        """

    def reversed(self) -> Robot:
        """The same chain re-rooted at its other end (link order reversed, COMs re-measured)."""

    @property
    def n(self) -> int:
        """Number of links (= joints); the state has 2n entries, ``tau`` n_actuated."""

    @property
    def n_actuated(self) -> int:
        """Number of actuated joints: the length of every torque array."""

    @property
    def actuated(self) -> list[bool]:
        """(n,) bools: which joints have a motor (torque arrays hold these, in chain order)."""

    @property
    def placements(self) -> _F:
        """(n, 3) joint placements ``(x, y, α)`` in the parent frames, m, m, rad."""

    @property
    def tip_offset(self) -> _F:
        """(2,) the tip (the swinging gripper) in the last link's frame, m."""

    @property
    def armature(self) -> _F:
        """(n,) rotor armature per joint, kg·m²."""

    @property
    def g(self) -> float:
        """Gravity along −y of the plane, m/s²."""

    @property
    def plane(self) -> _F:
        """(3, 3) the plane in the 3-D world: rows origin (the grip), x axis, y axis, m."""

    def plane_point(self, p: ArrayLike) -> _F:
        """A point ``p`` (3,) of the 3-D world (a model file's frame), m, in the robot's plane:
        its orthogonal projection (2,), m. Use it to place a bar given in the file's world.
        """

    def world_point(self, xy: ArrayLike) -> _F:
        """A point ``xy`` (2,) of the robot's plane, m, in the 3-D world (3,), m."""

    @property
    def is_rod_chain(self) -> bool:
        """Whether this is a paper-style rod chain (joints on unrotated x axes, COMs on the
        links, tip at the last joint's link end, joint 1 alone passive, one torque limit).
        """

    @property
    def lengths(self) -> _F:
        """(n,) bone lengths, m: joint i to joint i+1, the last link's to the tip (the capsules)."""

    @property
    def masses(self) -> _F:
        """(n,) link masses, kg."""

    @property
    def coms(self) -> _F:
        """(n, 2) COMs in the link frames, m (a rod's: ``(distance from joint i, 0)``)."""

    @property
    def inertias(self) -> _F:
        """(n,) planar inertias about the COM, kg·m²."""

    @property
    def link_radius(self) -> float:
        """Capsule radius of every link, m."""

    @property
    def torque_limit(self) -> _F:
        """(n_actuated,) symmetric actuator limits ``|tau_k| ≤ torque_limit[k]``, N·m."""

    @property
    def q_min(self) -> _F:
        """(n,) lower joint bounds, rad."""

    @property
    def q_max(self) -> _F:
        """(n,) upper joint bounds, rad."""

    @property
    def qd_max(self) -> _F:
        """(n,) joint speed bounds, rad/s: ``|qd_i| ≤ qd_max[i]``."""
    @property
    def damping(self) -> _F:
        """(n,) viscous joint damping b, N·m·s/rad (default 0).

        Joint i feels the generalised force ``−b_i·q̇_i``; entry 0 is the grip's bearing.
        """
    @property
    def friction(self) -> _F:
        """(n,) Coulomb joint friction c, N·m (default 0).

        Joint i feels ``−c_i·tanh(q̇_i/ε)``, ε = ``FRICTION_SMOOTHING`` rad/s; entry 0 is the
        grip's bearing.
        """

    @property
    def reach(self) -> float:
        """Length of the stretched chain Σ lengths, m: no farther target is reachable."""

    def mass_matrix(self, q: ArrayLike) -> _F:
        """Mass matrix M(q), (n, n), kg·m², symmetric positive definite. ``q``: (n,) rad."""

    def bias(self, q: ArrayLike, qd: ArrayLike) -> _F:
        """C(q, qd)·qd + G(q), (n,), N·m (joint friction not included).

        ``q``: (n,) rad, ``qd``: (n,) rad/s.
        """

    def gravity(self, q: ArrayLike) -> _F:
        """Gravity generalised force G(q) = ∂V/∂q, (n,), N·m. ``q``: (n,) rad."""

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> _F:
        """Joint accelerations qdd = M⁻¹(B·tau + f_friction(qd) − C·qd − G), (n,), rad/s².

        ``q``: (n,) rad, ``qd``: (n,) rad/s, ``tau``: (n_actuated,) N·m on the actuated joints;
        ``f_friction`` is the joint friction of ``damping`` and ``friction`` (zero by default).
        """

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> _F:
        """Generalised forces M·qdd + C·qd + G − f_friction(qd), (n,), N·m.

        The entries of the passive joints (the grip's, entry 0, for the paper's robot) are the
        torques they would need: all zero exactly when ``qdd`` (n,) rad/s² is reachable with the
        actuators alone; the actuated joints' entries are their torques (the joint friction is
        overcome too).
        """

    def regressor(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> _F:
        """The inverse-dynamics regressor Y(q, qd, qdd): ``Y @ parameters()`` equals
        ``inverse_dynamics(q, qd, qdd)`` (N·m, all n joints, row 0 the grip's).

        ``q`` rad, ``qd`` rad/s, ``qdd`` rad/s²: each (n,), giving (n, 7n); or each (K, n) for K
        samples, giving (K, n, 7n). Columns in the order of ``parameter_names()``.
        """

    def parameter_names(self) -> list[str]:
        """Names of the 7n dynamic parameters, in the order of ``parameters()``: per link
        ``m_i`` (kg), ``mcx_i``, ``mcy_i`` (first moment m·c in link i's frame, kg·m), ``I_i``
        (inertia about joint i, ``I_c + m·|c|²``, kg·m²); then ``armature_i`` (kg·m²),
        ``damping_i`` (N·m·s/rad), ``friction_i`` (Coulomb, N·m) per joint; i counts from 1.
        """

    def parameters(self) -> _F:
        """The dynamic parameters π, (7n,), in the order and units of ``parameter_names()``."""

    def with_parameters(self, pi: ArrayLike) -> Robot:
        """The same robot (placements, tip, limits, actuation, plane kept) with the dynamic
        parameters ``pi`` (7n,): COM ``c = (mcx, mcy)/m``, inertia about the COM ``I − m·|c|²``.

        Raises:
            ParameterError: a mass ≤ 0, an inertia about the COM ≤ 0, negative armature,
                damping or friction (the message names the parameter).
            ShapeError: ``pi`` is not (7n,).
            NonFiniteError: ``pi`` holds NaN or inf.
        """

    def joint_positions(self, q: ArrayLike) -> _F:
        """Positions of the grip, the joints 2…n and the tip, (n + 1, 2), m. ``q``: (n,) rad."""

    def tip(self, q: ArrayLike) -> _F:
        """Tip (swinging gripper) position (x, y), (2,), m. ``q``: (n,) rad."""

    def tip_jacobian(self, q: ArrayLike) -> _F:
        """Tip Jacobian ∂tip/∂q, (2, n), m/rad. ``q``: (n,) rad."""

    def tip_velocity(self, q: ArrayLike, qd: ArrayLike) -> _F:
        """Tip velocity J(q)·qd, (2,), m/s. ``q``: (n,) rad, ``qd``: (n,) rad/s."""

    def energy(self, q: ArrayLike, qd: ArrayLike) -> tuple[float, float]:
        """(kinetic, potential) energy, J; the potential is zero at the grip height."""

    def linearize(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> tuple[_F, _F]:
        """Exact continuous-time Jacobians of xdot = f(x, u) at (q, qd, tau).

        Returns ``(A, B)``: ``A = ∂f/∂x`` (2n, 2n) and ``B = ∂f/∂u`` (2n, n_actuated), with
        ``x = [q, qd]`` and ``u = tau``; analytic (joint friction included), not finite
        differences.
        """

    def generalized_force(self, q: ArrayLike, link: int, s: float, force: ArrayLike) -> _F:
        """Generalised force (n,), N·m, of a planar force ``force`` (2,) N at ``s`` m along a link.

        ``link`` is 0-based, ``s`` is measured from its proximal joint: ``J_pointᵀ·force``.
        Raises ``ParameterError`` naming ``link`` if ``link ≥ n``.
        """

    # --- model files (rust/python/export.rs) ---

    def to_urdf(self, *, name: str | None = None, bars: Sequence[tuple[float, float]] = ...) -> str:
        """URDF of this robot (Pinocchio ``buildModelFromXML``, Drake, ROS).

        Root link ``world`` (the grip), links ``link1…linkN``, revolute joints ``joint1…jointN``
        about z at the robot's placements (``xyz="x y 0" rpy="0 0 α"``), a massless ``tip`` link
        at ``tip_offset``; inertias about each COM (planar moment on ``izz``, ``ixx = iyy =
        izz``); passive joints ``effort="0"``, actuated ones ``effort`` = their torque limit with
        a ``SimpleTransmission`` (and Drake's ``<drake:rotor_inertia>`` for their armature; URDF
        cannot carry a passive joint's); limits from ``q_min``, ``q_max`` and ``qd_max``,
        ``<dynamics>`` from ``damping`` and ``friction``. URDF has no gravity: set (0, −g, 0)
        m/s² in the simulator.

        Args:
            name: model name (default ``brachiation_<n>link``; letters, digits, ``_-.``).
            bars: (x, y) m in the grip's frame; fixed frames ``grip`` (the origin) and
                ``bar0…`` are written.

        Raises:
            ParameterError: an invalid ``name``.
            NonFiniteError: naming ``bars``.
        """

    def to_mjcf(
        self,
        *,
        timestep: float = 0.001,
        integrator: str = "RK4",
        joint_limits: bool = True,
        name: str | None = None,
        bars: Sequence[tuple[float, float]] = ...,
    ) -> str:
        """MJCF of this robot (MuJoCo ``MjModel.from_xml_string``).

        Bodies at the robot's placements (``pos="x y 0" euler="0 0 α"``) with hinge joints
        ``joint1…jointN`` about z, gravity (0, −g, 0) m/s², one motor ``motor<j>`` (gear 1,
        ctrlrange ± its torque limit) per actuated joint ``j``, so ``data.ctrl`` is ``tau``
        (n_actuated,); each joint's ``damping``, ``frictionloss`` and ``armature`` from the
        robot's ``damping``, ``friction`` (MuJoCo's dry friction, the smooth law's limit) and
        ``armature``; contacts disabled; sites ``grip`` and ``tip`` (at ``tip_offset``); camera
        ``side``.

        Args:
            timestep: integration step, s, > 0.
            integrator: ``"Euler"``, ``"RK4"``, ``"implicit"`` or ``"implicitfast"``.
            joint_limits: write ``q_min``/``q_max`` as joint ranges (MuJoCo limits act only
                outside them).
            name: model name (default ``brachiation_<n>link``).
            bars: (x, y) m in the grip's frame: a site ``bar{k}`` each and a disabled
                ``connect`` equality ``catch{k}`` between the sites ``tip`` and ``bar{k}``;
                a MuJoCo loop closes the gripper with ``data.eq_active[mujoco.mj_name2id(
                model, mujoco.mjtObj.mjOBJ_EQUALITY, "catch0")] = 1``.

        Raises:
            ParameterError: naming ``timestep``, ``integrator`` or ``name``.
            NonFiniteError: naming ``bars``.
        """

    # --- model files read (rust/python/import.rs) ---

    @staticmethod
    def from_urdf(
        source: str | os.PathLike[str], *, tip: str | None = None, link_radius: float | None = None
    ) -> Robot:
        """The planar robot of a URDF (a path, or the XML text itself).

        The chain is the revolute and continuous joints from the world (the root link) to
        ``tip``; the file's joint angles are the robot's angles, so a state logged on the
        robot, or read from Pinocchio or Drake loaded from the same file, is used as it is.

        - **Tip**: ``tip`` names a link (typically a fixed child link, e.g. a hook) whose
          origin is the gripper. Default: the tree's unique leaf; a branched tree (an IMU
          link next to the hook, say) needs ``tip``, and the error lists the leaves.
        - **Plane**: the joint axes, in the world at the zero pose, must be parallel and
          point the same way (an antiparallel axis is refused: flip it and negate its
          angle). The plane is normal to the axis n. Gravity (0, 0, −9.81) m/s² (or the
          (0, −g, 0) this project's ``to_urdf`` records in its header comment) is projected
          into the plane: the plane's −y is along it, x = y × n, the origin is joint 1, and
          ``g`` is its in-plane magnitude. Gravity along the axis is refused.
        - **Zero pose**: every link's frame is the plane's frame moved to its joint
          (``placements[:, 2] = 0``); placements, COMs and the tip are the projected
          differences of the file's points at q = 0.
        - **Folding**: links on fixed joints (sensors, batteries, hooks) add their mass,
          COM and planar inertia (nᵀ R I Rᵀ n plus the parallel-axis term) to their
          parent's; links fixed to the world are ignored. Meshes and all geometry are
          ignored for the dynamics; the capsules run along the bones, radius
          ``link_radius`` (default 0.02 m, the core's ``DEFAULT_LINK_RADIUS``).
        - **Joints**: ``<limit lower upper effort velocity>`` (continuous: ±4π rad, the
          core's ``UNLIMITED_RANGE``; no or non-positive velocity: 15 rad/s),
          ``<dynamics damping friction>``. A joint named in a ``<transmission>`` is actuated
          with its ``effort`` as torque limit, and Drake's ``<drake:rotor_inertia>`` ·
          ``<drake:gear_ratio>`` squared in it is its armature (URDF cannot carry a passive joint's
          armature). A file without transmissions actuates every joint with effort > 0
          except joint 1.

        Args:
            source: path (str or os.PathLike) or XML text (a str starting with ``<``); at
                most 16 MiB (``MAX_FILE_BYTES``), checked before reading.
            tip: name of the link whose origin is the gripper (default: the unique leaf).
            link_radius: capsule radius, m, ≥ 0 (default 0.02).

        Raises:
            ModelFileError: naming the joint or link: malformed XML (with line and column),
                prismatic, floating or planar joints in the chain, a branch off the chain,
                axes that are not parallel, a moving link without ``<inertial>``, a
                non-positive mass, an inertia that is not positive definite or breaks the
                triangle inequality, fewer than two joints, no actuated joint, a ``<mimic>``
                joint, a xacro file, or a file that is too large.
            ParameterError: ``source`` is neither text nor a path, or a bad ``link_radius``.
        """

    @staticmethod
    def from_mjcf(
        source: str | os.PathLike[str], *, tip: str | None = None, link_radius: float | None = None
    ) -> Robot:
        """The planar robot of an MJCF model (a path, or the XML text itself).

        The chain is the hinge joints from the world to ``tip``; the file's joint angles
        are the robot's angles (MuJoCo's ``qpos``, ``qvel`` and, for motors with
        ``gear="1"``, ``ctrl`` are used as they are).

        - **Tip**: ``tip`` names a site or a body whose origin is the gripper. Default:
          the tree's unique leaf body: its one site if it has exactly one, else its origin;
          a branched tree needs ``tip``, and the error lists the leaves.
        - **Plane**, **zero pose** and **folding** as in :meth:`from_urdf`: parallel axes
          pointing the same way, the plane normal to them, ``<option gravity>`` (default
          0 0 −9.81) projected into it as −y, the origin at joint 1, every fixed angle 0.
          Bodies without joints fold into their parent; geoms never enter the dynamics.
        - **Read**: ``<compiler angle>`` (MuJoCo's default is **degree**) for ``euler``,
          ``axisangle`` and ``range``; ``eulerseq``; body ``pos`` and ``quat``,
          ``axisangle``, ``euler``, ``xyaxes`` or ``zaxis``; ``<default>`` classes (nested,
          ``class`` and ``childclass``); joint ``pos axis range limited damping
          frictionloss armature`` (unlimited: ±4π rad; MJCF has no speed limit: 15 rad/s);
          ``<inertial pos quat… mass diaginertia|fullinertia>``, required on every moving
          body (a body MuJoCo would weigh from its geoms is refused: add ``<inertial>``).
        - **Actuators**: ``<motor>`` or ``<general>`` (fixed gain, no bias) on a joint; the
          torque limit is the smallest of ``|gear·gain|·min|ctrlrange|``,
          ``|gear|·min|forcerange|`` and the joint's ``actuatorfrcrange``, whichever are
          limited. A joint without an
          actuator is passive.
        - **Refused**: joint ``stiffness`` or ``ref`` ≠ 0 (they would change what the angles
          mean), several joints in one body, ``<include>``, ``<frame>``, ``<replicate>``,
          ``<attach>``, ``<composite>``, ``<flexcomp>`` (save the expanded model with
          ``mujoco.mj_saveLastXML`` first), other actuator types, ``inertiafromgeom="true"``.

        Args:
            source: path (str or os.PathLike) or XML text (a str starting with ``<``); at
                most 16 MiB (``MAX_FILE_BYTES``), checked before reading.
            tip: name of the site or body whose origin is the gripper.
            link_radius: capsule radius, m, ≥ 0 (default 0.02).

        Raises:
            ModelFileError: naming the joint, body or element: malformed XML (with line and
                column), slide, ball or free joints in the chain, a branch off the chain,
                axes that are not parallel, a missing inertial, a non-positive mass, an
                inertia that is not positive definite or breaks the triangle inequality, an
                unbounded actuator, or one of the refusals above.
            ParameterError: ``source`` is neither text nor a path, or a bad ``link_radius``.
        """

    # --- collision queries (rust/python/collision.rs) ---
    # Link i is the capsule around joint i → joint i+1 with radius ``link_radius``; obstacles
    # are discs. Distances are signed surface-to-surface (m): negative when shapes overlap.
    # ``q`` may be one configuration (n,) or a time-major trajectory (K, n) (one call, GIL
    # released). ``obstacles`` is a sequence of :class:`Obstacle` (anything else raises
    # ``ParameterError`` naming the entry).

    def clearance(self, q: ArrayLike, obstacles: Sequence[Obstacle]) -> Any:
        """Smallest signed distance between any link capsule and any obstacle disc, m.

        ``q`` (n,) → float; ``q`` (K, n) → (K,) array (one call, GIL released). Negative when a
        link overlaps a disc; ``+inf`` for no obstacles. Computed with parry's signed
        capsule–ball contact query.
        """

    def distances(self, q: ArrayLike, obstacles: Sequence[Obstacle]) -> _F:
        """Signed link–obstacle distances, m: ``q`` (n,) → (n, m); ``q`` (K, n) → (K, n, m)."""

    def distances_jacobian(self, q: ArrayLike, obstacles: Sequence[Obstacle]) -> _F:
        """Gradients of :meth:`distances` in ``q`` at one ``q`` (n,): (n, m, n), m/rad.

        Entry ``[i, k, j] = ∂d(link i, obstacle k)/∂q_j`` (the unit vector from the disc's
        centre to the closest axis point, times that point's Jacobian).
        """

    def self_clearance(self, q: ArrayLike) -> Any:
        """Smallest signed distance between non-adjacent link capsules, m.

        The axes' segment–segment distance minus ``2·link_radius`` (CONVENTIONS.md): the
        capsules' surface distance when apart, ``−2·link_radius`` when the axes cross. ``q``
        (n,) → float; (K, n) → (K,). A two-link robot has no non-adjacent pair: ``+inf``.
        """

    def __eq__(self, other: object, /) -> bool: ...
    def __reduce__(self) -> tuple[Any, ...]: ...

FRICTION_SMOOTHING: float
MAX_COORDINATE: float
"""Velocity scale ε of the smooth Coulomb law ``−c·tanh(q̇/ε)``, rad/s."""

def simulate(robot: Robot, x0: ArrayLike, tau: ArrayLike, dt: float) -> _F:
    """RK4 rollout with zero-order-hold torques (the GIL is released while it runs).

    Args:
        robot: the model.
        x0: (2n,) initial state [q, qd], rad and rad/s.
        tau: (K, n_actuated) torques, N·m; row k is held constant over step k.
        dt: step, s, > 0.

    Returns:
        (K + 1, 2n) states, row 0 is ``x0``.
    """

# --- scene (rust/python/scene.rs) --------------------------------------------------------------

@final
class Obstacle:
    """A fixed disc in the swing plane: ``center`` (x, y) m in the grip frame, ``radius`` m > 0.

    Immutable, compared by value, picklable. Raises ``ParameterError`` naming a non-positive
    ``radius``, ``NonFiniteError`` or ``ShapeError`` naming ``center``.
    """

    def __new__(cls, center: ArrayLike, radius: float) -> Obstacle: ...
    @property
    def center(self) -> tuple[float, float]:
        """Centre (x, y), m."""

    @property
    def radius(self) -> float:
        """Radius, m."""

    def __eq__(self, other: object, /) -> bool: ...
    def __reduce__(self) -> tuple[Any, ...]: ...

@final
class FreeBody:
    """A free rigid disc the robot can knock away (the paper's robustness experiment).

    ``center`` (x, y) m, ``radius`` m > 0, ``mass`` kg > 0, ``velocity`` (vx, vy) m/s;
    ``gravity=False`` keeps it floating. Immutable, picklable; a ``ContactModel`` moves a
    copy.
    """

    def __new__(
        cls,
        center: ArrayLike,
        radius: float = 0.05,
        mass: float = 0.4,
        velocity: tuple[float, float] = ...,  # (0.0, 0.0)
        gravity: bool = False,
    ) -> FreeBody: ...
    @property
    def center(self) -> tuple[float, float]:
        """Centre (x, y), m."""

    @property
    def velocity(self) -> tuple[float, float]:
        """Linear velocity (vx, vy), m/s."""

    @property
    def radius(self) -> float:
        """Radius, m."""

    @property
    def mass(self) -> float:
        """Mass, kg."""

    @property
    def gravity(self) -> bool:
        """Whether gravity acts on it."""

    def __reduce__(self) -> tuple[Any, ...]: ...

# --- contact (rust/python/collision.rs) --------------------------------------------------------

@final
class ContactEvent:
    """One resolved impact (impulse model: Newton restitution, Coulomb friction).

    The first participant is the robot ``link`` if the robot is involved, else ``body``; the
    second is ``body`` (hit by the robot), ``other_body`` or ``obstacle``. ``impulse`` is what
    the first exerts on the second; the first receives its negative. Immutable, compared by
    value.

    The constructor takes every field, as the properties give them back (e.g. read from a
    saved run). Exactly one pair is set: ``link``–``body``, ``link``–``obstacle``,
    ``body``–``obstacle`` or ``body``–``other_body``; else ``ParameterError`` naming ``link``.
    ``impulse``, ``point``, ``normal``: (2,) N·s, m, unit; ``t`` s and ``gap`` m finite.
    """

    def __new__(
        cls,
        t: float,
        link: int | None,
        body: int | None,
        obstacle: int | None,
        other_body: int | None,
        impulse: ArrayLike,
        point: ArrayLike,
        normal: ArrayLike,
        gap: float,
    ) -> ContactEvent: ...
    def __eq__(self, other: object, /) -> bool: ...
    @property
    def t(self) -> float:
        """Time of the impact, s (a plant-step boundary, at most one step before touching)."""

    @property
    def link(self) -> int | None:
        """Robot link (0-based: 0 hangs from the grip), or None for body–wall/body–body."""

    @property
    def body(self) -> int | None:
        """Free body index (the first one for body–body contacts), or None for robot–wall."""

    @property
    def obstacle(self) -> int | None:
        """Wall index, or None."""

    @property
    def other_body(self) -> int | None:
        """Second free body of a body–body contact, or None."""

    @property
    def impulse(self) -> _F:
        """(2,) impulse on the second participant, world frame, N·s."""

    @property
    def point(self) -> _F:
        """(2,) point of application, m."""

    @property
    def normal(self) -> _F:
        """(2,) unit normal from the first participant toward the second."""

    @property
    def gap(self) -> float:
        """Signed surface distance when resolved, m (≤ one step's travel; < 0 if overlapping)."""

@final
class BodyTrajectory:
    """History of one free disc, one row per recorded instant (initial state, then each step).

    ``len()`` is the number of samples S. The constructor takes every field, as the
    properties give them back (e.g. read from a saved run): ``position``, ``velocity``
    (S, 2) m, m/s; ``spin`` (S,) rad/s; ``radius`` m and ``mass`` kg > 0. Raises
    ``ShapeError`` or ``ParameterError`` naming the argument.
    """

    def __new__(
        cls, position: ArrayLike, velocity: ArrayLike, spin: ArrayLike, radius: float, mass: float
    ) -> BodyTrajectory: ...
    @property
    def position(self) -> _F:
        """(S, 2) centre, m."""

    @property
    def velocity(self) -> _F:
        """(S, 2) velocity of the centre, m/s."""

    @property
    def spin(self) -> _F:
        """(S,) angular velocity, rad/s (counter-clockwise; only friction changes it)."""

    @property
    def radius(self) -> float:
        """Radius, m."""

    @property
    def mass(self) -> float:
        """Mass, kg."""

    def __len__(self) -> int: ...

@final
class ContactModel:
    """Free discs and fixed walls around a robot, advanced and resolved once per plant step.

    Impacts are velocity-level impulses (not a spring–damper): Newton restitution ``e`` on the
    normal velocity, Coulomb friction ``μ`` bounding the tangential impulse, effective mass
    from the contact Jacobian and the mass matrix (``1/(nᵀJM⁻¹Jᵀn + 1/m)`` for a frictionless
    hit); equal and opposite impulses, so momentum is exchanged exactly; friction is reduced
    on an impact where it would create energy. Detection (parry) is speculative: a pair
    closing its gap within the next step is resolved now, so nothing tunnels at 1 kHz. Walls
    have infinite mass; free discs are uniform (inertia m r²/2) and collide with the robot,
    walls and each other; the chain's self-contact is not modelled.

    Args:
        robot: the (plant) robot.
        bodies: free discs (``FreeBody``), copied.
        obstacles: fixed walls (``Obstacle``).
        restitution: e ∈ [0, 1] (default 0.5).
        friction: μ ≥ 0 (default 0.3).
        restitution_threshold: approach speed, m/s, below which impacts are plastic
            (default 0.01).
        slop: tolerated overlap, m (default 1e-4).
        recovery: fraction ∈ [0, 1] of a deeper overlap removed per step, by moving
            positions, never velocities (default 0.2).
        t0: time of the initial state, s.

    The defaults are the core's ``ContactParams::default()``.

    Raises:
        ParameterError: a bad entry of ``bodies``/``obstacles`` or parameter, named.
    """

    def __new__(
        cls,
        robot: Robot,
        bodies: Sequence[FreeBody] | None = None,
        obstacles: Sequence[Obstacle] | None = None,
        restitution: float = ...,
        friction: float = ...,
        restitution_threshold: float = ...,
        slop: float = ...,
        recovery: float = ...,
        t0: float = 0.0,
    ) -> ContactModel: ...
    def step(self, t: float, x: ArrayLike) -> _F:
        """One plant step: the robot was integrated to ``t`` (s) with state ``x`` (2n,).

        The bodies follow to ``t`` (later than the previous step, else ``ParameterError``
        naming ``t``), impacts are resolved. Returns the new state (2n,).
        """

    def resolve(self, x: ArrayLike, h: float) -> _F:
        """Resolves the impacts now (bodies not moved), looking ``h`` s ahead; new state (2n,)."""

    def rollout(self, x0: ArrayLike, tau: ArrayLike, dt: float) -> _F:
        """Open-loop RK4 with contacts: ``x0`` (2n,), ``tau`` (K, n_actuated) N·m held per step.

        Steps of ``dt`` s → states (K + 1, 2n). GIL released.
        """

    def kinetic_energy(self, x: ArrayLike) -> float:
        """Kinetic energy of the robot at ``x`` (2n,) plus the free bodies (spin included), J."""

    @property
    def time(self) -> float:
        """Time of the bodies' current state, s."""

    @property
    def contacts(self) -> list[ContactEvent]:
        """Every impact so far, in time order (``ContactEvent``)."""

    @property
    def bodies(self) -> list[BodyTrajectory]:
        """Histories of the free bodies (``BodyTrajectory``), one per body."""

    def trajectories(self, length: int | None = None) -> list[BodyTrajectory]:
        """Histories truncated to their first ``length`` samples (``None``: all)."""

    @property
    def spins(self) -> list[float]:
        """Current angular velocity of each free body, rad/s (counter-clockwise)."""

    @property
    def obstacles(self) -> list[Obstacle]:
        """The walls (``Obstacle``)."""

    def body_states(self) -> list[FreeBody]:
        """Current state of each free body as a ``FreeBody`` (spin not included)."""

# --- control (rust/python/control.rs) -----------------------------------------------------------
# The Rust cores of the controllers and the closed loop. The public faces are
# ``brachiation.MPC``/``TVLQR``/``PDFeedforward``/``OpenLoop`` (control.py) and
# ``brachiation.track`` (simulate.py), which document the defaults and resample the plan; the plan
# arrays here are the reference already at the control times: ``t (M+1,)`` s starting at 0 and
# strictly increasing, ``q``, ``qd (M+1, n)``, ``tau (M+1, n−1)``.

class _ControllerCore:
    """``reset``/``step`` and the step counts shared by the five controller cores (one macro in
    control.rs). The core keeps the counts whoever drives it: ``step``, ``ClosedLoop``
    (``brachiation.track``) and the re-planner, which counts across its re-plans."""

    def reset(
        self,
        robot: Robot,
        t: ArrayLike,
        q: ArrayLike,
        qd: ArrayLike,
        tau: ArrayLike,
        t0: float = 0.0,
    ) -> None:
        """Sets the reference from plan arrays at the control rate (``robot``: the chain they
        belong to), GIL released; ``t0``: the caller's clock time (s) of the plan's start.
        Clears the step counts."""

    def step(self, t: float, q: ArrayLike, qd: ArrayLike) -> _F:
        """Torque (n_actuated,) N·m for the measured state ``q``, ``qd`` (n,) at time ``t`` s
        (the
        plan's time).
        """

    def step_with_info(self, t: float, q: ArrayLike, qd: ArrayLike) -> tuple[_F, bool]:
        """``step``, and whether it fell back to the saturated reference torque."""

    def hold_step(self, t: float, q: ArrayLike, qd: ArrayLike) -> _F:
        """The hold after a catch (torque (n_actuated,) N·m for the measured ``q``, ``qd``
        (n,) at the plan's time ``t`` s): a joint PD about the reference at ``t`` (past
        the end: the final pose with the grasp-holding torque) with its torque as
        feedforward, saturated — the law ``track(grasp=)`` applies once the gripper has
        closed. Counted as a step; ``NotResetError`` before any reset.
        """

    def count_passive_step(self) -> None:
        """Counts a step whose torque the caller chose itself (zero torque past the plan's end
        with ``after_end="passive"``): not a fallback."""

    @property
    def steps(self) -> int:
        """Control updates since the last reset (every caller's: ``step``, ``track``, the
        re-planner's loop, which keeps counting across its re-plans)."""
    @property
    def fallbacks(self) -> int:
        """Steps since the last reset whose torque fell back to the saturated reference."""
    @property
    def last_fallback(self) -> bool:
        """Whether the last step fell back."""
    @property
    def reference(self) -> ReferenceCore | None:
        """The reference tracked since the last reset (``None`` before any)."""
    @property
    def current_reference(self) -> tuple[ReferenceCore, float] | None:
        """``(reference, start)``: the reference the controller tracks now and its start,
        s on the plan's clock — a re-planning controller's (the NMPC's) latest, else the
        reset's with start 0 (``None`` before any reset).
        """
    @property
    def t0(self) -> float:
        """The caller's clock time (s) of the reference's start."""
    @property
    def T(self) -> float:
        """The reference's swing time, s; ``NotResetError`` before any reset."""

@final
class ReferenceCore:
    """A plan's reference at the control rate, evaluated at any time: the samples
    interpolated linearly, then the final pose at rest with the grasp-holding torque (the
    core's ``Reference``, as every controller and the runner see it).
    """

    def __new__(
        cls, robot: Robot, t: ArrayLike, q: ArrayLike, qd: ArrayLike, tau: ArrayLike
    ) -> ReferenceCore: ...
    @property
    def duration(self) -> float:
        """Time of the last sample (the swing time T), s."""
    def at(self, t: float) -> tuple[_F, _F, _F, _F]:
        """``(q (n,), qd (n,), tau (n_actuated,), tip (2,))`` at ``t`` s."""

_Weight = float | ArrayLike
"""A cost weight: a scalar (``s·I``), a vector (its diagonal) or a square matrix."""

@final
class MPCSettings:
    """Every option of the MPC, frozen: a wrapper of the core's ``MpcConfig``, which owns the
    defaults and checks every value when the settings are made (the weights' sizes when
    the controller is built). ``blocks``, ``Q``, ``W``, ``R``, ``clearance_steps`` left
    ``None`` take the core's default for the robot (the blocks and clearance steps: their
    defaults for ``horizon``). A weight is a scalar (``s·I``), a vector (the diagonal) or
    a square matrix.

    Raises:
        ParameterError: a value out of range or of the wrong type, naming its field (an
            unknown ``discretization``, ``prediction`` or ``linearize_about`` string too).
        ShapeError: a weight that is not a number, a vector or a matrix of numbers.
        NonFiniteError: a weight holding NaN or inf.
    """

    FIELDS: tuple[tuple[str, str], ...]
    """``(name, kind)`` of every field, in the constructor's order: what the config's ``[mpc]``
    table and the ``--mpc-*`` flags accept (kinds: ``int``, ``float``, ``str``, ``ints``,
    ``weight``, ``obstacles``)."""

    def __new__(
        cls,
        horizon: int = ...,
        dt: float = ...,
        blocks: Sequence[int] | None = None,
        Q: _Weight | None = None,
        W: _Weight | None = None,
        R: _Weight | None = None,
        discretization: str = ...,
        prediction: str = ...,
        linearize_about: str = ...,
        tol: float = ...,
        max_iter: int = ...,
        obstacles: Sequence[Obstacle] = ...,
        clearance_margin: float = ...,
        slack_weight: float = ...,
        clearance_steps: Sequence[int] | None = None,
        activation_distance: float = ...,
        max_clearance_rows: int = ...,
    ) -> MPCSettings: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, Any]]:
        """Pickling: the constructor's keywords (``to_dict``)."""
    def to_dict(self) -> dict[str, Any]:
        """Every field as a dict, as the constructor takes it back
        (``Settings(**s.to_dict())``).
        """
    @property
    def horizon(self) -> int:
        """Prediction steps ``N``."""
    @property
    def dt(self) -> float:
        """Prediction step, s."""
    @property
    def blocks(self) -> list[int] | None:
        """Input block lengths in prediction steps, summing to ``horizon`` (``None``: the core's
        blocking of the horizon).
        """
    @property
    def Q(self) -> float | _F | None:
        """State weight on ``[q − q_d, q̇ − q̇_d]`` (2n, 2n) as given
        (``None``: ``diag(10·I_n, 1·I_n)``).
        """
    @property
    def W(self) -> float | _F | None:
        """Tip weight (2, 2), 1/m², as given (``None``: ``1e6·I₂``)."""
    @property
    def R(self) -> float | _F | None:
        """Input weight (n_actuated, n_actuated) on ``τ − τ_plan``, 1/(N·m)², as given
        (``None``: ``1e-2·I``).
        """
    @property
    def discretization(self) -> str:
        """Discretisation of the prediction model: ``"exact"`` (zero-order hold) or ``"euler"``."""
    @property
    def prediction(self) -> str:
        """Nominal trajectory of the prediction: ``"nonlinear"`` (RK4) or ``"linear"`` (the
        paper's)."""
    @property
    def linearize_about(self) -> str:
        """Linearisation torque: ``"applied"`` (the last applied one) or ``"reference"``."""
    @property
    def tol(self) -> float:
        """Clarabel's gap and feasibility tolerance, in (0, 1)."""
    @property
    def max_iter(self) -> int:
        """Clarabel's iteration cap; beyond it the step falls back."""
    @property
    def obstacles(self) -> list[Obstacle]:
        """Obstacle discs the QP's clearance rows keep clear (empty: the plain QP)."""
    @property
    def clearance_margin(self) -> float:
        """Clearance kept beyond touching, m."""
    @property
    def slack_weight(self) -> float:
        """Cost per metre of clearance violation."""
    @property
    def clearance_steps(self) -> list[int] | None:
        """Prediction steps (1-based) carrying clearance rows (``None``: the ends of the
        horizon's quarters)."""
    @property
    def activation_distance(self) -> float:
        """A link–disc pair gets a row only if its nominal clearance is below this, m."""
    @property
    def max_clearance_rows(self) -> int:
        """Clearance rows in the QP (fixed, so its dimensions never change)."""

@final
class QPSnapshot:
    """The condensed QP of one MPC step, not applied, and Clarabel's solution:
    ``min ½ vᵀ P v + qᵀ v``, ``lb ≤ v ≤ ub`` (``v``: per block, the torque deviations from
    the plan, N·m).
    """

    @property
    def P(self) -> _F:
        """(nv, nv) Hessian."""
    @property
    def q(self) -> _F:
        """(nv,) linear term."""
    @property
    def lb(self) -> _F:
        """(nv,) lower bounds."""
    @property
    def ub(self) -> _F:
        """(nv,) upper bounds."""
    @property
    def x(self) -> _F:
        """(nv,) Clarabel's solution."""
    @property
    def z_upper(self) -> _F:
        """(nv,) duals ≥ 0 of ``v ≤ ub``."""
    @property
    def z_lower(self) -> _F:
        """(nv,) duals ≥ 0 of ``v ≥ lb``."""
    @property
    def status(self) -> str:
        """Clarabel's status, e.g. ``"Solved"``."""
    @property
    def iterations(self) -> int:
        """Clarabel's interior-point iterations."""
    @property
    def clearance_pairs(self) -> list[tuple[int, int, int]]:
        """``(step, link, obstacle)`` of each clearance row in use, R tuples (step 1-based)."""
    @property
    def clearance_A(self) -> _F:
        """(R, nv) coefficients of the clearance rows: the predicted clearance is
        ``clearance_b + clearance_A @ v``, m.
        """
    @property
    def clearance_b(self) -> _F:
        """(R,) predicted clearances at ``v = 0``, margin included, m."""
    @property
    def clearance_nominal(self) -> _F:
        """(R,) clearances ``c(q̄_k)`` of the rows at their nominal configurations, margin
        included, m.
        """
    @property
    def slack(self) -> float:
        """The clearance slack ≥ 0 shared by the rows in Clarabel's solution, m
        (``clearance_b + clearance_A @ v ≥ −slack``).
        """

@final
class MpcCore(_ControllerCore):
    """The linear MPC (``rust/mpc``): linearise at the measured state, discretise, condense
    over the horizon with blocked torque deviations from the plan, solve the box-constrained
    QP with Clarabel, apply the first input. Use ``brachiation.MPC``, which documents the
    defaults.

    Args:
        robot: the model robot the controller predicts with.
        settings: every option (``None``: ``MPCSettings()``).

    Raises:
        ShapeError: a weight of the wrong size for ``robot``.
        ParameterError: a weight that is not symmetric positive semidefinite.
    """

    def __new__(cls, robot: Robot, settings: MPCSettings | None = None) -> MpcCore: ...
    def qp(self, t: float, q: ArrayLike, qd: ArrayLike) -> QPSnapshot:
        """The condensed QP at (t, q, qd) and Clarabel's solution, without applying it."""

    @property
    def settings(self) -> MPCSettings:
        """The settings in effect, every field resolved (blocks and weights included)."""
    @property
    def n_variables(self) -> int:
        """QP variables, ``len(blocks)·(n_actuated)``."""
    @property
    def robot(self) -> Robot:
        """The model robot the controller was built for."""
    @property
    def last_status(self) -> str | None:
        """Clarabel's status of the last step (``None``: it fell back before solving)."""
    @property
    def last_iterations(self) -> int:
        """Clarabel's iterations at the last step."""
    def set_applied(self, tau: ArrayLike) -> None:
        """The torque (n_actuated,) N·m the actuators really applied over the last step: the next
        linearisation is about it.
        """
    @property
    def last_times(self) -> tuple[float, float]:
        """Wall times of the last step, s: (linearise + discretise + condense, QP solve)."""

@final
class NmpcCore(_ControllerCore):
    """The nonlinear MPC (``rust/control/nmpc.rs``): every ``period`` s the rest of the swing is
    re-optimised from the measured state by ``iterations`` box-FDDP iterations of the swing
    problem (real-time iteration, warm from the last solution shifted), and the linear MPC
    tracks the latest solution at every step. Use ``brachiation.NMPC``, which documents the
    defaults.

    Args:
        robot: the model robot.
        target: (2,) the bar, m.
        period: update period, s.
        iterations: DDP iterations per update.
        knot_step: largest knot step at reset, s.
        min_remaining: no update once less of the swing is left, s.
        estimate_time_constant: of the state estimate that starts each update, s (0: the
            measurement itself).
        t_extra: latest end after the plan's, s.
        torque_headroom: fraction of the torque limits the solutions use.
        Q1: (n, n) joint-speed weight (default ``I``).
        R1: (n_actuated, n_actuated) torque weight (default ``10·I``).
        obstacles: sequence of ``Obstacle`` kept clear by the swing problem.
        margin: their clearance, m.
        mpc: the tracking MPC's ``MPCSettings`` (default ``MPCSettings()``).

    Raises:
        ParameterError: a setting out of range, named.
        UnreachableTargetError: a target beyond the chain's reach or inside an obstacle.
        ShapeError: a weight of the wrong size.
    """

    def __new__(
        cls,
        robot: Robot,
        target: ArrayLike,
        *,
        period: float | None = None,
        iterations: int | None = None,
        knot_step: float | None = None,
        min_remaining: float | None = None,
        estimate_time_constant: float | None = None,
        t_extra: float | None = None,
        torque_headroom: float | None = None,
        Q1: ArrayLike | None = None,
        R1: ArrayLike | None = None,
        obstacles: Sequence[Obstacle] | None = None,
        margin: float | None = None,
        mpc: MPCSettings | None = None,
    ) -> NmpcCore: ...
    @property
    def options(self) -> dict[str, Any]:
        """The settings in effect: ``{"target", "period", "iterations", "knot_step",
        "min_remaining", "estimate_time_constant", "t_extra", "torque_headroom", "margin"}``
        (SI units).
        """
    @property
    def mpc_settings(self) -> MPCSettings:
        """The tracking MPC's settings."""
    @property
    def updates(self) -> _F:
        """The updates since the last reset, an array (K, 5): run time (s), wall time (s), the
        adopted solution's largest constraint violation (NaN: not adopted), 1.0 if adopted and
        the swing end after the update (s).
        """
    @property
    def swing_end(self) -> float:
        """End of the latest solution, s on the plan's clock: the NMPC's own swing end (the
        plan's ``T`` until the first update).
        """
    def set_applied(self, tau: ArrayLike) -> None:
        """The torque (n_actuated,) N·m the actuators really applied over the last step: the
        tracking MPC linearises about it and the state estimate predicts with it.
        """
    @property
    def solution(self) -> tuple[float, float, _F, _F]:
        """The latest solution ``(t0, h, xs (N+1, 2n), us (N, n_actuated))``: its start (s, the
        plan's clock), step (s), knots and held torques.
        """
    @property
    def robot(self) -> Robot:
        """The model robot the controller was built for."""

@final
class OpenLoopCore(_ControllerCore):
    """Open-loop replay of the reference torques, whatever the state (Rust core)."""

    def __new__(cls) -> OpenLoopCore: ...

@final
class PdCore(_ControllerCore):
    """PD on the actuated joints plus the planned torque, saturated (Rust core); the passive
    joint gets no feedback.

    Args:
        robot: the model robot.
        kp: proportional gains (1,) (one for every actuated joint) or (n_actuated,), N·m/rad.
        kd: derivative gains (1,) or (n_actuated,), N·m·s/rad.

    Raises:
        ShapeError: gains of another length.
        ParameterError: a gain that is negative or not finite.
    """

    def __new__(cls, robot: Robot, kp: ArrayLike, kd: ArrayLike) -> PdCore: ...
    @property
    def kp(self) -> _F:
        """Proportional gains (n_actuated,), N·m/rad."""
    @property
    def kd(self) -> _F:
        """Derivative gains (n_actuated,), N·m·s/rad."""
    @property
    def robot(self) -> Robot:
        """The model robot the controller was built for."""

@final
class TVLQRSettings:
    """Every option of the TVLQR, frozen: a wrapper of the core's ``TvlqrConfig``, which owns
    the defaults and the validation. Weights left ``None`` take the core's default for the
    robot (``Qf = None``: ``terminal_scale`` stage weights); a weight is a scalar, a
    vector (the diagonal) or a square matrix.

    Raises:
        ParameterError: a negative ``terminal_scale``, an unknown ``discretization``, or a
            value of the wrong type, naming its field.
        ShapeError: a weight that is not a number, a vector or a matrix of numbers.
        NonFiniteError: a weight holding NaN or inf.
    """

    FIELDS: tuple[tuple[str, str], ...]
    """``(name, kind)`` of every field, in the constructor's order (see
    ``MPCSettings.FIELDS``)."""

    def __new__(
        cls,
        Q: _Weight | None = None,
        R: _Weight | None = None,
        W: _Weight | None = None,
        Qf: _Weight | None = None,
        terminal_scale: float = ...,
        discretization: str = ...,
    ) -> TVLQRSettings: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, Any]]:
        """Pickling: the constructor's keywords (``to_dict``)."""
    def to_dict(self) -> dict[str, Any]:
        """Every field as a dict, as the constructor takes it back
        (``Settings(**s.to_dict())``).
        """
    @property
    def Q(self) -> float | _F | None:
        """State weight per grid step (2n, 2n) as given (``None``: ``diag(10·I, I)``)."""
    @property
    def R(self) -> float | _F | None:
        """Input weight per grid step (n_actuated, n_actuated), positive definite
        (``None``: ``1e-2·I``).
        """
    @property
    def W(self) -> float | _F | None:
        """Tip weight (2, 2), 1/m² (``None``: ``1e5·I₂``)."""
    @property
    def Qf(self) -> float | _F | None:
        """Terminal weight (2n, 2n) (``None``: ``terminal_scale`` stage weights at the plan's
        end)."""
    @property
    def terminal_scale(self) -> float:
        """Multiplier of the default terminal weight."""
    @property
    def discretization(self) -> str:
        """Discretisation of each grid step: ``"exact"`` or ``"euler"``."""

@final
class TvlqrCore(_ControllerCore):
    """Time-varying LQR along the reference (Rust core): a discrete Riccati pass at ``reset``
    gives one gain per grid interval.

    Args:
        robot: the model robot.
        settings: every option (``None``: ``TVLQRSettings()``).

    Raises:
        ShapeError: a weight of the wrong size for ``robot``.
        ParameterError: ``R`` not symmetric positive definite, or ``Q``, ``W``, ``Qf`` not
            symmetric positive semidefinite.
    """

    def __new__(cls, robot: Robot, settings: TVLQRSettings | None = None) -> TvlqrCore: ...
    @property
    def settings(self) -> TVLQRSettings:
        """The settings in effect, weights resolved for the robot (``Qf`` stays ``None`` when
        unset)."""
    def gain(self, k: int) -> _F:
        """Gain ``K_k`` (n_actuated, 2n) of grid interval ``k`` of the reference; ``ParameterError``
        past the grid or before ``reset``.
        """
    @property
    def robot(self) -> Robot:
        """The model robot the controller was built for."""

@final
class RunResult:
    """Histories of one closed-loop run (the core ``RunResult``), ``K`` steps of ``dt``."""

    @property
    def t(self) -> _F:
        """(K+1,) times, s."""
    @property
    def q(self) -> _F:
        """(K+1, n) plant joint angles, rad."""
    @property
    def qd(self) -> _F:
        """(K+1, n) plant joint rates, rad/s."""
    @property
    def tau(self) -> _F:
        """(K, n−1) applied torques, N·m; row k held over step k."""
    @property
    def tip(self) -> _F:
        """(K+1, 2) tip positions, m."""
    @property
    def tip_ref(self) -> _F:
        """(K+1, 2) reference tip, m."""
    @property
    def q_ref(self) -> _F:
        """(K+1, n) reference angles, rad."""
    @property
    def qd_ref(self) -> _F:
        """(K+1, n) reference rates, rad/s."""
    @property
    def tau_ref(self) -> _F:
        """(K, n−1) reference torques, N·m."""
    @property
    def solve_times(self) -> _F:
        """(K,) wall time of each controller step, s."""
    @property
    def dt(self) -> float:
        """Control period, s."""
    @property
    def steps(self) -> int:
        """Steps simulated, K (fewer than requested if the run stopped early)."""
    @property
    def energy(self) -> float:
        """Signed actuator work ``Σ_k τ_k·(q_{k+1} − q_k)`` over the actuated joints, J."""
    @property
    def energy_abs(self) -> float:
        """Absolute actuator work ``Σ_k Σ_i |τ_k,i·(q_{k+1,i+1} − q_{k,i+1})|``, J."""
    @property
    def status(self) -> str:
        """``"ok"`` or what went wrong (early stop, fallback count)."""
    @property
    def fallbacks(self) -> int:
        """Steps that fell back to the saturated reference torque."""
    @property
    def failure(self) -> str | None:
        """Why the run stopped early (plant integration failed or diverged), or None."""

_Controller = MpcCore | TvlqrCore | PdCore | OpenLoopCore

@final
class MonitorSettings:
    """Thresholds of the measurement-only event monitor (see ``rust/control/monitor.rs``),
    frozen: a wrapper of the core's ``MonitorSettings``, which owns the defaults and the
    validation.

    Raises:
        ParameterError: a threshold or time that is negative, not finite or not a number.
    """

    FIELDS: tuple[tuple[str, str], ...]
    """``(name, kind)`` of every field, in the constructor's order (see
    ``MPCSettings.FIELDS``)."""

    def __new__(
        cls,
        rate_jump: float = ...,
        tip_deviation: float = ...,
        settle: float = ...,
        min_interval: float = ...,
    ) -> MonitorSettings: ...
    def __getnewargs_ex__(self) -> tuple[tuple[()], dict[str, Any]]:
        """Pickling: the constructor's keywords (``to_dict``)."""
    def to_dict(self) -> dict[str, Any]:
        """Every field as a dict, as the constructor takes it back
        (``Settings(**s.to_dict())``).
        """
    @property
    def rate_jump(self) -> float:
        """Largest joint-rate prediction error tolerated, rad/s."""
    @property
    def tip_deviation(self) -> float:
        """Largest tip deviation from the reference tolerated, m."""
    @property
    def settle(self) -> float:
        """Delay between the first threshold crossing and firing, s."""
    @property
    def min_interval(self) -> float:
        """Quiet time after firing, s."""

@final
class Trigger:
    """Why the monitor fired: run time ``t`` of the measurement it fired on, ``t_detect`` of
    the first threshold crossing, ``reason`` (``"rate_jump"`` or ``"tip_deviation"``) and
    the signal ``value`` (rad/s or m).
    """

    @property
    def t(self) -> float:
        """Time of the measurement it fired on, s."""
    @property
    def t_detect(self) -> float:
        """First threshold crossing, s."""
    @property
    def reason(self) -> str:
        """``"rate_jump"`` or ``"tip_deviation"``."""
    @property
    def value(self) -> float:
        """The signal at detection, rad/s or m."""

@final
class Monitor:
    """The measurement-only event monitor: the model's one-step prediction against the
    measured rates, and the tip's deviation from the reference. Call
    ``update(t, q, qd, applied, tip_ref)`` per control step on a real robot or another
    simulator; ``ClosedLoop.advance`` calls it inside the loop.

    Args:
        robot: the model robot that predicts the rates.
        settings: the thresholds (``None``: ``MonitorSettings()``).
    """

    def __new__(cls, robot: Robot, settings: MonitorSettings | None = None) -> Monitor: ...
    def update(
        self, t: float, q: ArrayLike, qd: ArrayLike, applied: ArrayLike, tip_ref: ArrayLike
    ) -> Trigger | None:
        """Feeds one measurement (``q``, ``qd`` (n,) rad, rad/s at ``t`` s), the torque
        ``applied`` (n_actuated,) N·m from ``t`` on, and the reference tip (2,) m at ``t``;
        returns a
        ``Trigger`` when the monitor fires, else ``None``.
        """
    def reset(self) -> None:
        """Forgets the previous measurement and any armed event."""
    @property
    def last_signals(self) -> tuple[float, float]:
        """``(prediction error rad/s, tip deviation m)`` of the last update."""
    @property
    def settings(self) -> MonitorSettings:
        """The thresholds in use."""

@final
class ClosedLoop:
    """The closed loop in pieces (``rust/control/runner.rs``): ``advance`` until a step or an
    event, ``switch_reference`` to a new plan, ``predict`` from a measurement, ``finish``
    for the histories (as ``run_closed_loop`` returns them).
    """

    def __new__(
        cls,
        plant: Robot,
        controller: _Controller,
        t: ArrayLike,
        q: ArrayLike,
        qd: ArrayLike,
        tau: ArrayLike,
        dt: float,
        steps: int,
        noise_q: float = 0.0,
        noise_qd: float = 0.0,
        delay: int = 0,
        pushes: Sequence[tuple[float, int, float, float, float, float | None]] = ...,
        seed: int = 0,
        *,
        encoder_counts: int | None = None,
        velocity_taps: Sequence[float] = ...,
        imu: tuple[float, float, float, float] | None = None,
        actuators: tuple[float, float, float] | None = None,
        control_every: int | None = None,
        compensation: tuple[Robot, int, float, float] | None = None,
        pulses: Sequence[tuple[float, float, int, float]] = ...,
    ) -> ClosedLoop: ...
    def advance(
        self,
        controller: _Controller,
        until: int,
        contact: ContactModel | None = None,
        monitor: Monitor | None = None,
        grasp: Grasp | None = None,
    ) -> Trigger | str | None:
        """Simulates up to step ``until`` (GIL released); returns ``None`` when it got there, a
        ``Trigger`` when ``monitor`` fired, or the string ``"failed"`` when the plant failed.
        ``contact`` and ``grasp`` are the plant hooks (contacts first).
        """
    def switch_reference(
        self,
        controller: _Controller,
        t: ArrayLike,
        q: ArrayLike,
        qd: ArrayLike,
        tau: ArrayLike,
        t_origin: float,
    ) -> None:
        """Tracks the plan ``(t, q, qd, tau)`` from the next step on; its time 0 is run time
        ``t_origin`` s (≤ now). The controller is reset on it (its step counts carry on).
        """
    def predict(
        self,
        model: Robot,
        controller: _Controller,
        q: ArrayLike,
        qd: ArrayLike,
        t0: float,
        steps: int,
    ) -> tuple[_F, _F]:
        """Predicts the state ``steps`` control periods after run time ``t0`` from the measured
        ``q``, ``qd`` (n,): the robot ``model`` in closed loop with a duplicate of
        ``controller`` tracking the current reference (the core's ``predict_closed_loop``).
        Returns ``(q, qd)``.
        """
    def last_measurement(self) -> tuple[_F, _F]:
        """The measurement the controller saw at the last step: ``(q, qd)`` (n,) each."""
    @property
    def time(self) -> float:
        """Run time now, s."""
    @property
    def step_index(self) -> int:
        """Control steps simulated so far."""
    def finish(self) -> RunResult:
        """Ends the run: its histories (as ``run_closed_loop`` returns them). Every call after it
        (a second ``finish`` included) raises ``StateError``.
        """

# --- grasp (rust/python/grasp.rs) ---------------------------------------------------------------

@final
class Bar:
    """A bar in the frame of the current grip (m) with the gripper's capture criterion: the tip
    within ``capture_radius`` (m) and slower than ``capture_speed`` (m/s).

    Defaults: 0.02 m (the paper's 2 cm final-position tolerance) and 0.2 m/s, the core's
    ``Bar::CAPTURE_RADIUS`` and ``Bar::CAPTURE_SPEED``. Immutable, compared by value,
    hashable. Raises ``NonFiniteError`` naming ``position`` or ``ParameterError`` naming a
    non-positive radius or speed.
    """

    def __new__(
        cls,
        position: ArrayLike,
        capture_radius: float = ...,
        capture_speed: float = ...,
    ) -> Bar: ...
    @property
    def position(self) -> tuple[float, float]:
        """Bar position (x, y), m."""
    @property
    def capture_radius(self) -> float:
        """Largest tip–bar distance at which the gripper closes, m."""
    @property
    def capture_speed(self) -> float:
        """Largest tip speed at which the gripper keeps the bar, m/s."""
    def __eq__(self, value: object, /) -> bool: ...
    def __hash__(self) -> int: ...

@final
class Grasp:
    """The grasp hook of one run: closes on ``bar`` at the first plant step at or after
    ``armed_from`` s where the criterion holds, then keeps the tip on it.

    Pass it to ``ClosedLoop.advance``; read the outcome back after the run. Raises
    ``NonFiniteError`` naming ``armed_from``.
    """

    def __new__(cls, bar: Bar, armed_from: float = 0.0) -> Grasp: ...
    @property
    def caught(self) -> bool:
        """Whether the gripper closed on the bar."""
    @property
    def capture(self) -> tuple[float, float, float, float] | None:
        """``(t s, distance m, speed m/s, energy_lost J)`` of the catch, or None."""
    @property
    def closest(self) -> tuple[float, float, float]:
        """Closest approach before the catch (the whole run on a miss): ``(distance m, t s,
        speed m/s)``; the distance is inf if the gripper was never armed.
        """
    @property
    def max_drift(self) -> float:
        """Largest tip–bar distance after the catch (a plant step's, before the projection), m."""
    @property
    def reason(self) -> str | None:
        """Why the gripper did not close, or None after a catch."""

# --- swing optimal control (rust/python/ocp.rs) ------------------------------------------------

@final
class SwingSolver:
    """The remaining swing as a constrained optimal-control problem, solved in Rust by box-FDDP
    inside an augmented Lagrangian (the Rust core's ``ocp`` module documents the method).

    Cost ``Σ_{k=0}^{N} qd_kᵀ Q1 qd_k + Σ_{k=0}^{N−1} tau_kᵀ R1 tau_k`` (``tau_N = 0``) on the
    knots of ``x_{k+1} = RK4(x_k, tau_k, h)`` (the plant's integrator), ``h = T/N``, with the
    torque box, the robot's joint position and speed bounds and the clearance
    ``≥ margin`` to every obstacle at every knot, and the tip on ``target`` at zero tip speed.
    Derivatives are analytic (chain rule through the RK4 stages), never finite differences.

    Keep one instance per control loop: its buffers are reused when the problem's size
    repeats. ``solve`` releases the GIL while it runs.
    """

    def __new__(cls) -> SwingSolver: ...
    def solve(
        self,
        robot: Robot,
        x0: ArrayLike,
        target: ArrayLike,
        knots: int,
        T: float | None = None,
        *,
        T_bounds: tuple[float, float] | None = None,
        obstacles: Sequence[Obstacle] | None = None,
        margin: float = ...,
        Q1: ArrayLike | None = None,
        R1: ArrayLike | None = None,
        torque_limits: ArrayLike | None = None,
        warm_xs: ArrayLike | None = None,
        warm_us: ArrayLike | None = None,
        approach: tuple[float, float] | None = None,
        tol_constraint: float = 1e-6,
        max_iterations: int = 500,
    ) -> SwingSolution:
        """Solves the swing from ``x0`` to ``target``.

        Args:
            robot: the model.
            x0: (2n,) start state [q, qd], rad and rad/s (within the robot's bounds).
            target: (2,) the bar, m.
            knots: number of steps N ≥ 2.
            T: swing time, s (> 0); with ``T_bounds`` the initial guess of a free one
                (default: the bounds' midpoint).
            T_bounds: ``(T_min, T_max)`` s for a free swing time (the step ``T/N`` is a
                decision variable of the DDP).
            obstacles: sequence of ``Obstacle``.
            margin: clearance kept from every obstacle, m (≥ 0).
            Q1: (n, n) joint-speed weight (default ``I``).
            R1: (n_actuated, n_actuated) torque weight (default ``10·I``).
            torque_limits: (n_actuated,) N·m, each within the robot's limit (default: those).
            warm_xs: (N + 1, 2n) warm-start states (e.g. the rest of the current plan); its
                first row is replaced by ``x0``. Needs ``warm_us``.
            warm_us: (N, n_actuated) warm-start torques, N·m.
            approach: ``None``, or ``(duration, speed)`` (s, m/s): at the knots of the last
                ``duration`` before the final one the tip moves at most at ``speed``; the knots
                are counted on the initial step ``T/N`` (the ``Planner``'s ``approach``).
            tol_constraint: largest constraint violation of a converged solution.
            max_iterations: DDP iterations at most.

        Returns:
            a ``SwingSolution``; its ``status`` is ``"converged"``, ``"iteration_limit"`` or
            ``"infeasible"`` (a solve that does not converge is returned, not raised).

        Raises ``ShapeError``, ``NonFiniteError`` or ``ParameterError`` (all ``ValueError``)
        naming the bad argument: wrong shapes, NaN, ``T_min > T_max``, no torque at all, a
        start outside the bounds; ``UnreachableTargetError`` (a ``ParameterError``) for a target
        beyond the chain's reach or inside an obstacle.
        """

@final
class SwingSolution:
    """The result of :meth:`SwingSolver.solve`."""

    @property
    def xs(self) -> _F:
        """(N + 1, 2n) states [q, qd] at the knots, rad and rad/s."""
    @property
    def us(self) -> _F:
        """(N, n_actuated) torques, N·m; row k is held over step k."""
    @property
    def T(self) -> float:
        """Swing time, s (the one found, for a free time)."""
    @property
    def cost(self) -> float:
        """The problem's cost (no penalty terms)."""
    @property
    def iterations(self) -> int:
        """DDP iterations (backward and forward passes), over all outer iterations."""
    @property
    def outer_iterations(self) -> int:
        """Augmented-Lagrangian outer iterations."""
    @property
    def max_violation(self) -> float:
        """Largest constraint violation (m, m/s, rad, rad/s alike)."""
    @property
    def status(self) -> str:
        """``"converged"``, ``"iteration_limit"`` or ``"infeasible"``."""
