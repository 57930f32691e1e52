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

use nalgebra::{Cholesky, DMatrix, DVector, Dyn};
use parry2d_f64::query::Contact;

use crate::collision::{capsule_disc, check_obstacles, disc_disc};
use crate::error::{check_finite, check_len, Error, Result};
use crate::model::{Robot, GRAVITY};
use crate::plant::PlantHook;
use crate::scene::{FreeBody, Obstacle};

/// Material and numerical parameters of the contact model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactParams {
    /// Newton coefficient of restitution `e ∈ [0, 1]` (0: plastic, 1: elastic).
    pub restitution: f64,
    /// Coulomb friction coefficient `μ ≥ 0`.
    pub friction: f64,
    /// Approach speed (m/s) below which an impact is treated as plastic (`e = 0`).
    pub restitution_threshold: f64,
    /// Overlap depth (m) tolerated without positional correction; gaps below it count as touching.
    pub slop: f64,
    /// Fraction of a deeper overlap removed per step, in `[0, 1]`.
    pub recovery: f64,
}

impl Default for ContactParams {
    /// `e = 0.5`, `μ = 0.3` (a hard plastic or metal disc on an aluminium link), threshold
    /// 0.01 m/s, slop 0.1 mm, recovery 0.2.
    fn default() -> Self {
        ContactParams {
            restitution: 0.5,
            friction: 0.3,
            restitution_threshold: 0.01,
            slop: 1e-4,
            recovery: 0.2,
        }
    }
}

impl ContactParams {
    /// `Err` naming the first non-physical field.
    pub fn validate(&self) -> Result<()> {
        let checks = [
            (
                "restitution",
                self.restitution,
                (0.0..=1.0).contains(&self.restitution),
            ),
            ("friction", self.friction, self.friction >= 0.0),
            (
                "restitution_threshold",
                self.restitution_threshold,
                self.restitution_threshold >= 0.0,
            ),
            ("slop", self.slop, self.slop >= 0.0),
            (
                "recovery",
                self.recovery,
                (0.0..=1.0).contains(&self.recovery),
            ),
        ];
        for (name, v, ok) in checks {
            if !(v.is_finite() && ok) {
                let want = match name {
                    "restitution" | "recovery" => "in [0, 1]",
                    _ => "finite and ≥ 0",
                };
                return Err(Error::param(name, format!("must be {want}, got {v}")));
            }
        }
        Ok(())
    }
}

/// One side of a contact.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Participant {
    /// Robot link (0-based, link 0 hangs from the grip).
    Link(usize),
    /// Free body (index into the model's bodies).
    Body(usize),
    /// Fixed wall (index into the model's obstacles).
    Obstacle(usize),
}

/// One resolved impact. The impulse acts from `first` on `second`; `first` receives its negative.
/// `first` is the robot link when the robot is involved, else a free body; `second` is a free
/// body or a wall. A sustained contact (pushing against a wall) gives one event per step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactEvent {
    /// Time, s.
    pub t: f64,
    /// Who pushes.
    pub first: Participant,
    /// Who is pushed.
    pub second: Participant,
    /// Impulse on `second` in the world frame, N·s.
    pub impulse: [f64; 2],
    /// Point of application (both sides), m.
    pub point: [f64; 2],
    /// Unit contact normal from `first` toward `second`.
    pub normal: [f64; 2],
    /// Signed gap at the impact, m (≤ one step's travel; negative when overlapping).
    pub gap: f64,
}

impl ContactEvent {
    /// The robot link involved, if any.
    pub fn link(&self) -> Option<usize> {
        match self.first {
            Participant::Link(l) => Some(l),
            _ => None,
        }
    }
    /// The free body involved (the first one for body–body contacts), if any.
    pub fn body(&self) -> Option<usize> {
        match (self.first, self.second) {
            (Participant::Body(b), _) | (Participant::Link(_), Participant::Body(b)) => Some(b),
            _ => None,
        }
    }
    /// The wall involved, if any.
    pub fn obstacle(&self) -> Option<usize> {
        match self.second {
            Participant::Obstacle(k) => Some(k),
            _ => None,
        }
    }
    /// The second free body of a body–body contact.
    pub fn other_body(&self) -> Option<usize> {
        match (self.first, self.second) {
            (Participant::Body(_), Participant::Body(b)) => Some(b),
            _ => None,
        }
    }

