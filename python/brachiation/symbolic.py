"""Symbolic (CasADi) dynamics and kinematics of a general planar brachiation robot.

The second implementation of the one dynamics specification (the first is the Rust core,
``rust/dynamics/``); ``tests/test_symbolic.py`` asserts that both agree to 1e-10 at random
states, so the planner can never optimise a model other than the one the simulator runs.

Coordinates as in CONVENTIONS.md: joint angles relative, counter-clockwise positive; link ``i``'s
frame has the absolute angle ``Σ_{k≤i} (α_k + q_k)`` (``α`` the fixed placement angles; zero for
the paper's rods, where ``q1`` is then absolute from +x). Link ``i``'s *bone* ``b_i`` runs from
its joint to the next joint (the last link's to the tip), and its first moment is
``G_i = m_i c_i + (Σ_{k>i} m_k) b_i`` (vectors in the link frame). With the bone and moment
angles ``ψ_i = Σ_{k≤i} q_k + o_i`` and ``χ_i = Σ_{k≤i} q_k + o'_i`` (constant offsets), the
Lagrangian of the chain is compact:

    M_θ[i][j] = h_ij cos(ψ_i − χ_j)  (i < j),   h_ii = m_i|c_i|² + I_i + |b_i|² Σ_{k>i} m_k,
    h_ij = |b_i| |G_j|,   b_θ,i = Σ_{j≠i} h_ij sin φ_ij θ̇_j² + g |G_i| cos χ_i,

with ``φ_ij = ψ_i − χ_j`` for ``i < j`` and ``χ_i − ψ_j`` for ``i > j``, the armature added as
``S⁻ᵀ diag(a) S⁻¹`` (tridiagonal), and ``M = Sᵀ M_θ S``, ``C q̇ + G = Sᵀ b_θ``, ``Bτ`` mapped by
``S⁻ᵀ`` (``S`` lower-triangular ones). Every function accepts CasADi ``SX``/``MX``/``DM`` or plain
numbers; vectors are column vectors of length n (``q``, ``qd``, ``qdd``) or n_actuated
(``tau``); points are 2-vectors (m).
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from brachiation import _core
from brachiation.chain import actuated_joints, geometry
from brachiation.errors import ShapeError


def _col(x, length: int, name: str):
    """A CasADi column of `length` entries from a symbol, DM, list or ndarray."""
    if isinstance(x, (ca.SX, ca.MX, ca.DM)):
        if x.numel() != length:
            raise ShapeError(f"`{name}` must have {length} entries, got {x.numel()}")
        return ca.reshape(x, length, 1)
    arr = np.asarray(x, dtype=float).reshape(-1)
    if arr.size != length:
        raise ShapeError(f"`{name}` must have {length} entries, got {arr.size}")
    return ca.DM(arr)


class SymbolicRobot:
    """CasADi mirror of a :class:`brachiation.Robot` (same parameters, same equations).

    Built from the robot's public parameters only (placements, tip offset, masses, COMs,
    planar inertias about the COM, armature, actuated joints, gravity), so it shares no code
    with the Rust core.
    """

    def __init__(self, robot):
        self.robot = robot
        self.n = n = int(robot.n)
        self.masses = m = np.asarray(robot.masses, dtype=float)
        coms = np.asarray(robot.coms, dtype=float).reshape(n, 2)
        self.inertias = inertia = np.asarray(robot.inertias, dtype=float)
        armature = np.asarray(robot.armature, dtype=float)
        self.g = float(robot.g)
        self.actuated = actuated_joints(robot)
        self.n_actuated = self.actuated.size
        geo = geometry(robot)
        bones = geo.bones
        distal = np.array([m[i + 1 :].sum() for i in range(n)])
        #: Bone lengths |b_i| (m) and first-moment magnitudes |G_i| (kg·m).
        self.lengths = geo.lengths
        self.first_moments = geo.first_moments
        self.bone_offsets = geo.bone_offsets
        self.moment_offsets = geo.moment_offsets
        h = np.empty((n, n))
        for i in range(n):
            h[i, i] = m[i] * coms[i] @ coms[i] + inertia[i] + bones[i] @ bones[i] * distal[i]
            h[i, i] += armature[i] + (armature[i + 1] if i + 1 < n else 0.0)
            for j in range(i + 1, n):
                h[i, j] = h[j, i] = self.lengths[i] * self.first_moments[j]
        self.coupling = h
        #: Armature's constant off-diagonal of M_θ: M_θ[i][i+1] += −armature[i+1].
        self.armature_coupling = -armature[1:]
        # Joint friction (default 0): −b q̇ − c tanh(q̇/ε), ε from the core (one place).
        self.damping = np.asarray(getattr(robot, "damping", np.zeros(n)), dtype=float)
        self.friction = np.asarray(getattr(robot, "friction", np.zeros(n)), dtype=float)
        self.has_friction = bool(np.any(self.damping) or np.any(self.friction))

    # ----------------------------------------------------------------------------- kinematics
    def absolute_angles(self, q):
        """``Σ_{k≤i} q_k`` (n,): the running joint-angle sums, rad (the link frames' absolute
        angles up to the constant placement angles)."""
        q = _col(q, self.n, "q")
        return ca.cumsum(q)

    def bone_angles(self, q):
        """ψ (n,): the absolute angle of every bone (joint → next joint or tip), rad."""
        return self.absolute_angles(q) + ca.DM(self.bone_offsets)

    def _moment_angles(self, q):
        return self.absolute_angles(q) + ca.DM(self.moment_offsets)

    def joint_positions(self, q):
        """Points ``[grip, joint 2, …, tip]`` as a 2×(n+1) matrix, m."""
        psi = self.bone_angles(q)
        pts = [ca.DM.zeros(2, 1)]
        x = y = 0
        for i in range(self.n):
            x = x + self.lengths[i] * ca.cos(psi[i])
            y = y + self.lengths[i] * ca.sin(psi[i])
            pts.append(ca.vertcat(x, y))
        return ca.horzcat(*pts)

    def tip(self, q):
        """Tip (swinging gripper) position (2,), m."""
        return self.joint_positions(q)[:, self.n]

    def tip_jacobian(self, q):
        """∂tip/∂q (2×n), m/rad, closed form: column j sums the bones j…n."""
        psi = self.bone_angles(q)
        jx = [-self.lengths[i] * ca.sin(psi[i]) for i in range(self.n)]
        jy = [self.lengths[i] * ca.cos(psi[i]) for i in range(self.n)]
        cols = []
        for j in range(self.n):
            cols.append(ca.vertcat(sum(jx[j:]), sum(jy[j:])))
        return ca.horzcat(*cols)

    def tip_velocity(self, q, qd):
        """Tip velocity J(q)·q̇ (2,), m/s."""
        return ca.mtimes(self.tip_jacobian(q), _col(qd, self.n, "qd"))

    # ------------------------------------------------------------------------------- dynamics
    def _phase(self, psi, chi, i, j):
        """φ_ij: ψ_i − χ_j for i < j, χ_i − ψ_j for i > j (so φ_ji = −φ_ij)."""
        return psi[i] - chi[j] if i < j else chi[i] - psi[j]

    def _mass_theta(self, q):
        n, h = self.n, self.coupling
        psi, chi = self.bone_angles(q), self._moment_angles(q)
        rows = []
        for i in range(n):
            row = []
            for j in range(n):
                if i == j:
                    row.append(h[i, i])
                    continue
                v = h[i, j] * ca.cos(self._phase(psi, chi, min(i, j), max(i, j)))
                if abs(i - j) == 1:
                    v = v + self.armature_coupling[min(i, j)]
                row.append(v)
            rows.append(ca.horzcat(*row))
        return ca.vertcat(*rows)

    def _bias_theta(self, q, thd):
        n, h = self.n, self.coupling
        psi, chi = self.bone_angles(q), self._moment_angles(q)
        out = []
        for i in range(n):
            b = self.g * self.first_moments[i] * ca.cos(chi[i])
            for j in range(n):
                if j != i:
                    b = b + h[i, j] * ca.sin(self._phase(psi, chi, i, j)) * thd[j] ** 2
            out.append(b)
        return ca.vertcat(*out)

    @staticmethod
    def _suffix_sum(v):
        """Sᵀ v (maps θ-space forces to the paper's coordinates)."""
        n = v.shape[0]
        return ca.vertcat(*[sum(v[k] for k in range(i, n)) for i in range(n)])

    def mass_matrix(self, q):
        """M(q) (n×n) in the paper's coordinates, kg·m²."""
        s = np.tril(np.ones((self.n, self.n)))
        return ca.mtimes(ca.mtimes(s.T, self._mass_theta(q)), s)

    def bias(self, q, qd):
        """C(q, q̇) q̇ + G(q) (n,), N·m."""
        thd = ca.cumsum(_col(qd, self.n, "qd"))
        return self._suffix_sum(self._bias_theta(q, thd))

    def gravity(self, q):
        """G(q) = ∂V/∂q (n,), N·m."""
        return self._suffix_sum(self._bias_theta(q, ca.DM.zeros(self.n, 1)))

    def actuation(self, tau):
        """Bτ (n,): the actuated torques (n_actuated,) spread over the joints, N·m."""
        tau = _col(tau, self.n_actuated, "tau")
        u = [0] * self.n
        for k, j in enumerate(self.actuated):
            u[int(j)] = tau[k]
        return u

    def _actuation_theta(self, tau):
        """S⁻ᵀ B τ: the actuated torques as θ-space forces, (S⁻ᵀu)_i = u_i − u_{i+1}."""
        n = self.n
        u = self.actuation(tau)
        return ca.vertcat(*[u[i] - (u[i + 1] if i + 1 < n else 0) for i in range(n)])

    def joint_friction(self, qd):
        """Joint friction generalised force ``−b∘q̇ − c∘tanh(q̇/ε)`` (n,), N·m (zero by default;
        ε = ``_core.FRICTION_SMOOTHING`` rad/s)."""
        qd = _col(qd, self.n, "qd")
        eps = _core.FRICTION_SMOOTHING
        return ca.vertcat(
            *[
                -float(self.damping[i]) * qd[i] - float(self.friction[i]) * ca.tanh(qd[i] / eps)
                for i in range(self.n)
            ]
        )

    def _friction_theta(self, qd):
        """S⁻ᵀ f_friction(q̇), or 0 without friction."""
        if not self.has_friction:
            return 0
        f = self.joint_friction(qd)
        n = self.n
        return ca.vertcat(*[f[i] - (f[i + 1] if i + 1 < n else 0) for i in range(n)])

    def forward_dynamics(self, q, qd, tau):
        """q̈ = M⁻¹(Bτ + f_friction(q̇) − C q̇ − G) (n,), rad/s², by a symbolic LDLᵀ solve in
        θ-space.

        ``M_θ`` is symmetric positive definite for positive inertias, so the unpivoted LDLᵀ
        factorisation is exact and keeps the expression graph small (O(n³) nodes).
        """
        n = self.n
        thd = ca.cumsum(_col(qd, n, "qd"))
        a = self._mass_theta(q)
        rhs = self._actuation_theta(tau) + self._friction_theta(qd) - self._bias_theta(q, thd)
        thdd = ldl_solve(a, rhs)
        return ca.vertcat(thdd[0], *[thdd[i] - thdd[i - 1] for i in range(1, n)])

    def dynamics_residual(self, q, qd, qdd, tau):
        """``M_θ θ̈ + b_θ − S⁻ᵀ(Bτ + f_friction)`` (n,), N·m: zero iff ``qdd`` is the forward
        dynamics.

        Equals ``S⁻ᵀ (M q̈ + C q̇ + G − Bτ)`` with ``S⁻ᵀ`` invertible, so it is an implicit form of
        the equations of motion that avoids the symbolic solve (a far smaller expression).
        """
        n = self.n
        thd = ca.cumsum(_col(qd, n, "qd"))
        thdd = ca.cumsum(_col(qdd, n, "qdd"))
        return (
            ca.mtimes(self._mass_theta(q), thdd)
            + self._bias_theta(q, thd)
            - self._actuation_theta(tau)
            - self._friction_theta(qd)
        )

    def inverse_dynamics(self, q, qd, qdd):
        """M q̈ + C q̇ + G − f_friction (n,), N·m; entry 0 is zero iff ``qdd`` needs no torque at
        the grip."""
        out = ca.mtimes(self.mass_matrix(q), _col(qdd, self.n, "qdd")) + self.bias(q, qd)
        return out - self.joint_friction(qd) if self.has_friction else out

    def energy(self, q, qd):
        """(kinetic, potential) energy, J; potential zero at the grip height."""
        thd = ca.cumsum(_col(qd, self.n, "qd"))
        kin = 0.5 * ca.mtimes(ca.mtimes(thd.T, self._mass_theta(q)), thd)
        chi = self._moment_angles(q)
        pot = sum(self.g * self.first_moments[i] * ca.sin(chi[i]) for i in range(self.n))
        return kin, pot

    # ------------------------------------------------------------------------------ functions
    def functions(self) -> dict[str, ca.Function]:
        """Numeric ``casadi.Function`` objects (SX) of the quantities above, for tests and tools."""
        n = self.n
        q = ca.SX.sym("q", n)
        qd = ca.SX.sym("qd", n)
        qdd = ca.SX.sym("qdd", n)
        tau = ca.SX.sym("tau", self.n_actuated)
        kin, pot = self.energy(q, qd)
        return {
            "mass_matrix": ca.Function("mass_matrix", [q], [self.mass_matrix(q)]),
            "bias": ca.Function("bias", [q, qd], [self.bias(q, qd)]),
            "gravity": ca.Function("gravity", [q], [self.gravity(q)]),
            "forward_dynamics": ca.Function(
                "forward_dynamics", [q, qd, tau], [self.forward_dynamics(q, qd, tau)]
            ),
            "inverse_dynamics": ca.Function(
                "inverse_dynamics", [q, qd, qdd], [self.inverse_dynamics(q, qd, qdd)]
            ),
            "joint_positions": ca.Function("joint_positions", [q], [self.joint_positions(q)]),
            "tip": ca.Function("tip", [q], [self.tip(q)]),
            "tip_jacobian": ca.Function("tip_jacobian", [q], [self.tip_jacobian(q)]),
            "tip_velocity": ca.Function("tip_velocity", [q, qd], [self.tip_velocity(q, qd)]),
            "energy": ca.Function("energy", [q, qd], [kin, pot]),
        }


def ldl_solve(a, b):
    """Solve ``a x = b`` for a symmetric positive definite ``a`` (k×k) by unpivoted LDLᵀ."""
    k = a.shape[0]
    lo = [[None] * k for _ in range(k)]
    d = [None] * k
    for j in range(k):
        dj = a[j, j] - sum(lo[j][p] ** 2 * d[p] for p in range(j))
        d[j] = dj
        for i in range(j + 1, k):
            lo[i][j] = (a[i, j] - sum(lo[i][p] * lo[j][p] * d[p] for p in range(j))) / dj
    y = [None] * k
    for i in range(k):
        y[i] = b[i] - sum(lo[i][p] * y[p] for p in range(i))
    x = [None] * k
    for i in reversed(range(k)):
        x[i] = y[i] / d[i] - sum(lo[p][i] * x[p] for p in range(i + 1, k))
    return ca.vertcat(*x)


# ------------------------------------------------------------------------------- distances
def segment_point_distance_sq(a, b, p, length_sq=None):
    """Exact squared distance (m²) from point ``p`` to the segment ``a→b`` (2-vectors).

    ``d² = |p − a − t* (b − a)|²`` with ``t* = clamp(((p − a)·(b − a)) / |b − a|², 0, 1)``. The
    squared distance to a convex set is continuously differentiable with a Lipschitz gradient
    (the clamp's kinks cancel: at ``t* ∈ {0, 1}`` the perpendicular and the endpoint branches
    have equal value and gradient), so Newton-type solvers handle it as a smooth constraint;
    no sphere sampling is involved. ``length_sq`` may pass a known ``|b − a|²`` (a link's
    constant ``L²``), which removes the division from the expression.
    """
    v = b - a
    w = p - a
    den = ca.dot(v, v) if length_sq is None else length_sq
    t = ca.fmin(ca.fmax(ca.dot(w, v) / den, 0), 1)
    r = w - t * v
    return ca.dot(r, r)


def segment_point_distance(a, b, p, length_sq=None):
    """Exact distance (m) from ``p`` to the segment ``a→b`` (see ``segment_point_distance_sq``)."""
    return ca.sqrt(segment_point_distance_sq(a, b, p, length_sq))


def segment_segment_distance_sq_terms(a, b, c, d, len_ab_sq=None, len_cd_sq=None):
    """The four endpoint-to-segment squared distances (m²) of segments ``a→b`` and ``c→d``.

    For two planar segments that do not cross, their distance is the least of these four
    (the closest pair always involves an endpoint), so requiring each term ≥ d_min² is an exact
    and C¹ formulation of ``distance ≥ d_min`` away from crossings; a crossing needs an
    endpoint to pass through the other segment first, which the same constraints forbid.
    """
    return [
        segment_point_distance_sq(c, d, a, len_cd_sq),
        segment_point_distance_sq(c, d, b, len_cd_sq),
        segment_point_distance_sq(a, b, c, len_ab_sq),
        segment_point_distance_sq(a, b, d, len_ab_sq),
    ]


def segment_segment_distance(a, b, c, d):
    """Exact distance (m) between two planar segments, zero if they cross (not smooth there)."""

    def cross(u, v):
        return u[0] * v[1] - u[1] * v[0]

    terms = segment_segment_distance_sq_terms(a, b, c, d)
    dmin = ca.sqrt(ca.fmin(ca.fmin(terms[0], terms[1]), ca.fmin(terms[2], terms[3])))
    # Proper crossing: c and d on opposite sides of a→b and a, b on opposite sides of c→d.
    s1 = cross(b - a, c - a) * cross(b - a, d - a)
    s2 = cross(d - c, a - c) * cross(d - c, b - c)
    crossing = ca.logic_and(s1 < 0, s2 < 0)
    return ca.if_else(crossing, 0, dmin)
