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

/// A cost weight as given, robot-independent: resolved against its size (`2n`, `2`, `n − 1`)
/// when a controller is built, and only then checked (symmetric, PSD, finite).
#[derive(Debug, Clone, PartialEq)]
pub enum Weight {
    /// `s·I`.
    Scalar(f64),
    /// `diag(d)`.
    Diagonal(Vec<f64>),
    /// The full matrix.
    Matrix(DMatrix<f64>),
}

impl Weight {
    /// The `size × size` matrix, or a shape error naming `name`.
    pub fn matrix(&self, name: &str, size: usize) -> Result<DMatrix<f64>> {
        let expected = format!("a scalar, ({size},) or ({size}, {size})");
        match self {
            Weight::Scalar(s) => Ok(DMatrix::from_diagonal_element(size, size, *s)),
            Weight::Diagonal(d) if d.len() == size => {
                Ok(DMatrix::from_diagonal(&DVector::from_column_slice(d)))
            }
            Weight::Diagonal(d) => Err(Error::shape(name, expected, format!("({},)", d.len()))),
            Weight::Matrix(m) if m.shape() == (size, size) => Ok(m.clone()),
            Weight::Matrix(m) => Err(Error::shape(
                name,
                expected,
                format!("({}, {})", m.nrows(), m.ncols()),
            )),
        }
    }
}

/// `w` resolved to a `size × size` matrix, `default` when unset.
pub(crate) fn resolve_weight(
    w: &Option<Weight>,
    name: &str,
    size: usize,
    default: impl FnOnce() -> DMatrix<f64>,
) -> Result<DMatrix<f64>> {
    match w {
        Some(w) => w.matrix(name, size),
        None => Ok(default()),
    }
}

/// The default state weight `diag(10·I_n, 1·I_n)` of the MPC and the TVLQR.
pub(crate) fn default_state_weight(n: usize) -> DMatrix<f64> {
    let mut qd = vec![10.0; n];
    qd.extend(std::iter::repeat(1.0).take(n));
    DMatrix::from_diagonal(&DVector::from_vec(qd))
}

/// MPC parameters: the one owner of every MPC setting (the Python `MPCSettings` wraps this,
/// the config's `[mpc]` table and the `--mpc-*` flags fill it). [`MpcConfig::default`] is
/// robot-independent: the fields left `None` take their defaults for the robot (weights) or
/// the horizon (blocks, clearance steps) when the controller is built.
#[derive(Debug, Clone, PartialEq)]
pub struct MpcConfig {
    /// Prediction steps `N` (≥ 1).
    pub horizon: usize,
    /// Prediction step `h`, s.
    pub dt: f64,
    /// Input blocks: lengths in prediction steps, summing to `horizon`; the QP has
    /// `blocks.len()·(n_actuated)` variables (`None`: [`default_blocks`] of the horizon).
    pub blocks: Option<Vec<usize>>,
    /// State weight `Q` (2n×2n, PSD) on `x − x_d` (`None`: `diag(10·I_n, 1·I_n)`).
    pub q: Option<Weight>,
    /// Tip weight `W` (2×2, PSD) on `y − y_d`, 1/m² (`None`: `1e6·I₂`).
    pub w: Option<Weight>,
    /// Input weight `R` (n_actuated×n_actuated, PSD) on `u − u_d`, 1/(N·m)² (`None`: `1e-2·I`).
    pub r: Option<Weight>,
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
    /// Prediction steps (1-based, increasing, within the horizon) that carry clearance rows
    /// (`None`: [`default_clearance_steps`] of the horizon).
    pub clearance_steps: Option<Vec<usize>>,
    /// A link–disc pair gets a row at a step only if its nominal clearance there (margin
    /// included) is below this, m.
    pub activation_distance: f64,
    /// Clearance rows (and slacks) in the QP: the closest pairs fill them, unused rows are
    /// inert; fixed, so the QP's dimensions never change.
    pub max_clearance_rows: usize,
}

impl Default for MpcConfig {
    /// The documented defaults (README, "MPC defaults"): `N = 20` steps of `h = 1 ms` (a 20 ms
    /// look-ahead), inputs in blocks of 2 + 6 + 12 steps (9 QP variables for 4 links),
    /// `Q = diag(10·I_n, 1·I_n)`, `W = 1e6·I₂`, `R = 1e-2·I`, exact discretisation.
    fn default() -> Self {
        MpcConfig {
            horizon: Self::HORIZON,
            dt: Self::DT,
            blocks: None,
            q: None,
            w: None,
            r: None,
            discretization: Discretization::default(),
            prediction: Prediction::default(),
            linearize_about: LinearizeAbout::default(),
            qp: QpSettings::default(),
            obstacles: Vec::new(),
            clearance_margin: Self::CLEARANCE_MARGIN,
            slack_weight: Self::SLACK_WEIGHT,
            clearance_steps: None,
            activation_distance: Self::ACTIVATION_DISTANCE,
            max_clearance_rows: Self::MAX_CLEARANCE_ROWS,
        }
    }
}

