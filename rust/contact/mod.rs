//! Contact between the robot, free rigid discs and fixed walls: detection with parry, resolution
//! with velocity-level impulses.
//!
//! # Model: impulses with Newton restitution and Coulomb friction
//!
//! Contacts are resolved as *impacts* (instantaneous impulses on the velocities), not with a
//! stiff spring–damper. A spring–damper stiff enough to keep a 0.4 kg disc from sinking into a
//! link at metres per second has contact times far below the 1 ms plant step: it would need
//! sub-stepping (or a stiff integrator) in the middle of the RK4 plant, plus stiffness and
//! damping constants nobody can measure for this robot. The impulse model needs only the
//! coefficient of restitution `e` and the friction coefficient `μ`, works at the plant step, and
//! conserves momentum exactly by construction.
//!
//! For a contact between participants A and B (A is the robot link, or a free body; B a free
//! body or a wall) with unit normal `n` from A to B, tangent `t = ẑ × n`, at the point `p`:
//!
//! - the relative velocity of B with respect to A at `p` is `u = v_B(p) − v_A(p)`, written
//!   `(u_n, u_t)` in the contact frame;
//! - an impulse `P` on B (and `−P` on A) changes it by `Δu = K P`, with the contact-space
//!   inverse inertia `K = K_A + K_B`: `J M⁻¹ Jᵀ` for the robot (`J` the 2×n Jacobian of the
//!   material point `p` of the link, `M` the mass matrix, so the robot's velocity jump is
//!   `Δq̇ = −M⁻¹ Jᵀ P`), `I/m + r⊥ r⊥ᵀ/I_b` for a free disc (`r⊥ = ẑ × (p − centre)`, a uniform
//!   disc, `I_b = m r²/2`), and 0 for a wall (infinite mass). Along the normal this is the
//!   effective mass `1/(nᵀ J M⁻¹ Jᵀ n + 1/m)` of a frictionless central hit.
//! - Newton's law sets the normal velocity after the impact to `u_n⁺ = −e u_n⁻` (with `e = 0`
//!   below `restitution_threshold`, so resting contacts do not jitter); Coulomb's law keeps
//!   `|P_t| ≤ μ P_n`: the sticking impulse (`u_t⁺ = 0`) if it lies in the friction cone, else
//!   the sliding impulse on the cone's edge that still meets the normal law. With one contact
//!   this is solved exactly; several simultaneous contacts are solved by projected block
//!   Gauss–Seidel on the accumulated impulses.
//! - Newton restitution with friction can *gain* energy on coupled systems (Kane's
//!   counter-example): when the solved impulses would raise the kinetic energy, the friction
//!   coefficient of that impact is reduced (bisection) until they do not. Frictionless impacts
//!   with `e = 1` conserve the kinetic energy exactly; with `e < 1` they dissipate it.
//!
//! The grip is a fixed pivot: the reaction it exerts during an impact is whatever the robot's
//! constrained dynamics (`M Δq̇ = −Jᵀ P`) imply. Angular momentum about the grip of robot and
//! discs together is therefore conserved through an impact (the grip reaction has no moment
//! about it); linear momentum is not (the bar pushes back).
//!
//! # Time stepping and tunnelling
//!
//! [`ContactModel::step`] runs once per plant step, after the robot's RK4 step to `t`:
//! it advances the free bodies over the same interval (ballistic, exact), then detects every
//! pair with parry's signed `contact` query and resolves *speculatively*: a pair is treated as
//! an impact if it touches already, or if it is approaching fast enough to close its gap `d`
//! within the next step (`d + u_n h ≤ 0`, `h` the step). The impact is therefore applied up to
//! one step (1 ms) before the surfaces meet, at a gap below `|u_n| h` (5 mm at 5 m/s), and the
//! surfaces do not interpenetrate: there is no tunnelling at any speed whose per-step travel
//! the linear prediction covers, independent of the shapes' thickness. A residual overlap
//! deeper than `slop` (from curvature of the links' paths within a step, or bodies created
//! overlapping) is removed at a fraction `recovery` of its depth per step by moving the
//! positions (mass-weighted, along the normal), never the velocities: the correction injects no
//! kinetic energy.
//!
//! Self-contact of the chain is not modelled (the planner keeps non-adjacent links apart); free
//! bodies collide with the robot, the walls and each other.
//!
//! The pieces: [`ContactParams`] and the [`ContactEvent`]s (`events.rs`), the free discs'
//! [`BodyState`] (`body.rs`), detection and positional correction (`detect.rs`), the impulse
//! solve (`impulse.rs`).

