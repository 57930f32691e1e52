//! Time-varying LQR along the plan: the AcroMonk / Drake `FiniteHorizonLinearQuadraticRegulator`
//! baseline, discrete.
//!
//! Along the reference grid `(x_k, u_k)`, `k = 0…M−1`, the dynamics are linearised exactly and
//! discretised over one grid step (`Φ_k`, `B_k = Γ_k B`), and the discrete Riccati recursion runs
//! backwards from `P_M = Q_f`:
//!
//! ```text
//! Q_k = Q + C_kᵀ W C_k   (C_k = [J_tip(q_k), 0]: the same tip weight as the MPC)
//! K_k = (R + B_kᵀ P_{k+1} B_k)⁻¹ B_kᵀ P_{k+1} Φ_k
//! P_k = Q_k + Φ_kᵀ P_{k+1} (Φ_k − B_k K_k)
//! ```
//!
//! The law is `u = u_ref(t) − K_k (x − x_ref(t))`, saturated, with `k` the grid interval
//! holding `t` (the last gain after the swing).

use std::sync::Arc;

use nalgebra::DMatrix;

use crate::control::{
    check_reference, check_step_args, check_weight, no_reference, saturate, Controller, Reference,
    StepInfo,
};
use crate::dynamics::Workspace;
use crate::error::{Error, Result};
use crate::kinematics::tip_and_jacobian;
use crate::linear::{Discretization, Discretizer};
use crate::model::Robot;
use crate::mpc::config::{check_weight_values, default_state_weight, resolve_weight};
use crate::mpc::Weight;

/// TVLQR settings: the one owner of them (the Python `TVLQRSettings` wraps this, the
/// config's `[tvlqr]` table and the `--tvlqr-*` flags fill it). [`TvlqrConfig::default`] is
/// robot-independent: weights left `None` take their defaults for the robot when the
/// controller is built.
#[derive(Debug, Clone, PartialEq)]
pub struct TvlqrConfig {
    /// State weight per grid step (2n×2n, PSD; `None`: `diag(10·I, I)`).
    pub q: Option<Weight>,
    /// Input weight per grid step (n_actuated×n_actuated, positive definite; `None`: `1e-2·I`).
    pub r: Option<Weight>,
    /// Tip weight (2×2, PSD), added as `C_kᵀ W C_k` (`None`: `1e5·I₂`).
    pub w: Option<Weight>,
    /// Terminal weight (2n×2n, PSD); `None`: `Q + C_Mᵀ W C_M` times `terminal_scale`.
    pub qf: Option<Weight>,
    /// Multiplier of the default terminal weight.
    pub terminal_scale: f64,
    /// Discretisation of each grid step.
    pub discretization: Discretization,
}

impl Default for TvlqrConfig {
    /// `Q = diag(10·I, I)`, `W = 1e5·I` (a tenth of the MPC's: with `1e6` the Riccati gains
    /// grow large enough to destabilise under noise), `R = 1e-2·I`, and a terminal weight
    /// of 100 stage weights, exact discretisation.
    fn default() -> Self {
        TvlqrConfig {
            q: None,
            r: None,
            w: None,
            qf: None,
            terminal_scale: Self::TERMINAL_SCALE,
            discretization: Discretization::default(),
        }
    }
}

/// The weights of a [`TvlqrConfig`] as matrices for one robot.
#[derive(Debug, Clone)]
struct Weights {
    q: DMatrix<f64>,
    r: DMatrix<f64>,
    w: DMatrix<f64>,
    qf: Option<DMatrix<f64>>,
}

impl TvlqrConfig {
    /// Default multiplier of the terminal weight.
    pub const TERMINAL_SCALE: f64 = 100.0;
    /// Default tip weight, 1/m².
    pub const TIP_WEIGHT: f64 = 1e5;
    /// Default input weight, 1/(N·m)².
    pub const INPUT_WEIGHT: f64 = 1e-2;

    /// The defaults ([`TvlqrConfig::default`]) with the weights resolved for `robot`.
    pub fn defaults(robot: &Robot) -> Self {
        TvlqrConfig {
            q: Some(Weight::Matrix(default_state_weight(robot.n()))),
            r: Some(Weight::Scalar(Self::INPUT_WEIGHT)),
            w: Some(Weight::Scalar(Self::TIP_WEIGHT)),
            ..TvlqrConfig::default()
        }
    }

