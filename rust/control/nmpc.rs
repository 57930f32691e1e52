//! Nonlinear MPC: the remaining swing re-optimised every update period by real-time iteration
//! of the swing solver ([`crate::ocp`]), tracked in between by the paper's linear MPC.
//!
//! Every `period` seconds (default 5 ms, 200 Hz) and only while more than `min_remaining` of
//! the swing is left:
//! 1. **shift**: the last solution is re-sampled on `N` knots from now to its end (cubic
//!    Hermite in `q` through `(q_k, q̇_k)`, torques held), the measured state as knot 0 (or,
//!    with `estimate_time_constant` > 0, an estimate: the model's prediction under the
//!    commanded torques pulled toward each measurement);
//! 2. **iterate**: `iterations` box-FDDP iterations (default 1) of the swing problem from that
//!    warm start, the swing time free within `[rest/2, T_plan + t_extra − t]`; the multipliers
//!    of the terminal rows are re-estimated from the warm start at each update (first order,
//!    one extra backward sweep), so that no outer loop is needed between updates;
//! 3. **hand over**: the new knots become the linear MPC's reference (the knots' Hermite
//!    interpolant on the MPC's own grid), which runs at every control step.
//!
//! Why hand over rather than apply the knots' torques: the knots are 20–50 ms apart and held
//! torques between them; the linear MPC closes the loop at 1 kHz with the torque bounds in its
//! QP, corrects what a 1-iteration solution has not yet converged, and keeps the tip on the bar
//! past the swing's end. The NMPC's part is what the linear MPC cannot do: a new plan from a
//! state far from the old one (a hit, a push), within one update period and without a monitor
//! deciding when to re-plan.
//!
//! The controller sees only its measurement `(t, q, q̇)` and the torque it commanded: never the
//! simulator's contacts or the plant's true parameters.

use std::sync::Arc;
use std::time::Instant;

use super::reference::hermite;
use super::{check_reference, check_step_args, no_reference, Controller, Reference, StepInfo};
use crate::error::{Error, Result};
use crate::integrate::Rk4;
use crate::model::Robot;
use crate::mpc::{Mpc, MpcConfig};
use crate::ocp::{Solver, SolverSettings, SwingProblem, SwingTime};
use crate::scene::{Obstacle, DEFAULT_MARGIN};

/// Settings of the [`Nmpc`] (SI units).
#[derive(Debug, Clone, PartialEq)]
pub struct NmpcConfig {
    /// The bar, m (grip frame).
    pub target: [f64; 2],
    /// Update period, s (> 0; a multiple of the control step is best).
    pub period: f64,
    /// DDP iterations per update (≥ 1).
    pub iterations: usize,
    /// Largest knot step of the swing problem at reset, s: `N = ⌈T/h⌉` knots with
    /// `h = min(knot_step, KNOT_ACCURACY/ω)` ([`NmpcConfig::KNOT_ACCURACY`]), kept for the
    /// whole swing (their step shrinks with what is left).
    pub knot_step: f64,
    /// No update once less of the swing than this is left, s: the linear MPC tracks the last
    /// solution onto the bar. Late updates amplify measurement noise (the knot step shrinks
    /// with what is left, and the terminal multipliers' estimate grows ill-conditioned): with
    /// 0.1 s, 14 of 50 swings under the Monte-Carlo's 3× sensor noise missed the bar (some by
    /// a metre); with 0.25 s none did, and the hit map kept its 23 of 24.
    pub min_remaining: f64,
    /// Time constant of the state estimate that becomes knot 0, s (0, the default: the
    /// measurement itself). Between measurements the estimate follows the model under the
    /// commanded torque (one RK4 step per control step) and moves toward each measurement by
    /// `1 − exp(−Δt/τ)`; the linear MPC keeps the raw measurement. A trade, measured: with
    /// 0.01 s, 1 of the Monte-Carlo's 50 "all ×3" swings missed against 4 (3× sensor noise,
    /// each update re-planning from it), but the estimate lags a hit, and the hit map
    /// recovered 22 of 24 against 23 (caught: 23 either way); a tip hit at 45 % ended 6.5 mm
    /// off against 0.1 mm.
    pub estimate_time_constant: f64,
    /// Latest end of the swing after the plan's, s.
    pub t_extra: f64,
    /// Fraction of each actuated joint's torque limit the solutions may use (the rest is the
    /// linear MPC's authority to correct them).
    pub torque_headroom: f64,
    /// Joint-speed weight `Q1` (n×n row-major; `None`: identity).
    pub q1: Option<Vec<f64>>,
    /// Torque weight `R1` (nu×nu row-major; `None`: 10·identity).
    pub r1: Option<Vec<f64>>,
    /// Obstacle discs kept clear by the swing problem.
    pub obstacles: Vec<Obstacle>,
    /// Clearance kept from them, m.
    pub margin: f64,
    /// The linear MPC that tracks each solution.
    pub mpc: MpcConfig,
}