impl MpcConfig {
    /// Default prediction steps.
    pub const HORIZON: usize = 20;
    /// Default prediction step, s.
    pub const DT: f64 = 0.001;
    /// Default tip weight, 1/m².
    pub const TIP_WEIGHT: f64 = 1e6;
    /// Default input weight, 1/(N·m)².
    pub const INPUT_WEIGHT: f64 = 1e-2;
    /// Default clearance margin, m: the planner's.
    pub const CLEARANCE_MARGIN: f64 = DEFAULT_MARGIN;
    /// Default cost per metre of clearance violation.
    pub const SLACK_WEIGHT: f64 = 1e7;
    /// Default activation distance of a clearance row, m.
    pub const ACTIVATION_DISTANCE: f64 = 0.05;
    /// Default number of clearance rows.
    pub const MAX_CLEARANCE_ROWS: usize = 8;

    /// The defaults ([`MpcConfig::default`]) with the weights resolved for `robot` (the
    /// blocks and clearance steps stay `None`: the defaults of whatever horizon is set).
    pub fn paper_defaults(robot: &Robot) -> Self {
        let d = MpcConfig::default();
        let n = robot.n();
        MpcConfig {
            q: Some(Weight::Matrix(default_state_weight(n))),
            w: Some(Weight::Scalar(Self::TIP_WEIGHT)),
            r: Some(Weight::Scalar(Self::INPUT_WEIGHT)),
            ..d
        }
    }

    /// Sets the horizon to `horizon` steps, and the input blocks and clearance steps back to
    /// their defaults for it: a new horizon invalidates both.
    pub fn set_horizon(&mut self, horizon: usize) {
        self.horizon = horizon;
        self.blocks = None;
        self.clearance_steps = None;
    }

    /// The input blocks: as given, else [`default_blocks`] of the horizon.
    pub fn blocks(&self) -> Vec<usize> {
        self.blocks
            .clone()
            .unwrap_or_else(|| default_blocks(self.horizon))
    }

    /// The clearance steps: as given, else [`default_clearance_steps`] of the horizon.
    pub fn clearance_steps(&self) -> Vec<usize> {
        self.clearance_steps
            .clone()
            .unwrap_or_else(|| default_clearance_steps(self.horizon))
    }

    /// `(Q, W, R)` as matrices for `robot` (defaults for unset ones); shape errors name them.
    pub fn weights(&self, robot: &Robot) -> Result<(DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
        let n = robot.n();
        Ok((
            resolve_weight(&self.q, "Q", 2 * n, || default_state_weight(n))?,
            resolve_weight(&self.w, "W", 2, || {
                DMatrix::from_diagonal_element(2, 2, Self::TIP_WEIGHT)
            })?,
            resolve_weight(&self.r, "R", robot.nu(), || {
                DMatrix::from_diagonal_element(robot.nu(), robot.nu(), Self::INPUT_WEIGHT)
            })?,
        ))
    }

    /// Every `None` replaced by its default for `robot` and the horizon, weights as matrices:
    /// the configuration a controller reports.
    pub fn resolved(&self, robot: &Robot) -> Result<Self> {
        let (q, w, r) = self.weights(robot)?;
        Ok(MpcConfig {
            blocks: Some(self.blocks()),
            clearance_steps: Some(self.clearance_steps()),
            q: Some(Weight::Matrix(q)),
            w: Some(Weight::Matrix(w)),
            r: Some(Weight::Matrix(r)),
            ..self.clone()
        })
    }

    /// Clearance rows of the QP: `max_clearance_rows` with obstacles, else none.
    pub fn clearance_rows(&self) -> usize {
        if self.obstacles.is_empty() {
            0
        } else {
            self.max_clearance_rows
        }
    }

    /// Checks every field against `robot` ([`MpcConfig::validate_settings`], then the
    /// weights' sizes and definiteness), naming the offending one.
    pub fn validate(&self, robot: &Robot) -> Result<()> {
        self.validate_settings()?;
        let n = robot.n();
        let (q, w, r) = self.weights(robot)?;
        check_weight("Q", &q, 2 * n, false)?;
        check_weight("W", &w, 2, false)?;
        check_weight("R", &r, robot.nu(), false)
    }

