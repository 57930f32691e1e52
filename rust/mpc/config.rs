//! The MPC's configuration: prediction and linearisation choices, weights, horizon and input
//! blocks, clearance rows; defaults for a robot and their validation.

use nalgebra::{DMatrix, DVector};

use super::QpSettings;
use crate::control::check_weight;
use crate::error::{Error, Result};
use crate::linear::Discretization;
use crate::model::Robot;
use crate::scene::{Obstacle, DEFAULT_MARGIN};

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
