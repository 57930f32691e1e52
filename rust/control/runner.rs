//! The closed-loop simulation: a controller at the control rate on an RK4 plant, with sensor
//! noise, measurement delay, pushes, and a hook for contacts.
//!
//! One loop, one function ([`run_closed_loop`]), entirely in Rust. Per step `k` (`t_k = k·dt`):
//!
//! 1. measure: `x̃_k = x_k + ε_k`, `ε ~ N(0, diag(σ_q², σ_q̇²))` from a seeded PCG stream;
//! 2. the controller sees the measurement `x̃_{k−d}` (`d` = `delay` steps; `x̃_0` while
//!    `k < d`) and returns `τ_k`, saturated to the plant's limit and held over `[t_k, t_{k+1})`;
//! 3. external forces for the step: every [`Push`] active during it (scaled by the overlap so
//!    that the impulse `F·duration` is exact) plus the hook's [`PlantHook::external_force`];
//! 4. one RK4 step of the plant (`Rk4::step` with the generalised force `f_ext`);
//! 5. [`PlantHook::after_step`] may change the state (contact impulses), then the step is
//!    recorded.
//!
//! Nothing here allocates per step except the recorded histories (reserved up front).

use std::sync::Arc;
use std::time::Instant;

use rand_distr::{Distribution, StandardNormal};
use rand_pcg::rand_core::SeedableRng;
use rand_pcg::Pcg64Mcg;

use crate::control::{saturate, Controller, Reference};
use crate::error::{Error, Result};
use crate::integrate::Rk4;
use crate::kinematics::{add_point_force, tip_and_jacobian};
use crate::model::Robot;
use crate::plant::PlantHook;

/// A planar force `force` (N) on link `link` (0-based: link 0 hangs from the grip) at `s`
/// metres from its proximal joint, applied during `[t, t + duration)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Push {
    /// Start, s.
    pub t: f64,
    /// Length, s (> 0). The impulse is `force·duration`.
    pub duration: f64,
    /// Link index, 0-based.
    pub link: usize,
    /// Point of application along the link, m from its proximal joint.
    pub s: f64,
    /// Force in the world frame (x, y), N.
    pub force: [f64; 2],
}

impl Push {
    /// Validating constructor; `s = None` applies the force at the link's centre of mass.
    pub fn new(
        robot: &Robot,
        t: f64,
        link: usize,
        force: [f64; 2],
        duration: f64,
        s: Option<f64>,
    ) -> Result<Self> {
        if !(t.is_finite() && t >= 0.0) {
            return Err(Error::param(
                "push.t",
                format!("must be finite and ≥ 0, got {t}"),
            ));
        }
        if !(duration.is_finite() && duration > 0.0) {
            return Err(Error::param(
                "push.duration",
                format!("must be finite and positive, got {duration}"),
            ));
        }
        if link >= robot.n() {
            return Err(Error::param(
                "push.link",
                format!(
                    "link {link} does not exist: links are 0-based, 0…{}",
                    robot.n() - 1
                ),
            ));
        }
        if !force.iter().all(|f| f.is_finite()) {
            return Err(Error::NonFinite {
                arg: "push.force".to_string(),
            });
        }
        let len = robot.lengths()[link];
        let s = s.unwrap_or(robot.coms()[link]);
        if !(s.is_finite() && (0.0..=len).contains(&s)) {
            return Err(Error::param(
                "push.s",
                format!("must lie on the link, in [0, {len}] m, got {s}"),
            ));
        }
        Ok(Push {
            t,
            duration,
            link,
            s,
            force,
        })
    }

    /// Fraction of the step `[t0, t0 + dt)` during which the push acts.
    fn overlap(&self, t0: f64, dt: f64) -> f64 {
        let a = t0.max(self.t);
        let b = (t0 + dt).min(self.t + self.duration);
        ((b - a) / dt).max(0.0)
    }
}

/// Options of one closed-loop run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// Control period = plant step, s.
    pub dt: f64,
    /// Number of control steps `K`.
    pub steps: usize,
    /// Sensor noise standard deviation on `q`, rad.
    pub noise_q: f64,
    /// Sensor noise standard deviation on `q̇`, rad/s.
    pub noise_qd: f64,
    /// Measurement delay, control steps.
    pub delay: usize,
    /// External pushes.
    pub pushes: Vec<Push>,
    /// Seed of the noise stream.
    pub seed: u64,
}

impl RunOptions {
    /// Longest run, control steps (about 2.8 h at 1 kHz, a few GB of histories).
    pub const MAX_STEPS: usize = 10_000_000;

    /// Noise-free, delay-free, push-free run of `steps` steps of `dt`.
    pub fn new(dt: f64, steps: usize) -> Self {
        RunOptions {
            dt,
            steps,
            noise_q: 0.0,
            noise_qd: 0.0,
            delay: 0,
            pushes: Vec::new(),
            seed: 0,
        }
    }

