//! The swing problem, the solver's settings and its result, with the validation of every input.

use crate::collision::check_obstacles;
use crate::error::{check_finite, check_len, Error, Result};
use crate::model::Robot;
use crate::scene::{Obstacle, DEFAULT_MARGIN};

/// The swing time: fixed, or free within bounds (s).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SwingTime {
    /// A fixed swing time `T` (s, > 0); the step is `h = T/N`.
    Fixed(f64),
    /// A free swing time within `[min, max]` (s, `0 < min ≤ max`): the step `h = T/N` is a
    /// decision variable of the DDP (a parameter of the whole trajectory), starting from
    /// `guess` (clamped into the bounds).
    Free {
        /// Shortest allowed swing, s.
        min: f64,
        /// Longest allowed swing, s.
        max: f64,
        /// Initial swing time, s.
        guess: f64,
    },
}

/// A slow final approach: at the last `knots` knots before the final one the tip moves at
/// most at `speed` m/s (a tracking controller can follow it onto the bar).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Approach {
    /// Knots `N − knots … N − 1` are bound (≤ N).
    pub knots: usize,
    /// Largest tip speed there, m/s (≥ 0).
    pub speed: f64,
}

/// The remaining swing from the state `x0` to the bar `target`, on `knots` RK4 steps
/// (CONVENTIONS.md, "Planner"; SI units):
///
/// ```text
/// min  Σ_{k=0}^{N} q̇_kᵀ Q1 q̇_k + Σ_{k=0}^{N−1} τ_kᵀ R1 τ_k       (τ_N = 0, as the paper)
/// s.t. x_{k+1} = RK4(x_k, τ_k, h),  x_0 = x0,  |τ_k| ≤ torque_limits
///      tip(q_N) = target,  J(q_N) q̇_N = 0
///      q_min ≤ q_k ≤ q_max,  |q̇_k| ≤ qd_max,  dist(link_i, obstacle_j)(q_k) ≥ margin   (k ≥ 1)
/// ```
///
/// `dist` is the signed capsule–disc distance of [`Robot::distances`] (link radius included).
#[derive(Debug, Clone)]
pub struct SwingProblem<'a> {
    /// The chain.
    pub robot: &'a Robot,
    /// Start state `[q, q̇]` (2n), rad and rad/s.
    pub x0: Vec<f64>,
    /// The bar, m (grip frame).
    pub target: [f64; 2],
    /// Number of steps `N` (the knots are `0…N`).
    pub knots: usize,
    /// Fixed or free swing time.
    pub time: SwingTime,
    /// Joint-speed weight `Q1` (n×n, row-major, symmetric, positive semidefinite).
    pub q1: Vec<f64>,
    /// Torque weight `R1` (nu×nu, row-major, symmetric positive definite).
    pub r1: Vec<f64>,
    /// Obstacle discs.
    pub obstacles: Vec<Obstacle>,
    /// Clearance kept from every obstacle, m (≥ 0).
    pub margin: f64,
    /// Torque bounds `|τ_j| ≤ torque_limits[j]` (nu, N·m, each in `[0, robot limit]`).
    pub torque_limits: Vec<f64>,
    /// Optional slow final approach of the tip.
    pub approach: Option<Approach>,
}

impl<'a> SwingProblem<'a> {
    /// A fixed-time problem with the paper's defaults: `Q1 = I`, `R1 = 10·I`, no obstacle,
    /// margin [`DEFAULT_MARGIN`], the robot's torque limits.
    pub fn new(robot: &'a Robot, x0: &[f64], target: [f64; 2], knots: usize, t: f64) -> Self {
        let (n, nu) = (robot.n(), robot.nu());
        let mut q1 = vec![0.0; n * n];
        (0..n).for_each(|i| q1[i * n + i] = 1.0);
        let mut r1 = vec![0.0; nu * nu];
        (0..nu).for_each(|i| r1[i * nu + i] = 10.0);
        SwingProblem {
            robot,
            x0: x0.to_vec(),
            target,
            knots,
            time: SwingTime::Fixed(t),
            q1,
            r1,
            obstacles: Vec::new(),
            margin: DEFAULT_MARGIN,
            torque_limits: robot.torque_limits().to_vec(),
            approach: None,
        }
    }

    /// The same problem with obstacles.
    pub fn with_obstacles(mut self, obstacles: &[Obstacle]) -> Self {
        self.obstacles = obstacles.to_vec();
        self
    }

    /// The same problem with a free swing time in `[t_min, t_max]` s, starting from the fixed
    /// time it had (or from the midpoint).
    pub fn with_free_time(mut self, t_min: f64, t_max: f64) -> Self {
        let guess = match self.time {
            SwingTime::Fixed(t) => t,
            SwingTime::Free { .. } => 0.5 * (t_min + t_max),
        };
        self.time = SwingTime::Free {
            min: t_min,
            max: t_max,
            guess,
        };
        self
    }