impl NmpcConfig {
    /// Default update period, s (200 Hz).
    pub const PERIOD: f64 = 0.005;
    /// Default DDP iterations per update.
    pub const ITERATIONS: usize = 1;
    /// Default time constant of the state estimate, s (0: the measurement itself).
    pub const ESTIMATE_TIME_CONSTANT: f64 = 0.0;
    /// Default largest knot step, s (the Rust re-planner's).
    pub const KNOT_STEP: f64 = 0.05;
    /// Largest `h·ω` of the knots, `ω` the robot's fastest linear mode along the plan (rad/s,
    /// the largest `|λ(∂f/∂x)|`): the step is `min(knot_step, KNOT_ACCURACY/ω)`, about half of
    /// RK4's stability limit 2.83 on the imaginary axis, so that one RK4 step per knot follows
    /// the chain. Measured: the paper's robot (ω = 20 rad/s at mid-swing) tracks well with 0.05
    /// s knots (`h·ω` = 1.0); the scaling benchmark's 12-link chain (ω = 161 rad/s) missed the
    /// bar by 119 mm with 0.05 s knots (8) and by 308 mm with 0.0215 s (3.5), and landed within
    /// 0.1 mm with 0.01 s (1.6).
    pub const KNOT_ACCURACY: f64 = 1.5;
    /// Default swing left below which no update runs, s.
    pub const MIN_REMAINING: f64 = 0.25;
    /// Default latest end after the plan's, s.
    pub const T_EXTRA: f64 = 0.6;
    /// Default torque headroom (the re-planner's).
    pub const TORQUE_HEADROOM: f64 = 0.8;

    /// The defaults for the bar `target`.
    pub fn new(target: [f64; 2]) -> Self {
        NmpcConfig {
            target,
            period: Self::PERIOD,
            iterations: Self::ITERATIONS,
            knot_step: Self::KNOT_STEP,
            min_remaining: Self::MIN_REMAINING,
            estimate_time_constant: Self::ESTIMATE_TIME_CONSTANT,
            t_extra: Self::T_EXTRA,
            torque_headroom: Self::TORQUE_HEADROOM,
            q1: None,
            r1: None,
            obstacles: Vec::new(),
            margin: DEFAULT_MARGIN,
            mpc: MpcConfig::default(),
        }
    }

    /// `Err` naming the first bad setting (the swing problem's own checks run at each solve).
    pub fn validate(&self, robot: &Robot) -> Result<()> {
        crate::error::check_finite("target", &self.target)?;
        for (name, v) in [
            ("period", self.period),
            ("knot_step", self.knot_step),
            ("min_remaining", self.min_remaining),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(Error::param(
                    name,
                    format!("must be finite and positive (s), got {v}"),
                ));
            }
        }
        if !(self.estimate_time_constant.is_finite() && self.estimate_time_constant >= 0.0) {
            return Err(Error::param(
                "estimate_time_constant",
                format!(
                    "must be finite and ≥ 0 s, got {}",
                    self.estimate_time_constant
                ),
            ));
        }
        if !(self.t_extra.is_finite() && self.t_extra >= 0.0) {
            return Err(Error::param(
                "t_extra",
                format!("must be finite and ≥ 0 s, got {}", self.t_extra),
            ));
        }
        if !(self.torque_headroom > 0.0 && self.torque_headroom <= 1.0) {
            return Err(Error::param(
                "torque_headroom",
                format!("must lie in (0, 1], got {}", self.torque_headroom),
            ));
        }
        if self.iterations == 0 || self.iterations > 1000 {
            return Err(Error::param(
                "iterations",
                format!("must be in [1, 1000], got {}", self.iterations),
            ));
        }
        if self.mpc.dt > self.period + 1e-12 {
            return Err(Error::param(
                "period",
                format!(
                    "{} s is shorter than the linear MPC's step {} s",
                    self.period, self.mpc.dt
                ),
            ));
        }
        // The swing problem's checks of everything else, on a trivial instance.
        let n = robot.n();
        let mut p = SwingProblem::new(robot, &vec![0.0; 2 * n], self.target, 2, 1.0);
        self.fill(&mut p);
        for i in 0..n {
            p.x0[i] = 0.0f64.clamp(robot.q_min()[i], robot.q_max()[i]);
        }
        p.validate()
    }

    /// Copies the weights, obstacles, margin and torque limits into `p`.
    fn fill(&self, p: &mut SwingProblem<'_>) {
        if let Some(q1) = &self.q1 {
            p.q1 = q1.clone();
        }
        if let Some(r1) = &self.r1 {
            p.r1 = r1.clone();
        }
        p.obstacles = self.obstacles.clone();
        p.margin = self.margin;
        for (t, l) in p.torque_limits.iter_mut().zip(p.robot.torque_limits()) {
            *t = self.torque_headroom * l;
        }
    }
}