    fn weights(&self, robot: &Robot) -> Result<Weights> {
        let (n, nu) = (robot.n(), robot.nu());
        Ok(Weights {
            q: resolve_weight(&self.q, "Q", 2 * n, || default_state_weight(n))?,
            r: resolve_weight(&self.r, "R", nu, || {
                DMatrix::from_diagonal_element(nu, nu, Self::INPUT_WEIGHT)
            })?,
            w: resolve_weight(&self.w, "W", 2, || {
                DMatrix::from_diagonal_element(2, 2, Self::TIP_WEIGHT)
            })?,
            qf: self
                .qf
                .as_ref()
                .map(|w| w.matrix("Qf", 2 * n))
                .transpose()?,
        })
    }

    /// Every weight as a matrix for `robot` (`qf` stays `None` when unset: its default
    /// depends on the reference's last pose).
    pub fn resolved(&self, robot: &Robot) -> Result<Self> {
        let w = self.weights(robot)?;
        Ok(TvlqrConfig {
            q: Some(Weight::Matrix(w.q)),
            r: Some(Weight::Matrix(w.r)),
            w: Some(Weight::Matrix(w.w)),
            qf: w.qf.map(Weight::Matrix),
            ..self.clone()
        })
    }

    /// Checks the fields that do not depend on the robot, naming the offending one.
    pub fn validate_settings(&self) -> Result<()> {
        for (name, w) in [
            ("Q", &self.q),
            ("R", &self.r),
            ("W", &self.w),
            ("Qf", &self.qf),
        ] {
            check_weight_values(name, w)?;
        }
        if !(self.terminal_scale.is_finite() && self.terminal_scale >= 0.0) {
            return Err(Error::param(
                "terminal_scale",
                format!("must be finite and ≥ 0, got {}", self.terminal_scale),
            ));
        }
        Ok(())
    }

    /// Checks shapes and definiteness, naming the offending weight.
    pub fn validate(&self, robot: &Robot) -> Result<()> {
        self.validate_settings()?;
        let n = robot.n();
        let w = self.weights(robot)?;
        check_weight("Q", &w.q, 2 * n, false)?;
        check_weight("R", &w.r, robot.nu(), true)?;
        check_weight("W", &w.w, 2, false)?;
        if let Some(qf) = &w.qf {
            check_weight("Qf", qf, 2 * n, false)?;
        }
        Ok(())
    }
}

/// The TVLQR controller; gains computed by [`Controller::reset`].
#[derive(Debug, Clone)]
pub struct Tvlqr {
    robot: Robot,
    cfg: TvlqrConfig,
    weights: Weights,
    reference: Option<Arc<Reference>>,
    /// `M` gains, each (n_actuated)×2n, row-major.
    gains: Vec<f64>,
    x_ref: Vec<f64>,
}

impl Tvlqr {
    /// Validates the weights; the gains come with the reference.
    pub fn new(robot: &Robot, cfg: TvlqrConfig) -> Result<Self> {
        cfg.validate(robot)?;
        Ok(Tvlqr {
            robot: robot.clone(),
            weights: cfg.weights(robot)?,
            cfg: cfg.resolved(robot)?,
            reference: None,
            gains: Vec::new(),
            x_ref: vec![0.0; 2 * robot.n()],
        })
    }

    /// The settings in use, weights resolved.
    pub fn config(&self) -> &TvlqrConfig {
        &self.cfg
    }

    /// Gain `K_k` ((n_actuated)×2n, row-major) of grid interval `k`.
    pub fn gain(&self, k: usize) -> Option<&[f64]> {
        let w = self.robot.nu() * 2 * self.robot.n();
        self.gains.get(k * w..(k + 1) * w)
    }

    fn tip_weight(&self, q: &[f64], jac: &mut [f64], out: &mut DMatrix<f64>) {
        let n = self.robot.n();
        let mut tip = [0.0; 2];
        tip_and_jacobian(&self.robot, q, &mut tip, jac);
        let mut c = DMatrix::zeros(2, 2 * n);
        for k in 0..n {
            c[(0, k)] = jac[k];
            c[(1, k)] = jac[n + k];
        }
        *out = c.transpose() * &self.weights.w * c;
    }

