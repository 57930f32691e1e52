//! The closed-loop simulation: a controller at the control rate on an RK4 plant, with sensor
//! noise, measurement delay, the sensors and motors of [`super::sensing`], pushes, and a hook
//! for contacts.
//!
//! One loop, one function ([`run_closed_loop`]), entirely in Rust. Per plant step `k`
//! (`t_k = k·dt`):
//!
//! 1. measure: `x̃_k = x_k + ε_k`, `ε ~ N(0, diag(σ_q², σ_q̇²))` from a seeded PCG stream; then
//!    the [`Sensors`]: the IMU's angle and rate on the passive joints, encoder quantisation on
//!    the others, and their speeds from the FIR filter of the measured angles;
//! 2. every `control_every` steps the controller sees the measurement `x̃_{k−d}` (`d` =
//!    `delay` steps; `x̃_0` while `k < d`) — or, with a [`super::sensing::Compensation`], that measurement
//!    rolled forward `d` steps by its model under its own commands — and returns the command
//!    `u_k`, saturated to the limit; between updates the last command is held;
//! 3. the motors ([`Actuators`]): `a_k = a_{k−1} + α (u_k − a_{k−1})`, plus torque noise,
//!    saturated: `τ_k`, held over `[t_k, t_{k+1})`;
//! 4. external forces for the step: every [`Push`] active during it (scaled by the overlap so
//!    that the impulse `F·duration` is exact) plus the hook's [`PlantHook::external_force`];
//! 5. one RK4 step of the plant (`Rk4::step` with the generalised force `f_ext`);
//! 6. [`PlantHook::after_step`] may change the state (contact impulses), then the step is
//!    recorded.
//!
//! With the default (ideal) sensors and motors the loop draws no extra random numbers and is
//! the loop it was before they existed, to the bit.
//!
//! Nothing here allocates per step except the recorded histories (reserved up front).
//!
//! Its inputs and outputs ([`Push`], [`RunOptions`], [`RunResult`]) are in `run.rs`.

use std::sync::Arc;
use std::time::Instant;

use rand_distr::{Distribution, StandardNormal};
use rand_pcg::rand_core::SeedableRng;
use rand_pcg::Pcg64Mcg;

pub use super::run::{Pulse, Push, RunOptions, RunResult};
use super::sensing::{Actuators, Predictor, Sensors};
use crate::control::monitor::{Monitor, Trigger};
use crate::control::{saturate, Controller, Reference};
use crate::error::{Error, Result};
use crate::integrate::Rk4;
use crate::kinematics::{add_point_force, tip_and_jacobian};
use crate::model::Robot;
use crate::plant::PlantHook;

/// Runs `controller` (reset on `reference` first) against `plant` from the reference's initial
/// state. See the module documentation for the order of operations.
pub fn run_closed_loop(
    plant: &Robot,
    reference: &Arc<Reference>,
    controller: &mut dyn Controller,
    opts: &RunOptions,
    hook: Option<&mut dyn PlantHook>,
) -> Result<RunResult> {
    let mut run = ClosedLoop::new(plant, reference, controller, opts)?;
    run.advance(controller, hook, opts.steps, None)?;
    Ok(run.finish())
}

/// Predicts the state `steps` control periods of `dt` after run time `t0`, starting from the
/// measured `x0 = [q, q̇]`: `model` (the controller's model, not the plant) in closed loop with
/// a [`Controller::duplicate`] of `controller` tracking `reference`, whose time 0 is run time
/// `t_origin` — no noise, delay, pushes or contacts (nothing a robot could know ahead).
#[allow(clippy::too_many_arguments)]
pub fn predict_closed_loop(
    model: &Robot,
    controller: &dyn Controller,
    reference: &Arc<Reference>,
    t_origin: f64,
    x0: &[f64],
    t0: f64,
    dt: f64,
    steps: usize,
) -> Result<Vec<f64>> {
    let n = model.n();
    crate::error::check_len("x0", x0, 2 * n)?;
    crate::error::check_finite("x0", x0)?;
    if !(dt.is_finite() && dt > 0.0) {
        return Err(Error::param(
            "dt",
            format!("must be finite and positive, got {dt}"),
        ));
    }
    if steps > RunOptions::MAX_STEPS {
        return Err(Error::param(
            "steps",
            format!("{steps} exceed {}", RunOptions::MAX_STEPS),
        ));
    }
    let mut c = controller.duplicate()?;
    c.reset(reference)?;
    let mut x = x0.to_vec();
    let mut tau = vec![0.0; model.nu()];
    let mut rk4 = Rk4::new(model);
    let limit = model.torque_limits();
    for k in 0..steps {
        let t = t0 + k as f64 * dt;
        let info = c.step(t - t_origin, &x[..n], &x[n..], &mut tau)?;
        if info.fallback || !tau.iter().all(|u| u.is_finite()) {
            reference.tau_at(t - t_origin, &mut tau);
        }
        saturate(&mut tau, limit);
        rk4.step(model, &mut x, &tau, None, dt)?;
        if !x.iter().all(|v| v.is_finite()) {
            return Err(Error::param("x0", "the predicted state became non-finite"));
        }
    }
    Ok(x)
}