    /// `Err` naming the first bad input: wrong lengths, non-finite values, non-physical weights,
    /// bounds or times, a start state outside the robot's bounds, no torque available, or a
    /// target out of reach (farther than the stretched chain, or inside an obstacle).
    pub fn validate(&self) -> Result<()> {
        let r = self.robot;
        let (n, nu) = (r.n(), r.nu());
        check_len("x0", &self.x0, 2 * n)?;
        check_finite("x0", &self.x0)?;
        check_finite("target", &self.target)?;
        if self.knots < 2 || self.knots > 100_000 {
            return Err(Error::param(
                "knots",
                format!("must be in [2, 100000], got {}", self.knots),
            ));
        }
        match self.time {
            SwingTime::Fixed(t) => {
                if !(t.is_finite() && t > 0.0) {
                    return Err(Error::param(
                        "T",
                        format!("must be finite and positive, got {t}"),
                    ));
                }
            }
            SwingTime::Free { min, max, guess } => {
                if !guess.is_finite() {
                    return Err(Error::param(
                        "T",
                        format!("the initial swing time must be finite, got {guess}"),
                    ));
                }
                if !(min.is_finite() && max.is_finite() && min > 0.0) {
                    return Err(Error::param(
                        "T_bounds",
                        format!("must be finite and positive, got [{min}, {max}]"),
                    ));
                }
                if min > max {
                    return Err(Error::param(
                        "T_bounds",
                        format!("T_min = {min} s exceeds T_max = {max} s: no swing time fits"),
                    ));
                }
            }
        }
        check_len("Q1", &self.q1, n * n)?;
        check_finite("Q1", &self.q1)?;
        check_len("R1", &self.r1, nu * nu)?;
        check_finite("R1", &self.r1)?;
        symmetric("Q1", &self.q1, n)?;
        symmetric("R1", &self.r1, nu)?;
        if (0..n).any(|i| self.q1[i * n + i] < 0.0) {
            return Err(Error::param(
                "Q1",
                "must be positive semidefinite (a negative diagonal entry)",
            ));
        }
        if !positive_definite(&self.r1, nu) {
            return Err(Error::param(
                "R1",
                "must be positive definite (the torque cost keeps each stage's QP strictly convex)",
            ));
        }
        if !(self.margin.is_finite() && self.margin >= 0.0) {
            return Err(Error::param(
                "margin",
                format!("must be finite and ≥ 0 m, got {}", self.margin),
            ));
        }
        check_obstacles(&self.obstacles)?;
        if let Some(a) = self.approach {
            if !(a.speed.is_finite() && a.speed >= 0.0) || a.knots > self.knots {
                return Err(Error::param(
                    "approach",
                    format!(
                        "needs a finite speed ≥ 0 m/s over at most the {} knots, got {} m/s \
                         over {}",
                        self.knots, a.speed, a.knots
                    ),
                ));
            }
        }
        check_len("torque_limits", &self.torque_limits, nu)?;
        for (j, (&t, &lim)) in self.torque_limits.iter().zip(r.torque_limits()).enumerate() {
            if !(t.is_finite() && (0.0..=lim).contains(&t)) {
                return Err(Error::param(
                    "torque_limits",
                    format!("entry {j} = {t} N·m must lie in [0, {lim}] (the robot's limit)"),
                ));
            }
        }
        if self.torque_limits.iter().all(|&t| t == 0.0) {
            return Err(Error::param(
                "torque_limits",
                "every limit is 0 N·m: a swing with no torque at all cannot be steered",
            ));
        }
        let dist = self.target[0].hypot(self.target[1]);
        if dist > r.reach() {
            return Err(Error::unreachable(
                "target",
                format!(
                    "({}, {}) is {dist:.4} m from the grip, beyond the chain's reach {:.4} m",
                    self.target[0],
                    self.target[1],
                    r.reach()
                ),
            ));
        }
        for (k, o) in self.obstacles.iter().enumerate() {
            let d = (self.target[0] - o.center[0]).hypot(self.target[1] - o.center[1]);
            if d < o.radius + r.link_radius() + self.margin {
                return Err(Error::unreachable(
                    "target",
                    format!(
                        "lies within obstacle {k}'s radius + link radius + margin: the tip \
                         cannot reach it with the clearance kept"
                    ),
                ));
            }
        }
        let (q, qd) = self.x0.split_at(n);
        for i in 0..n {
            if q[i] < r.q_min()[i] || q[i] > r.q_max()[i] || qd[i].abs() > r.qd_max()[i] {
                return Err(Error::param(
                    "x0",
                    format!(
                        "joint {} starts outside the robot's bounds (q = {}, qd = {}): the \
                         bounds cannot hold from the first knot",
                        i + 1,
                        q[i],
                        qd[i]
                    ),
                ));
            }
        }
        Ok(())
    }
}

