//! The grasp: a gripper at the tip closing on a bar, as a [`PlantHook`].
//!
//! **Capture criterion** (what a gripper can measure): after every plant step from
//! `armed_from` on, the tip `p(q)` must lie within [`Bar::capture_radius`] of the bar `b`
//! and move slower than [`Bar::capture_speed`]. The defaults: a radius of 2 cm, the paper's
//! final-position tolerance (its jaws' half opening); a speed of 0.2 m/s = radius / closing
//! time for a gripper that closes in 0.1 s (a hobby-servo gripper: 0.1 s per 60°), so that
//! the bar cannot leave the jaws while they close. Outside the criterion nothing happens: a
//! miss is a miss.
//!
//! **Catch**: an inelastic impulse through the tip Jacobian `J` stops the tip,
//! `q̇⁺ = q̇ − M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹J q̇` (the least kinetic-energy change with `J q̇⁺ = 0`); the
//! kinetic energy it removes, `½q̇ᵀMq̇ − ½q̇⁺ᵀMq̇⁺`, is [`Capture::energy_lost`]. The jaws centre
//! the bar: `q` is projected onto `p(q) = b` in the same metric (Gauss–Newton,
//! `Δq = −M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹(p(q) − b)`).
//!
//! **Hanging from two points**: from then on the tip is a holonomic constraint `p(q) = b`
//! (the chain is closed through the bar): over each step the bar's reaction `Jᵀλ` (the
//! force that keeps the tip's acceleration zero, evaluated at the step's predicted midpoint)
//! acts as an external force, and after the RK4 step the state is projected back onto the
//! constraint, positions as above and velocities by the same impulse (the largest drift a
//! step produced is [`Grasp::max_drift`]). Energy is kept to second order in `dt`: a
//! passive chain swinging on both points drifts 2·10⁻⁵ J in 2 s at 1 ms (unit test). The old grip stays where it is (the
//! chain's root): releasing it and re-rooting at the new bar is the caller's next step
//! (`Robot::reversed` and the ladder's state map).

use nalgebra::{DMatrix, DVector, Matrix2, Vector2};

use crate::error::{Error, Result};
use crate::kinematics::tip_and_jacobian;
use crate::model::Robot;
use crate::plant::PlantHook;

/// A bar the tip's gripper can close on, in the frame of the current grip, m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bar {
    /// Bar position (x, y), m.
    pub position: [f64; 2],
    /// Largest tip–bar distance at which the gripper closes on the bar, m.
    pub capture_radius: f64,
    /// Largest tip speed at which the gripper keeps the bar, m/s.
    pub capture_speed: f64,
}

impl Bar {
    /// Default capture radius, m: the paper's 2 cm final-position tolerance.
    pub const CAPTURE_RADIUS: f64 = 0.02;
    /// Default capture speed, m/s: capture radius / a 0.1 s gripper closing time.
    pub const CAPTURE_SPEED: f64 = 0.2;

    /// Validating constructor; `None` takes the defaults above.
    pub fn new(
        position: [f64; 2],
        capture_radius: Option<f64>,
        capture_speed: Option<f64>,
    ) -> Result<Self> {
        if !position.iter().all(|v| v.is_finite()) {
            return Err(Error::NonFinite {
                arg: "position".to_string(),
            });
        }
        crate::model::check_bounded("position", &position)?;
        let capture_radius = capture_radius.unwrap_or(Self::CAPTURE_RADIUS);
        let capture_speed = capture_speed.unwrap_or(Self::CAPTURE_SPEED);
        for (name, v) in [
            ("capture_radius", capture_radius),
            ("capture_speed", capture_speed),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::param(
                    name,
                    format!("must be finite and positive, got {v}"),
                ));
            }
        }
        Ok(Bar {
            position,
            capture_radius,
            capture_speed,
        })
    }
}

/// What happened at the catch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Capture {
    /// Time of the catch, s.
    pub t: f64,
    /// Tip–bar distance when the gripper closed, m.
    pub distance: f64,
    /// Tip speed when the gripper closed, m/s.
    pub speed: f64,
    /// Kinetic energy removed by the catching impulse, J (≥ 0).
    pub energy_lost: f64,
}