    fn validate(&self) -> Result<()> {
        if !(self.dt.is_finite() && self.dt > 0.0) {
            return Err(Error::param(
                "dt",
                format!("must be finite and positive, got {}", self.dt),
            ));
        }
        if self.steps == 0 {
            return Err(Error::param(
                "duration",
                "must cover at least one control step",
            ));
        }
        if self.steps > Self::MAX_STEPS {
            return Err(Error::param(
                "duration",
                format!(
                    "{} control steps exceed the limit of {} (the histories would not fit in \
                     memory); shorten the run or raise dt",
                    self.steps,
                    Self::MAX_STEPS
                ),
            ));
        }
        if self.delay > self.steps {
            return Err(Error::param(
                "delay",
                format!(
                    "{} steps is longer than the run ({} steps)",
                    self.delay, self.steps
                ),
            ));
        }
        for (name, v) in [("noise", self.noise_q), ("noise", self.noise_qd)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::param(
                    name,
                    format!("standard deviations must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// Histories of one run (row-major, time-major), `K` = steps actually simulated.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// Links.
    pub n: usize,
    /// Step, s.
    pub dt: f64,
    /// Times `(K+1)`, s.
    pub t: Vec<f64>,
    /// True plant angles `(K+1)×n`.
    pub q: Vec<f64>,
    /// True plant rates `(K+1)×n`.
    pub qd: Vec<f64>,
    /// Applied torques `(K)×(n−1)`, `tau[k]` held over `[t_k, t_{k+1})`.
    pub tau: Vec<f64>,
    /// Plant tip `(K+1)×2`.
    pub tip: Vec<f64>,
    /// Reference tip `(K+1)×2`.
    pub tip_ref: Vec<f64>,
    /// Reference angles `(K+1)×n`.
    pub q_ref: Vec<f64>,
    /// Reference rates `(K+1)×n`.
    pub qd_ref: Vec<f64>,
    /// Reference torques `(K)×(n−1)`.
    pub tau_ref: Vec<f64>,
    /// Wall time of each controller step `(K)`, s.
    pub solve_times: Vec<f64>,
    /// Steps where the controller fell back to the saturated reference torque.
    pub fallbacks: usize,
    /// Why the run stopped early (plant integration failed or diverged), if it did.
    pub failure: Option<String>,
    /// Requested steps.
    pub requested_steps: usize,
}

impl RunResult {
    /// Steps simulated, `K`.
    pub fn steps(&self) -> usize {
        self.t.len() - 1
    }

    /// Signed actuator work `Σ_k τ_k·(q_{k+1} − q_k)` over the actuated joints, J
    /// (CONVENTIONS.md: exact for torques held over each step).
    pub fn energy(&self) -> f64 {
        self.work(false)
    }

    /// Absolute actuator work `Σ_k Σ_i |τ_k,i (q_{k+1,i+1} − q_{k,i+1})|`, J.
    pub fn energy_abs(&self) -> f64 {
        self.work(true)
    }

    fn work(&self, abs: bool) -> f64 {
        let (n, nu) = (self.n, self.n - 1);
        let mut e = 0.0;
        for k in 0..self.steps() {
            for i in 0..nu {
                let w =
                    self.tau[k * nu + i] * (self.q[(k + 1) * n + i + 1] - self.q[k * n + i + 1]);
                e += if abs { w.abs() } else { w };
            }
        }
        e
    }

    /// `"ok"`, or what went wrong: early stop, fallback count.
    pub fn status(&self) -> String {
        let mut parts = Vec::new();
        if let Some(f) = &self.failure {
            parts.push(format!(
                "stopped after {} of {} steps: {f}",
                self.steps(),
                self.requested_steps
            ));
        }
        if self.fallbacks > 0 {
            parts.push(format!(
                "{} of {} steps fell back to the saturated reference torque (QP failure or \
                 non-finite state)",
                self.fallbacks,
                self.steps()
            ));
        }
        if parts.is_empty() {
            "ok".to_string()
        } else {
            parts.join("; ")
        }
    }
}

/// Runs `controller` (reset on `reference` first) against `plant` from the reference's initial
/// state. See the module documentation for the order of operations.
pub fn run_closed_loop(
    plant: &Robot,
    reference: &Arc<Reference>,
    controller: &mut dyn Controller,
    opts: &RunOptions,
    mut hook: Option<&mut dyn PlantHook>,
) -> Result<RunResult> {
    opts.validate()?;
    let (n, nu) = (plant.n(), plant.nu());
    if reference.n() != n {
        return Err(Error::param(
            "plant",
            format!(
                "the plant has {n} links but the plan is for {} links",
                reference.n()
            ),
        ));
    }
    for p in &opts.pushes {
        // Re-validate against this plant (a push may have been built for another robot).
        Push::new(plant, p.t, p.link, p.force, p.duration, Some(p.s))?;
    }
    controller.reset(reference)?;
    let k_max = opts.steps;
    let dt = opts.dt;
    let limit = plant.torque_limit();

    let mut res = RunResult {
        n,
        dt,
        t: Vec::with_capacity(k_max + 1),
        q: Vec::with_capacity((k_max + 1) * n),
        qd: Vec::with_capacity((k_max + 1) * n),
        tau: Vec::with_capacity(k_max * nu),
        tip: Vec::with_capacity((k_max + 1) * 2),
        tip_ref: Vec::with_capacity((k_max + 1) * 2),
        q_ref: Vec::with_capacity((k_max + 1) * n),
        qd_ref: Vec::with_capacity((k_max + 1) * n),
        tau_ref: Vec::with_capacity(k_max * nu),
        solve_times: Vec::with_capacity(k_max),
        fallbacks: 0,
        failure: None,
        requested_steps: k_max,
    };

    let mut x = vec![0.0; 2 * n];
    {
        let (q0, qd0) = x.split_at_mut(n);
        reference.state_at(0.0, q0, qd0);
    }
    let mut rk4 = Rk4::new(plant);
    let mut rng = Pcg64Mcg::seed_from_u64(opts.seed);
    let slots = opts.delay + 1;
    let mut meas = vec![0.0; slots * 2 * n];
    let mut tau = vec![0.0; nu];
    let mut tau_ref = vec![0.0; nu];
    let mut f_ext = vec![0.0; n];
    let mut qr = vec![0.0; n];
    let mut qdr = vec![0.0; n];
    let mut jac = vec![0.0; 2 * n];
    let mut tip = [0.0; 2];

    let record_state = |res: &mut RunResult, t: f64, x: &[f64], qr: &mut [f64], qdr: &mut [f64]| {
        res.t.push(t);
        res.q.extend_from_slice(&x[..n]);
        res.qd.extend_from_slice(&x[n..]);
        reference.state_at(t, qr, qdr);
        res.q_ref.extend_from_slice(qr);
        res.qd_ref.extend_from_slice(qdr);
        let tr = reference.tip_at(t);
        res.tip_ref.extend_from_slice(&tr);
    };

    record_state(&mut res, 0.0, &x, &mut qr, &mut qdr);
    tip_and_jacobian(plant, &x[..n], &mut tip, &mut jac);
    res.tip.extend_from_slice(&tip);

    for k in 0..k_max {
        let t = k as f64 * dt;
        // 1. measurement into its slot of the delay line.
        let slot = k % slots;
        let m = &mut meas[slot * 2 * n..(slot + 1) * 2 * n];
        m.copy_from_slice(&x);
        if opts.noise_q > 0.0 || opts.noise_qd > 0.0 {
            for (i, v) in m.iter_mut().enumerate() {
                let sigma = if i < n { opts.noise_q } else { opts.noise_qd };
                let e: f64 = StandardNormal.sample(&mut rng);
                *v += sigma * e;
            }
        }
        // 2. the controller on the delayed measurement.
        let seen = if k >= opts.delay {
            (k - opts.delay) % slots
        } else {
            0
        };
        let m = &meas[seen * 2 * n..(seen + 1) * 2 * n];
        reference.tau_at(t, &mut tau_ref);
        let start = Instant::now();
        let info = controller.step(t, &m[..n], &m[n..], &mut tau)?;
        res.solve_times.push(start.elapsed().as_secs_f64());
        let mut fallback = info.fallback;
        if !tau.iter().all(|u| u.is_finite()) {
            tau.copy_from_slice(&tau_ref);
            fallback = true;
        }
        if fallback {
            res.fallbacks += 1;
        }
        saturate(&mut tau, limit);
        // 3. external forces over [t, t + dt).
        f_ext.fill(0.0);
        let mut forced = false;
        for p in &opts.pushes {
            let w = p.overlap(t, dt);
            if w > 0.0 {
                add_point_force(
                    plant,
                    &x[..n],
                    p.link,
                    p.s,
                    [w * p.force[0], w * p.force[1]],
                    &mut f_ext,
                );
                forced = true;
            }
        }
        if let Some(h) = hook.as_deref_mut() {
            forced |= h.external_force(plant, t, dt, &x, &mut f_ext)?;
        }
        // 4. the plant.
        let fx = if forced { Some(&f_ext[..]) } else { None };
        let stepped = rk4.step(plant, &mut x, &tau, fx, dt);
        let t_next = (k + 1) as f64 * dt;
        // 5. contact hook, then record.
        let stepped = match (stepped, hook.as_deref_mut()) {
            (Ok(()), Some(h)) => h.after_step(plant, t_next, &mut x),
            (r, _) => r,
        };
        if let Err(e) = stepped {
            res.failure = Some(format!("plant step failed at t = {t:.4} s: {e}"));
            break;
        }
        if !x.iter().all(|v| v.is_finite()) {
            res.failure = Some(format!(
                "plant state became non-finite at t = {t_next:.4} s"
            ));
            break;
        }
        res.tau.extend_from_slice(&tau);
        res.tau_ref.extend_from_slice(&tau_ref);
        record_state(&mut res, t_next, &x, &mut qr, &mut qdr);
        tip_and_jacobian(plant, &x[..n], &mut tip, &mut jac);
        res.tip.extend_from_slice(&tip);
    }
    // Keep solve_times aligned with tau on an early stop.
    res.solve_times.truncate(res.tau.len() / nu.max(1));
    Ok(res)
}
