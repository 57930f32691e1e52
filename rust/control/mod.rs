//! Trajectory-tracking controllers and the closed-loop runner.
//!
//! Every controller maps `(t, q, q̇)` to the `n − 1` actuated torques through one trait,
//! [`Controller`], so that the runner, the Python bindings and a user's own loop (hardware,
//! another simulator) drive them the same way: `reset(reference)` once, then `step` at the
//! control rate. The reference is a [`Reference`]: the plan resampled to a uniform grid.
//!
//! Controllers here: [`OpenLoop`] (replay the planned torques), [`PdFeedforward`] (PD on the
//! actuated joints plus the planned torque), [`Tvlqr`] (time-varying LQR along the plan, the
//! AcroMonk / Drake choice) and the paper's linear MPC, [`crate::mpc::Mpc`].

mod baselines;
mod reference;
pub mod runner;
mod tvlqr;

pub use baselines::{OpenLoop, PdFeedforward};
pub use reference::Reference;
pub use runner::{run_closed_loop, PlantHook, Push, RunOptions, RunResult};
pub use tvlqr::{Tvlqr, TvlqrConfig};

use crate::error::{check_len, Error, Result};
use crate::model::Robot;

/// What one control step did besides returning a torque.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StepInfo {
    /// The controller could not compute its law (QP failure, non-finite measurement) and
    /// returned the reference torque saturated to the limit instead.
    pub fallback: bool,
}

