//! Robot parameters: a general planar serial chain of `n ≥ 2` rigid links hanging from a grip.
//!
//! Conventions (see `shared/CONVENTIONS.md`, and the model guide): joint `i` carries link `i`.
//! Its placement in the parent's frame (link `i−1`, or the plane for joint 1) is a point
//! `(x, y)` and a fixed angle `α_i`; link `i`'s frame is that placement rotated by `q_i`, so
//! its absolute angle is `θ_i = Σ_{k≤i} (α_k + q_k)`. Each link has its mass, its COM `(x, y)`
//! in its own frame and its planar inertia about the COM; each joint its armature, damping,
//! friction, limits and whether it is actuated. The tip (the swinging gripper) is a point in
//! the last link's frame. Gravity acts along −y of the plane; the plane's origin is the grip.
//!
//! The paper's rods are the special case: placements `(L_{i−1}, 0, 0)`, COMs `(c_i, 0)`, tip
//! `(L_n, 0)`, joint 1 passive.
//!
//! Why this parametrisation is cheap: a link's geometry enters the kinematics only through its
//! *bone*, the vector from its joint to the next joint (or to the tip), and its dynamics only
//! through its bone and its first moment `m_i c_i + (Σ_{k>i} m_k) bone_i`. With both written
//! as a length and an angle in the link frame, the mass matrix keeps the rods' closed form
//! `M_θ[i][j] = h_ij cos(θ_i − θ_j + δ_ij)`, only with constant phase offsets.
//!
//! Over 600 lines, one concern: the chain's parameters, their validation with a message per
//! field, and the derived quantities every other module reads (bones, reach, limits).

use crate::error::{Error, Result};

/// Standard gravity, m/s², acting along −y.
pub const GRAVITY: f64 = 9.81;
/// Largest coordinate or length a scene may hold, m: beyond it nothing is a physical
/// brachiation scene, and the distance queries lose every digit (an obstacle at 1e160 m made
/// parry's clamp panic on a NaN bound). Obstacles, bars, placements, tip offsets and the link
/// radius are checked against it.
pub const MAX_COORDINATE: f64 = 1e6;

/// Default capsule radius of every link, m (CONVENTIONS.md).
pub const DEFAULT_LINK_RADIUS: f64 = 0.02;
/// Default symmetric actuator limit, N·m (CONVENTIONS.md: ±5 N·m on joints 2…n).
pub const DEFAULT_TORQUE_LIMIT: f64 = 5.0;
/// Default range of `q1`, rad (CONVENTIONS.md: `q1 ∈ [−3π/2, π/2]`).
pub const DEFAULT_Q1_RANGE: (f64, f64) = (-1.5 * std::f64::consts::PI, std::f64::consts::FRAC_PI_2);
/// Default bound on the relative angles, rad (CONVENTIONS.md: `|q2…qn| ≤ 2.8`).
pub const DEFAULT_Q_REL_MAX: f64 = 2.8;
/// Default joint speed bound, rad/s (CONVENTIONS.md: `|qd| ≤ 15`).
pub const DEFAULT_QD_MAX: f64 = 15.0;
/// Velocity scale of the smooth Coulomb law `−c·tanh(q̇/ε)`, rad/s: within ±ε the friction
/// torque ramps through zero (a differentiable model for the planner and the MPC's Jacobians);
/// at |q̇| ≥ 3ε it is within 0.5 % of `∓c`.
pub const FRICTION_SMOOTHING: f64 = 0.01;

/// One link of a general planar chain and the joint that carries it (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct Link {
    /// Position of the joint in the parent's frame, m (joint 1: the grip, must be `(0, 0)`).
    pub joint_xy: [f64; 2],
    /// Fixed rotation `α` of this link's frame relative to the parent's at `q = 0`, rad.
    pub joint_angle: f64,
    /// Mass, kg, > 0.
    pub mass: f64,
    /// Centre of mass in this link's frame, m.
    pub com: [f64; 2],
    /// Planar moment of inertia about the COM, kg·m², > 0.
    pub inertia: f64,
    /// Rotor inertia reflected to the joint, kg·m², ≥ 0 (adds to `M[i][i]`).
    pub armature: f64,
    /// Viscous damping of the joint, N·m·s/rad, ≥ 0.
    pub damping: f64,
    /// Coulomb friction of the joint, N·m, ≥ 0.
    pub friction: f64,
    /// Whether a motor drives this joint.
    pub actuated: bool,
    /// Symmetric torque limit of the joint's motor, N·m, > 0 (read only if actuated).
    pub torque_limit: f64,
    /// Lower and upper position bounds, rad, finite, `q_min < q_max`.
    pub q_min: f64,
    /// Upper position bound, rad.
    pub q_max: f64,
    /// Speed bound `|q̇| ≤ qd_max`, rad/s, > 0.
    pub qd_max: f64,
}