fn symmetric(arg: &str, m: &[f64], n: usize) -> Result<()> {
    for i in 0..n {
        for j in 0..i {
            let (a, b) = (m[i * n + j], m[j * n + i]);
            if (a - b).abs() > 1e-12 * (1.0 + a.abs().max(b.abs())) {
                return Err(Error::param(
                    arg,
                    format!("must be symmetric: entry ({i}, {j}) = {a} but ({j}, {i}) = {b}"),
                ));
            }
        }
    }
    Ok(())
}

fn positive_definite(m: &[f64], n: usize) -> bool {
    let mut l = vec![0.0; n * n];
    for a in 0..n {
        for b in 0..=a {
            let mut s = m[a * n + b];
            for k in 0..b {
                s -= l[a * n + k] * l[b * n + k];
            }
            if a == b {
                if s.is_nan() || s <= 0.0 {
                    return false;
                }
                l[a * n + a] = s.sqrt();
            } else {
                l[a * n + b] = s / l[b * n + b];
            }
        }
    }
    true
}

/// Settings of the solver (tolerances, iteration budgets, the augmented-Lagrangian schedule).
#[derive(Debug, Clone, PartialEq)]
pub struct SolverSettings {
    /// Largest constraint violation of a converged solution (m, m/s, rad, rad/s alike).
    pub tol_constraint: f64,
    /// An inner DDP solve stops when its expected cost decrease is below this fraction of
    /// `1 + |cost|`.
    pub tol_stationarity: f64,
    /// DDP iterations (backward + forward pass) of one solve at most, over all outer loops.
    pub max_iterations: usize,
    /// Augmented-Lagrangian outer iterations (multiplier updates) at most.
    pub max_outer: usize,
    /// Initial penalty `μ₀` of a cold solve.
    pub penalty_init: f64,
    /// Initial penalty of a warm solve (its terminal multipliers are estimated first).
    pub penalty_init_warm: f64,
    /// Penalty growth factor when the violation did not fall below a quarter of the last one.
    pub penalty_growth: f64,
    /// Largest penalty: the problem is reported `Infeasible` once `μ` would exceed it.
    pub penalty_max: f64,
}

impl Default for SolverSettings {
    fn default() -> Self {
        SolverSettings {
            tol_constraint: 1e-6,
            tol_stationarity: 1e-6,
            max_iterations: 500,
            max_outer: 30,
            penalty_init: 1e5,
            penalty_init_warm: 1e6,
            penalty_growth: 10.0,
            penalty_max: 1e12,
        }
    }
}

impl SolverSettings {
    /// `Err` naming a non-positive or non-finite setting.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("tol_constraint", self.tol_constraint),
            ("tol_stationarity", self.tol_stationarity),
            ("penalty_init", self.penalty_init),
            ("penalty_init_warm", self.penalty_init_warm),
            ("penalty_max", self.penalty_max),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::param(
                    name,
                    format!("must be finite and positive, got {v}"),
                ));
            }
        }
        if !(self.penalty_growth.is_finite() && self.penalty_growth > 1.0) {
            return Err(Error::param(
                "penalty_growth",
                format!("must be finite and > 1, got {}", self.penalty_growth),
            ));
        }
        if self.max_iterations == 0 || self.max_outer == 0 {
            return Err(Error::param(
                "max_iterations",
                "the iteration budgets must be at least 1",
            ));
        }
        Ok(())
    }
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Every constraint holds within `tol_constraint` at a stationary point.
    Converged,
    /// The iteration budget ran out first.
    IterationLimit,
    /// The penalty grew past its bound with the constraints still violated: no trajectory
    /// within the bounds was found (e.g. a swing time too short for the torque limits).
    Infeasible,
}

impl Status {
    /// `"converged"`, `"iteration_limit"` or `"infeasible"`.
    pub fn as_str(&self) -> &'static str {
        match self {
            Status::Converged => "converged",
            Status::IterationLimit => "iteration_limit",
            Status::Infeasible => "infeasible",
        }
    }
}

/// A solve's result (time-major, row-major arrays).
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// States `(N+1) × 2n`, `[q, q̇]` per knot.
    pub xs: Vec<f64>,
    /// Torques `N × nu`, held over each step.
    pub us: Vec<f64>,
    /// Swing time, s.
    pub t: f64,
    /// The problem's cost (without penalty terms).
    pub cost: f64,
    /// DDP iterations (backward + forward passes).
    pub iterations: usize,
    /// Augmented-Lagrangian outer iterations.
    pub outer_iterations: usize,
    /// Largest constraint violation (terminal, path bounds, clearance, dynamics gaps).
    pub max_violation: f64,
    /// How the solve ended.
    pub status: Status,
}
