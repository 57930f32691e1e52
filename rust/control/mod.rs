//! Trajectory-tracking controllers and the closed-loop runner.
//!
//! Every controller maps `(t, q, q̇)` to the `n − 1` actuated torques through one trait,
//! [`Controller`], so that the runner, the Python bindings and a user's own loop (hardware,
//! another simulator) drive them the same way: `reset(reference)` once, then `step` at the
//! control rate. The reference is a [`Reference`]: the plan resampled to a uniform grid.
//!
//! Controllers here: [`OpenLoop`] (replay the planned torques), [`PdFeedforward`] (PD on the
//! actuated joints plus the planned torque), [`Tvlqr`] (time-varying LQR along the plan, the
//! AcroMonk / Drake choice), the paper's linear MPC, [`crate::mpc::Mpc`], and the nonlinear MPC
//! [`Nmpc`] (the swing re-optimised every update, tracked by the linear MPC).

mod baselines;
pub mod monitor;
mod nmpc;
mod reference;
mod run;
pub mod runner;
pub mod sensing;
mod tvlqr;

pub use baselines::{OpenLoop, PdFeedforward};
pub use monitor::{Monitor, MonitorSettings, Trigger};
pub use nmpc::{Nmpc, NmpcConfig, NmpcUpdate};
pub use reference::{Reference, TIP_REST_SPEED};
pub use runner::{
    predict_closed_loop, run_closed_loop, ClosedLoop, Pause, Pulse, Push, RunOptions, RunResult,
};
pub use sensing::{Actuators, Compensation, Imu, Sensors};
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
    /// An independent copy with the same model and settings, tracking the same reference, its
    /// solver state fresh: what a re-planner simulates to predict the loop ahead.
    fn duplicate(&self) -> Result<Box<dyn Controller>>;
    /// The reference tracked now and the time (s, the `step` clock) at which it starts, for a
    /// controller that re-plans its own ([`Nmpc`]); `None`: the one of `reset`, from 0. The
    /// runner's hold law after a catch and its fallback torque read it.
    fn current_reference(&self) -> Option<(&std::sync::Arc<Reference>, f64)> {
        None
    }
}

/// Clamps every entry to `±limit`.
pub(crate) fn saturate(tau: &mut [f64], limits: &[f64]) {
    for (u, l) in tau.iter_mut().zip(limits) {
        *u = u.clamp(-l, *l);
    }
}

/// Shape checks shared by every controller's `step`.
pub(crate) fn check_step_args(
    (n, nu): (usize, usize),
    q: &[f64],
    qd: &[f64],
    tau: &[f64],
) -> Result<()> {
    check_len("q", q, n)?;
    check_len("qd", qd, n)?;
    check_len("tau", tau, nu)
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

#[cfg(test)]
mod tests {
    use super::*;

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