/// The grasp hook: watches the tip, closes on the bar when the criterion holds, then keeps
/// the tip on the bar (see the module documentation).
#[derive(Debug, Clone)]
pub struct Grasp {
    bar: Bar,
    armed_from: f64,
    capture: Option<Capture>,
    /// Closest approach before a catch: (distance m, time s, tip speed m/s).
    closest: (f64, f64, f64),
    max_drift: f64,
    t: f64,
}

/// The hold after a catch: a joint PD about the pose `q_ref` with the holding torque `tau_ref`
/// as feedforward on the actuated joints (`actuated`, chain order),
/// `τ_k = τ_ref,k + K_p (q_ref − q)_j − K_d q̇_j`, `j = actuated[k]`, gains [`Grasp::HOLD_KP`] and
/// [`Grasp::HOLD_KD`]; unsaturated. One law for the closed loop's gripper and for a controller
/// asked to hold from another simulator.
pub fn hold_law(
    actuated: &[usize],
    q: &[f64],
    qd: &[f64],
    q_ref: &[f64],
    tau_ref: &[f64],
    tau: &mut [f64],
) {
    for (k, &j) in actuated.iter().enumerate() {
        tau[k] = tau_ref[k] + Grasp::HOLD_KP * (q_ref[j] - q[j]) - Grasp::HOLD_KD * qd[j];
    }
}

impl Grasp {
    /// Hold-law stiffness, N·m/rad (5 N·m, the paper's torque limit, at 0.1 rad).
    pub const HOLD_KP: f64 = 50.0;
    /// Hold-law damping, N·m·s/rad.
    pub const HOLD_KD: f64 = 2.0;

    /// A gripper that may close on `bar` at any plant step at or after `armed_from` s.
    pub fn new(bar: Bar, armed_from: f64) -> Result<Self> {
        if !armed_from.is_finite() {
            return Err(Error::NonFinite {
                arg: "armed_from".to_string(),
            });
        }
        Ok(Grasp {
            bar,
            armed_from,
            capture: None,
            closest: (f64::INFINITY, f64::NAN, f64::NAN),
            max_drift: 0.0,
            t: 0.0,
        })
    }

    /// The bar.
    pub fn bar(&self) -> &Bar {
        &self.bar
    }

    /// The catch, if the gripper closed.
    pub fn capture(&self) -> Option<&Capture> {
        self.capture.as_ref()
    }

    /// Closest tip–bar approach seen before the catch (the whole run on a miss):
    /// `(distance m, time s, tip speed m/s)`; the distance is infinite before any step.
    pub fn closest(&self) -> (f64, f64, f64) {
        self.closest
    }

    /// Largest tip–bar distance a plant step produced after the catch, before the projection
    /// put the tip back, m.
    pub fn max_drift(&self) -> f64 {
        self.max_drift
    }

    /// Why the gripper did not close (`None` after a catch).
    pub fn miss_reason(&self) -> Option<String> {
        if self.capture.is_some() {
            return None;
        }
        let (d, t, v) = self.closest;
        if !d.is_finite() {
            return Some("the run ended before the gripper was armed".to_string());
        }
        let b = &self.bar;
        let why = if d > b.capture_radius {
            format!(
                "the tip never came within {:.0} mm of the bar",
                1e3 * b.capture_radius
            )
        } else {
            format!(
                "the tip was within {:.0} mm of the bar only faster than {} m/s",
                1e3 * b.capture_radius,
                b.capture_speed
            )
        };
        Some(format!(
            "{why} (closest approach {:.1} mm at t = {t:.3} s, moving at {v:.3} m/s)",
            1e3 * d
        ))
    }

    /// `(tip − bar, J)` at `q`: J row-major 2×n.
    fn residual(&self, plant: &Robot, q: &[f64], jac: &mut [f64]) -> Vector2<f64> {
        let mut tip = [0.0; 2];
        tip_and_jacobian(plant, q, &mut tip, jac);
        Vector2::new(tip[0] - self.bar.position[0], tip[1] - self.bar.position[1])
    }