/// A feedback law `τ = π(t, q, q̇)` tracking a [`Reference`].
///
/// `step` never fails on bad *values* (a non-finite state or a failed solve falls back to the
/// saturated reference torque and says so in [`StepInfo`]); it fails only on wrong shapes or
/// when no reference was set.
pub trait Controller: Send {
    /// Short name for reports (`"mpc"`, `"tvlqr"`, …).
    fn name(&self) -> &'static str;
    /// Sets the trajectory to track and clears the internal state (last torque, solver data).
    fn reset(&mut self, reference: &std::sync::Arc<Reference>) -> Result<()>;
    /// Torque (n − 1, N·m) to hold from time `t` (s) on, given the measured `q`, `qd` (n).
    fn step(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> Result<StepInfo>;
}

/// Clamps every entry to `±limit`.
pub(crate) fn saturate(tau: &mut [f64], limit: f64) {
    for u in tau {
        *u = u.clamp(-limit, limit);
    }
}

/// Shape checks shared by every controller's `step`.
pub(crate) fn check_step_args(n: usize, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<()> {
    check_len("q", q, n)?;
    check_len("qd", qd, n)?;
    check_len("tau", tau, n - 1)
}

/// The error of a controller stepped before `reset`.
pub(crate) fn no_reference() -> Error {
    Error::param(
        "plan",
        "the controller has no reference yet: call reset(plan) first",
    )
}

/// `Err` unless the reference was built for a chain with the controller's number of links.
pub(crate) fn check_reference(robot: &Robot, reference: &Reference) -> Result<()> {
    if reference.n() == robot.n() {
        Ok(())
    } else {
        Err(Error::param(
            "plan",
            format!(
                "the plan is for a {}-link robot, the controller's robot has {} links",
                reference.n(),
                robot.n()
            ),
        ))
    }
}

/// Checks that a square weight matrix (row-major `k×k`) is finite, symmetric and positive
/// semidefinite (`definite = true`: positive definite), naming it in the error.
pub(crate) fn check_weight(
    name: &str,
    m: &nalgebra::DMatrix<f64>,
    k: usize,
    definite: bool,
) -> Result<()> {
    if m.shape() != (k, k) {
        return Err(Error::shape(
            name,
            format!("({k}, {k})"),
            format!("{:?}", m.shape()),
        ));
    }
    if !m.iter().all(|x| x.is_finite()) {
        return Err(Error::NonFinite {
            arg: name.to_string(),
        });
    }
    let scale = m.amax().max(1e-300);
    for i in 0..k {
        for j in i + 1..k {
            if (m[(i, j)] - m[(j, i)]).abs() > 1e-12 * scale {
                return Err(Error::param(name, "must be symmetric"));
            }
        }
    }
    let eig = nalgebra::SymmetricEigen::new(m.clone());
    let min = eig.eigenvalues.min();
    if definite && min <= 1e-12 * scale {
        return Err(Error::param(
            name,
            format!("must be positive definite (smallest eigenvalue {min:.3e})"),
        ));
    }
    if min < -1e-12 * scale {
        return Err(Error::param(
            name,
            format!("must be positive semidefinite (smallest eigenvalue {min:.3e})"),
        ));
    }
    Ok(())
}

/// Allocation-free kinematics used on the control path: tip position and the 2×n tip Jacobian
/// (row-major: `jac[0..n]` is ∂x/∂q, `jac[n..2n]` is ∂y/∂q).
pub(crate) fn tip_and_jacobian(robot: &Robot, q: &[f64], tip: &mut [f64; 2], jac: &mut [f64]) {
    let n = robot.n();
    let (mut th, mut x, mut y) = (0.0, 0.0, 0.0);
    for i in 0..n {
        th += q[i];
        let (s, c) = th.sin_cos();
        let l = robot.lengths()[i];
        x += l * c;
        y += l * s;
        jac[i] = -l * s;
        jac[n + i] = l * c;
    }
    // ∂/∂q_k = Σ_{j ≥ k} ∂/∂θ_j (θ = S q).
    for k in (0..n - 1).rev() {
        jac[k] += jac[k + 1];
        jac[n + k] += jac[n + k + 1];
    }
    *tip = [x, y];
}

/// Allocation-free generalised force (n) of a planar force `f` (N) at `s` m along `link`:
/// `out = J_pointᵀ f`, accumulated (`out +=`) so that several forces can be summed.
pub(crate) fn add_point_force(
    robot: &Robot,
    q: &[f64],
    link: usize,
    s: f64,
    f: [f64; 2],
    out: &mut [f64],
) {
    // ∂p/∂θ_j = a_j (−sin θ_j, cos θ_j) for j ≤ link; the generalised force in θ is its dot
    // product with f, mapped to q by suffix sums (Sᵀ).
    let mut th = 0.0;
    let mut acc = 0.0;
    let mut f_theta = [0.0; 32];
    let n = robot.n();
    let mut spill = Vec::new();
    let ft: &mut [f64] = if n <= 32 {
        &mut f_theta[..n]
    } else {
        spill.resize(n, 0.0);
        &mut spill
    };
    for j in 0..=link {
        th += q[j];
        let a = if j == link { s } else { robot.lengths()[j] };
        let (sn, cs) = th.sin_cos();
        ft[j] = a * (-sn * f[0] + cs * f[1]);
    }
    for k in (0..=link).rev() {
        acc += ft[k];
        out[k] += acc;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tip_jacobian_matches_core() {
        let r = Robot::paper();
        let q = [-2.35, 0.3, -1.55, 0.7];
        let mut tip = [0.0; 2];
        let mut jac = vec![0.0; 8];
        tip_and_jacobian(&r, &q, &mut tip, &mut jac);
        let t = r.tip(&q).unwrap();
        let j = r.tip_jacobian(&q).unwrap();
        assert!((tip[0] - t[0]).abs() < 1e-15 && (tip[1] - t[1]).abs() < 1e-15);
        for i in 0..4 {
            assert!((jac[i] - j[(0, i)]).abs() < 1e-15);
            assert!((jac[4 + i] - j[(1, i)]).abs() < 1e-15);
        }
    }

    #[test]
    fn point_force_matches_core() {
        let r = Robot::paper();
        let q = [-2.0, 0.4, -1.0, 0.2];
        for link in 0..4 {
            let mut out = vec![0.0; 4];
            add_point_force(&r, &q, link, 0.1, [1.5, -2.0], &mut out);
            let g = r.generalized_force(&q, link, 0.1, [1.5, -2.0]).unwrap();
            for i in 0..4 {
                assert!((out[i] - g[i]).abs() < 1e-14, "link {link}");
            }
        }
    }

    #[test]
    fn weight_checks() {
        use nalgebra::DMatrix;
        let good = DMatrix::from_diagonal_element(3, 3, 2.0);
        assert!(check_weight("Q", &good, 3, true).is_ok());
        let psd = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, 0.0, 1.0]));
        assert!(check_weight("Q", &psd, 3, false).is_ok());
        assert!(check_weight("Q", &psd, 3, true).is_err());
        let neg = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![1.0, -1.0, 1.0]));
        let e = check_weight("W", &neg, 3, false).unwrap_err();
        assert!(e.to_string().contains('W'), "{e}");
        let asym = DMatrix::from_row_slice(2, 2, &[1.0, 0.5, 0.0, 1.0]);
        assert!(check_weight("R", &asym, 2, false).is_err());
        assert!(check_weight("R", &good, 2, false).is_err());
    }
}