/// One update's record.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NmpcUpdate {
    /// Run time of the update, s (the controller's clock).
    pub t: f64,
    /// Wall time of shift + iterations + hand-over, s.
    pub wall: f64,
    /// Largest constraint violation of the adopted solution (m, m/s, rad, …).
    pub violation: f64,
    /// Whether the solution was adopted (a solve error keeps the previous one).
    pub adopted: bool,
    /// Swing end after the update, s (the controller's clock): where the free time put it.
    pub end: f64,
}

/// The nonlinear MPC (see the module documentation).
#[derive(Debug)]
pub struct Nmpc {
    robot: Robot,
    cfg: NmpcConfig,
    inner: Mpc,
    solver: Solver,
    settings: SolverSettings,
    /// The plan of `reset`.
    plan: Option<Arc<Reference>>,
    /// The reference the linear MPC tracks: the last solution's, which starts at `sol_t0`.
    current: Option<Arc<Reference>>,
    /// The last solution: knots `(N+1)×2n`, torques `N×nu`, its start time and step.
    xs: Vec<f64>,
    us: Vec<f64>,
    sol_t0: f64,
    sol_h: f64,
    knots: usize,
    warm_xs: Vec<f64>,
    warm_us: Vec<f64>,
    next_update: f64,
    /// A state's worth of scratch (the shifted knots, the measured state).
    scratch: Vec<f64>,
    /// The state estimate (knot 0 of the updates), its run time (`None` before the first
    /// step) and the integrator that predicts it.
    estimate: Vec<f64>,
    est_t: Option<f64>,
    rk4: Rk4,
    last_tau: Vec<f64>,
    updates: Vec<NmpcUpdate>,
}

impl Nmpc {
    /// Validates `cfg` and builds the linear MPC.
    pub fn new(robot: &Robot, cfg: NmpcConfig) -> Result<Self> {
        cfg.validate(robot)?;
        let inner = Mpc::new(robot, cfg.mpc.clone())?;
        let settings = SolverSettings {
            max_iterations: cfg.iterations,
            ..SolverSettings::default()
        };
        Ok(Nmpc {
            robot: robot.clone(),
            inner,
            solver: Solver::new(),
            settings,
            plan: None,
            current: None,
            xs: Vec::new(),
            us: Vec::new(),
            sol_t0: 0.0,
            sol_h: 0.0,
            knots: 0,
            warm_xs: Vec::new(),
            warm_us: Vec::new(),
            next_update: 0.0,
            scratch: vec![0.0; 2 * robot.n()],
            estimate: vec![0.0; 2 * robot.n()],
            est_t: None,
            rk4: Rk4::new(robot),
            last_tau: vec![0.0; robot.nu()],
            updates: Vec::new(),
            cfg,
        })
    }

    /// The settings in use.
    pub fn config(&self) -> &NmpcConfig {
        &self.cfg
    }

    /// The linear MPC tracking the solutions.
    pub fn mpc(&self) -> &Mpc {
        &self.inner
    }

    /// The updates since the last reset.
    pub fn updates(&self) -> &[NmpcUpdate] {
        &self.updates
    }

    /// The last solution: `(t0, h, xs (N+1)×2n, us N×nu)`, `t0` its start (s, the
    /// controller's clock) and `h` its step.
    pub fn solution(&self) -> (f64, f64, &[f64], &[f64]) {
        (self.sol_t0, self.sol_h, &self.xs, &self.us)
    }

    /// The torque (nu) N·m the actuators really applied over the last step: the linear MPC
    /// linearises about it and the state estimate predicts with it (saturated, as the MPC).
    pub fn set_applied(&mut self, tau: &[f64]) -> Result<()> {
        self.inner.set_applied(tau)?;
        self.last_tau.copy_from_slice(tau);
        crate::control::saturate(&mut self.last_tau, self.robot.torque_limits());
        Ok(())
    }

