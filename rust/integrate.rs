//! Classical RK4 with zero-order-hold torques: one step, and whole rollouts in one call.

use crate::dynamics::Workspace;
use crate::error::{check_len, Result};
use crate::model::Robot;

/// Reusable RK4 stepper: owns its stage buffers and the dynamics workspace, so stepping never
/// allocates.
#[derive(Debug, Clone)]
pub struct Rk4 {
    n: usize,
    k: [Vec<f64>; 4],
    xt: Vec<f64>,
    ws: Workspace,
}

impl Rk4 {
    /// Stepper sized for `robot`.
    pub fn new(robot: &Robot) -> Self {
        let n = robot.n();
        Rk4 {
            n,
            k: std::array::from_fn(|_| vec![0.0; 2 * n]),
            xt: vec![0.0; 2 * n],
            ws: Workspace::new(robot),
        }
    }

    fn deriv(
        robot: &Robot,
        x: &[f64],
        tau: &[f64],
        f_ext: Option<&[f64]>,
        ws: &mut Workspace,
        out: &mut [f64],
    ) -> Result<()> {
        let n = robot.n();
        let (q, qd) = x.split_at(n);
        let (dq, dqd) = out.split_at_mut(n);
        dq.copy_from_slice(qd);
        robot.forward_dynamics_into(q, qd, tau, f_ext, ws, dqd)
    }

    /// Advances the state `x = [q, qd]` (2n) in place by `dt` seconds with `tau` held constant;
    /// `f_ext` is an optional constant generalised force (n).
    pub fn step(
        &mut self,
        robot: &Robot,
        x: &mut [f64],
        tau: &[f64],
        f_ext: Option<&[f64]>,
        dt: f64,
    ) -> Result<()> {
        check_len("x", x, 2 * self.n)?;
        let m = 2 * self.n;
        let [k1, k2, k3, k4] = &mut self.k;
        Self::deriv(robot, x, tau, f_ext, &mut self.ws, k1)?;
        for i in 0..m {
            self.xt[i] = x[i] + 0.5 * dt * k1[i];
        }
        Self::deriv(robot, &self.xt, tau, f_ext, &mut self.ws, k2)?;
        for i in 0..m {
            self.xt[i] = x[i] + 0.5 * dt * k2[i];
        }
        Self::deriv(robot, &self.xt, tau, f_ext, &mut self.ws, k3)?;
        for i in 0..m {
            self.xt[i] = x[i] + dt * k3[i];
        }
        Self::deriv(robot, &self.xt, tau, f_ext, &mut self.ws, k4)?;
        for i in 0..m {
            x[i] += dt / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        Ok(())
    }
}

/// Rolls out `K = tau.len() / (n−1)` RK4 steps of `dt` from `x0` (2n) with torques `tau`
/// (`K×(n−1)`, row-major, each held over its step). Returns the states `(K+1)×2n`, row-major.
pub fn rollout(robot: &Robot, x0: &[f64], tau: &[f64], dt: f64) -> Result<Vec<f64>> {
    let n = robot.n();
    let nu = robot.nu();
    check_len("x0", x0, 2 * n)?;
    crate::error::check_finite("x0", x0)?;
    crate::error::check_finite("tau", tau)?;
    if tau.len() % nu != 0 {
        return Err(crate::Error::shape(
            "tau",
            format!("(K, {nu})"),
            format!("{} values", tau.len()),
        ));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(crate::Error::param(
            "dt",
            format!("must be finite and positive, got {dt}"),
        ));
    }
    let k = tau.len() / nu;
    let mut out = Vec::with_capacity((k + 1) * 2 * n);
    out.extend_from_slice(x0);
    let mut x = x0.to_vec();
    let mut rk = Rk4::new(robot);
    for s in 0..k {
        rk.step(robot, &mut x, &tau[s * nu..(s + 1) * nu], None, dt)?;
        out.extend_from_slice(&x);
    }
    Ok(out)
}