    fn riccati(&mut self, r: &Reference) -> Result<()> {
        let (n, nu) = (self.robot.n(), self.robot.nu());
        let nx = 2 * n;
        let m = r.len() - 1;
        let mut ws = Workspace::new(&self.robot);
        let mut a = DMatrix::zeros(nx, nx);
        let mut b = DMatrix::zeros(nx, nu);
        let mut disc = Discretizer::new(nx);
        let mut jac = vec![0.0; 2 * n];
        let mut cwc = DMatrix::zeros(nx, nx);
        let q_end = &r.q()[m * n..(m + 1) * n];
        let mut p = match &self.weights.qf {
            Some(qf) => qf.clone(),
            None => {
                self.tip_weight(q_end, &mut jac, &mut cwc);
                (&self.weights.q + &cwc) * self.cfg.terminal_scale
            }
        };
        self.gains = vec![0.0; m * nu * nx];
        for k in (0..m).rev() {
            let qk = &r.q()[k * n..(k + 1) * n];
            let qdk = &r.qd()[k * n..(k + 1) * n];
            let uk = &r.tau()[k * nu..(k + 1) * nu];
            self.robot
                .linearize_into(qk, qdk, uk, &mut ws, &mut a, &mut b)?;
            let h = r.times()[k + 1] - r.times()[k];
            disc.run(&a, h, self.cfg.discretization);
            let phi = &disc.phi;
            let bd = &disc.gamma * &b;
            let pb = &p * &bd;
            let s = &self.weights.r + bd.transpose() * &pb;
            let rhs = pb.transpose() * phi;
            let chol = s.cholesky().ok_or_else(|| Error::Solver {
                status: format!("TVLQR: R + BᵀPB not positive definite at step {k}"),
            })?;
            let gain = chol.solve(&rhs);
            self.tip_weight(qk, &mut jac, &mut cwc);
            let closed = phi - &bd * &gain;
            let mut p_new = &self.weights.q + &cwc + phi.transpose() * &p * closed;
            p_new = (&p_new + p_new.transpose()) * 0.5;
            if !p_new.iter().all(|x| x.is_finite()) {
                return Err(Error::Solver {
                    status: format!("TVLQR: Riccati recursion diverged at step {k}"),
                });
            }
            p = p_new;
            let off = k * nu * nx;
            for i in 0..nu {
                for j in 0..nx {
                    self.gains[off + i * nx + j] = gain[(i, j)];
                }
            }
        }
        Ok(())
    }
}

impl Controller for Tvlqr {
    fn name(&self) -> &'static str {
        "tvlqr"
    }

    fn reset(&mut self, reference: &Arc<Reference>) -> Result<()> {
        check_reference(&self.robot, reference)?;
        self.riccati(reference)?;
        self.reference = Some(reference.clone());
        Ok(())
    }

    fn step(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> Result<StepInfo> {
        let r = self.reference.as_ref().ok_or_else(no_reference)?;
        check_step_args((self.robot.n(), self.robot.nu()), q, qd, tau)?;
        let (n, nu) = (self.robot.n(), self.robot.nu());
        let nx = 2 * n;
        r.tau_at(t, tau);
        if !(q.iter().chain(qd).all(|x| x.is_finite())) {
            saturate(tau, self.robot.torque_limits());
            return Ok(StepInfo { fallback: true });
        }
        let (xq, xv) = self.x_ref.split_at_mut(n);
        r.state_at(t, xq, xv);
        let k = r.interval(t);
        let g = &self.gains[k * nu * nx..(k + 1) * nu * nx];
        for i in 0..nu {
            let mut acc = 0.0;
            for j in 0..n {
                acc += g[i * nx + j] * (q[j] - self.x_ref[j]);
                acc += g[i * nx + n + j] * (qd[j] - self.x_ref[n + j]);
            }
            tau[i] -= acc;
        }
        saturate(tau, self.robot.torque_limits());
        Ok(StepInfo::default())
    }

    fn duplicate(&self) -> Result<Box<dyn Controller>> {
        Ok(Box::new(self.clone()))
    }
}