    /// The `(first, second)` pair that the accessors [`link`](Self::link),
    /// [`body`](Self::body), [`obstacle`](Self::obstacle) and [`other_body`](Self::other_body)
    /// describe (their inverse): link–body, link–wall, body–wall or body–body.
    pub fn participants(
        link: Option<usize>,
        body: Option<usize>,
        obstacle: Option<usize>,
        other_body: Option<usize>,
    ) -> Result<(Participant, Participant)> {
        use Participant::{Body, Link, Obstacle};
        match (link, body, obstacle, other_body) {
            (Some(l), Some(b), None, None) => Ok((Link(l), Body(b))),
            (Some(l), None, Some(k), None) => Ok((Link(l), Obstacle(k))),
            (None, Some(b), Some(k), None) => Ok((Body(b), Obstacle(k))),
            (None, Some(b), None, Some(c)) => Ok((Body(b), Body(c))),
            _ => Err(Error::param(
                "link",
                format!(
                    "link={link:?}, body={body:?}, obstacle={obstacle:?}, \
                     other_body={other_body:?} is no contact pair (link–body, link–obstacle, \
                     body–obstacle or body–other_body)"
                ),
            )),
        }
    }
}

/// State of one free disc during a simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Centre, m.
    pub center: [f64; 2],
    /// Velocity of the centre, m/s.
    pub velocity: [f64; 2],
    /// Spin, rad/s (counter-clockwise); only friction changes it.
    pub omega: f64,
    /// Radius, m.
    pub radius: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Moment of inertia about the centre, kg·m² (uniform disc, `m r²/2`).
    pub inertia: f64,
    /// Whether gravity acts on it.
    pub gravity: bool,
}

impl BodyState {
    fn from_free(b: &FreeBody) -> Self {
        BodyState {
            center: b.center,
            velocity: b.velocity,
            omega: 0.0,
            radius: b.radius,
            mass: b.mass,
            inertia: 0.5 * b.mass * b.radius * b.radius,
            gravity: b.gravity,
        }
    }

    /// Exact ballistic motion over `h` seconds.
    fn advance(&mut self, h: f64) {
        let g = if self.gravity { GRAVITY } else { 0.0 };
        self.center[0] += self.velocity[0] * h;
        self.center[1] += self.velocity[1] * h - 0.5 * g * h * h;
        self.velocity[1] -= g * h;
    }

    fn velocity_at(&self, p: [f64; 2]) -> [f64; 2] {
        let r = [p[0] - self.center[0], p[1] - self.center[1]];
        [
            self.velocity[0] - self.omega * r[1],
            self.velocity[1] + self.omega * r[0],
        ]
    }

    /// Applies the impulse `imp` (world) at `p`.
    fn apply(&mut self, imp: [f64; 2], p: [f64; 2]) {
        let r = [p[0] - self.center[0], p[1] - self.center[1]];
        self.velocity[0] += imp[0] / self.mass;
        self.velocity[1] += imp[1] / self.mass;
        self.omega += (r[0] * imp[1] - r[1] * imp[0]) / self.inertia;
    }

    /// Contact-frame inverse inertia `[[nn, nt], [nt, tt]]` at `p`.
    fn k_block(&self, p: [f64; 2], n: [f64; 2], t: [f64; 2]) -> [f64; 3] {
        let r = [p[0] - self.center[0], p[1] - self.center[1]];
        let rp = [-r[1], r[0]];
        let (an, at) = (dot(rp, n), dot(rp, t));
        let im = 1.0 / self.mass;
        let ii = 1.0 / self.inertia;
        [im + ii * an * an, ii * an * at, im + ii * at * at]
    }

    fn kinetic(&self) -> f64 {
        0.5 * self.mass * dot(self.velocity, self.velocity)
            + 0.5 * self.inertia * self.omega * self.omega
    }
}

fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