    /// `M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹` (n×2) at `q`.
    fn pin_map(plant: &Robot, q: &[f64], jac: &[f64]) -> Result<DMatrix<f64>> {
        let n = plant.n();
        let m = plant.mass_matrix(q)?;
        let chol = m.cholesky().ok_or(Error::SingularMassMatrix)?;
        let jt = DMatrix::from_fn(n, 2, |i, r| jac[r * n + i]);
        let minv_jt = chol.solve(&jt);
        let a = jt.transpose() * &minv_jt;
        let a = Matrix2::new(a[(0, 0)], a[(0, 1)], a[(1, 0)], a[(1, 1)]);
        let inv = a.try_inverse().ok_or_else(|| {
            Error::param(
                "grasp",
                "the tip Jacobian is singular at the bar (the chain is stretched straight)",
            )
        })?;
        let inv = DMatrix::from_fn(2, 2, |i, j| inv[(i, j)]);
        Ok(minv_jt * inv)
    }

    /// Projects `x = [q, q̇]` onto `p(q) = b`, `J q̇ = 0`; returns the kinetic energy removed
    /// from `q̇`, J.
    fn project(&self, plant: &Robot, x: &mut [f64]) -> Result<f64> {
        let n = plant.n();
        let mut jac = vec![0.0; 2 * n];
        for _ in 0..8 {
            let e = self.residual(plant, &x[..n], &mut jac);
            if e.norm() < 1e-13 {
                break;
            }
            let k = Self::pin_map(plant, &x[..n], &jac)?;
            let dq = k * DVector::from_column_slice(e.as_slice());
            for i in 0..n {
                x[i] -= dq[i];
            }
        }
        let q = x[..n].to_vec();
        self.residual(plant, &q, &mut jac);
        let k = Self::pin_map(plant, &q, &jac)?;
        let qd = DVector::from_column_slice(&x[n..]);
        let jm = DMatrix::from_row_slice(2, n, &jac);
        let m = plant.mass_matrix(&q)?;
        let ke0 = 0.5 * qd.dot(&(&m * &qd));
        let qd_new = &qd - k * (jm * &qd);
        let ke1 = 0.5 * qd_new.dot(&(&m * &qd_new));
        x[n..].copy_from_slice(qd_new.as_slice());
        Ok(ke0 - ke1)
    }
    /// The bar's reaction (generalised force, n) at `(q, q̇)` with torques `tau` and other
    /// forces `f`, and the constrained acceleration `q̈` it gives.
    fn reaction(
        &self,
        plant: &Robot,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        f: &[f64],
    ) -> Result<(DVector<f64>, DVector<f64>)> {
        let n = plant.n();
        let mut jac = vec![0.0; 2 * n];
        self.residual(plant, q, &mut jac);
        let mut rhs = DVector::from_column_slice(f) - plant.bias(q, qd)?;
        let mut u = vec![0.0; n];
        plant.add_actuation(tau, &mut u);
        for (r, ui) in rhs.iter_mut().zip(&u) {
            *r += ui;
        }
        let chol = plant
            .mass_matrix(q)?
            .cholesky()
            .ok_or(Error::SingularMassMatrix)?;
        let a_free = chol.solve(&rhs);
        // J̇q̇ = −Σ_i L_i θ̇_i² (cos ψ_i, sin ψ_i), ψ_i the bone angles.
        let (mut th, mut thd) = (0.0, 0.0);
        let mut acc = Vector2::zeros();
        for i in 0..n {
            th += q[i];
            thd += qd[i];
            let l = plant.lengths()[i];
            let psi = plant.bone_angle(i, th);
            acc -= l * thd * thd * Vector2::new(psi.cos(), psi.sin());
        }
        for r in 0..2 {
            acc[r] += (0..n).map(|i| jac[r * n + i] * a_free[i]).sum::<f64>();
        }
        let jt = DMatrix::from_fn(n, 2, |i, r| jac[r * n + i]);
        let minv_jt = chol.solve(&jt);
        let jmj = jt.transpose() * &minv_jt;
        let lam = jmj
            .lu()
            .solve(&DVector::from_column_slice(acc.as_slice()))
            .ok_or_else(|| Error::param("grasp", "the tip Jacobian is singular at the bar"))?;
        let force = &jt * (-&lam);
        let qdd = a_free - minv_jt * lam;
        Ok((force, qdd))
    }
}