    /// Checks every field that does not depend on the robot, naming the offending one: what
    /// the settings object checks when it is made, before any robot is known.
    pub fn validate_settings(&self) -> Result<()> {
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
        let blocks = self.blocks();
        if blocks.is_empty() || blocks.contains(&0) {
            return Err(Error::param(
                "blocks",
                "needs at least one block, each at least 1 step long",
            ));
        }
        let total: usize = blocks.iter().sum();
        if total != self.horizon {
            return Err(Error::param(
                "blocks",
                format!(
                    "block lengths sum to {total} steps but the horizon is {} steps",
                    self.horizon
                ),
            ));
        }
        for (name, w) in [("Q", &self.q), ("W", &self.w), ("R", &self.r)] {
            check_weight_values(name, w)?;
        }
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
        // The default steps matter only with rows; steps given are always checked.
        let s = &self.clearance_steps();
        if (!self.obstacles.is_empty() || self.clearance_steps.is_some())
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

/// A weight's entries, before its size is known: finite (a NaN weight is refused by the
/// settings object, not only by the controller).
pub(crate) fn check_weight_values(name: &str, w: &Option<Weight>) -> Result<()> {
    let finite = match w {
        None => true,
        Some(Weight::Scalar(s)) => s.is_finite(),
        Some(Weight::Diagonal(d)) => d.iter().all(|x| x.is_finite()),
        Some(Weight::Matrix(m)) => m.iter().all(|x| x.is_finite()),
    };
    if finite {
        Ok(())
    } else {
        Err(Error::NonFinite {
            arg: name.to_string(),
        })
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_need_no_robot_and_resolve_for_any() {
        let d = MpcConfig::default();
        d.validate_settings().unwrap();
        assert_eq!(d.blocks(), vec![2, 6, 12]);
        assert_eq!(d.clearance_steps(), vec![5, 10, 15, 20]);
        for n in [2, 4, 6] {
            let robot = Robot::new(
                vec![0.3; n],
                vec![0.5; n],
                vec![0.15; n],
                vec![0.01; n],
                0.02,
            )
            .unwrap();
            let r = d.resolved(&robot).unwrap();
            let (q, w, rr) = r.weights(&robot).unwrap();
            assert_eq!((q.nrows(), w.nrows(), rr.nrows()), (2 * n, 2, n - 1));
            assert_eq!(q[(0, 0)], 10.0);
            assert_eq!(q[(2 * n - 1, 2 * n - 1)], 1.0);
            assert_eq!(w[(1, 1)], MpcConfig::TIP_WEIGHT);
            assert_eq!(r.blocks, Some(vec![2, 6, 12]));
            r.validate(&robot).unwrap();
        }
    }

    #[test]
    fn a_weight_is_a_scalar_a_diagonal_or_a_matrix_of_its_size() {
        let m = Weight::Scalar(3.0).matrix("W", 2).unwrap();
        assert_eq!(m, DMatrix::from_diagonal_element(2, 2, 3.0));
        let m = Weight::Diagonal(vec![1.0, 2.0]).matrix("W", 2).unwrap();
        assert_eq!(
            m,
            DMatrix::from_diagonal(&DVector::from_vec(vec![1.0, 2.0]))
        );
        let full = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
        assert_eq!(Weight::Matrix(full.clone()).matrix("W", 2).unwrap(), full);
        for w in [
            Weight::Diagonal(vec![1.0; 3]),
            Weight::Matrix(DMatrix::zeros(3, 3)),
        ] {
            let e = w.matrix("W", 2).unwrap_err();
            assert!(matches!(&e, Error::Shape { arg, .. } if arg == "W"), "{e}");
        }
    }

    #[test]
    fn every_robot_free_field_is_checked_without_a_robot_naming_it() {
        type Edit = fn(&mut MpcConfig);
        let cases: [(&str, Edit); 12] = [
            ("horizon", |c| c.horizon = 0),
            ("dt", |c| c.dt = f64::NAN),
            ("blocks", |c| c.blocks = Some(vec![5, 5])),
            ("Q", |c| c.q = Some(Weight::Scalar(f64::INFINITY))),
            ("W", |c| c.w = Some(Weight::Diagonal(vec![f64::NAN, 1.0]))),
            ("R", |c| {
                c.r = Some(Weight::Matrix(DMatrix::from_element(1, 1, f64::NAN)))
            }),
            ("tol", |c| c.qp.tol = 1.0),
            ("max_iter", |c| c.qp.max_iter = 0),
            ("clearance_margin", |c| c.clearance_margin = -1.0),
            ("slack_weight", |c| c.slack_weight = 0.0),
            ("clearance_steps", |c| c.clearance_steps = Some(vec![3, 2])),
            ("max_clearance_rows", |c| c.max_clearance_rows = 0),
        ];
        for (field, edit) in cases {
            let mut c = MpcConfig::default();
            edit(&mut c);
            let e = c.validate_settings().unwrap_err().to_string();
            assert!(e.contains(&format!("`{field}`")), "{field}: {e}");
        }
    }
}