fn vec2(v: parry2d_f64::math::Vector) -> [f64; 2] {
    [v.x, v.y]
}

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

    /// Positional correction of overlaps deeper than `slop`: a fraction `recovery` of the excess
    /// depth is removed by moving the configuration along the contact normal, weighted by the
    /// inverse masses (`Δq = −M⁻¹Jᵀn·λ` for the robot, `Δc = n·λ/m` for a disc). Velocities are
    /// untouched, so no kinetic energy is injected (a velocity bias would be: Baumgarte).
    fn push_apart(&mut self, x: &mut [f64]) {
        let n = self.robot.n();
        let p = self.params;
        for i in 0..self.rows.len() {
            let r = &self.rows[i];
            let excess = -r.gap - p.slop;
            if excess <= 0.0 || p.recovery == 0.0 {
                continue;
            }
            let inv = |side: Participant| -> f64 {
                match side {
                    Participant::Link(_) => r.jn.iter().zip(&r.wn).map(|(a, b)| a * b).sum(),
                    Participant::Body(b) => 1.0 / self.bodies[b].mass,
                    Participant::Obstacle(_) => 0.0,
                }
            };
            let k = inv(r.first) + inv(r.second);
            if k <= 1e-14 {
                continue;
            }
            let lambda = p.recovery * excess / k;
            let nrm = r.n;
            match r.first {
                Participant::Link(_) => {
                    for (qc, w) in x[..n].iter_mut().zip(&r.wn) {
                        *qc -= w * lambda;
                    }
                }
                Participant::Body(b) => {
                    let m = self.bodies[b].mass;
                    self.bodies[b].center[0] -= nrm[0] * lambda / m;
                    self.bodies[b].center[1] -= nrm[1] * lambda / m;
                }
                Participant::Obstacle(_) => {}
            }
            if let Participant::Body(b) = r.second {
                let m = self.bodies[b].mass;
                self.bodies[b].center[0] += nrm[0] * lambda / m;
                self.bodies[b].center[1] += nrm[1] * lambda / m;
            }
        }
    }

    /// Fills `self.rows` with the pairs that touch or will close their gap within `h`.
    fn detect(&mut self, x: &[f64], h: f64) -> Result<()> {
        self.rows.clear();
        let n = self.robot.n();
        let (q, qd) = x.split_at(n);
        let slop = self.params.slop;
        self.robot.joints_into(q, &mut self.joints);
        // Speed bound of any robot point: Σ_j |q̇_j| · (distance from joint j to the tip + r).
        let reach = self.robot.reach() + self.robot.link_radius();
        let robot_speed: f64 = qd.iter().map(|w| w.abs()).sum::<f64>() * reach;
        let body_speed =
            |b: &BodyState| dot(b.velocity, b.velocity).sqrt() + b.omega.abs() * b.radius;
        // Pairs within reach of each other over the next step (or touching).
        let mut cand: Vec<Candidate> = Vec::new();
        let mut consider = |first, second, c: Contact, speed: f64| {
            if c.dist <= slop || c.dist <= speed * h {
                cand.push(Candidate {
                    first,
                    second,
                    n: vec2(c.normal1),
                    p: vec2((c.point1 + c.point2) * 0.5),
                    gap: c.dist,
                });
            }
        };
        for l in 0..n {
            let cap = self.robot.link_capsule(&self.joints, l);
            for (i, b) in self.bodies.iter().enumerate() {
                let c = capsule_disc(&cap, b.center, b.radius)?;
                consider(
                    Participant::Link(l),
                    Participant::Body(i),
                    c,
                    robot_speed + body_speed(b),
                );
            }
            for (k, o) in self.obstacles.iter().enumerate() {
                let c = capsule_disc(&cap, o.center, o.radius)?;
                consider(
                    Participant::Link(l),
                    Participant::Obstacle(k),
                    c,
                    robot_speed,
                );
            }
        }
        for (i, a) in self.bodies.iter().enumerate() {
            for (k, o) in self.obstacles.iter().enumerate() {
                let c = disc_disc(a.center, a.radius, o.center, o.radius)?;
                consider(
                    Participant::Body(i),
                    Participant::Obstacle(k),
                    c,
                    body_speed(a),
                );
            }
            for (j, b) in self.bodies.iter().enumerate().skip(i + 1) {
                let c = disc_disc(a.center, a.radius, b.center, b.radius)?;
                consider(
                    Participant::Body(i),
                    Participant::Body(j),
                    c,
                    body_speed(a) + body_speed(b),
                );
            }
        }
        for Candidate {
            first,
            second,
            n: nrm,
            p,
            gap,
        } in cand
        {
            let t = [-nrm[1], nrm[0]];
            let mut row = Row {
                first,
                second,
                n: nrm,
                t,
                p,
                gap,
                jn: Vec::new(),
                jt: Vec::new(),
                wn: Vec::new(),
                wt: Vec::new(),
                k: [0.0; 3],
                target: 0.0,
                imp: [0.0; 2],
            };
            if let Participant::Link(l) = first {
                let j = self.material_point_jacobian(q, l, p)?;
                row.jn = (0..n)
                    .map(|c| j[(0, c)] * nrm[0] + j[(1, c)] * nrm[1])
                    .collect();
                row.jt = (0..n)
                    .map(|c| j[(0, c)] * t[0] + j[(1, c)] * t[1])
                    .collect();
            }
            let u = self.rel_velocity(&row, qd);
            // Touching, or closing the gap before the next step.
            if gap <= slop || gap + u[0] * h <= 0.0 {
                self.rows.push(row);
            }
        }
        Ok(())
    }

    /// Jacobian (2×n) of the material point of link `l` currently at `p`: the axis point's
    /// Jacobian from [`Robot::point_jacobian`] plus the rotation of the offset from the axis.
    fn material_point_jacobian(&self, q: &[f64], l: usize, p: [f64; 2]) -> Result<DMatrix<f64>> {
        let a = self.joints[l];
        let b = self.joints[l + 1];
        let len = self.robot.lengths()[l];
        let e = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
        let s = dot([p[0] - a[0], p[1] - a[1]], e).clamp(0.0, len);
        let mut j = self.robot.point_jacobian(q, l, s)?;
        let off = [p[0] - a[0] - s * e[0], p[1] - a[1] - s * e[1]];
        for c in 0..=l {
            j[(0, c)] -= off[1];
            j[(1, c)] += off[0];
        }
        Ok(j)
    }

    fn k_of(&self, r: &Row) -> [f64; 3] {
        let mut k = [0.0; 3];
        for side in [r.first, r.second] {
            let add = match side {
                Participant::Link(_) => {
                    let d = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
                    [d(&r.jn, &r.wn), d(&r.jn, &r.wt), d(&r.jt, &r.wt)]
                }
                Participant::Body(i) => self.bodies[i].k_block(r.p, r.n, r.t),
                Participant::Obstacle(_) => [0.0; 3],
            };
            for c in 0..3 {
                k[c] += add[c];
            }
        }
        k
    }

    /// `(u_n, u_t)`: velocity of `second` relative to `first` at the contact point.
    fn rel_velocity(&self, r: &Row, qd: &[f64]) -> [f64; 2] {
        let vel = |side: Participant| -> [f64; 2] {
            match side {
                Participant::Link(_) => [
                    r.jn.iter().zip(qd).map(|(a, b)| a * b).sum(),
                    r.jt.iter().zip(qd).map(|(a, b)| a * b).sum(),
                ],
                Participant::Body(i) => {
                    let v = self.bodies[i].velocity_at(r.p);
                    [dot(v, r.n), dot(v, r.t)]
                }
                Participant::Obstacle(_) => [0.0, 0.0],
            }
        };
        let (a, b) = (vel(r.first), vel(r.second));
        [b[0] - a[0], b[1] - a[1]]
    }

    /// Applies the contact-frame impulse increment `d` of row `i` to both sides.
    fn apply(&mut self, i: usize, d: [f64; 2], qd: &mut [f64]) {
        let r = &self.rows[i];
        let w = [d[0] * r.n[0] + d[1] * r.t[0], d[0] * r.n[1] + d[1] * r.t[1]];
        let p = r.p;
        match r.first {
            Participant::Link(_) => {
                for (c, v) in qd.iter_mut().enumerate() {
                    *v -= r.wn[c] * d[0] + r.wt[c] * d[1];
                }
            }
            Participant::Body(b) => self.bodies[b].apply([-w[0], -w[1]], p),
            Participant::Obstacle(_) => {}
        }
        match r.second {
            Participant::Body(b) => self.bodies[b].apply(w, p),
            Participant::Link(_) | Participant::Obstacle(_) => {}
        }
    }

    /// Projected block Gauss–Seidel over the rows with friction coefficient `mu`; exact in one
    /// sweep for a single contact.
    fn solve(&mut self, qd: &mut [f64], mu: f64) {
        for r in self.rows.iter_mut() {
            r.imp = [0.0; 2];
        }
        let sweeps = if self.rows.len() == 1 { 1 } else { 100 };
        for _ in 0..sweeps {
            let mut change: f64 = 0.0;
            let mut scale: f64 = 0.0;
            for i in 0..self.rows.len() {
                let u = self.rel_velocity(&self.rows[i], qd);
                let r = &self.rows[i];
                let [knn, knt, ktt] = r.k;
                // Velocity without this row's own impulse.
                let u0 = [
                    u[0] - knn * r.imp[0] - knt * r.imp[1],
                    u[1] - knt * r.imp[0] - ktt * r.imp[1],
                ];
                let new = block_impulse(r.k, u0, r.target, mu);
                let d = [new[0] - r.imp[0], new[1] - r.imp[1]];
                change = change.max(d[0].abs().max(d[1].abs()));
                scale = scale.max(new[0].abs());
                self.rows[i].imp = new;
                self.apply(i, d, qd);
            }
            if change <= 1e-13 * scale.max(1e-300) {
                break;
            }
        }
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

/// The impulse `(P_n, P_t)` of one contact with inverse inertia `k = [nn, nt, tt]`, velocity
/// `u0` without it, normal target `target`, friction `mu`: sticking if inside the cone, else
/// sliding on the cone's edge; zero if the contact separates by itself.
fn block_impulse(k: [f64; 3], u0: [f64; 2], target: f64, mu: f64) -> [f64; 2] {
    let [knn, knt, ktt] = k;
    if knn <= 1e-14 {
        return [0.0, 0.0]; // nothing can move along the normal (a point at the grip).
    }
    let dn = target - u0[0];
    let frictionless = [(dn / knn).max(0.0), 0.0];
    if dn <= 0.0 {
        // Separating fast enough without this contact: no impulse (it cannot pull).
        return [0.0, 0.0];
    }
    if mu == 0.0 {
        return frictionless;
    }
    let det = knn * ktt - knt * knt;
    if det > 1e-12 * knn * ktt {
        // Sticking: u_n⁺ = target, u_t⁺ = 0.
        let dt = -u0[1];
        let pn = (ktt * dn - knt * dt) / det;
        let pt = (knn * dt - knt * dn) / det;
        if pn >= 0.0 && pt.abs() <= mu * pn {
            return [pn, pt];
        }
        // Sliding: P_t = σ μ P_n with σ the sticking impulse's direction; the normal law fixes P_n.
        let sigma = if pt >= 0.0 { 1.0 } else { -1.0 };
        let denom = knn + knt * sigma * mu;
        if denom > 1e-14 {
            let pn = dn / denom;
            if pn >= 0.0 {
                return [pn, sigma * mu * pn];
            }
        }
        frictionless
    } else {
        // Degenerate tangential mobility (rank-one K): normal impulse, then the friction that
        // stops the slip as far as the cone allows.
        let pn = dn / knn;
        let ut = u0[1] + knt * pn;
        let pt = if ktt > 1e-14 {
            (-ut / ktt).clamp(-mu * pn, mu * pn)
        } else {
            0.0
        };
        [pn, pt]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_impulse_sticks_inside_and_slides_outside_the_cone() {
        // Point mass (K = I/m): a head-on hit with slip.
        let k = [1.0, 0.0, 1.0];
        let p = block_impulse(k, [-1.0, 0.1], 0.5, 0.5);
        assert!((p[0] - 1.5).abs() < 1e-15 && (p[1] + 0.1).abs() < 1e-15);
        let p = block_impulse(k, [-1.0, 2.0], 0.5, 0.5);
        assert!((p[0] - 1.5).abs() < 1e-15 && (p[1] + 0.75).abs() < 1e-15);
        // Already separating: nothing.
        assert_eq!(block_impulse(k, [0.7, 2.0], 0.5, 0.5), [0.0, 0.0]);
    }

    #[test]
    fn params_are_validated() {
        let bad = ContactParams {
            restitution: 1.5,
            ..Default::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("restitution"));
        let bad = ContactParams {
            friction: f64::NAN,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("friction"));
    }
}
