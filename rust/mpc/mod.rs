//! The paper's linear MPC (Section IV), solved by Clarabel at every control step.
//!
//! At time `t`, with the measured state `x* = [q*, q̇*]` and the last applied torque `u*`:
//!
//! 1. linearise `ẋ = f(x, u)` exactly (analytic [`Robot::linearize_into`]):
//!    `δẋ = A δx + B δu + f(x*, u*)`;
//! 2. discretise over the prediction step `h` ([`Discretization`]: the paper's forward Euler,
//!    or the exact zero-order hold, the default);
//! 3. linearise the tip output `y = fk(q) ≈ tip(q*) + J(q*) δq` (the paper's `C`, `f`);
//! 4. condense over `N` prediction steps, the torque deviations from the plan blocked into a few
//!    piecewise-constant blocks, and minimise
//!    `‖X − X_d‖²_Q + ‖Y − Y_d‖²_W + ‖U − U_d‖²_R` subject to `|u| ≤ torque_limit`;
//! 5. apply the first input (receding horizon).
//!
//! Departures from the paper's text, each measured on the tracking swing (see
//! `benchmarks/bench_mpc.py` and the report in the README):
//!
//! - the input cost penalises `U − U_d`, not `U` (with `‖U‖` the tip ends 0.5 m off);
//! - the deviations `U − U_d` are blocked (3 blocks: 9 variables instead of 60), so that an
//!   interior-point solve fits well inside the 1 ms period; blocking `U` itself instead would
//!   make the plan's own varying torque unrepresentable;
//! - [`Prediction::Nonlinear`] (default): the deviations use the Jacobians of step 1, but around
//!   the model's own RK4 prediction under `U_d` rather than around the affine model all along
//!   the horizon ([`Prediction::Linear`], the paper's). The affine model is first-order accurate
//!   in the distance travelled over the horizon and made the MPC drift by 0.35 rad on an exactly
//!   feasible reference; with the nonlinear nominal it reproduces such a reference to rounding;
//! - a shrinking horizon at the end of the swing: prediction steps past the plan's end carry no
//!   state cost (the plan says nothing there; freezing the final sample made the MPC brake).
//!
//! Optionally ([`MpcConfig::obstacles`] non-empty) the QP keeps known obstacle discs clear with
//! linearised, slack-penalised clearance rows at a few prediction steps (the module
//! `clearance`); without obstacles the QP is exactly the one above.

mod clearance;
mod qp;

pub use clearance::ClearanceRow;
pub use qp::{QpInfo, QpSettings};

use std::sync::Arc;
use std::time::Instant;

use clarabel::solver::SolverStatus;
use nalgebra::{DMatrix, DVector};

use crate::control::{
    check_reference, check_step_args, check_weight, no_reference, saturate, Controller, Reference,
    StepInfo,
};
use crate::dynamics::Workspace;
use crate::error::{check_len, Error, Result};
use crate::integrate::Rk4;
use crate::kinematics::tip_and_jacobian;
use crate::linear::{Discretization, Discretizer};
use crate::model::Robot;
use crate::scene::{Obstacle, DEFAULT_MARGIN};
use clearance::Clearance;
use qp::{ClarabelQp, Condenser, StepData};

/// How the horizon's nominal (zero-deviation) trajectory is predicted (default: nonlinear).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Prediction {
    /// The paper's: the affine model `x_{j+1} = Φ x_j + B_d u_j + F̄` about the measured state
    /// all along the horizon, tip `tip(q*) + J(q*) δq`. First-order accurate in the distance
    /// travelled over the horizon, so it drifts even on a physically exact reference.
    Linear,
    /// The same Jacobians (measured state, last torque) for the deviations, around the model's
    /// own RK4 prediction under the reference torques (and its exact tips). On an exact
    /// reference from an exact state the QP's optimum is the reference torque itself.
    #[default]
    Nonlinear,
}

impl Prediction {
    /// Parses `"linear"` or `"nonlinear"`, ignoring case; else an error naming `prediction`.
    pub fn parse(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "linear" => Ok(Prediction::Linear),
            "nonlinear" => Ok(Prediction::Nonlinear),
            _ => Err(Error::param(
                "prediction",
                format!("must be \"nonlinear\" or \"linear\", got {s:?}"),
            )),
        }
    }
    /// Name as parsed by [`Prediction::parse`].
    pub fn as_str(&self) -> &'static str {
        match self {
            Prediction::Linear => "linear",
            Prediction::Nonlinear => "nonlinear",
        }
    }
}