mod body;
mod detect;
mod events;
mod impulse;

pub use body::BodyState;
pub use events::{ContactEvent, ContactParams, Participant};

use nalgebra::{Cholesky, DVector, Dyn};

use crate::collision::check_obstacles;
use crate::error::{check_finite, check_len, Error, Result};
use crate::model::Robot;
use crate::plant::PlantHook;
use crate::scene::{FreeBody, Obstacle};

/// A pair close enough to be checked for an impact.
struct Candidate {
    first: Participant,
    second: Participant,
    n: [f64; 2],
    p: [f64; 2],
    gap: f64,
}

/// One active contact during a resolution.
#[derive(Debug, Clone)]
struct Row {
    first: Participant,
    second: Participant,
    n: [f64; 2],
    t: [f64; 2],
    p: [f64; 2],
    gap: f64,
    /// Robot part when `first` is a link: `Jᵀn`, `Jᵀt`, `M⁻¹Jᵀn`, `M⁻¹Jᵀt` (each n).
    jn: Vec<f64>,
    jt: Vec<f64>,
    wn: Vec<f64>,
    wt: Vec<f64>,
    /// `K` in the contact frame: `[nn, nt, tt]`.
    k: [f64; 3],
    /// Normal velocity the impact must reach at least.
    target: f64,
    /// Accumulated impulse `(P_n, P_t)` on `second`.
    imp: [f64; 2],
}

/// Free bodies and walls around one robot, advanced and resolved once per plant step.
#[derive(Debug, Clone)]
pub struct ContactModel {
    robot: Robot,
    bodies: Vec<BodyState>,
    obstacles: Vec<Obstacle>,
    params: ContactParams,
    t: f64,
    events: Vec<ContactEvent>,
    /// Per step (row) and body: centre, velocity (2 each), spin.
    positions: Vec<f64>,
    velocities: Vec<f64>,
    spins: Vec<f64>,
    joints: Vec<[f64; 2]>,
    rows: Vec<Row>,
}

impl ContactModel {
    /// A model for `robot` with free `bodies` and fixed `obstacles` (walls) at time `t0` (s).
    /// The bodies' histories start with their initial state.
    pub fn new(
        robot: &Robot,
        bodies: &[FreeBody],
        obstacles: &[Obstacle],
        params: ContactParams,
        t0: f64,
    ) -> Result<Self> {
        params.validate()?;
        check_obstacles(obstacles)?;
        for (i, b) in bodies.iter().enumerate() {
            // Bodies are plain structs: re-validate hand-built ones, naming the entry.
            FreeBody::new(b.center, b.radius, b.mass, b.velocity, b.gravity).map_err(
                |e| match e {
                    Error::InvalidParameter { field, reason } => Error::InvalidParameter {
                        field: format!("bodies[{i}].{field}"),
                        reason,
                    },
                    other => other,
                },
            )?;
        }
        if !t0.is_finite() {
            return Err(Error::param("t0", format!("must be finite, got {t0}")));
        }
        let mut m = ContactModel {
            robot: robot.clone(),
            bodies: bodies.iter().map(BodyState::from_free).collect(),
            obstacles: obstacles.to_vec(),
            params,
            t: t0,
            events: Vec::new(),
            positions: Vec::new(),
            velocities: Vec::new(),
            spins: Vec::new(),
            joints: Vec::with_capacity(robot.n() + 1),
            rows: Vec::new(),
        };
        m.record();
        Ok(m)
    }

