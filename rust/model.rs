//! Robot parameters: a planar serial chain of `n ≥ 2` rigid links hanging from a grip point.
//!
//! Conventions (see `shared/CONVENTIONS.md`): link `i` runs from joint `i` to joint `i+1`, its centre
//! of mass lies on that segment at `coms[i]` from joint `i`, and `inertias[i]` is the planar
//! moment of inertia about that centre of mass.

use crate::error::{Error, Result};

/// Standard gravity, m/s², acting along −y.
pub const GRAVITY: f64 = 9.81;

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

/// Immutable model of a planar brachiation robot (the "model" of Pinocchio's model/data split;
/// scratch space lives in [`crate::dynamics::Workspace`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    lengths: Vec<f64>,
    masses: Vec<f64>,
    coms: Vec<f64>,
    inertias: Vec<f64>,
    link_radius: f64,
    torque_limit: f64,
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
    /// Whether any damping or friction is non-zero (the frictionless paths stay bit-identical).
    pub(crate) has_friction: bool,
    /// Constant coupling coefficients of the absolute-angle mass matrix:
    /// `M_θ[i][j] = h[i][j]·cos(θ_i − θ_j)`, row-major `n×n`.
    pub(crate) h: Vec<f64>,
    /// First moments `m_i·c_i + L_i·Σ_{k>i} m_k` (kg·m): gravity torque on θ_i is `g·gc_i·cos θ_i`.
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

impl Robot {
    /// Validating constructor. All values in SI units (m, kg, kg·m²).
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
        if !link_radius.is_finite() || link_radius < 0.0 {
            return Err(Error::param(
                "link_radius",
                format!("must be finite and non-negative, got {link_radius}"),
            ));
        }
        if !torque_limit.is_finite() || torque_limit <= 0.0 {
            return Err(Error::param(
                "torque_limit",
                format!("must be finite and positive, got {torque_limit}"),
            ));
        }
        let mut gc = vec![0.0; n];
        for i in 0..n {
            let distal: f64 = masses[i + 1..].iter().sum();
            gc[i] = masses[i] * coms[i] + lengths[i] * distal;
        }
        let mut h = vec![0.0; n * n];
        for i in 0..n {
            let distal: f64 = masses[i + 1..].iter().sum();
            h[i * n + i] =
                masses[i] * coms[i] * coms[i] + lengths[i] * lengths[i] * distal + inertias[i];
            for j in i + 1..n {
                h[i * n + j] = lengths[i] * gc[j];
                h[j * n + i] = h[i * n + j];
            }
        }
        let (q1_lo, q1_hi) = DEFAULT_Q1_RANGE;
        let mut q_min = vec![-DEFAULT_Q_REL_MAX; n];
        let mut q_max = vec![DEFAULT_Q_REL_MAX; n];
        q_min[0] = q1_lo;
        q_max[0] = q1_hi;
        Ok(Robot {
            lengths,
            masses,
            coms,
            inertias,
            link_radius,
            torque_limit,
            q_min,
            q_max,
            qd_max: vec![DEFAULT_QD_MAX; n],
            damping: vec![0.0; n],
            friction: vec![0.0; n],
            has_friction: false,
            h,
            gc,
        })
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
            if let Some((i, x)) = v
                .iter()
                .enumerate()
                .find(|(_, x)| !(x.is_finite() && **x >= 0.0))
            {
                return Err(Error::param(
                    name,
                    format!("entry {i} must be finite and ≥ 0, got {x}"),
                ));
            }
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
            if let Some((i, x)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(Error::param(name, format!("entry {i} is not finite ({x})")));
            }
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
            coms.push(base.coms[i] * s);
            inertias.push(base.inertias[i] * s * s * s);
        }
        Self::with_torque_limit(
            lengths,
            masses,
            coms,
            inertias,
            base.link_radius,
            base.torque_limit,
        )
    }

    /// The same physical chain re-rooted at its other end (for re-grasping): link order reversed,
    /// each COM measured from the other end of its link.
    pub fn reversed(&self) -> Self {
        let lengths: Vec<f64> = self.lengths.iter().rev().copied().collect();
        let coms: Vec<f64> = self
            .coms
            .iter()
            .zip(&self.lengths)
            .rev()
            .map(|(c, l)| l - c)
            .collect();
        Self::with_torque_limit(
            lengths,
            self.masses.iter().rev().copied().collect(),
            coms,
            self.inertias.iter().rev().copied().collect(),
            self.link_radius,
            self.torque_limit,
        )
        .and_then(|r| {
            // q1 stays absolute; relative joint i of the reversed chain is the negated joint
            // n−i of this one, so its range is the mirrored one.
            let n = self.n();
            let mut q_min = self.q_min.clone();
            let mut q_max = self.q_max.clone();
            let mut qd_max = self.qd_max.clone();
            for i in 1..n {
                q_min[i] = -self.q_max[n - i];
                q_max[i] = -self.q_min[n - i];
                qd_max[i] = self.qd_max[n - i];
            }
            // The grip's bearing stays with the grip; the other joints reverse order.
            let mut damping = self.damping.clone();
            let mut friction = self.friction.clone();
            for i in 1..n {
                damping[i] = self.damping[n - i];
                friction[i] = self.friction[n - i];
            }
            r.with_joint_limits(q_min, q_max, qd_max)?
                .with_joint_friction(damping, friction)
        })
        .expect("reversing a valid robot gives a valid robot")
    }

    /// Number of links (= joints); the state has `2n` entries, the input `n − 1`.
    pub fn n(&self) -> usize {
        self.lengths.len()
    }
    /// Number of actuated joints, `n − 1`.
    pub fn nu(&self) -> usize {
        self.lengths.len() - 1
    }
    /// Link lengths, m.
    pub fn lengths(&self) -> &[f64] {
        &self.lengths
    }
    /// Link masses, kg.
    pub fn masses(&self) -> &[f64] {
        &self.masses
    }
    /// COM distances from the proximal joint, m.
    pub fn coms(&self) -> &[f64] {
        &self.coms
    }
    /// Planar inertias about the COM, kg·m².
    pub fn inertias(&self) -> &[f64] {
        &self.inertias
    }
    /// Capsule radius of every link, m.
    pub fn link_radius(&self) -> f64 {
        self.link_radius
    }
    /// Symmetric actuator limit, N·m.
    pub fn torque_limit(&self) -> f64 {
        self.torque_limit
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
                assert!(rel(r.coms()[i] / li, p.coms()[i] / p.lengths()[i]));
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
            assert!((a - b).abs() < 1e-15);
        }
        assert_eq!(rr.lengths(), p.lengths());
    }
}