/// About which torque the dynamics are linearised (the state is always the measured one).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearizeAbout {
    /// The torque applied at the previous step (the paper's `u*`, the default).
    #[default]
    LastApplied,
    /// The reference torque at the current time.
    Reference,
}

impl LinearizeAbout {
    /// Parses `"applied"` or `"reference"`; else an error naming `linearize_about`.
    pub fn parse(s: &str) -> Result<Self> {
        match s {
            "applied" => Ok(LinearizeAbout::LastApplied),
            "reference" => Ok(LinearizeAbout::Reference),
            _ => Err(Error::param(
                "linearize_about",
                format!("must be \"applied\" or \"reference\", got {s:?}"),
            )),
        }
    }
    /// Name as parsed by [`LinearizeAbout::parse`].
    pub fn as_str(&self) -> &'static str {
        match self {
            LinearizeAbout::LastApplied => "applied",
            LinearizeAbout::Reference => "reference",
        }
    }
}

/// MPC parameters. [`MpcConfig::paper_defaults`] gives the documented defaults.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcConfig {
    /// Prediction steps `N` (≥ 1).
    pub horizon: usize,
    /// Prediction step `h`, s.
    pub dt: f64,
    /// Input blocks: lengths in prediction steps, summing to `horizon`; the QP has
    /// `blocks.len()·(n−1)` variables.
    pub blocks: Vec<usize>,
    /// State weight `Q` (2n×2n, PSD) on `x − x_d`.
    pub q: DMatrix<f64>,
    /// Tip weight `W` (2×2, PSD) on `y − y_d`, 1/m².
    pub w: DMatrix<f64>,
    /// Input weight `R` ((n−1)×(n−1), PSD) on `u − u_d`, 1/(N·m)².
    pub r: DMatrix<f64>,
    /// Discretisation of the prediction model.
    pub discretization: Discretization,
    /// Nominal trajectory of the prediction.
    pub prediction: Prediction,
    /// Linearisation torque.
    pub linearize_about: LinearizeAbout,
    /// Clarabel options.
    pub qp: QpSettings,
    /// Obstacle discs the prediction keeps clear of (empty: no clearance rows, the plain QP).
    pub obstacles: Vec<Obstacle>,
    /// Clearance kept beyond touching (surface to surface), m (the planner's margin).
    pub clearance_margin: f64,
    /// Cost per metre of clearance violation: linear (an exact penalty) on the slack shared by
    /// the rows, in the tracking cost's units per metre.
    pub slack_weight: f64,
    /// Prediction steps (1-based, increasing, within the horizon) that carry clearance rows.
    pub clearance_steps: Vec<usize>,
    /// A link–disc pair gets a row at a step only if its nominal clearance there (margin
    /// included) is below this, m.
    pub activation_distance: f64,
    /// Clearance rows (and slacks) in the QP: the closest pairs fill them, unused rows are
    /// inert; fixed, so the QP's dimensions never change.
    pub max_clearance_rows: usize,
}

impl MpcConfig {
    /// Default prediction steps.
    pub const HORIZON: usize = 20;
    /// Default prediction step, s.
    pub const DT: f64 = 0.001;
    /// Default clearance margin, m: the planner's.
    pub const CLEARANCE_MARGIN: f64 = DEFAULT_MARGIN;
    /// Default cost per metre of clearance violation.
    pub const SLACK_WEIGHT: f64 = 1e7;
    /// Default activation distance of a clearance row, m.
    pub const ACTIVATION_DISTANCE: f64 = 0.05;
    /// Default number of clearance rows.
    pub const MAX_CLEARANCE_ROWS: usize = 8;