    /// Reserves history for `steps` more steps (avoids reallocation in long runs).
    pub fn reserve(&mut self, steps: usize) {
        let nb = self.bodies.len();
        self.positions.reserve(2 * nb * steps);
        self.velocities.reserve(2 * nb * steps);
        self.spins.reserve(nb * steps);
    }

    fn record(&mut self) {
        for b in &self.bodies {
            self.positions.extend_from_slice(&b.center);
            self.velocities.extend_from_slice(&b.velocity);
            self.spins.push(b.omega);
        }
    }

    /// The robot the model was built for.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
    /// Current time of the bodies, s.
    pub fn time(&self) -> f64 {
        self.t
    }
    /// Current body states.
    pub fn bodies(&self) -> &[BodyState] {
        &self.bodies
    }
    /// The walls.
    pub fn obstacles(&self) -> &[Obstacle] {
        &self.obstacles
    }
    /// The parameters.
    pub fn params(&self) -> &ContactParams {
        &self.params
    }
    /// Every impact so far, in time order.
    pub fn events(&self) -> &[ContactEvent] {
        &self.events
    }
    /// Number of recorded instants (initial state plus one per step).
    pub fn history_len(&self) -> usize {
        if self.bodies.is_empty() {
            0
        } else {
            self.spins.len() / self.bodies.len()
        }
    }
    /// History of body `i`: centres and velocities (`S × 2`, row-major) and spins (`S`), where
    /// `S` = [`ContactModel::history_len`]. `None` if `i` is out of range.
    pub fn history(&self, i: usize) -> Option<(Vec<f64>, Vec<f64>, Vec<f64>)> {
        let nb = self.bodies.len();
        if i >= nb {
            return None;
        }
        let s = self.history_len();
        let mut p = Vec::with_capacity(2 * s);
        let mut v = Vec::with_capacity(2 * s);
        let mut w = Vec::with_capacity(s);
        for k in 0..s {
            let j = k * nb + i;
            p.extend_from_slice(&self.positions[2 * j..2 * j + 2]);
            v.extend_from_slice(&self.velocities[2 * j..2 * j + 2]);
            w.push(self.spins[j]);
        }
        Some((p, v, w))
    }

    /// Total kinetic energy of the robot at `x = [q, q̇]` and the free bodies, J.
    pub fn kinetic_energy(&self, x: &[f64]) -> Result<f64> {
        let n = self.robot.n();
        check_len("x", x, 2 * n)?;
        let (kin, _) = self.robot.energy(&x[..n], &x[n..])?;
        Ok(kin + self.bodies.iter().map(BodyState::kinetic).sum::<f64>())
    }