impl PlantHook for Grasp {
    /// After the catch: the bar's reaction `Jᵀλ` that keeps the tip's acceleration zero,
    /// `JM⁻¹Jᵀ λ = −J̇q̇ − JM⁻¹(Bτ + f − Cq̇ − G)`, evaluated at the midpoint of the step
    /// predicted with the reaction at its start (held like the torque; second order in `dt`).
    fn external_force(
        &mut self,
        plant: &Robot,
        _t: f64,
        dt: f64,
        x: &[f64],
        tau: &[f64],
        f_ext: &mut [f64],
    ) -> Result<bool> {
        if self.capture.is_none() {
            return Ok(false);
        }
        let n = plant.n();
        let (q, qd) = x.split_at(n);
        let (_, a0) = self.reaction(plant, q, qd, tau, f_ext)?;
        let qm: Vec<f64> = (0..n).map(|i| q[i] + 0.5 * dt * qd[i]).collect();
        let qdm: Vec<f64> = (0..n).map(|i| qd[i] + 0.5 * dt * a0[i]).collect();
        let (f, _) = self.reaction(plant, &qm, &qdm, tau, f_ext)?;
        for i in 0..n {
            f_ext[i] += f[i];
        }
        Ok(true)
    }

    fn after_step(&mut self, plant: &Robot, t: f64, x: &mut [f64]) -> Result<()> {
        let n = plant.n();
        self.t = t;
        let mut jac = vec![0.0; 2 * n];
        let e = self.residual(plant, &x[..n], &mut jac);
        let d = e.norm();
        if self.capture.is_some() {
            self.max_drift = self.max_drift.max(d);
            self.project(plant, x)?;
            return Ok(());
        }
        if t + 1e-12 < self.armed_from {
            return Ok(());
        }
        let v = (0..2)
            .map(|r| (0..n).map(|i| jac[r * n + i] * x[n + i]).sum::<f64>())
            .fold(0.0, |a: f64, c| a.hypot(c));
        if d < self.closest.0 {
            self.closest = (d, t, v);
        }
        if d <= self.bar.capture_radius && v <= self.bar.capture_speed {
            // The impulse first (at the measured configuration), then the jaws centre the bar.
            let mut xi = x.to_vec();
            let k = Self::pin_map(plant, &x[..n], &jac)?;
            let qd = DVector::from_column_slice(&x[n..]);
            let jm = DMatrix::from_row_slice(2, n, &jac);
            let m = plant.mass_matrix(&x[..n])?;
            let qd_new = &qd - k * (jm * &qd);
            let lost = 0.5 * qd.dot(&(&m * &qd)) - 0.5 * qd_new.dot(&(&m * &qd_new));
            xi[n..].copy_from_slice(qd_new.as_slice());
            let lost = lost + self.project(plant, &mut xi)?;
            x.copy_from_slice(&xi);
            self.capture = Some(Capture {
                t,
                distance: d,
                speed: v,
                energy_lost: lost,
            });
        }
        Ok(())
    }

    /// After the catch the swing controller (whose model is the chain hanging from one bar)
    /// hands over to a joint PD hold about the reference pose with the reference's holding
    /// torque as feedforward: `τ = τ_ref + K_p(q_ref − q)_{2…n} − K_d q̇_{2…n}` (a passive law,
    /// stable on the closed chain), gains [`Grasp::HOLD_KP`], [`Grasp::HOLD_KD`].
    fn hold_torque(
        &mut self,
        plant: &Robot,
        x_meas: &[f64],
        q_ref: &[f64],
        tau_ref: &[f64],
        tau: &mut [f64],
    ) -> bool {
        if self.capture.is_none() {
            return false;
        }
        let n = plant.n();
        hold_law(
            plant.actuated_joints(),
            &x_meas[..n],
            &x_meas[n..],
            q_ref,
            tau_ref,
            tau,
        );
        true
    }