    /// Defaults for `robot` (README, "MPC defaults"): `N = 20` steps of `h = 1 ms` (a 20 ms
    /// look-ahead), inputs in blocks of 2 + 6 + 12 steps (9 QP variables for 4 links),
    /// `Q = diag(10·I_n, 1·I_n)`, `W = 1e6·I₂`, `R = 1e-2·I`, exact discretisation.
    pub fn paper_defaults(robot: &Robot) -> Self {
        let n = robot.n();
        let mut qd = vec![10.0; n];
        qd.extend(std::iter::repeat(1.0).take(n));
        MpcConfig {
            horizon: Self::HORIZON,
            dt: Self::DT,
            blocks: default_blocks(Self::HORIZON),
            q: DMatrix::from_diagonal(&DVector::from_vec(qd)),
            w: DMatrix::from_diagonal_element(2, 2, 1e6),
            r: DMatrix::from_diagonal_element(n - 1, n - 1, 1e-2),
            discretization: Discretization::default(),
            prediction: Prediction::default(),
            linearize_about: LinearizeAbout::default(),
            qp: QpSettings::default(),
            obstacles: Vec::new(),
            clearance_margin: Self::CLEARANCE_MARGIN,
            slack_weight: Self::SLACK_WEIGHT,
            clearance_steps: default_clearance_steps(Self::HORIZON),
            activation_distance: Self::ACTIVATION_DISTANCE,
            max_clearance_rows: Self::MAX_CLEARANCE_ROWS,
        }
    }

    /// Sets the horizon to `horizon` steps, and the input blocks and clearance steps to their
    /// defaults for it ([`default_blocks`], [`default_clearance_steps`]): a new horizon
    /// invalidates both.
    pub fn set_horizon(&mut self, horizon: usize) {
        self.horizon = horizon;
        self.blocks = default_blocks(horizon);
        self.clearance_steps = default_clearance_steps(horizon);
    }

    /// Clearance rows of the QP: `max_clearance_rows` with obstacles, else none.
    pub fn clearance_rows(&self) -> usize {
        if self.obstacles.is_empty() {
            0
        } else {
            self.max_clearance_rows
        }
    }

    /// Checks every field against `robot`, naming the offending one.
    pub fn validate(&self, robot: &Robot) -> Result<()> {
        let n = robot.n();
        if self.horizon == 0 {
            return Err(Error::param("horizon", "must be at least 1 step"));
        }
        if self.horizon > 10_000 {
            return Err(Error::param(
                "horizon",
                format!(
                    "{} steps is beyond any real-time use (at most 10000)",
                    self.horizon
                ),
            ));
        }
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(Error::param(
                "dt",
                format!("must be finite and positive, got {}", self.dt),
            ));
        }
        if self.blocks.is_empty() || self.blocks.contains(&0) {
            return Err(Error::param(
                "blocks",
                "needs at least one block, each at least 1 step long",
            ));
        }
        let total: usize = self.blocks.iter().sum();
        if total != self.horizon {
            return Err(Error::param(
                "blocks",
                format!(
                    "block lengths sum to {total} steps but the horizon is {} steps",
                    self.horizon
                ),
            ));
        }
        check_weight("Q", &self.q, 2 * n, false)?;
        check_weight("W", &self.w, 2, false)?;
        check_weight("R", &self.r, n - 1, false)?;
        if !(self.qp.tol.is_finite() && self.qp.tol > 0.0 && self.qp.tol < 1.0) {
            return Err(Error::param(
                "tol",
                format!("must lie in (0, 1), got {}", self.qp.tol),
            ));
        }
        if self.qp.max_iter == 0 {
            return Err(Error::param("max_iter", "must be at least 1"));
        }
        self.validate_clearance()
    }

    fn validate_clearance(&self) -> Result<()> {
        crate::collision::check_obstacles(&self.obstacles)?;
        if !(self.clearance_margin.is_finite() && self.clearance_margin >= 0.0) {
            return Err(Error::param(
                "clearance_margin",
                format!("must be finite and ≥ 0 m, got {}", self.clearance_margin),
            ));
        }
        if !(self.slack_weight.is_finite() && self.slack_weight > 0.0) {
            return Err(Error::param(
                "slack_weight",
                format!("must be finite and positive, got {}", self.slack_weight),
            ));
        }
        if !(self.activation_distance.is_finite() && self.activation_distance > 0.0) {
            return Err(Error::param(
                "activation_distance",
                format!(
                    "must be finite and positive (m), got {}",
                    self.activation_distance
                ),
            ));
        }
        // The steps matter only with rows (a horizon set by hand keeps working without them).
        let s = &self.clearance_steps;
        if !self.obstacles.is_empty()
            && (s.is_empty()
                || s[0] == 0
                || s.windows(2).any(|w| w[0] >= w[1])
                || s[s.len() - 1] > self.horizon)
        {
            return Err(Error::param(
                "clearance_steps",
                format!(
                    "must be increasing prediction steps in 1..={}, got {s:?}",
                    self.horizon
                ),
            ));
        }
        if self.max_clearance_rows == 0 || self.max_clearance_rows > 64 {
            return Err(Error::param(
                "max_clearance_rows",
                format!("must lie in 1..=64, got {}", self.max_clearance_rows),
            ));
        }
        Ok(())
    }
}