    /// End of the current solution, s on the controller's clock: the NMPC's own swing end.
    pub fn swing_end(&self) -> f64 {
        self.sol_t0 + self.sol_h * self.knots as f64
    }

    /// The state of the last solution at `t` (s): cubic Hermite between its knots.
    fn solution_state(&self, t: f64, x: &mut [f64]) {
        hermite(
            &self.xs,
            self.robot.n(),
            self.sol_h,
            self.knots,
            t - self.sol_t0,
            x,
        );
    }

    /// Shift, iterate, hand over (module docs); `(q, q̇)` knot 0 (the measurement, or the
    /// state estimate).
    ///
    /// Allocates only the swing problem (its weights and obstacles), the solver's solution and
    /// the new reference (the MPC shares it, so it cannot be refilled in place): all inside the
    /// update's measured wall time.
    fn update(&mut self, t: f64, q: &[f64], qd: &[f64]) -> Result<()> {
        let start = Instant::now();
        let (n, nu, big_n) = (self.robot.n(), self.robot.nu(), self.knots);
        let nx = 2 * n;
        let end = self.swing_end();
        let rest = end - t;
        let plan_end = self.plan.as_ref().map_or(end, |p| p.duration());
        let hi = (plan_end + self.cfg.t_extra - t).max(rest);
        let lo = 0.5 * rest;
        let h = rest / big_n as f64;
        let mut x = std::mem::take(&mut self.scratch);
        for k in 0..=big_n {
            self.solution_state(t + k as f64 * h, &mut x[..nx]);
            self.warm_xs[k * nx..(k + 1) * nx].copy_from_slice(&x[..nx]);
        }
        x[..n].copy_from_slice(q);
        x[n..nx].copy_from_slice(qd);
        for k in 0..big_n {
            let j =
                (((t + (k as f64 + 0.5) * h - self.sol_t0) / self.sol_h) as usize).min(big_n - 1);
            self.warm_us[k * nu..(k + 1) * nu].copy_from_slice(&self.us[j * nu..(j + 1) * nu]);
        }
        let mut p = SwingProblem::new(&self.robot, &x[..nx], self.cfg.target, big_n, rest);
        self.scratch = x;
        self.cfg.fill(&mut p);
        p.time = SwingTime::Free {
            min: lo,
            max: hi,
            guess: rest,
        };
        let outcome = self
            .solver
            .solve(&p, Some((&self.warm_xs, &self.warm_us)), &self.settings);
        let (adopted, violation) = match outcome {
            Ok(sol) if sol.xs.iter().chain(&sol.us).all(|v| v.is_finite()) => {
                self.xs.copy_from_slice(&sol.xs);
                self.us.copy_from_slice(&sol.us);
                self.sol_t0 = t;
                self.sol_h = sol.t / big_n as f64;
                self.hand_over()?;
                (true, sol.max_violation)
            }
            // A state the problem refuses (outside the joint bounds) or a diverged solve:
            // keep tracking the last solution.
            _ => (false, f64::NAN),
        };
        self.updates.push(NmpcUpdate {
            t,
            wall: start.elapsed().as_secs_f64(),
            violation,
            adopted,
            end: self.swing_end(),
        });
        Ok(())
    }

    /// Moves the state estimate to run time `t`: one RK4 step of the model under the last
    /// commanded torque, then toward the measurement `(q, q̇)` by `1 − exp(−Δt/τ)`. The first
    /// step after a reset, a clock that did not advance, `τ = 0` or a prediction the model
    /// cannot make take the measurement as it is.
    fn estimate_state(&mut self, t: f64, q: &[f64], qd: &[f64]) {
        let n = self.robot.n();
        let tc = self.cfg.estimate_time_constant;
        let mut x = std::mem::take(&mut self.estimate);
        let predicted = match self.est_t {
            Some(te) if tc > 0.0 && t > te => {
                self.rk4
                    .step(&self.robot, &mut x, &self.last_tau, None, t - te)
                    .is_ok()
                    && x.iter().all(|v| v.is_finite())
            }
            _ => false,
        };
        if predicted {
            let gain = -(-(t - self.est_t.unwrap_or(t)) / tc).exp_m1();
            for i in 0..n {
                x[i] += gain * (q[i] - x[i]);
                x[n + i] += gain * (qd[i] - x[n + i]);
            }
        } else {
            x[..n].copy_from_slice(q);
            x[n..].copy_from_slice(qd);
        }
        self.estimate = x;
        self.est_t = Some(t);
    }