    fn time(&self) -> f64 {
        self.t
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::integrate::Rk4;

    /// A passive chain pinned at its tip swings hanging from two points: the tip stays on the
    /// bar and the energy is conserved to second order.
    #[test]
    fn pinned_chain_stays_on_the_bar_and_keeps_its_energy() {
        let r = Robot::paper();
        let q0 = [-2.0, 0.5, -1.2, 0.4];
        let tip = r.tip(&q0).unwrap();
        let bar = Bar::new([tip[0] + 0.01, tip[1]], None, None).unwrap();
        let mut g = Grasp::new(bar, 0.0).unwrap();
        let mut x = [q0.as_slice(), &[0.0; 4]].concat();
        let mut rk = Rk4::new(&r);
        g.after_step(&r, 0.0, &mut x).unwrap();
        let c = *g.capture().expect("caught at rest within 1 cm");
        assert!(c.energy_lost.abs() < 1e-12 && c.distance > 0.009);
        let (k0, v0) = r.energy(&x[..4], &x[4..]).unwrap();
        let h = 1e-3;
        for s in 1..=2000 {
            let mut f = [0.0; 4];
            g.external_force(&r, 0.0, h, &x, &[0.0; 3], &mut f).unwrap();
            rk.step(&r, &mut x, &[0.0; 3], Some(&f), h).unwrap();
            g.after_step(&r, s as f64 * h, &mut x).unwrap();
            let p = r.tip(&x[..4]).unwrap();
            let d = (p[0] - bar.position[0]).hypot(p[1] - bar.position[1]);
            assert!(d < 1e-9, "step {s}: {d}");
            let (k, v) = r.energy(&x[..4], &x[4..]).unwrap();
            // Second order in dt: 2e-5 J over 2 s at 1 ms (2e-7 J at 0.1 ms), kinetic ≈ 1 J.
            assert!((k + v - k0 - v0).abs() < 1e-4, "step {s}: energy drift");
        }
        assert!(g.max_drift() < 1e-4);
    }

    #[test]
    fn outside_the_criterion_nothing_closes() {
        let r = Robot::paper();
        let q0 = [-2.0, 0.5, -1.2, 0.4];
        let tip = r.tip(&q0).unwrap();
        let bar = Bar::new([tip[0] + 0.03, tip[1]], None, None).unwrap();
        let mut g = Grasp::new(bar, 0.0).unwrap();
        let mut x = [q0.as_slice(), &[0.0; 4]].concat();
        g.after_step(&r, 0.0, &mut x).unwrap();
        assert!(g.capture().is_none());
        assert!(g.miss_reason().unwrap().contains("never came within 20 mm"));
        // Close enough but too fast.
        let bar = Bar::new(tip, None, None).unwrap();
        let mut g = Grasp::new(bar, 0.0).unwrap();
        let mut x = [q0.as_slice(), &[1.0, 0.0, 0.0, 0.0]].concat();
        g.after_step(&r, 0.0, &mut x).unwrap();
        assert!(g.capture().is_none());
        assert!(g.miss_reason().unwrap().contains("only faster"));
        assert!(Bar::new([0.0, 0.0], Some(-1.0), None).is_err());
        assert!(Bar::new([f64::NAN, 0.0], None, None).is_err());
    }

    #[test]
    fn the_catch_stops_the_tip_and_reports_the_energy() {
        let r = Robot::paper();
        let q0 = [-2.0, 0.5, -1.2, 0.4];
        let qd0 = [0.1, -0.05, 0.08, 0.02];
        let tip = r.tip(&q0).unwrap();
        let bar = Bar::new(tip, None, None).unwrap();
        let mut g = Grasp::new(bar, 0.0).unwrap();
        let mut x = [q0.as_slice(), qd0.as_slice()].concat();
        let (k0, _) = r.energy(&q0, &qd0).unwrap();
        g.after_step(&r, 0.0, &mut x).unwrap();
        let c = *g.capture().expect("caught");
        let (k1, _) = r.energy(&x[..4], &x[4..]).unwrap();
        assert!((k0 - k1 - c.energy_lost).abs() < 1e-12 && c.energy_lost > 0.0);
        let v = r.tip_velocity(&x[..4], &x[4..]).unwrap();
        assert!(v[0].hypot(v[1]) < 1e-12);
    }

    /// Tip Jacobian (2×n) by a five-point central difference of `Robot::tip` (error ~1e-12):
    /// independent of the kinematics' own Jacobian and of this module.
    fn fd_jacobian(r: &Robot, q: &[f64]) -> DMatrix<f64> {
        let n = q.len();
        let h = 1e-3;
        DMatrix::from_fn(2, n, |row, k| {
            let at = |s: f64| {
                let mut qs = q.to_vec();
                qs[k] += s * h;
                r.tip(&qs).unwrap()[row]
            };
            (at(-2.0) - 8.0 * at(-1.0) + 8.0 * at(1.0) - at(2.0)) / (12.0 * h)
        })
    }

    /// The impulsive projection `q̇ − M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹J q̇` (written out again, from M and the
    /// finite-difference J), and its `M⁻¹Jᵀ(JM⁻¹Jᵀ)⁻¹` map.
    fn reference_map(r: &Robot, q: &[f64]) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let m = r.mass_matrix(q).unwrap();
        let j = fd_jacobian(r, q);
        let minv = m.clone().try_inverse().unwrap();
        let a = &j * &minv * j.transpose();
        let k = &minv * j.transpose() * a.try_inverse().unwrap();
        (m, j, k)
    }

