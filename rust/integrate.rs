//! Classical RK4 with zero-order-hold torques: one step, and whole rollouts in one call.

use crate::dynamics::{arr, Workspace};
use crate::error::{check_finite, check_len, Error, Result};
use crate::model::Robot;
use crate::plant::PlantHook;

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
        if robot.n() != self.n {
            return Err(Error::shape(
                "robot",
                format!("the n = {} robot this Rk4 was built for", self.n),
                format!("a robot with n = {}", robot.n()),
            ));
        }
        check_len("x", x, 2 * self.n)?;
        check_len("tau", tau, robot.nu())?;
        if let Some(f) = f_ext {
            check_len("f_ext", f, robot.n())?;
        }
        macro_rules! fixed {
            ($($k:literal)*) => {
                match self.n {
                    $($k => return step_fixed::<$k>(robot, x, tau, f_ext, dt),)*
                    _ => {}
                }
            };
        }
        fixed!(2 3 4 5 6 7 8);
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

/// One RK4 step on stack arrays for `N ≤ 8` links; the same arithmetic, in the same order, as
/// the workspace path (`k` stages of `[q̇, q̈]`). The input is constant over the step, so it is
/// mapped to θ-space once, not at every stage.
#[inline]
fn step_fixed<const N: usize>(
    robot: &Robot,
    x: &mut [f64],
    tau: &[f64],
    f_ext: Option<&[f64]>,
    dt: f64,
) -> Result<()> {
    let d = robot.theta_input::<N>(tau, f_ext);
    let (xq, xv) = x.split_at_mut(N);
    let (q, v): (&[f64; N], &[f64; N]) = (arr(xq)?, arr(xv)?);
    let (q, v) = (*q, *v);
    let mut a = [[0.0; N]; 4];
    let mut vs = [[0.0; N]; 4];
    let (mut qt, mut vt) = (q, v);
    vs[0] = v;
    robot.fd_fixed::<N>(&q, &v, &d, &mut a[0])?;
    for stage in 1..4 {
        let f = if stage == 3 { dt } else { 0.5 * dt };
        for i in 0..N {
            qt[i] = q[i] + f * vs[stage - 1][i];
            vt[i] = v[i] + f * a[stage - 1][i];
        }
        vs[stage] = vt;
        robot.fd_fixed::<N>(&qt, &vt, &d, &mut a[stage])?;
    }
    for i in 0..N {
        xq[i] += dt / 6.0 * (vs[0][i] + 2.0 * vs[1][i] + 2.0 * vs[2][i] + vs[3][i]);
        xv[i] += dt / 6.0 * (a[0][i] + 2.0 * a[1][i] + 2.0 * a[2][i] + a[3][i]);
    }
    Ok(())
}

/// Rolls out `K = tau.len() / (n−1)` RK4 steps of `dt` from `x0` (2n) with torques `tau`
/// (`K×(n−1)`, row-major, each held over its step). Returns the states `(K+1)×2n`, row-major.
///
/// With a `hook` (e.g. a [`crate::contact::ContactModel`]), every step is bracketed as in the
/// closed-loop runner: [`PlantHook::external_force`] over `[t, t + dt)`, the RK4 step, then
/// [`PlantHook::after_step`] at `t + dt`, with `t` counted from the hook's [`PlantHook::time`].
pub fn rollout(
    robot: &Robot,
    x0: &[f64],
    tau: &[f64],
    dt: f64,
    mut hook: Option<&mut dyn PlantHook>,
) -> Result<Vec<f64>> {
    let n = robot.n();
    let nu = robot.nu();
    check_len("x0", x0, 2 * n)?;
    check_finite("x0", x0)?;
    check_finite("tau", tau)?;
    if tau.len() % nu != 0 {
        return Err(Error::shape(
            "tau",
            format!("(K, {nu})"),
            format!("{} values", tau.len()),
        ));
    }
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::param(
            "dt",
            format!("must be finite and positive, got {dt}"),
        ));
    }
    let k = tau.len() / nu;
    let t0 = hook.as_deref().map_or(0.0, |h| h.time());
    if let Some(h) = hook.as_deref_mut() {
        h.reserve(k);
    }
    let mut out = Vec::with_capacity((k + 1) * 2 * n);
    out.extend_from_slice(x0);
    let mut x = x0.to_vec();
    let mut f_ext = vec![0.0; n];
    let mut rk = Rk4::new(robot);
    for s in 0..k {
        let t = t0 + s as f64 * dt;
        let u = &tau[s * nu..(s + 1) * nu];
        match hook.as_deref_mut() {
            None => rk.step(robot, &mut x, u, None, dt)?,
            Some(h) => {
                f_ext.fill(0.0);
                let forced = h.external_force(robot, t, dt, &x, u, &mut f_ext)?;
                rk.step(robot, &mut x, u, forced.then_some(&f_ext[..]), dt)?;
                h.after_step(robot, t0 + (s + 1) as f64 * dt, &mut x)?;
            }
        }
        out.extend_from_slice(&x);
    }
    Ok(out)
}