/// Default prediction steps of the clearance rows for a horizon of `n` steps: the ends of its
/// quarters (5, 10, 15, 20 for 20 steps; fewer, deduplicated, for short horizons). Rows at the
/// first steps would be wasted: torque barely moves the positions within a few milliseconds.
pub fn default_clearance_steps(n: usize) -> Vec<usize> {
    let mut s: Vec<usize> = (1..=4).map(|i| (i * n / 4).max(1)).collect();
    s.dedup();
    s
}

/// Default input blocking for a horizon of `n` steps: roughly 10 %, 30 % and 60 % of the
/// horizon (2 + 6 + 12 for 20 steps), the first block short so that the applied input reacts
/// quickly, the later ones long so that the QP stays small.
pub fn default_blocks(n: usize) -> Vec<usize> {
    match n {
        0 => vec![],
        1 => vec![1],
        2 => vec![1, 1],
        _ => {
            let b0 = (n / 10).max(1);
            let b1 = ((3 * n) / 10).max(1);
            vec![b0, b1, n - b0 - b1]
        }
    }
}

/// Diagnostics of the last MPC step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcStats {
    /// Clarabel's status (`None` if the step fell back before solving).
    pub status: Option<SolverStatus>,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Wall time of linearise + discretise + condense, s.
    pub build_time: f64,
    /// Wall time of the Clarabel update and solve, s.
    pub qp_time: f64,
}

impl MpcStats {
    const EMPTY: MpcStats = MpcStats {
        status: None,
        iterations: 0,
        build_time: 0.0,
        qp_time: 0.0,
    };
}

/// The condensed QP of one step, for inspection and for cross-checking with other solvers:
/// `min ½ vᵀ P v + pᵀ v` s.t. `lb ≤ v ≤ ub`, with Clarabel's solution and duals. `v` stacks,
/// block by block, the torque deviation from the plan (`τ_j = τ_plan,j + v_{b(j)}`).
#[derive(Debug, Clone, PartialEq)]
pub struct QpSnapshot {
    /// Hessian (nv×nv, symmetric).
    pub p: DMatrix<f64>,
    /// Linear term (nv).
    pub q: Vec<f64>,
    /// Lower bounds (nv).
    pub lb: Vec<f64>,
    /// Upper bounds (nv).
    pub ub: Vec<f64>,
    /// Clarabel's primal solution (nv).
    pub x: Vec<f64>,
    /// Duals of `v ≤ ub` (nv, ≥ 0).
    pub z_upper: Vec<f64>,
    /// Duals of `v ≥ lb` (nv, ≥ 0).
    pub z_lower: Vec<f64>,
    /// The clearance rows in use (empty without obstacles).
    pub clearance: Vec<ClearanceRow>,
    /// The clearance slack shared by the rows, m (≥ 0; 0 without obstacles).
    pub slack: f64,
    /// Solver diagnostics.
    pub info: QpInfo,
}

/// The linear MPC controller (see the module documentation).
#[derive(Debug)]
pub struct Mpc {
    robot: Robot,
    cfg: MpcConfig,
    reference: Option<Arc<Reference>>,
    ws: Workspace,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    bd: DMatrix<f64>,
    cd: DVector<f64>,
    f0: DVector<f64>,
    x_star: Vec<f64>,
    x_bar: Vec<f64>,
    tip_bar: Vec<f64>,
    c_prime: Vec<f64>,
    x_nom: Vec<f64>,
    jac_nom: Vec<f64>,
    rk4: Rk4,
    qdd: Vec<f64>,
    jac: Vec<f64>,
    xd: Vec<f64>,
    yd: Vec<f64>,
    ud: Vec<f64>,
    u_star: Vec<f64>,
    u_prev: Vec<f64>,
    block_of: Vec<usize>,
    lb: Vec<f64>,
    ub: Vec<f64>,
    disc: Discretizer,
    cond: Condenser,
    clearance: Clearance,
    qp: ClarabelQp,
    stats: MpcStats,
}