/// Why [`ClosedLoop::advance`] returned.
#[derive(Debug, Clone, PartialEq)]
pub enum Pause {
    /// The requested step was reached.
    Reached,
    /// The monitor fired (the run can go on).
    Event(Trigger),
    /// The plant failed or diverged; the run cannot go on (see [`RunResult::failure`]).
    Failed,
}

/// The closed loop as a resumable object: [`run_closed_loop`] in pieces. It pauses when a
/// [`Monitor`] fires, so that a re-planner can solve while the loop goes on tracking the old
/// reference, and switches to a new reference at a later step.
///
/// The current reference is tracked in its own time: the controller sees `t − t_origin`, where
/// `t_origin` is the run time its plan starts at (0 for the first). Pushes, noise and delay keep
/// run time.
pub struct ClosedLoop {
    plant: Robot,
    opts: RunOptions,
    reference: Arc<Reference>,
    t_origin: f64,
    x: Vec<f64>,
    k: usize,
    rk4: Rk4,
    rng: Pcg64Mcg,
    meas: Vec<f64>,
    applied: Vec<f64>,
    tau: Vec<f64>,
    tau_ref: Vec<f64>,
    f_ext: Vec<f64>,
    qr: Vec<f64>,
    qdr: Vec<f64>,
    jac: Vec<f64>,
    res: RunResult,
    failed: bool,
    /// Measured angles of the last steps, for the speed filter (ring, `n` per step).
    angles: Vec<f64>,
    /// Motor torque state `a` (nu) and the torque the motors apply this step.
    motor: Vec<f64>,
    applied_now: Vec<f64>,
    alpha: f64,
    predictor: Option<Predictor>,
}