    /// A catch 15 mm off the bar at 0.15 m/s tip speed (inside the criterion, far enough from
    /// the bar that the jaws' re-centring moves `q`): the post-catch `q̇` and the energy lost
    /// equal the paper's impulse at the measured `q`, then the Gauss–Newton centring and the
    /// same impulse at the centred `q`, computed here from `M` and a finite-difference `J`
    /// only. A sign error in the impulse (`q̇ + KJq̇`) moves `q̇⁺` by 1e-4 rad/s here; with
    /// the bar at the tip the later projection hides it.
    #[test]
    fn an_off_centre_catch_matches_the_impulse_formula() {
        let r = Robot::paper();
        let n = 4;
        let q0 = [-2.0, 0.5, -1.2, 0.4];
        let dir = DVector::from_column_slice(&[0.1, -0.05, 0.08, 0.02]);
        let v_dir = fd_jacobian(&r, &q0) * &dir;
        let qd0 = &dir * (0.15 / v_dir.norm());
        let tip = r.tip(&q0).unwrap();
        let bar = Bar::new([tip[0] + 0.012, tip[1] - 0.009], None, None).unwrap();
        let mut g = Grasp::new(bar, 0.0).unwrap();
        let mut x = [q0.as_slice(), qd0.as_slice()].concat();
        g.after_step(&r, 0.0, &mut x).unwrap();
        let c = *g.capture().expect("caught at 15 mm, 0.15 m/s");
        assert!((c.distance - 0.015).abs() < 1e-12 && (c.speed - 0.15).abs() < 1e-9);

        // The impulse at the measured configuration.
        let ke = |m: &DMatrix<f64>, v: &DVector<f64>| 0.5 * v.dot(&(m * v));
        let (m0, j0, k0) = reference_map(&r, &q0);
        let qd1 = &qd0 - &k0 * (&j0 * &qd0);
        let mut lost = ke(&m0, &qd0) - ke(&m0, &qd1);
        // The jaws centre the bar: Gauss–Newton in the M metric, then the impulse again.
        let mut q = DVector::from_column_slice(&q0);
        for _ in 0..8 {
            let p = r.tip(q.as_slice()).unwrap();
            let e = DVector::from_column_slice(&[p[0] - bar.position[0], p[1] - bar.position[1]]);
            if e.norm() < 1e-13 {
                break;
            }
            let (_, _, k) = reference_map(&r, q.as_slice());
            q -= k * e;
        }
        let (m1, j1, k1) = reference_map(&r, q.as_slice());
        let qd2 = &qd1 - &k1 * (&j1 * &qd1);
        lost += ke(&m1, &qd1) - ke(&m1, &qd2);

        for i in 0..n {
            assert!((x[i] - q[i]).abs() < 1e-9, "q[{i}]: {} vs {}", x[i], q[i]);
            assert!(
                (x[n + i] - qd2[i]).abs() < 1e-9,
                "qd[{i}]: {} vs {}",
                x[n + i],
                qd2[i]
            );
        }
        assert!(
            (c.energy_lost - lost).abs() < 1e-9,
            "energy lost {} vs {lost}",
            c.energy_lost
        );
        // The tip is on the bar and at rest, and the catch took energy out.
        let p = r.tip(&x[..n]).unwrap();
        assert!((p[0] - bar.position[0]).hypot(p[1] - bar.position[1]) < 1e-12);
        assert!((fd_jacobian(&r, &x[..n]) * DVector::from_column_slice(&x[n..])).norm() < 1e-9);
        assert!(lost > 1e-4, "{lost}");
    }
}