    /// The last solution as the linear MPC's reference (from its start `sol_t0`).
    fn hand_over(&mut self) -> Result<()> {
        let reference = Arc::new(Reference::from_knots(
            &self.robot,
            &self.xs,
            &self.us,
            self.sol_h,
            self.cfg.mpc.dt,
        )?);
        self.inner.reset(&reference)?;
        self.inner.set_applied(&self.last_tau)?;
        self.current = Some(reference);
        Ok(())
    }
}

/// The largest `|λ|` of `∂f/∂x` (rad/s) at 11 samples of `reference`: the fastest mode the
/// knots must resolve.
fn fastest_mode(robot: &Robot, reference: &Reference) -> Result<f64> {
    let (n, nu) = (robot.n(), robot.nu());
    let (mut q, mut qd, mut tau) = (vec![0.0; n], vec![0.0; n], vec![0.0; nu]);
    let mut omega = 0.0f64;
    for k in 0..=10 {
        let t = reference.duration() * k as f64 / 10.0;
        reference.state_at(t, &mut q, &mut qd);
        reference.tau_at(t, &mut tau);
        let (a, _) = robot.linearize(&q, &qd, &tau)?;
        for l in a.complex_eigenvalues().iter() {
            omega = omega.max(l.norm());
        }
    }
    Ok(omega)
}

impl Controller for Nmpc {
    fn name(&self) -> &'static str {
        "nmpc"
    }

    /// Starts from the plan: its samples at `N + 1` knots as the first solution (the first
    /// update, at the first step, re-optimises from the measured state).
    fn reset(&mut self, reference: &Arc<Reference>) -> Result<()> {
        check_reference(&self.robot, reference)?;
        let (n, nu) = (self.robot.n(), self.robot.nu());
        let nx = 2 * n;
        let duration = reference.duration();
        let omega = fastest_mode(&self.robot, reference)?;
        let step = self
            .cfg
            .knot_step
            .min(NmpcConfig::KNOT_ACCURACY / omega.max(1e-9));
        let big_n = ((duration / step) - 1e-9).ceil().max(2.0) as usize;
        let h = duration / big_n as f64;
        self.knots = big_n;
        self.sol_t0 = 0.0;
        self.sol_h = h;
        self.xs = vec![0.0; (big_n + 1) * nx];
        self.us = vec![0.0; big_n * nu];
        self.warm_xs = vec![0.0; (big_n + 1) * nx];
        self.warm_us = vec![0.0; big_n * nu];
        for k in 0..=big_n {
            let (q, qd) = self.xs[k * nx..(k + 1) * nx].split_at_mut(n);
            reference.state_at(k as f64 * h, q, qd);
        }
        for k in 0..big_n {
            reference.tau_at((k as f64 + 0.5) * h, &mut self.us[k * nu..(k + 1) * nu]);
        }
        self.inner.reset(reference)?;
        reference.tau_at(0.0, &mut self.last_tau);
        self.plan = Some(reference.clone());
        self.current = Some(reference.clone());
        self.next_update = f64::NEG_INFINITY;
        self.est_t = None;
        self.updates.clear();
        // The swing may end up to `t_extra` after the plan: no reallocation in the loop.
        self.updates
            .reserve(((duration + self.cfg.t_extra) / self.cfg.period).ceil() as usize + 2);
        Ok(())
    }

    fn step(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> Result<StepInfo> {
        if self.plan.is_none() {
            return Err(no_reference());
        }
        let n = self.robot.n();
        check_step_args((n, self.robot.nu()), q, qd, tau)?;
        let finite = q.iter().chain(qd).all(|v| v.is_finite());
        if finite {
            self.estimate_state(t, q, qd);
        }
        if finite && t >= self.next_update - 1e-9 * self.cfg.period {
            self.next_update = t + self.cfg.period;
            if self.swing_end() - t > self.cfg.min_remaining {
                let est = std::mem::take(&mut self.estimate);
                let result = self.update(t, &est[..n], &est[n..]);
                self.estimate = est;
                result?;
            }
        }
        let info = self.inner.step(t - self.sol_t0, q, qd, tau)?;
        self.last_tau.copy_from_slice(tau);
        Ok(info)
    }

    fn duplicate(&self) -> Result<Box<dyn Controller>> {
        let mut c = Nmpc::new(&self.robot, self.cfg.clone())?;
        if let Some(r) = &self.plan {
            c.reset(r)?;
        }
        Ok(Box::new(c))
    }

    fn current_reference(&self) -> Option<(&Arc<Reference>, f64)> {
        self.current.as_ref().map(|r| (r, self.sol_t0))
    }
}