    /// One plant step: the robot has just been integrated to time `t` (state `x = [q, q̇]`,
    /// modified in place by impacts); the bodies follow over the same interval, then contacts
    /// are detected and resolved. Returns the number of impacts resolved.
    pub fn step(&mut self, robot: &Robot, t: f64, x: &mut [f64]) -> Result<usize> {
        let n = self.robot.n();
        if robot.n() != n {
            return Err(Error::param(
                "plant",
                format!(
                    "the contact model was built for {n} links, the plant has {}",
                    robot.n()
                ),
            ));
        }
        check_len("x", x, 2 * n)?;
        check_finite("x", x)?;
        let h = t - self.t;
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::param(
                "t",
                format!(
                    "must be later than the previous step ({} s), got {t}",
                    self.t
                ),
            ));
        }
        for b in &mut self.bodies {
            b.advance(h);
        }
        self.t = t;
        let count = self.resolve(x, h)?;
        self.record();
        Ok(count)
    }

    /// Detects and resolves the impacts at the current instant, with look-ahead `h` (s: the
    /// step length); changes `x`'s velocities and the bodies' velocities. Returns the number of
    /// impacts recorded.
    pub fn resolve(&mut self, x: &mut [f64], h: f64) -> Result<usize> {
        let n = self.robot.n();
        check_len("x", x, 2 * n)?;
        check_finite("x", x)?;
        if !(h.is_finite() && h > 0.0) {
            return Err(Error::param(
                "h",
                format!("must be finite and positive, got {h}"),
            ));
        }
        self.detect(x, h)?;
        if self.rows.is_empty() {
            return Ok(0);
        }
        let has_robot = self
            .rows
            .iter()
            .any(|r| matches!(r.first, Participant::Link(_)));
        let q = x[..n].to_vec();
        // The robot's mass matrix once per impact (only when the robot is involved).
        let mass = if has_robot {
            let m = self.robot.mass_matrix(&q)?;
            let chol = Cholesky::<f64, Dyn>::new(m.clone()).ok_or(Error::SingularMassMatrix)?;
            Some((m, chol))
        } else {
            None
        };
        if let Some((_, chol)) = &mass {
            for r in self.rows.iter_mut() {
                if let Participant::Link(_) = r.first {
                    r.wn = chol
                        .solve(&DVector::from_column_slice(&r.jn))
                        .as_slice()
                        .to_vec();
                    r.wt = chol
                        .solve(&DVector::from_column_slice(&r.jt))
                        .as_slice()
                        .to_vec();
                }
            }
        }
        // Contact-frame inverse inertias, approach velocities, targets.
        let p = self.params;
        let qd0 = x[n..].to_vec();
        for i in 0..self.rows.len() {
            let k = self.k_of(&self.rows[i]);
            let u = self.rel_velocity(&self.rows[i], &qd0);
            let r = &mut self.rows[i];
            r.k = k;
            let e = if u[0] < -p.restitution_threshold {
                p.restitution
            } else {
                0.0
            };
            r.target = (-e * u[0]).max(0.0);
        }
        let bodies0 = self.bodies.clone();
        let kin = |m: &Self, qd: &[f64]| -> f64 {
            let robot = match &mass {
                Some((mm, _)) => {
                    let v = DVector::from_column_slice(qd);
                    0.5 * v.dot(&(mm * &v))
                }
                None => 0.0,
            };
            robot + m.bodies.iter().map(BodyState::kinetic).sum::<f64>()
        };
        let e_before = kin(self, &qd0);
        let mut qd = qd0.clone();
        self.solve(&mut qd, p.friction);
        let tol = 1e-12 * e_before.max(1e-12);
        if p.friction > 0.0 && kin(self, &qd) > e_before + tol {
            // Newton restitution with friction would create energy: largest μ' < μ that does not.
            let (mut lo, mut hi) = (0.0, p.friction);
            for _ in 0..40 {
                let mid = 0.5 * (lo + hi);
                self.bodies.copy_from_slice(&bodies0);
                qd.copy_from_slice(&qd0);
                self.solve(&mut qd, mid);
                if kin(self, &qd) > e_before + tol {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            self.bodies.copy_from_slice(&bodies0);
            qd.copy_from_slice(&qd0);
            self.solve(&mut qd, lo);
        }
        x[n..].copy_from_slice(&qd);
        self.push_apart(x);
        let mut count = 0;
        for r in &self.rows {
            if r.imp[0] > 0.0 {
                let imp = [
                    r.imp[0] * r.n[0] + r.imp[1] * r.t[0],
                    r.imp[0] * r.n[1] + r.imp[1] * r.t[1],
                ];
                self.events.push(ContactEvent {
                    t: self.t,
                    first: r.first,
                    second: r.second,
                    impulse: imp,
                    point: r.p,
                    normal: r.n,
                    gap: r.gap,
                });
                count += 1;
            }
        }
        Ok(count)
    }
}

/// The plant hook of the runner and of [`crate::integrate::rollout`]: one
/// [`ContactModel::step`] after every plant step.
impl PlantHook for ContactModel {
    fn after_step(&mut self, plant: &Robot, t: f64, x: &mut [f64]) -> Result<()> {
        self.step(plant, t, x).map(|_| ())
    }
    fn time(&self) -> f64 {
        ContactModel::time(self)
    }
    fn reserve(&mut self, steps: usize) {
        ContactModel::reserve(self, steps);
    }
}