impl Link {
    /// A paper-style rod link: joint at `(offset, 0)` of the parent, COM `(com, 0)`, no
    /// armature or friction, the CONVENTIONS.md limits for joint `index` (0-based).
    pub fn rod(index: usize, offset: f64, mass: f64, com: f64, inertia: f64, tau_max: f64) -> Self {
        let (q1_lo, q1_hi) = DEFAULT_Q1_RANGE;
        Link {
            joint_xy: [offset, 0.0],
            joint_angle: 0.0,
            mass,
            com: [com, 0.0],
            inertia,
            armature: 0.0,
            damping: 0.0,
            friction: 0.0,
            actuated: index > 0,
            torque_limit: tau_max,
            q_min: if index == 0 {
                q1_lo
            } else {
                -DEFAULT_Q_REL_MAX
            },
            q_max: if index == 0 { q1_hi } else { DEFAULT_Q_REL_MAX },
            qd_max: DEFAULT_QD_MAX,
        }
    }
}

/// Immutable model of a planar brachiation robot (the "model" of Pinocchio's model/data split;
/// scratch space lives in [`crate::dynamics::Workspace`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// Joint placements `(x, y, α)` in the parent frames (`n`).
    placements: Vec<[f64; 3]>,
    masses: Vec<f64>,
    /// COMs in the link frames, m (`n`).
    coms: Vec<[f64; 2]>,
    inertias: Vec<f64>,
    armature: Vec<f64>,
    actuated: Vec<bool>,
    /// Indices of the actuated joints, chain order (`nu`).
    actuated_joints: Vec<usize>,
    /// Torque limits of the actuated joints, N·m (`nu`).
    torque_limits: Vec<f64>,
    /// The tip in the last link's frame, m.
    tip_offset: [f64; 2],
    link_radius: f64,
    /// Gravity along −y of the plane, m/s².
    g: f64,
    /// Where the plane sits in a 3-D world (a model file's): origin (the grip), x and y axes
    /// (orthonormal), m. Default: the world's x–y plane.
    plane: [[f64; 3]; 3],
    /// Lower joint bounds, rad (`n`).
    q_min: Vec<f64>,
    /// Upper joint bounds, rad (`n`).
    q_max: Vec<f64>,
    /// Symmetric joint speed bounds `|qd_i| ≤ qd_max[i]`, rad/s (`n`).
    qd_max: Vec<f64>,
    /// Viscous joint damping `b_i`, N·m·s/rad (`n`; entry 0 the grip's bearing).
    damping: Vec<f64>,
    /// Coulomb joint friction `c_i`, N·m (`n`; entry 0 the grip's bearing).
    friction: Vec<f64>,
    /// Bone lengths `|joint i → joint i+1|` (the last: to the tip), m (`n`).
    lengths: Vec<f64>,
    /// Whether any damping or friction is non-zero (the frictionless paths stay bit-identical).
    pub(crate) has_friction: bool,
    /// Whether any armature is non-zero.
    pub(crate) has_armature: bool,
    /// Whether every bone is parallel to its first moment (then one angle per link serves the
    /// kinematics and the dynamics: the rods' fast path).
    pub(crate) axial: bool,
    /// Bone angle offsets: the bone of link i points along `Σ_{k≤i} q_k + bone_offset[i]`.
    pub(crate) bone_offset: Vec<f64>,
    /// First-moment angle offsets, as `bone_offset` for the first moment.
    pub(crate) moment_offset: Vec<f64>,
    /// Constant coupling coefficients of the absolute-angle mass matrix:
    /// `M_θ[i][j] = h[i][j]·cos(ψ_i − χ_j)` (i < j; ψ bone, χ moment angles), row-major `n×n`;
    /// the diagonal includes the armature.
    pub(crate) h: Vec<f64>,
    /// Armature's constant off-diagonal of `M_θ`: `M_θ[i][i+1] += arm_off[i] = −armature[i+1]`.
    pub(crate) arm_off: Vec<f64>,
    /// First-moment magnitudes (kg·m): the gravity torque on θ_i is `g·gc_i·cos χ_i`.
    pub(crate) gc: Vec<f64>,
}

fn check_positive(field: &str, v: &[f64]) -> Result<()> {
    for (i, x) in v.iter().enumerate() {
        if !x.is_finite() {
            return Err(Error::param(
                field,
                format!("entry {i} is not finite ({x})"),
            ));
        }
        if *x <= 0.0 {
            return Err(Error::param(
                field,
                format!("entry {i} must be positive, got {x}"),
            ));
        }
    }
    Ok(())
}

fn check_non_negative(field: &str, v: &[f64]) -> Result<()> {
    match v
        .iter()
        .enumerate()
        .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
    {
        Some((i, x)) => Err(Error::param(
            field,
            format!("entry {i} must be finite and ≥ 0, got {x}"),
        )),
        None => Ok(()),
    }
}

fn check_finite_field(field: &str, v: &[f64]) -> Result<()> {
    match v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
        Some((i, x)) => Err(Error::param(
            field,
            format!("entry {i} is not finite ({x})"),
        )),
        None => Ok(()),
    }
}

/// `Err` naming `field` if an entry's magnitude exceeds [`MAX_COORDINATE`].
pub(crate) fn check_bounded(field: &str, v: &[f64]) -> Result<()> {
    match v.iter().enumerate().find(|(_, x)| x.abs() > MAX_COORDINATE) {
        Some((i, x)) => Err(Error::param(
            field,
            format!(
                "entry {i} = {x:e} m is beyond {MAX_COORDINATE:e} m (MAX_COORDINATE): not a \
                 physical brachiation scene"
            ),
        )),
        None => Ok(()),
    }
}