impl ClosedLoop {
    /// Starts a run at the reference's initial state and resets `controller` on it.
    /// `opts.steps` is the expected length (the histories are reserved for it); `advance` may
    /// go further, up to [`RunOptions::MAX_STEPS`].
    pub fn new(
        plant: &Robot,
        reference: &Arc<Reference>,
        controller: &mut dyn Controller,
        opts: &RunOptions,
    ) -> Result<Self> {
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
        for p in &opts.pulses {
            Pulse::new(plant, p.t, p.duration, p.joint, p.torque)?;
        }
        controller.reset(reference)?;
        let k_max = opts.steps;
        let mut x = vec![0.0; 2 * n];
        {
            let (q0, qd0) = x.split_at_mut(n);
            reference.state_at(0.0, q0, qd0);
        }
        let res = RunResult {
            n,
            actuated: plant.actuated_joints().to_vec(),
            dt: opts.dt,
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
        let slots = opts.delay + 1;
        let taps = opts.sensors.velocity_taps.len();
        let history = if taps > 0 {
            (taps - 1) * opts.control_every + 1
        } else {
            0
        };
        let predictor = match &opts.compensation {
            Some(c) => Some(Predictor::new(c, plant, opts.dt)?),
            None => None,
        };
        let mut run = ClosedLoop {
            plant: plant.clone(),
            opts: opts.clone(),
            reference: Arc::clone(reference),
            t_origin: 0.0,
            x,
            k: 0,
            rk4: Rk4::new(plant),
            rng: Pcg64Mcg::seed_from_u64(opts.seed),
            meas: vec![0.0; slots * 2 * n],
            applied: vec![0.0; slots * nu],
            tau: vec![0.0; nu],
            tau_ref: vec![0.0; nu],
            f_ext: vec![0.0; n],
            qr: vec![0.0; n],
            qdr: vec![0.0; n],
            jac: vec![0.0; 2 * n],
            res,
            failed: false,
            angles: vec![0.0; history * n],
            motor: vec![0.0; nu],
            applied_now: vec![0.0; nu],
            alpha: opts.actuators.blend(opts.dt),
            predictor,
        };
        run.record_state(0.0);
        Ok(run)
    }

    /// Control steps simulated so far.
    pub fn step_index(&self) -> usize {
        self.k
    }

    /// Run time now, s.
    pub fn time(&self) -> f64 {
        self.k as f64 * self.opts.dt
    }

    /// Control period, s.
    pub fn dt(&self) -> f64 {
        self.opts.dt
    }

    /// The run time at which the current reference starts, s.
    pub fn t_origin(&self) -> f64 {
        self.t_origin
    }

    /// The measurement the controller saw at the last step (`[q̃, q̇̃]`, 2n; the initial state
    /// before the first step): what a re-planner may use.
    pub fn last_measurement(&self) -> &[f64] {
        let n = self.plant.n();
        if self.k == 0 {
            return &self.x;
        }
        let slot = self.seen_slot(self.k - 1);
        &self.meas[slot * 2 * n..(slot + 1) * 2 * n]
    }

    fn seen_slot(&self, k: usize) -> usize {
        if k >= self.opts.delay {
            (k - self.opts.delay) % (self.opts.delay + 1)
        } else {
            0
        }
    }

    /// Switches to `reference`, whose time 0 is run time `t_origin` (≤ now), from the next step
    /// on; `controller` is reset on it.
    pub fn switch_reference(
        &mut self,
        reference: &Arc<Reference>,
        t_origin: f64,
        controller: &mut dyn Controller,
    ) -> Result<()> {
        if reference.n() != self.plant.n() {
            return Err(Error::param(
                "plan",
                format!(
                    "the new plan is for {} links, the plant has {}",
                    reference.n(),
                    self.plant.n()
                ),
            ));
        }
        if !(t_origin.is_finite() && t_origin <= self.time() + 1e-9) {
            return Err(Error::param(
                "t_origin",
                format!(
                    "must be finite and not after the current time {:.4} s, got {t_origin}",
                    self.time()
                ),
            ));
        }
        controller.reset(reference)?;
        self.reference = Arc::clone(reference);
        self.t_origin = t_origin;
        Ok(())
    }

    fn record_state(&mut self, t: f64) {
        let n = self.plant.n();
        let local = t - self.t_origin;
        self.res.t.push(t);
        self.res.q.extend_from_slice(&self.x[..n]);
        self.res.qd.extend_from_slice(&self.x[n..]);
        self.reference.state_at(local, &mut self.qr, &mut self.qdr);
        self.res.q_ref.extend_from_slice(&self.qr);
        self.res.qd_ref.extend_from_slice(&self.qdr);
        let tr = self.reference.tip_at(local);
        self.res.tip_ref.extend_from_slice(&tr);
        let mut tip = [0.0; 2];
        tip_and_jacobian(&self.plant, &self.x[..n], &mut tip, &mut self.jac);
        self.res.tip.extend_from_slice(&tip);
    }

    /// Simulates until step `until` (exclusive of later steps), or until `monitor` fires, or the
    /// plant fails. The monitor sees exactly what the controller sees (the delayed, noisy
    /// measurement) and the torque applied from the time of that measurement on.
    pub fn advance(
        &mut self,
        controller: &mut dyn Controller,
        mut hook: Option<&mut dyn PlantHook>,
        until: usize,
        mut monitor: Option<&mut Monitor>,
    ) -> Result<Pause> {
        if until > RunOptions::MAX_STEPS {
            return Err(Error::param(
                "duration",
                format!(
                    "{until} control steps exceed the limit of {}",
                    RunOptions::MAX_STEPS
                ),
            ));
        }
        if self.failed {
            return Ok(Pause::Failed);
        }
        let (n, nu) = (self.plant.n(), self.plant.nu());
        let dt = self.opts.dt;
        let slots = self.opts.delay + 1;
        while self.k < until {
            let k = self.k;
            let t = k as f64 * dt;
            let local = t - self.t_origin;
            // 1. measurement into its slot of the delay line.
            let slot = k % slots;
            {
                let m = &mut self.meas[slot * 2 * n..(slot + 1) * 2 * n];
                m.copy_from_slice(&self.x);
                if self.opts.noise_q > 0.0 || self.opts.noise_qd > 0.0 {
                    for (i, v) in m.iter_mut().enumerate() {
                        let sigma = if i < n {
                            self.opts.noise_q
                        } else {
                            self.opts.noise_qd
                        };
                        let e: f64 = StandardNormal.sample(&mut self.rng);
                        *v += sigma * e;
                    }
                }
            }
            if !self.opts.sensors.is_ideal() {
                self.sense(k, slot);
            }
            // 2. the controller on the delayed (and compensated) measurement, at its rate.
            let seen = self.seen_slot(k);
            // The reference the controller tracks now (a re-planning controller's own).
            let (now_ref, now_local) = match controller.current_reference() {
                Some((r, t0)) => (Arc::clone(r), local - t0),
                None => (Arc::clone(&self.reference), local),
            };
            now_ref.tau_at(now_local, &mut self.tau_ref);
            if k % self.opts.control_every == 0 {
                let m = &self.meas[seen * 2 * n..(seen + 1) * 2 * n];
                let est = match self.predictor.as_mut() {
                    Some(p) => p.predict(k, m, dt),
                    None => m,
                };
                let start = Instant::now();
                let info = controller.step(local, &est[..n], &est[n..], &mut self.tau)?;
                self.res.solve_times.push(start.elapsed().as_secs_f64());
                let mut fallback = info.fallback;
                if !self.tau.iter().all(|u| u.is_finite()) {
                    self.tau.copy_from_slice(&self.tau_ref);
                    fallback = true;
                }
                if let Some(h) = hook.as_deref_mut() {
                    // After a catch the gripper's hold law may take over from the swing
                    // controller.
                    now_ref.state_at(now_local, &mut self.qr, &mut self.qdr);
                    if h.hold_torque(&self.plant, m, &self.qr, &self.tau_ref, &mut self.tau) {
                        fallback = false;
                    }
                }
                if fallback {
                    self.res.fallbacks += 1;
                }
                saturate(&mut self.tau, self.plant.torque_limits());
                if let Some(p) = self.predictor.as_ref() {
                    // The known motor lag: command what makes the motors apply `tau`.
                    p.invert(&mut self.tau, self.opts.control_every);
                    saturate(&mut self.tau, self.plant.torque_limits());
                }
            } else {
                self.res.solve_times.push(0.0); // the command is held
            }
            if let Some(p) = self.predictor.as_mut() {
                p.record(k, &self.tau);
            }
            // The command from this step on, filed under the measurement's slot so the monitor
            // pairs each measurement with the command that followed it (what the robot knows).
            self.applied[slot * nu..(slot + 1) * nu].copy_from_slice(&self.tau);
            // 3. the motors.
            if self.opts.actuators.is_ideal() {
                self.applied_now.copy_from_slice(&self.tau);
            } else {
                let act = self.opts.actuators;
                Actuators::advance(self.alpha, &self.tau, &mut self.motor);
                for (u, a) in self.applied_now.iter_mut().zip(&self.motor) {
                    *u = *a;
                    if act.noise > 0.0 {
                        let e: f64 = StandardNormal.sample(&mut self.rng);
                        *u += act.noise * e;
                    }
                }
                saturate(&mut self.applied_now, self.plant.torque_limits());
            }
            // 3. external forces over [t, t + dt).
            self.f_ext.fill(0.0);
            let mut forced = false;
            for p in &self.opts.pushes {
                let w = p.overlap(t, dt);
                if w > 0.0 {
                    add_point_force(
                        &self.plant,
                        &self.x[..n],
                        p.link,
                        p.s,
                        [w * p.force[0], w * p.force[1]],
                        &mut self.f_ext,
                    );
                    forced = true;
                }
            }
            for p in &self.opts.pulses {
                let w = p.overlap(t, dt);
                if w > 0.0 {
                    self.f_ext[p.joint] += w * p.torque;
                    forced = true;
                }
            }
            if let Some(h) = hook.as_deref_mut() {
                forced |= h.external_force(
                    &self.plant,
                    t,
                    dt,
                    &self.x,
                    &self.applied_now,
                    &mut self.f_ext,
                )?;
            }
            // 4. the plant.
            let fx = if forced { Some(&self.f_ext[..]) } else { None };
            let stepped = self
                .rk4
                .step(&self.plant, &mut self.x, &self.applied_now, fx, dt);
            let t_next = (k + 1) as f64 * dt;
            // 5. contact hook, then record.
            let stepped = match (stepped, hook.as_deref_mut()) {
                (Ok(()), Some(h)) => h.after_step(&self.plant, t_next, &mut self.x),
                (r, _) => r,
            };
            if let Err(e) = stepped {
                self.res.failure = Some(format!("plant step failed at t = {t:.4} s: {e}"));
                self.res.solve_times.pop();
                self.failed = true;
                return Ok(Pause::Failed);
            }
            if !self.x.iter().all(|v| v.is_finite()) {
                self.res.failure = Some(format!(
                    "plant state became non-finite at t = {t_next:.4} s"
                ));
                self.res.solve_times.pop();
                self.failed = true;
                return Ok(Pause::Failed);
            }
            self.res.tau.extend_from_slice(&self.applied_now);
            self.res.tau_ref.extend_from_slice(&self.tau_ref);
            self.k += 1;
            self.record_state(t_next);
            // 6. the monitor on the measurement the controller used, with the torque that
            // followed it (the one applied `delay` steps ago: `applied` is indexed like `meas`).
            if let Some(mon) = monitor.as_deref_mut() {
                let m = &self.meas[seen * 2 * n..(seen + 1) * 2 * n];
                let t_meas = (k.saturating_sub(self.opts.delay)) as f64 * dt;
                let a = &self.applied[seen * nu..(seen + 1) * nu];
                let tip_ref = self.reference.tip_at(t_meas - self.t_origin);
                if k >= self.opts.delay {
                    if let Some(tr) = mon.update(t_meas, m, a, tip_ref)? {
                        return Ok(Pause::Event(tr));
                    }
                }
            }
        }
        Ok(Pause::Reached)
    }

    /// The [`Sensors`] on the measurement of step `k` in delay-line slot `slot`: the IMU on
    /// the passive joints, quantisation and the speed filter on the others.
    fn sense(&mut self, k: usize, slot: usize) {
        let n = self.plant.n();
        let sensors = &self.opts.sensors;
        let actuated = self.plant.actuated();
        let m = &mut self.meas[slot * 2 * n..(slot + 1) * 2 * n];
        let imu_on = |i: usize| sensors.imu.is_some() && !actuated[i];
        for i in 0..n {
            if let (true, Some(imu)) = (imu_on(i), sensors.imu.as_ref()) {
                let e: f64 = StandardNormal.sample(&mut self.rng);
                let r: f64 = StandardNormal.sample(&mut self.rng);
                m[i] = self.x[i] + imu.angle_bias + imu.angle_noise * e;
                m[n + i] = self.x[n + i] + imu.rate_bias + imu.rate_noise * r;
            } else if let Some(c) = sensors.encoder_counts {
                m[i] = Sensors::quantise(m[i], c);
            }
        }
        let taps = &sensors.velocity_taps;
        if taps.is_empty() {
            return;
        }
        let every = self.opts.control_every;
        let len = self.angles.len() / n;
        let s = k % len;
        self.angles[s * n..(s + 1) * n].copy_from_slice(&m[..n]);
        for i in (0..n).filter(|&i| !imu_on(i)) {
            let mut v = 0.0;
            for (j, w) in taps.iter().enumerate() {
                // Before the first samples the filter sees the first angle (a start at rest).
                let back = (j * every).min(k);
                v += w * self.angles[((k - back) % len) * n + i];
            }
            m[n + i] = v;
        }
    }

    /// The reference tracked now.
    pub fn reference(&self) -> &Arc<Reference> {
        &self.reference
    }

    /// The simulated robot.
    pub fn result_robot(&self) -> &Robot {
        &self.plant
    }

    /// The histories so far.
    pub fn result(&self) -> &RunResult {
        &self.res
    }

    /// Ends the run and returns its histories.
    pub fn finish(mut self) -> RunResult {
        let nu = self.plant.nu();
        // Keep solve_times aligned with tau.
        self.res
            .solve_times
            .truncate(self.res.tau.len() / nu.max(1));
        self.res.requested_steps = self.res.requested_steps.max(self.k);
        self.res
    }
}
