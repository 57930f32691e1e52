//! Obstacle clearance rows of the MPC's QP: linearised, slack-penalised capsule–disc clearances.
//!
//! The geometry is the planner's (CONVENTIONS.md, "Collision primitives"): link `i` is the
//! capsule of radius `link_radius` around its segment, an obstacle a disc, and the clearance of a
//! pair is `c(q) = ‖p(q) − centre‖ − radius − link_radius − margin` (`p`: the closest point of
//! the segment), computed by parry as [`crate::Robot::distances`] does.
//!
//! At each prediction step `k` of `clearance_steps` (1-based), around the predicted nominal
//! `q̄_k` (the model's RK4 prediction under the plan torques; `q*` for the linear prediction) and
//! with the condensed linear response `δq_k = G_k^q v + e_k^q` of the positions to the
//! decision variables `v`, a pair whose nominal clearance is below `activation_distance` adds
//!
//! ```text
//! c(q̄_k) + ∇_q c(q̄_k) · δq_k(v) ≥ −s,   s ≥ 0,   cost + slack_weight · s
//! ```
//!
//! with one slack `s` (m) shared by all rows: a linear, exact penalty on the largest violation
//! (when the rows are satisfiable and `slack_weight` exceeds the sum of their multipliers the
//! slack is zero). One shared slack instead of one per row keeps the KKT system small (one
//! variable and one bound instead of `R` of each): the step stays within its time budget with
//! eight rows. At most `max_clearance_rows` pairs, those of smallest nominal clearance, get a
//! row; the QP always carries exactly `max_clearance_rows` rows (an unused row reads
//! `0·v − s ≤ 1`), so Clarabel's dimensions and sparsity never change and the solver is built
//! once.

use crate::collision::{capsule_disc, link_disc_gradient};
use crate::error::Result;
use crate::model::Robot;
use crate::scene::Obstacle;

/// Right-hand side of an unused row (`0·v − s ≤ INACTIVE_B`, satisfied with `s = 0`), m.
const INACTIVE_B: f64 = 1.0;

/// One clearance row in use: `b + a·v ≥ −slack` (the QP's shared slack).
#[derive(Debug, Clone, PartialEq)]
pub struct ClearanceRow {
    /// Prediction step (1-based: the state after `step` steps).
    pub step: usize,
    /// Link (0-based).
    pub link: usize,
    /// Obstacle (index into `MpcConfig::obstacles`).
    pub obstacle: usize,
    /// Nominal clearance `c(q̄_k)`, margin included, m.
    pub nominal: f64,
    /// `∂c/∂v` (nv): the row's coefficients in the QP variables, m per variable unit.
    pub a: Vec<f64>,
    /// `c(q̄_k) + ∇c · e_k`: the predicted clearance at `v = 0`, m.
    pub b: f64,
}

/// A candidate pair at one row step.
#[derive(Debug, Clone, Copy)]
struct Candidate {
    clearance: f64,
    slot: usize,
    link: usize,
    obstacle: usize,
}

/// Buffers of the clearance rows, sized once.
#[derive(Debug, Clone)]
pub(crate) struct Clearance {
    obstacles: Vec<Obstacle>,
    margin: f64,
    activation: f64,
    /// 1-based prediction steps carrying rows, one slot each.
    steps: Vec<usize>,
    rows: usize,
    nv: usize,
    joints: Vec<Vec<[f64; 2]>>,
    candidates: Vec<Candidate>,
    grad: Vec<f64>,
    /// Pairs in use, `≤ rows`, in row order.
    used: Vec<Candidate>,
    /// Row coefficients `a_r` (rows × nv, row-major).
    pub a: Vec<f64>,
    /// Row offsets `b_r` (rows).
    pub b: Vec<f64>,
}

impl Clearance {
    /// `rows` rows over the prediction steps `steps` (1-based) for `nv` QP variables.
    pub fn new(
        robot: &Robot,
        obstacles: &[Obstacle],
        margin: f64,
        activation: f64,
        steps: &[usize],
        rows: usize,
        nv: usize,
    ) -> Self {
        let n = robot.n();
        Clearance {
            obstacles: obstacles.to_vec(),
            margin,
            activation,
            steps: steps.to_vec(),
            rows,
            nv,
            joints: vec![Vec::with_capacity(n + 1); steps.len()],
            candidates: Vec::with_capacity(steps.len() * n * obstacles.len()),
            grad: vec![0.0; n],
            used: Vec::with_capacity(rows),
            a: vec![0.0; rows * nv],
            b: vec![INACTIVE_B; rows],
        }
    }

    /// Number of rows (= slack variables) of the QP.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Fills `a`, `b` from the nominal states `x_bar` (N × nx) and the position responses of
    /// the condenser: `gq` (per row step, n × nv column-major) and `eq` (per row step, n).
    pub fn build(&mut self, robot: &Robot, x_bar: &[f64], gq: &[f64], eq: &[f64]) -> Result<()> {
        let n = robot.n();
        let nx = 2 * n;
        let nv = self.nv;
        self.candidates.clear();
        for (slot, &step) in self.steps.iter().enumerate() {
            let q = &x_bar[(step - 1) * nx..(step - 1) * nx + n];
            let joints = &mut self.joints[slot];
            robot.joints_into(q, joints);
            for link in 0..n {
                let cap = robot.link_capsule(joints, link);
                for (k, o) in self.obstacles.iter().enumerate() {
                    let c = capsule_disc(&cap, o.center, o.radius)?.dist - self.margin;
                    if c < self.activation {
                        self.candidates.push(Candidate {
                            clearance: c,
                            slot,
                            link,
                            obstacle: k,
                        });
                    }
                }
            }
        }
        // The `rows` smallest nominal clearances (ties: earlier step, link, obstacle first).
        self.candidates.sort_unstable_by(|x, y| {
            x.clearance
                .total_cmp(&y.clearance)
                .then(x.slot.cmp(&y.slot))
        });
        self.candidates.truncate(self.rows);
        self.used.clear();
        self.used.extend_from_slice(&self.candidates);
        self.a.fill(0.0);
        self.b.fill(INACTIVE_B);
        for (r, cand) in self.used.iter().enumerate() {
            let slot = cand.slot;
            let q = &x_bar[(self.steps[slot] - 1) * nx..(self.steps[slot] - 1) * nx + n];
            let o = &self.obstacles[cand.obstacle];
            link_disc_gradient(robot, q, &self.joints[slot], cand.link, o, &mut self.grad)?;
            let g = &gq[slot * n * nv..(slot + 1) * n * nv];
            let row = &mut self.a[r * nv..(r + 1) * nv];
            for (c, ac) in row.iter_mut().enumerate() {
                *ac = (0..n).map(|i| self.grad[i] * g[c * n + i]).sum();
            }
            let e = &eq[slot * n..(slot + 1) * n];
            self.b[r] = cand.clearance + (0..n).map(|i| self.grad[i] * e[i]).sum::<f64>();
        }
        Ok(())
    }

    /// The rows in use.
    pub fn report(&self) -> Vec<ClearanceRow> {
        let nv = self.nv;
        self.used
            .iter()
            .enumerate()
            .map(|(r, c)| ClearanceRow {
                step: self.steps[c.slot],
                link: c.link,
                obstacle: c.obstacle,
                nominal: c.clearance,
                a: self.a[r * nv..(r + 1) * nv].to_vec(),
                b: self.b[r],
            })
            .collect()
    }
}
