//! Optimal control of the remaining swing in milliseconds: constrained DDP on the RK4
//! transcription (issue 24).
//!
//! **Problem** ([`SwingProblem`]): the paper's cost `Σ_{k=0}^{N} q̇ᵀQ1q̇ + Σ_{k=0}^{N−1} τᵀR1τ`
//! on `N + 1` knots, `h = T/N`; the last torque `τ_N` is 0 as in the paper (the RK4
//! transcription has only `N` held torques, so the `k = N` torque term is dropped rather than
//! carried as a variable without effect). Dynamics `x_{k+1} = RK4(x_k, τ_k, h)`, the plant's
//! own integrator ([`crate::Rk4`]): a re-simulation of the torques with the plant's step
//! reproduces the knots exactly. Final tip on the bar at zero tip speed, torque boxes, the
//! robot's joint position and speed bounds and the capsule–disc clearance `≥ margin` at
//! every knot `k ≥ 1`.
//!
//! **Derivatives** ([`step`]): the step's Jacobians by the chain rule through the four RK4
//! stages, each from the analytic continuous linearisation ([`Robot::linearize_into`]), never
//! finite differences. Second-order dynamics terms are dropped (iLQR / Gauss-Newton), and so
//! are the constraints' second derivatives: every constraint term contributes `μ ∇cᵀ∇c`.
//!
//! **Method** (Crocoddyl's `SolverBoxFDDP` inside ALTRO's augmented Lagrangian):
//! - inner loop: box-DDP — each stage's control step solves the box QP on `Q_uu` by projected
//!   Newton ([`boxqp`], Tassa et al. 2014), feedback only on the free torques — with the
//!   feasibility-driven (multiple-shooting) passes of FDDP: a warm start that is not a rollout
//!   keeps its states, the backward pass carries the gaps `d_k = F(x_k, u_k) − x_{k+1}`, and a
//!   step `α` shrinks them to `(1 − α) d_k` (a full step closes them). Line search on the
//!   augmented Lagrangian (Armijo), plus `10³·Σ‖d_k‖₁` while gaps remain.
//! - outer loop: terminal equalities `λ ← λ + μ c`, path inequalities (joint bounds, clearance)
//!   `λ ← max(0, λ + μ g)`, `μ ← 10 μ` whenever the violation did not drop below a quarter of
//!   the last one; `Converged` once the largest violation is below `tol_constraint`,
//!   `Infeasible` once `μ` passes `penalty_max`.
//! - free time: the step `h = T/N` is one more decision variable, a parameter of the whole
//!   trajectory (its derivatives `F_h` by the chain rule, `V_h`, `V_hh`, `V_xh` in the backward
//!   pass, gains `K_h`), clamped to `[T_min/N, T_max/N]` (the knot count stays). On the paper's
//!   swing: 32 DDP iterations against 189 for a golden-section search of `T` on converged
//!   solves, to the same optimum (T = 1.1357 s against 1.1350 s).
//!
//! Why DDP and not SQP on a Riccati-structured QP: the DDP backward pass *is* that Riccati
//! recursion with the box handled per stage, and its forward pass re-simulates the nonlinear
//! dynamics, so every iterate is a trajectory the plant can run (after the first full step).

mod boxqp;
mod ddp;
mod problem;
pub(crate) mod step;

pub use ddp::Solver;
pub use problem::{Approach, Solution, SolverSettings, Status, SwingProblem, SwingTime};

use crate::error::{check_finite, check_len, Error, Result};
use crate::model::Robot;

/// One RK4 step and its Jacobians (row-major), as [`rk4_step_jacobians`] returns them.
#[derive(Debug, Clone, PartialEq)]
pub struct StepJacobians {
    /// The end state (2n).
    pub x_next: Vec<f64>,
    /// `∂x_next/∂x` (2n×2n).
    pub fx: Vec<f64>,
    /// `∂x_next/∂u` (2n×nu).
    pub fu: Vec<f64>,
    /// `∂x_next/∂h` (2n), s⁻¹ per state unit.
    pub fh: Vec<f64>,
}

/// The RK4 step of `h` s from `x` (2n) under `u` (nu) and its Jacobians in `x`, `u` and `h`,
/// by the chain rule of [`step`] (exposed for tests and for other transcriptions).
pub fn rk4_step_jacobians(robot: &Robot, x: &[f64], u: &[f64], h: f64) -> Result<StepJacobians> {
    let (n, nu) = (robot.n(), robot.nu());
    check_len("x", x, 2 * n)?;
    check_finite("x", x)?;
    check_len("u", u, nu)?;
    check_finite("u", u)?;
    if !(h.is_finite() && h > 0.0) {
        return Err(Error::param(
            "h",
            format!("must be finite and positive, got {h}"),
        ));
    }
    let nx = 2 * n;
    let mut jac = step::StepJacobian::new(robot);
    let mut x_next = vec![0.0; nx];
    let mut fx = nalgebra::DMatrix::zeros(nx, nx);
    let mut fu = nalgebra::DMatrix::zeros(nx, nu);
    let mut fh = vec![0.0; nx];
    jac.run(robot, x, u, h, &mut x_next, &mut fx, &mut fu, &mut fh)?;
    let row_major = |m: &nalgebra::DMatrix<f64>| {
        let mut v = Vec::with_capacity(m.len());
        for i in 0..m.nrows() {
            for j in 0..m.ncols() {
                v.push(m[(i, j)]);
            }
        }
        v
    };
    Ok(StepJacobians {
        x_next,
        fx: row_major(&fx),
        fu: row_major(&fu),
        fh,
    })
}