impl Mpc {
    /// Validates `cfg` and allocates every buffer and the Clarabel solver once.
    pub fn new(robot: &Robot, cfg: MpcConfig) -> Result<Self> {
        cfg.validate(robot)?;
        let (n, nu) = (robot.n(), robot.nu());
        let nx = 2 * n;
        let nsteps = cfg.horizon;
        let nv = cfg.blocks.len() * nu;
        let rows = cfg.clearance_rows();
        let qp = ClarabelQp::new(nv, rows, cfg.slack_weight, robot.torque_limit(), &cfg.qp)?;
        let keep: &[usize] = if rows > 0 { &cfg.clearance_steps } else { &[] };
        let clearance = Clearance::new(
            robot,
            &cfg.obstacles,
            cfg.clearance_margin,
            cfg.activation_distance,
            keep,
            rows,
            nv,
        );
        Ok(Mpc {
            robot: robot.clone(),
            ws: Workspace::new(robot),
            a: DMatrix::zeros(nx, nx),
            b: DMatrix::zeros(nx, nu),
            bd: DMatrix::zeros(nx, nu),
            cd: DVector::zeros(nx),
            f0: DVector::zeros(nx),
            x_star: vec![0.0; nx],
            x_bar: vec![0.0; nsteps * nx],
            tip_bar: vec![0.0; nsteps * 2],
            c_prime: vec![0.0; nsteps * nx],
            x_nom: vec![0.0; nx],
            jac_nom: vec![0.0; 2 * n],
            rk4: Rk4::new(robot),
            qdd: vec![0.0; n],
            jac: vec![0.0; 2 * n],
            xd: vec![0.0; nsteps * nx],
            yd: vec![0.0; nsteps * 2],
            ud: vec![0.0; nsteps * nu],
            u_star: vec![0.0; nu],
            u_prev: vec![0.0; nu],
            block_of: cfg
                .blocks
                .iter()
                .enumerate()
                .flat_map(|(b, &len)| std::iter::repeat(b).take(len))
                .collect(),
            lb: vec![0.0; nv],
            ub: vec![0.0; nv],
            disc: Discretizer::new(nx),
            cond: Condenser::new(nx, nu, &cfg.blocks, keep),
            clearance,
            qp,
            reference: None,
            stats: MpcStats::EMPTY,
            cfg,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &MpcConfig {
        &self.cfg
    }
    /// The model robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }
    /// Diagnostics of the last step.
    pub fn stats(&self) -> MpcStats {
        self.stats
    }
    /// Number of QP variables, `blocks·(n−1)`.
    pub fn n_variables(&self) -> usize {
        self.cfg.blocks.len() * self.robot.nu()
    }

    /// Linearises, discretises and condenses at `(t, q, qd)`; `false` if the model cannot be
    /// evaluated there (non-finite state, or a nominal prediction that blows up).
    fn build(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<bool> {
        let r = self.reference.clone().ok_or_else(no_reference)?;
        let (n, nu) = (self.robot.n(), self.robot.nu());
        let nx = 2 * n;
        let steps = self.cfg.horizon;
        if !(q.iter().chain(qd).all(|x| x.is_finite())) {
            return Ok(false);
        }
        match self.cfg.linearize_about {
            LinearizeAbout::LastApplied => self.u_star.copy_from_slice(&self.u_prev),
            LinearizeAbout::Reference => r.tau_at(t, &mut self.u_star),
        }
        if self
            .robot
            .linearize_into(q, qd, &self.u_star, &mut self.ws, &mut self.a, &mut self.b)
            .is_err()
        {
            return Ok(false);
        }
        self.x_star[..n].copy_from_slice(q);
        self.x_star[n..].copy_from_slice(qd);
        let h = self.cfg.dt;
        self.disc.run(&self.a, h, self.cfg.discretization);
        self.bd.gemm(1.0, &self.disc.gamma, &self.b, 0.0);
        let mut tip = [0.0; 2];
        tip_and_jacobian(&self.robot, q, &mut tip, &mut self.jac);
        // Shrinking horizon at the end of the swing: while it is on, prediction steps past T get
        // no state or tip cost (the plan says nothing there: the grasp takes over), and their
        // reference torque is the last planned one. After T the full horizon tracks the hold.
        let t_end = r.duration();
        let swinging = t <= t_end + 1e-9 * h;
        let mut active = steps;
        for j in 0..steps {
            let tj = t + (j + 1) as f64 * h;
            if swinging && tj > t_end + 1e-9 * h && active == steps {
                active = j;
            }
            let (xq, xv) = self.xd[j * nx..(j + 1) * nx].split_at_mut(n);
            r.state_at(tj, xq, xv);
            let y = r.tip_at(tj);
            self.yd[2 * j] = y[0];
            self.yd[2 * j + 1] = y[1];
            let tu = t + j as f64 * h;
            let tu = if swinging { tu.min(t_end) } else { tu };
            r.tau_at(tu, &mut self.ud[j * nu..(j + 1) * nu]);
        }
        match self.cfg.prediction {
            Prediction::Linear => {
                // f₀ = f(x*, u*); x̄ = x*, ȳ = tip(q*).
                if self
                    .robot
                    .forward_dynamics_into(q, qd, &self.u_star, None, &mut self.ws, &mut self.qdd)
                    .is_err()
                {
                    return Ok(false);
                }
                self.f0.rows_mut(0, n).copy_from_slice(qd);
                self.f0.rows_mut(n, n).copy_from_slice(&self.qdd);
                self.cd.gemv(1.0, &self.disc.gamma, &self.f0, 0.0);
                for k in 0..nu {
                    self.cd.axpy(-self.u_star[k], &self.bd.column(k), 1.0);
                }
                // c'_j = Γ f₀ + B_d (u_d,j − u*).
                for j in 0..steps {
                    let c = &mut self.c_prime[j * nx..(j + 1) * nx];
                    c.copy_from_slice(self.cd.as_slice());
                    let u = &self.ud[j * nu..(j + 1) * nu];
                    for (i, ci) in c.iter_mut().enumerate() {
                        for (k, uk) in u.iter().enumerate() {
                            *ci += self.bd[(i, k)] * uk;
                        }
                    }
                    self.x_bar[j * nx..(j + 1) * nx].copy_from_slice(&self.x_star);
                    self.tip_bar[2 * j..2 * j + 2].copy_from_slice(&tip);
                }
            }
            Prediction::Nonlinear => {
                // x̄ by the model's RK4 under the reference torques; c'_j = 0.
                self.c_prime.fill(0.0);
                self.x_nom.copy_from_slice(&self.x_star);
                for j in 0..steps {
                    let u = &self.ud[j * nu..(j + 1) * nu];
                    let xs = &mut self.x_nom;
                    if self.rk4.step(&self.robot, xs, u, None, h).is_err()
                        || !xs.iter().all(|v| v.is_finite())
                    {
                        return Ok(false);
                    }
                    self.x_bar[j * nx..(j + 1) * nx].copy_from_slice(xs);
                    let mut yb = [0.0; 2];
                    tip_and_jacobian(&self.robot, &xs[..n], &mut yb, &mut self.jac_nom);
                    self.tip_bar[2 * j..2 * j + 2].copy_from_slice(&yb);
                }
            }
        }
        self.cond.build(&StepData {
            phi: &self.disc.phi,
            bd: &self.bd,
            c_prime: &self.c_prime,
            x_bar: &self.x_bar,
            tip_bar: &self.tip_bar,
            jac: &self.jac,
            xd: &self.xd,
            yd: &self.yd,
            active,
            q: &self.cfg.q,
            w: &self.cfg.w,
            r: &self.cfg.r,
        });
        if self.clearance.rows() > 0
            && self
                .clearance
                .build(&self.robot, &self.x_bar, &self.cond.gq, &self.cond.eq)
                .is_err()
        {
            return Ok(false);
        }
        // Per-block bounds on v so that |u_d,j + v_b| ≤ τ_max at every step of the block (if the
        // plan itself exceeds the limit within a block, the closest feasible point).
        let lim = self.robot.torque_limit();
        self.lb.fill(f64::NEG_INFINITY);
        self.ub.fill(f64::INFINITY);
        for (j, &b) in self.block_of.iter().enumerate() {
            for k in 0..nu {
                let u = self.ud[j * nu + k];
                let i = b * nu + k;
                self.lb[i] = self.lb[i].max(-lim - u);
                self.ub[i] = self.ub[i].min(lim - u);
            }
        }
        for (l, u) in self.lb.iter_mut().zip(self.ub.iter_mut()) {
            if *l > *u {
                let mid = 0.5 * (*l + *u);
                *l = mid;
                *u = mid;
            }
        }
        Ok(true)
    }

    /// The condensed QP at `(t, q, qd)` and Clarabel's solution of it, without applying it
    /// (the controller's state is unchanged).
    pub fn qp_snapshot(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<QpSnapshot> {
        let n = self.robot.n();
        check_len("q", q, n)?;
        check_len("qd", qd, n)?;
        if !self.build(t, q, qd)? {
            return Err(Error::NonFinite {
                arg: "q, qd".to_string(),
            });
        }
        let info = self.solve_qp();
        let nv = self.n_variables();
        let z = self.qp.z();
        let x = self.qp.x();
        Ok(QpSnapshot {
            p: &self.cond.h * 2.0,
            q: self.cond.g.iter().map(|x| 2.0 * x).collect(),
            lb: self.lb.clone(),
            ub: self.ub.clone(),
            x: x[..nv].to_vec(),
            z_upper: z[..nv].to_vec(),
            z_lower: z[nv..2 * nv].to_vec(),
            clearance: self.clearance.report(),
            slack: self.qp.slack(),
            info,
        })
    }

    fn solve_qp(&mut self) -> QpInfo {
        self.qp.solve(
            &self.cond.h,
            &self.cond.g,
            &self.lb,
            &self.ub,
            &self.clearance.a,
            &self.clearance.b,
        )
    }
}

impl Mpc {
    /// Tells the MPC the torque (n − 1, N·m) the actuators really applied over the last step
    /// (e.g. clipped by a simulator): the next linearisation is about it (the paper's `u*`),
    /// saturated to the limit. Errors on a wrong length or non-finite values.
    pub fn set_applied(&mut self, tau: &[f64]) -> Result<()> {
        crate::error::check_len("applied", tau, self.robot.nu())?;
        crate::error::check_finite("applied", tau)?;
        self.u_prev.copy_from_slice(tau);
        saturate(&mut self.u_prev, self.robot.torque_limit());
        Ok(())
    }
}

impl Controller for Mpc {
    fn name(&self) -> &'static str {
        "mpc"
    }

    fn reset(&mut self, reference: &Arc<Reference>) -> Result<()> {
        check_reference(&self.robot, reference)?;
        reference.tau_at(0.0, &mut self.u_prev);
        saturate(&mut self.u_prev, self.robot.torque_limit());
        self.reference = Some(reference.clone());
        self.stats = MpcStats::EMPTY;
        Ok(())
    }

    fn step(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> Result<StepInfo> {
        let r = self.reference.clone().ok_or_else(no_reference)?;
        check_step_args(self.robot.n(), q, qd, tau)?;
        let limit = self.robot.torque_limit();
        let start = Instant::now();
        let mut ok = self.build(t, q, qd)?;
        self.stats = MpcStats {
            build_time: start.elapsed().as_secs_f64(),
            ..MpcStats::EMPTY
        };
        if ok {
            let start = Instant::now();
            let info = self.solve_qp();
            self.stats.qp_time = start.elapsed().as_secs_f64();
            self.stats.status = Some(info.status);
            self.stats.iterations = info.iterations;
            ok = info.ok();
            if ok {
                // τ = u_d,0 + v_0 (ud[0] is the reference torque now).
                for ((u, ud), v) in tau.iter_mut().zip(&self.ud).zip(self.qp.x()) {
                    *u = ud + v;
                }
            }
        }
        if !ok {
            r.tau_at(t, tau);
        }
        saturate(tau, limit);
        self.u_prev.copy_from_slice(tau);
        Ok(StepInfo { fallback: !ok })
    }

    fn duplicate(&self) -> Result<Box<dyn Controller>> {
        let mut c = Mpc::new(&self.robot, self.cfg.clone())?;
        if let Some(r) = &self.reference {
            c.reset(r)?;
        }
        Ok(Box::new(c))
    }
}
