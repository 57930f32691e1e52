//! What a closed-loop run takes and gives: pushes, options (noise, delay, seed), histories.

use super::sensing::{Actuators, Compensation, Sensors};
use crate::error::{Error, Result};
use crate::model::Robot;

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
        let s = s.unwrap_or(robot.com_along_bone(link));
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
    pub(super) fn overlap(&self, t0: f64, dt: f64) -> f64 {
        let a = t0.max(self.t);
        let b = (t0 + dt).min(self.t + self.duration);
        ((b - a) / dt).max(0.0)
    }
}

/// A generalised torque `torque` (N·m) on joint `joint` (0-based: joint 0 is the grip) during
/// `[t, t + duration)`: the double-pendulum benchmark's torque perturbation, which acts on a
/// passive joint as well as on a motor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pulse {
    /// Start, s.
    pub t: f64,
    /// Length, s (> 0).
    pub duration: f64,
    /// Joint index, 0-based.
    pub joint: usize,
    /// Torque, N·m.
    pub torque: f64,
}

impl Pulse {
    /// Validating constructor.
    pub fn new(robot: &Robot, t: f64, duration: f64, joint: usize, torque: f64) -> Result<Self> {
        if !(t.is_finite() && t >= 0.0) {
            return Err(Error::param(
                "pulse.t",
                format!("must be finite and ≥ 0, got {t}"),
            ));
        }
        if !(duration.is_finite() && duration > 0.0) {
            return Err(Error::param(
                "pulse.duration",
                format!("must be finite and positive, got {duration}"),
            ));
        }
        if joint >= robot.n() {
            return Err(Error::param(
                "pulse.joint",
                format!(
                    "joint {joint} does not exist: joints are 0-based, 0…{}",
                    robot.n() - 1
                ),
            ));
        }
        if !torque.is_finite() {
            return Err(Error::NonFinite {
                arg: "pulse.torque".to_string(),
            });
        }
        Ok(Pulse {
            t,
            duration,
            joint,
            torque,
        })
    }

    /// Fraction of the step `[t0, t0 + dt)` during which the pulse acts.
    pub(super) fn overlap(&self, t0: f64, dt: f64) -> f64 {
        let a = t0.max(self.t);
        let b = (t0 + dt).min(self.t + self.duration);
        ((b - a) / dt).max(0.0)
    }
}

/// Options of one closed-loop run.
#[derive(Debug, Clone, PartialEq)]
pub struct RunOptions {
    /// Plant step, s (the RK4 step; the sensors sample the plant at it).
    pub dt: f64,
    /// Number of plant steps `K`.
    pub steps: usize,
    /// Sensor noise standard deviation on `q`, rad.
    pub noise_q: f64,
    /// Sensor noise standard deviation on `q̇`, rad/s.
    pub noise_qd: f64,
    /// Measurement delay, plant steps.
    pub delay: usize,
    /// External pushes.
    pub pushes: Vec<Push>,
    /// External joint torque pulses.
    pub pulses: Vec<Pulse>,
    /// Seed of the noise stream.
    pub seed: u64,
    /// Encoders, speed filter, IMU (default: ideal).
    pub sensors: Sensors,
    /// Motor lag, torque response and noise (default: ideal).
    pub actuators: Actuators,
    /// The controller runs every `control_every` plant steps and its torque is held between
    /// (zero-order hold); 1: at every step.
    pub control_every: usize,
    /// The controller's delay (and lag) compensation, if any.
    pub compensation: Option<Compensation>,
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
            pulses: Vec::new(),
            seed: 0,
            sensors: Sensors::default(),
            actuators: Actuators::default(),
            control_every: 1,
            compensation: None,
        }
    }

    pub(super) fn validate(&self) -> Result<()> {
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
        if self.control_every == 0 || self.control_every > 1000 {
            return Err(Error::param(
                "control_every",
                format!(
                    "the control period must be 1…1000 plant steps, got {}",
                    self.control_every
                ),
            ));
        }
        self.sensors.validate()?;
        self.actuators.validate()?;
        if let Some(c) = &self.compensation {
            c.actuators.validate()?;
            if c.delay > self.steps {
                return Err(Error::param(
                    "compensation.delay",
                    format!("{} steps is longer than the run", c.delay),
                ));
            }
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
    /// The actuated joints, chain order (`nu`): torque column `k` drives joint
    /// `actuated[k]`.
    pub actuated: Vec<usize>,
    /// Step, s.
    pub dt: f64,
    /// Times `(K+1)`, s.
    pub t: Vec<f64>,
    /// True plant angles `(K+1)×n`.
    pub q: Vec<f64>,
    /// True plant rates `(K+1)×n`.
    pub qd: Vec<f64>,
    /// Applied (motor) torques `(K)×(n_actuated)`, `tau[k]` held over `[t_k, t_{k+1})`.
    pub tau: Vec<f64>,
    /// Plant tip `(K+1)×2`.
    pub tip: Vec<f64>,
    /// Reference tip `(K+1)×2`.
    pub tip_ref: Vec<f64>,
    /// Reference angles `(K+1)×n`.
    pub q_ref: Vec<f64>,
    /// Reference rates `(K+1)×n`.
    pub qd_ref: Vec<f64>,
    /// Reference torques `(K)×(n_actuated)`.
    pub tau_ref: Vec<f64>,
    /// Wall time of each controller step `(K)`, s (0 on the steps between two updates when
    /// the controller runs slower than the plant).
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
        let (n, nu) = (self.n, self.actuated.len());
        let mut e = 0.0;
        for k in 0..self.steps() {
            for (i, &j) in self.actuated.iter().enumerate() {
                let w = self.tau[k * nu + i] * (self.q[(k + 1) * n + j] - self.q[k * n + j]);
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
