//! The paper's linear MPC (Section IV), solved by Clarabel at every control step.
//!
//! At time `t`, with the measured state `x* = [q*, q̇*]` and the last applied torque `u*`:
//!
//! 1. linearise `ẋ = f(x, u)` exactly (analytic [`Robot::linearize_into`]):
//!    `δẋ = A δx + B δu + f(x*, u*)`;
//! 2. discretise over the prediction step `h`
//!    ([`Discretization`](crate::linear::Discretization): the paper's forward Euler, or the
//!    exact zero-order hold, the default);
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
//!   joint-state cost (the plan says nothing there; freezing the final sample made the MPC
//!   brake), but when the plan ends with the tip at rest on the bar they keep the tip cost,
//!   which holds the tip there (without it the last few steps of a swing had almost no cost:
//!   after a hit the tip reached the bar at up to 1 m/s).
//!
//! Optionally ([`MpcConfig::obstacles`] non-empty) the QP keeps known obstacle discs clear with
//! linearised, slack-penalised clearance rows at a few prediction steps (the module
//! `clearance`); without obstacles the QP is exactly the one above.

mod clearance;
pub(crate) mod config;
mod qp;

pub use clearance::ClearanceRow;
pub use config::{
    default_blocks, default_clearance_steps, LinearizeAbout, MpcConfig, Prediction, Weight,
};
pub use qp::{QpInfo, QpSettings};

use std::sync::Arc;
use std::time::Instant;

use clarabel::solver::SolverStatus;
use nalgebra::{DMatrix, DVector};

use crate::control::{
    check_reference, check_step_args, no_reference, saturate, Controller, Reference, StepInfo,
};
use crate::dynamics::Workspace;
use crate::error::{check_len, Error, Result};
use crate::integrate::Rk4;
use crate::kinematics::tip_and_jacobian;
use crate::linear::Discretizer;
use crate::model::Robot;
use clearance::Clearance;
use qp::{ClarabelQp, Condenser, StepData};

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
    /// The configuration, every field resolved ([`MpcConfig::resolved`]).
    cfg: MpcConfig,
    /// `Q`, `W`, `R` as matrices (resolved once, read at every step).
    weights: (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>),
    /// Number of input blocks.
    n_blocks: usize,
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
        let cfg = cfg.resolved(robot)?;
        let (n, nu) = (robot.n(), robot.nu());
        let nx = 2 * n;
        let nsteps = cfg.horizon;
        let blocks = cfg.blocks();
        let nv = blocks.len() * nu;
        let rows = cfg.clearance_rows();
        let qp = ClarabelQp::new(nv, rows, cfg.slack_weight, robot.torque_limits(), &cfg.qp)?;
        let steps = cfg.clearance_steps();
        let keep: &[usize] = if rows > 0 { &steps } else { &[] };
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
            block_of: blocks
                .iter()
                .enumerate()
                .flat_map(|(b, &len)| std::iter::repeat(b).take(len))
                .collect(),
            lb: vec![0.0; nv],
            ub: vec![0.0; nv],
            disc: Discretizer::new(nx),
            cond: Condenser::new(nx, nu, &blocks, keep),
            weights: cfg.weights(robot)?,
            n_blocks: blocks.len(),
            clearance,
            qp,
            reference: None,
            stats: MpcStats::EMPTY,
            cfg,
        })
    }

    /// The configuration in use, every field resolved.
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
    /// Number of QP variables, `blocks·(n_actuated)`.
    pub fn n_variables(&self) -> usize {
        self.n_blocks * self.robot.nu()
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
        // no joint-state cost (the plan says nothing there: the grasp takes over) and their
        // reference torque is the last planned one; if the plan ends with the tip at rest (on
        // the bar), they keep the tip cost, holding the tip there. After T the full horizon
        // tracks the hold.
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
            hold_tip: r.tip_rests_at_end(),
            q: &self.weights.0,
            w: &self.weights.1,
            r: &self.weights.2,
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
        self.lb.fill(f64::NEG_INFINITY);
        self.ub.fill(f64::INFINITY);
        for (j, &b) in self.block_of.iter().enumerate() {
            for k in 0..nu {
                let u = self.ud[j * nu + k];
                let i = b * nu + k;
                let lim = self.robot.torque_limits()[k];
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
        saturate(&mut self.u_prev, self.robot.torque_limits());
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
        saturate(&mut self.u_prev, self.robot.torque_limits());
        self.reference = Some(reference.clone());
        self.stats = MpcStats::EMPTY;
        Ok(())
    }

    fn step(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> Result<StepInfo> {
        let r = self.reference.clone().ok_or_else(no_reference)?;
        check_step_args((self.robot.n(), self.robot.nu()), q, qd, tau)?;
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
        saturate(tau, self.robot.torque_limits());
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