/// `atan2` that gives 0 for a zero vector (a zero-length bone or moment has no direction).
fn angle_of(v: [f64; 2]) -> f64 {
    if v[0] == 0.0 && v[1] == 0.0 {
        0.0
    } else {
        v[1].atan2(v[0])
    }
}

impl Robot {
    /// The general constructor: `links` in chain order (joint 1 first), the tip in the last
    /// link's frame (m), the capsule radius (m) and gravity along −y (m/s²).
    ///
    /// Errors name the field: fewer than two links, a grip placed off the origin, non-positive
    /// or non-finite masses and inertias, negative armature, damping or friction, bad limits,
    /// no actuated joint, or a non-finite value anywhere.
    pub fn from_links(
        links: Vec<Link>,
        tip_offset: [f64; 2],
        link_radius: f64,
        g: f64,
    ) -> Result<Self> {
        let n = links.len();
        if n < 2 {
            return Err(Error::param(
                "lengths",
                format!("a brachiation robot needs at least 2 links, got {n}"),
            ));
        }
        let col = |f: &dyn Fn(&Link) -> f64| links.iter().map(f).collect::<Vec<f64>>();
        let placements: Vec<[f64; 3]> = links
            .iter()
            .map(|l| [l.joint_xy[0], l.joint_xy[1], l.joint_angle])
            .collect();
        let flat: Vec<f64> = placements.iter().flatten().copied().collect();
        check_finite_field("placements", &flat)?;
        check_bounded("placements", &flat)?;
        check_bounded("tip_offset", &tip_offset)?;
        let com_flat: Vec<f64> = links.iter().flat_map(|l| l.com).collect();
        check_bounded("coms", &com_flat)?;
        if placements[0][0] != 0.0 || placements[0][1] != 0.0 {
            return Err(Error::param(
                "placements",
                format!(
                    "joint 1 is the grip, the plane's origin: its position must be (0, 0), got ({}, {})",
                    placements[0][0], placements[0][1]
                ),
            ));
        }
        let masses = col(&|l| l.mass);
        let inertias = col(&|l| l.inertia);
        let coms: Vec<[f64; 2]> = links.iter().map(|l| l.com).collect();
        check_positive("masses", &masses)?;
        check_finite_field("coms", &coms.iter().flatten().copied().collect::<Vec<_>>())?;
        check_positive("inertias", &inertias)?;
        let armature = col(&|l| l.armature);
        check_non_negative("armature", &armature)?;
        check_finite_field("tip_offset", &tip_offset)?;
        if !link_radius.is_finite() || !(0.0..=MAX_COORDINATE).contains(&link_radius) {
            return Err(Error::param(
                "link_radius",
                format!("must be finite and in [0, {MAX_COORDINATE:e}] m, got {link_radius}"),
            ));
        }
        if !g.is_finite() || g < 0.0 {
            return Err(Error::param(
                "g",
                format!("gravity must be finite and ≥ 0 m/s², got {g}"),
            ));
        }
        let actuated: Vec<bool> = links.iter().map(|l| l.actuated).collect();
        let actuated_joints: Vec<usize> = (0..n).filter(|&i| actuated[i]).collect();
        if actuated_joints.is_empty() {
            return Err(Error::param(
                "actuated",
                "no joint is actuated: a brachiation robot needs at least one motor",
            ));
        }
        let torque_limits: Vec<f64> = actuated_joints
            .iter()
            .map(|&i| links[i].torque_limit)
            .collect();
        for (k, t) in torque_limits.iter().enumerate() {
            if !t.is_finite() || *t <= 0.0 {
                return Err(Error::param(
                    "torque_limit",
                    format!(
                        "must be finite and positive, got {t} (joint {})",
                        actuated_joints[k] + 1
                    ),
                ));
            }
        }
        // Bones: joint i → joint i+1 in link i's frame; the last link's runs to the tip.
        let bones: Vec<[f64; 2]> = (0..n)
            .map(|i| {
                if i + 1 < n {
                    links[i + 1].joint_xy
                } else {
                    tip_offset
                }
            })
            .collect();
        let lengths: Vec<f64> = bones.iter().map(|b| b[0].hypot(b[1])).collect();
        let mut gc = vec![0.0; n];
        let mut moments = vec![[0.0; 2]; n];
        for i in 0..n {
            let distal: f64 = masses[i + 1..].iter().sum();
            let mx = masses[i] * coms[i][0] + bones[i][0] * distal;
            let my = masses[i] * coms[i][1] + bones[i][1] * distal;
            moments[i] = [mx, my];
            gc[i] = mx.hypot(my);
        }
        let mut frame = 0.0;
        let mut bone_offset = vec![0.0; n];
        let mut moment_offset = vec![0.0; n];
        for i in 0..n {
            frame += placements[i][2];
            bone_offset[i] = frame + angle_of(bones[i]);
            moment_offset[i] = frame + angle_of(moments[i]);
        }
        let axial = (0..n)
            .all(|i| (lengths[i] == 0.0 || gc[i] == 0.0) || bone_offset[i] == moment_offset[i]);
        if axial {
            // A zero bone or moment has no direction of its own: share the other's.
            for i in 0..n {
                if lengths[i] == 0.0 {
                    bone_offset[i] = moment_offset[i];
                } else {
                    moment_offset[i] = bone_offset[i];
                }
            }
        }
        let mut h = vec![0.0; n * n];
        for i in 0..n {
            let distal: f64 = masses[i + 1..].iter().sum();
            let (cx, cy) = (coms[i][0], coms[i][1]);
            let (bx, by) = (bones[i][0], bones[i][1]);
            h[i * n + i] = masses[i] * cx * cx
                + masses[i] * cy * cy
                + (bx * bx + by * by) * distal
                + inertias[i];
            for j in i + 1..n {
                h[i * n + j] = lengths[i] * gc[j];
                h[j * n + i] = h[i * n + j];
            }
        }
        // Armature in θ-space: S⁻ᵀ diag(a) S⁻¹ is tridiagonal.
        let has_armature = armature.iter().any(|a| *a != 0.0);
        let mut arm_off = vec![0.0; n];
        if has_armature {
            for i in 0..n {
                h[i * n + i] += armature[i] + if i + 1 < n { armature[i + 1] } else { 0.0 };
                if i + 1 < n {
                    arm_off[i] = -armature[i + 1];
                }
            }
        }
        let q_min = col(&|l| l.q_min);
        let q_max = col(&|l| l.q_max);
        let qd_max = col(&|l| l.qd_max);
        let damping = col(&|l| l.damping);
        let friction = col(&|l| l.friction);
        let robot = Robot {
            placements,
            masses,
            coms,
            inertias,
            armature,
            actuated,
            actuated_joints,
            torque_limits,
            tip_offset,
            link_radius,
            g,
            plane: [[0.0; 3], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
            q_min: q_min.clone(),
            q_max: q_max.clone(),
            qd_max: qd_max.clone(),
            damping: damping.clone(),
            friction: friction.clone(),
            lengths,
            has_friction: false,
            has_armature,
            axial,
            bone_offset,
            moment_offset,
            h,
            arm_off,
            gc,
        };
        robot
            .with_joint_limits(q_min, q_max, qd_max)?
            .with_joint_friction(damping, friction)
    }

    /// The same robot placed in a 3-D world: the plane's origin (the grip) and its x and y
    /// axes in world coordinates (m). The axes are normalised; they must be finite, non-zero
    /// and perpendicular (within 1e-9). Only [`Robot::plane_point`] and
    /// [`Robot::world_point`] read it: the dynamics live in the plane.
    pub fn with_plane(
        mut self,
        origin: [f64; 3],
        x_axis: [f64; 3],
        y_axis: [f64; 3],
    ) -> Result<Self> {
        let flat: Vec<f64> = origin
            .iter()
            .chain(&x_axis)
            .chain(&y_axis)
            .copied()
            .collect();
        check_finite_field("plane", &flat)?;
        let norm = |v: [f64; 3]| (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
        let (nx, ny) = (norm(x_axis), norm(y_axis));
        if nx == 0.0 || ny == 0.0 {
            return Err(Error::param("plane", "the plane's axes must be non-zero"));
        }
        let ex = x_axis.map(|c| c / nx);
        let ey = y_axis.map(|c| c / ny);
        let dot = ex[0] * ey[0] + ex[1] * ey[1] + ex[2] * ey[2];
        if dot.abs() > 1e-9 {
            return Err(Error::param(
                "plane",
                format!("the plane's axes must be perpendicular, their cosine is {dot}"),
            ));
        }
        self.plane = [origin, ex, ey];
        Ok(self)
    }

    /// The plane's origin and x, y axes in the world, m.
    pub fn plane(&self) -> [[f64; 3]; 3] {
        self.plane
    }

    /// A world point (m) in the plane's coordinates: its orthogonal projection, m.
    pub fn plane_point(&self, p: [f64; 3]) -> [f64; 2] {
        let [o, ex, ey] = self.plane;
        let d = [p[0] - o[0], p[1] - o[1], p[2] - o[2]];
        [
            d[0] * ex[0] + d[1] * ex[1] + d[2] * ex[2],
            d[0] * ey[0] + d[1] * ey[1] + d[2] * ey[2],
        ]
    }

    /// A point of the plane (m) in world coordinates, m.
    pub fn world_point(&self, xy: [f64; 2]) -> [f64; 3] {
        let [o, ex, ey] = self.plane;
        [
            o[0] + xy[0] * ex[0] + xy[1] * ey[0],
            o[1] + xy[0] * ex[1] + xy[1] * ey[1],
            o[2] + xy[0] * ex[2] + xy[1] * ey[2],
        ]
    }

    /// The robot's links, as [`Robot::from_links`] takes them.
    pub fn links(&self) -> Vec<Link> {
        let mut tau = vec![DEFAULT_TORQUE_LIMIT; self.n()];
        for (k, &j) in self.actuated_joints.iter().enumerate() {
            tau[j] = self.torque_limits[k];
        }
        (0..self.n())
            .map(|i| Link {
                joint_xy: [self.placements[i][0], self.placements[i][1]],
                joint_angle: self.placements[i][2],
                mass: self.masses[i],
                com: self.coms[i],
                inertia: self.inertias[i],
                armature: self.armature[i],
                damping: self.damping[i],
                friction: self.friction[i],
                actuated: self.actuated[i],
                torque_limit: tau[i],
                q_min: self.q_min[i],
                q_max: self.q_max[i],
                qd_max: self.qd_max[i],
            })
            .collect()
    }

    /// Validating constructor of a rod chain (the paper's parametrisation). All values in SI
    /// units (m, kg, kg·m²): link `i` runs from joint `i` to joint `i+1` (`lengths`), its COM
    /// lies on that segment at `coms[i]` from joint `i`.
    ///
    /// Errors name the field: non-positive or non-finite entries, a COM outside its link,
    /// fewer than two links, or arrays of different lengths.
    pub fn new(
        lengths: Vec<f64>,
        masses: Vec<f64>,
        coms: Vec<f64>,
        inertias: Vec<f64>,
        link_radius: f64,
    ) -> Result<Self> {
        Self::with_torque_limit(
            lengths,
            masses,
            coms,
            inertias,
            link_radius,
            DEFAULT_TORQUE_LIMIT,
        )
    }

    /// As [`Robot::new`], with the symmetric actuator limit `|τ_i| ≤ torque_limit` (N·m).
    pub fn with_torque_limit(
        lengths: Vec<f64>,
        masses: Vec<f64>,
        coms: Vec<f64>,
        inertias: Vec<f64>,
        link_radius: f64,
        torque_limit: f64,
    ) -> Result<Self> {
        let n = lengths.len();
        if n < 2 {
            return Err(Error::param(
                "lengths",
                format!("a brachiation robot needs at least 2 links, got {n}"),
            ));
        }
        for (name, v) in [
            ("masses", &masses),
            ("coms", &coms),
            ("inertias", &inertias),
        ] {
            if v.len() != n {
                return Err(Error::param(
                    name,
                    format!("has {} entries but lengths has {n}", v.len()),
                ));
            }
        }
        check_positive("lengths", &lengths)?;
        check_positive("masses", &masses)?;
        check_positive("inertias", &inertias)?;
        for (i, (&c, &l)) in coms.iter().zip(&lengths).enumerate() {
            if !c.is_finite() || !(0.0..=l).contains(&c) {
                return Err(Error::param(
                    "coms",
                    format!("entry {i} = {c} lies outside its link [0, {l}]"),
                ));
            }
        }
        if !torque_limit.is_finite() || torque_limit <= 0.0 {
            return Err(Error::param(
                "torque_limit",
                format!("must be finite and positive, got {torque_limit}"),
            ));
        }
        let links = (0..n)
            .map(|i| {
                let offset = if i == 0 { 0.0 } else { lengths[i - 1] };
                Link::rod(i, offset, masses[i], coms[i], inertias[i], torque_limit)
            })
            .collect();
        Self::from_links(links, [lengths[n - 1], 0.0], link_radius, GRAVITY)
    }

    /// The same robot with joint friction: viscous damping `b_i ≥ 0` (N·m·s/rad) and Coulomb
    /// friction `c_i ≥ 0` (N·m), `n` each (entry 0 acts at the passive grip). Joint `i` feels
    /// the generalised force `−b_i q̇_i − c_i tanh(q̇_i/ε)`, ε = [`FRICTION_SMOOTHING`].
    pub fn with_joint_friction(mut self, damping: Vec<f64>, friction: Vec<f64>) -> Result<Self> {
        let n = self.n();
        for (name, v) in [("damping", &damping), ("friction", &friction)] {
            if v.len() != n {
                return Err(Error::param(
                    name,
                    format!("has {} entries but the robot has {n} joints", v.len()),
                ));
            }
            check_non_negative(name, v)?;
        }
        self.has_friction = damping.iter().chain(&friction).any(|v| *v != 0.0);
        self.damping = damping;
        self.friction = friction;
        Ok(self)
    }

    /// Joint friction generalised force `f_i = −b_i q̇_i − c_i tanh(q̇_i/ε)` (n) into `out`, and
    /// its derivative `∂f_i/∂q̇_i` into `deriv` if given.
    pub(crate) fn joint_friction(&self, qd: &[f64], out: &mut [f64], deriv: Option<&mut [f64]>) {
        for i in 0..qd.len() {
            let th = (qd[i] / FRICTION_SMOOTHING).tanh();
            out[i] = -self.damping[i] * qd[i] - self.friction[i] * th;
        }
        if let Some(d) = deriv {
            for i in 0..qd.len() {
                let th = (qd[i] / FRICTION_SMOOTHING).tanh();
                d[i] = -self.damping[i] - self.friction[i] * (1.0 - th * th) / FRICTION_SMOOTHING;
            }
        }
    }

    /// The same robot with joint bounds `q_min[i] < q_max[i]` (rad, `n` each, finite) and speed
    /// bounds `qd_max[i] > 0` (rad/s, `n`). Errors name the field.
    pub fn with_joint_limits(
        mut self,
        q_min: Vec<f64>,
        q_max: Vec<f64>,
        qd_max: Vec<f64>,
    ) -> Result<Self> {
        let n = self.n();
        for (name, v) in [("q_min", &q_min), ("q_max", &q_max), ("qd_max", &qd_max)] {
            if v.len() != n {
                return Err(Error::param(
                    name,
                    format!("has {} entries but the robot has {n} joints", v.len()),
                ));
            }
            check_finite_field(name, v)?;
        }
        check_positive("qd_max", &qd_max)?;
        for (i, (lo, hi)) in q_min.iter().zip(&q_max).enumerate() {
            if lo >= hi {
                return Err(Error::param(
                    "q_max",
                    format!("entry {i} = {hi} must exceed q_min[{i}] = {lo}"),
                ));
            }
        }
        self.q_min = q_min;
        self.q_max = q_max;
        self.qd_max = qd_max;
        Ok(self)
    }

    /// The paper's robot (Table I, inertia `I_yy` about the COM; CONVENTIONS.md), link radius 2 cm.
    pub fn paper() -> Self {
        Self::new(
            vec![0.355; 4],
            vec![0.35, 0.56, 0.56, 0.35],
            vec![0.2059, 0.1832, 0.1718, 0.1491],
            vec![0.015, 0.024, 0.024, 0.015],
            DEFAULT_LINK_RADIUS,
        )
        .expect("Table I parameters are valid")
    }

    /// The paper's arm-length study: each arm keeps 0.71 m, `r2 = L1/(L1+L2)`, `L4 = L1`,
    /// `L3 = L2`; mass ∝ length, COM fraction constant, inertia ∝ m·L². `r2 = 0.5` is Table I.
    pub fn paper_with_ratio(r2: f64) -> Result<Self> {
        if !r2.is_finite() || r2 <= 0.0 || r2 >= 1.0 {
            return Err(Error::param("r2", format!("must lie in (0, 1), got {r2}")));
        }
        let base = Self::paper();
        let arm = 0.71;
        let new_l = [r2 * arm, (1.0 - r2) * arm, (1.0 - r2) * arm, r2 * arm];
        let mut lengths = Vec::with_capacity(4);
        let mut masses = Vec::with_capacity(4);
        let mut coms = Vec::with_capacity(4);
        let mut inertias = Vec::with_capacity(4);
        for (i, &l) in new_l.iter().enumerate() {
            let s = l / base.lengths[i];
            lengths.push(l);
            masses.push(base.masses[i] * s);
            coms.push(base.coms[i][0] * s);
            inertias.push(base.inertias[i] * s * s * s);
        }
        Self::with_torque_limit(
            lengths,
            masses,
            coms,
            inertias,
            base.link_radius,
            base.torque_limits[0],
        )
    }

    /// The end point of link `i`'s bone in its own frame: the next joint, or the tip.
    fn distal(&self, i: usize) -> [f64; 2] {
        if i + 1 < self.n() {
            [self.placements[i + 1][0], self.placements[i + 1][1]]
        } else {
            self.tip_offset
        }
    }

    /// The same physical chain re-rooted at its tip (for re-grasping): link order reversed,
    /// each link frame moved to the link's distal end and turned by π (so a rod's COM is
    /// measured from its other end). The new joint 1 keeps the grip's properties; the fixed
    /// angle of the new joint 1 is `Σα` of this chain, so the state maps as
    /// `q'_1 = Σq + π`, `q'_i = −q_{n+2−i}` for every chain (see `regrasp_state`).
    pub fn reversed(&self) -> Self {
        let n = self.n();
        let old = self.links();
        let total_angle: f64 = self.placements.iter().map(|p| p[2]).sum();
        // A point p of old link j in its new frame: R(π)(p − d_j) = d_j − p.
        let flip = |p: [f64; 2], d: [f64; 2]| [d[0] - p[0], d[1] - p[1]];
        let links = (0..n)
            .map(|k| {
                let j = n - 1 - k; // the old link
                                   // Joint k of the new chain is old joint n−k (k ≥ 1); joint 0 stays the grip's.
                let joint = if k == 0 { &old[0] } else { &old[n - k] };
                let (joint_xy, joint_angle) = if k == 0 {
                    ([0.0, 0.0], total_angle)
                } else {
                    // The new joint k sits at old link j+1's origin, in the new frame of j+1.
                    let d_prev = self.distal(j + 1);
                    (flip([0.0, 0.0], d_prev), -self.placements[n - k][2])
                };
                let (q_min, q_max) = if k == 0 {
                    (joint.q_min, joint.q_max)
                } else {
                    (-joint.q_max, -joint.q_min)
                };
                Link {
                    joint_xy,
                    joint_angle,
                    mass: old[j].mass,
                    com: flip(old[j].com, self.distal(j)),
                    inertia: old[j].inertia,
                    armature: joint.armature,
                    damping: joint.damping,
                    friction: joint.friction,
                    actuated: joint.actuated,
                    torque_limit: joint.torque_limit,
                    q_min,
                    q_max,
                    qd_max: joint.qd_max,
                }
            })
            .collect();
        let tip = flip([0.0, 0.0], self.distal(0));
        let mut r = Self::from_links(links, tip, self.link_radius, self.g)
            .expect("reversing a valid robot gives a valid robot");
        // The same plane; its origin is the grip, so it stays where the old one was (a
        // traversal's swings are each in the frame of their own grip).
        r.plane = self.plane;
        r
    }

    /// Number of links (= joints); the state has `2n` entries.
    pub fn n(&self) -> usize {
        self.masses.len()
    }
    /// Number of actuated joints: the length of every torque array.
    pub fn nu(&self) -> usize {
        self.actuated_joints.len()
    }
    /// Whether each joint is actuated (`n`).
    pub fn actuated(&self) -> &[bool] {
        &self.actuated
    }
    /// The actuated joints' indices in chain order (`nu`): `tau[k]` drives joint
    /// `actuated_joints()[k]`.
    pub fn actuated_joints(&self) -> &[usize] {
        &self.actuated_joints
    }
    /// Bone lengths: joint `i` to joint `i+1`, the last link's to the tip, m (the capsules).
    pub fn lengths(&self) -> &[f64] {
        &self.lengths
    }
    /// Joint placements `(x, y, α)` in the parent frames, m and rad (`n`).
    pub fn placements(&self) -> &[[f64; 3]] {
        &self.placements
    }
    /// The tip in the last link's frame, m.
    pub fn tip_offset(&self) -> [f64; 2] {
        self.tip_offset
    }
    /// Link masses, kg.
    pub fn masses(&self) -> &[f64] {
        &self.masses
    }
    /// COMs in the link frames, m.
    pub fn coms(&self) -> &[[f64; 2]] {
        &self.coms
    }
    /// Distance of link `i`'s COM projected onto its bone from joint `i`, m, clamped to the
    /// bone (the point where a push "at the COM" is applied to the capsule).
    pub fn com_along_bone(&self, i: usize) -> f64 {
        let d = self.distal(i);
        let l = self.lengths[i];
        if l == 0.0 {
            return 0.0;
        }
        ((self.coms[i][0] * d[0] + self.coms[i][1] * d[1]) / l).clamp(0.0, l)
    }
    /// Planar inertias about the COM, kg·m².
    pub fn inertias(&self) -> &[f64] {
        &self.inertias
    }
    /// Rotor armature per joint, kg·m².
    pub fn armature(&self) -> &[f64] {
        &self.armature
    }
    /// Capsule radius of every link, m.
    pub fn link_radius(&self) -> f64 {
        self.link_radius
    }
    /// Gravity along −y of the plane, m/s².
    pub fn g(&self) -> f64 {
        self.g
    }
    /// Symmetric torque limits of the actuated joints, N·m (`nu`).
    pub fn torque_limits(&self) -> &[f64] {
        &self.torque_limits
    }
    /// Whether this is a paper-style rod chain: joints on the x axes of unrotated frames, COMs
    /// on the bones, tip at the end of the last bone, joint 1 alone passive.
    pub fn is_rod_chain(&self) -> bool {
        let n = self.n();
        (0..n).all(|i| {
            let d = self.distal(i);
            self.placements[i][1] == 0.0
                && self.placements[i][2] == 0.0
                && d[1] == 0.0
                && d[0] > 0.0
                && self.coms[i][1] == 0.0
                && (0.0..=d[0]).contains(&self.coms[i][0])
                && self.actuated[i] == (i > 0)
        }) && self
            .torque_limits
            .iter()
            .all(|t| *t == self.torque_limits[0])
    }
    /// Lower joint bounds, rad (`n`; CONVENTIONS.md defaults `q1 ≥ −3π/2`, `q_i ≥ −2.8`).
    pub fn q_min(&self) -> &[f64] {
        &self.q_min
    }
    /// Upper joint bounds, rad (`n`; defaults `q1 ≤ π/2`, `q_i ≤ 2.8`).
    pub fn q_max(&self) -> &[f64] {
        &self.q_max
    }
    /// Joint speed bounds `|qd_i| ≤ qd_max[i]`, rad/s (`n`; default 15).
    pub fn qd_max(&self) -> &[f64] {
        &self.qd_max
    }
    /// Viscous joint damping, N·m·s/rad (`n`; default 0).
    pub fn damping(&self) -> &[f64] {
        &self.damping
    }
    /// Coulomb joint friction, N·m (`n`; default 0).
    pub fn friction(&self) -> &[f64] {
        &self.friction
    }
    /// Length of the stretched chain, m: no target farther than this from the grip is reachable.
    pub fn reach(&self) -> f64 {
        self.lengths.iter().sum()
    }
    /// Total mass, kg.
    pub fn total_mass(&self) -> f64 {
        self.masses.iter().sum()
    }

    /// Bone angle of link `i` given the running sum `Σ_{k≤i} q_k`, rad.
    #[inline]
    pub(crate) fn bone_angle(&self, i: usize, q_sum: f64) -> f64 {
        q_sum + self.bone_offset[i]
    }

    /// `Bτ`: the actuated torques (`nu`) spread over the `n` joints, added into `u`.
    #[inline]
    pub(crate) fn add_actuation(&self, tau: &[f64], u: &mut [f64]) {
        for (t, &j) in tau.iter().zip(&self.actuated_joints) {
            u[j] += t;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_parameters_name_the_field() {
        let ok = || (vec![0.3; 3], vec![0.5; 3], vec![0.1; 3], vec![0.01; 3]);
        let (l, m, c, i) = ok();
        let e = Robot::new(l, vec![0.5, -1.0, 0.5], c, i, 0.02).unwrap_err();
        assert!(e.to_string().contains("masses"), "{e}");
        let (l, m2, _, inertia) = ok();
        let e = Robot::new(l, m2, vec![0.1, 0.4, 0.1], inertia, 0.02).unwrap_err();
        assert!(e.to_string().contains("coms"), "{e}");
        let (l, _, c, _) = ok();
        let e = Robot::new(l, m.clone(), c, vec![0.01, f64::NAN, 0.01], 0.02).unwrap_err();
        assert!(e.to_string().contains("inertias"), "{e}");
        let e = Robot::new(
            vec![0.3; 3],
            vec![0.5; 2],
            vec![0.1; 3],
            vec![0.01; 3],
            0.02,
        )
        .unwrap_err();
        assert!(e.to_string().contains("masses"), "{e}");
        let e = Robot::new(vec![0.3], vec![0.5], vec![0.1], vec![0.01], 0.02).unwrap_err();
        assert!(e.to_string().contains("lengths"), "{e}");
        let (l, m, c, i) = ok();
        let e = Robot::new(l, m, c, i, -0.1).unwrap_err();
        assert!(e.to_string().contains("link_radius"), "{e}");
    }

    #[test]
    fn ratio_half_is_table_one() {
        let r = Robot::paper_with_ratio(0.5).unwrap();
        let p = Robot::paper();
        for (a, b) in r.h.iter().zip(&p.h) {
            assert!((a - b).abs() < 1e-14);
        }
    }

    #[test]
    fn ratio_family_scales_each_link_as_conventions_say() {
        // CONVENTIONS.md: arms of 0.71 m, L4 = L1, L3 = L2, m ∝ L, com/L and I/(m·L²) constant.
        let p = Robot::paper();
        for r2 in [0.2, 0.35, 0.65, 0.8] {
            let r = Robot::paper_with_ratio(r2).unwrap();
            let l = r.lengths();
            assert!((l[0] - r2 * 0.71).abs() < 1e-15 && (l[0] + l[1] - 0.71).abs() < 1e-15);
            assert!((l[3] - l[0]).abs() < 1e-15 && (l[2] - l[1]).abs() < 1e-15);
            for (i, &li) in l.iter().enumerate() {
                let rel = |a: f64, b: f64| ((a - b) / b).abs() < 1e-12;
                assert!(rel(r.masses()[i] / li, p.masses()[i] / p.lengths()[i]));
                assert!(rel(r.coms()[i][0] / li, p.coms()[i][0] / p.lengths()[i]));
                let shape =
                    |rb: &Robot| rb.inertias()[i] / (rb.masses()[i] * rb.lengths()[i].powi(2));
                assert!(rel(shape(&r), shape(&p)), "r2 = {r2}, link {i}");
            }
        }
        assert!(
            Robot::paper_with_ratio(1.0).is_err() && Robot::paper_with_ratio(f64::NAN).is_err()
        );
    }

    #[test]
    fn joint_limits_default_to_conventions_and_are_validated() {
        let p = Robot::paper();
        assert_eq!(p.q_min(), [-1.5 * std::f64::consts::PI, -2.8, -2.8, -2.8]);
        assert_eq!(p.q_max(), [std::f64::consts::FRAC_PI_2, 2.8, 2.8, 2.8]);
        assert_eq!(p.qd_max(), [15.0; 4]);
        let e = p
            .clone()
            .with_joint_limits(vec![0.0; 4], vec![0.0; 4], vec![1.0; 4]);
        assert!(e.unwrap_err().to_string().contains("q_max"));
        let e = p
            .clone()
            .with_joint_limits(vec![0.0; 4], vec![1.0; 4], vec![1.0; 3]);
        assert!(e.unwrap_err().to_string().contains("qd_max"));
        let e = p
            .clone()
            .with_joint_limits(vec![f64::NAN; 4], vec![1.0; 4], vec![1.0; 4]);
        assert!(e.unwrap_err().to_string().contains("q_min"));
        let e = p.with_joint_limits(vec![0.0; 4], vec![1.0; 4], vec![0.0; 4]);
        assert!(e.unwrap_err().to_string().contains("qd_max"));
    }

    #[test]
    fn reversed_mirrors_the_relative_joint_limits() {
        let r = Robot::paper()
            .with_joint_limits(
                vec![-4.0, -1.0, -2.0, -3.0],
                vec![1.0, 0.5, 0.6, 0.7],
                vec![9.0, 1.0, 2.0, 3.0],
            )
            .unwrap()
            .reversed();
        assert_eq!(r.q_min(), [-4.0, -0.7, -0.6, -0.5]);
        assert_eq!(r.q_max(), [1.0, 3.0, 2.0, 1.0]);
        assert_eq!(r.qd_max(), [9.0, 3.0, 2.0, 1.0]);
    }

    #[test]
    fn reversed_twice_is_identity() {
        let p = Robot::paper();
        let rr = p.reversed().reversed();
        for (a, b) in rr.coms().iter().zip(p.coms()) {
            assert!((a[0] - b[0]).abs() + (a[1] - b[1]).abs() < 1e-15);
        }
        assert_eq!(rr.lengths(), p.lengths());
    }
}
