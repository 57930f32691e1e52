//! What a real robot's sensors and motors do to the closed loop, and what its controller may
//! do about it.
//!
//! - [`Sensors`]: encoders that quantise the joint angles, joint speeds estimated from those
//!   positions by a causal FIR filter (a Savitzky–Golay derivative, its taps computed by the
//!   Python layer with SciPy), and an IMU-like measurement of the passive joints (bias plus
//!   white noise on the angle and on the rate, the rate read directly as a gyro does).
//! - [`Actuators`]: the motor torque `a` follows the command `u` by
//!   `a_k = a_{k−1} + α (u_k − a_{k−1})` each plant step, with `α = r·(1 − e^{−dt/T})` for a
//!   first-order lag of time constant `T` (`α = r` without lag). `r` is the double-pendulum
//!   benchmark's torque-response factor (its `u_responsiveness`: below 1 the motor lags, above
//!   1 it overshoots). Then white torque noise and saturation at the joint's limit.
//! - [`Compensation`]: the controller's side. Its measurement is `d` steps old, so before it
//!   calls its law it rolls its *own model* forward over those steps with the torques it
//!   commanded, passed through the lag it believes the motors have. Then it inverts that lag:
//!   it commands `u = a + (τ − a)/(1 − (1 − α)^m)` (`a` the motor torque it believes, `τ` its
//!   law's torque, `m` the steps the command is held), so that the motors apply `τ` where the
//!   limits allow. It uses nothing the robot could not know: the measurement, its own
//!   commands, its model.
//!
//! The defaults are ideal (no quantisation, the true speeds, no IMU, no lag, `g = 1`, no
//! noise), so that a run without these models is the run it was before, to the bit, and draws
//! no random numbers.

use crate::error::{Error, Result};
use crate::integrate::Rk4;
use crate::model::Robot;

/// The IMU of the passive joints: `q̃ = q + bias + N(0, σ²)`, `q̇̃ = q̇ + rate_bias + N(0, σ̇²)`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Imu {
    /// Constant angle bias, rad.
    pub angle_bias: f64,
    /// Angle noise standard deviation, rad.
    pub angle_noise: f64,
    /// Constant rate bias, rad/s.
    pub rate_bias: f64,
    /// Rate noise standard deviation, rad/s.
    pub rate_noise: f64,
}

/// The sensors of a run. Encoders are on the actuated joints; the passive joints are read by
/// the [`Imu`] when there is one (otherwise like the actuated joints).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sensors {
    /// Encoder counts per revolution (`None`: exact angles). The angle is rounded to the
    /// nearest count, `2π/counts` rad.
    pub encoder_counts: Option<u32>,
    /// Causal FIR taps of the speed estimate, 1/s: `q̇̂_k = Σ_j taps[j]·q̃_{k−j·m}` (`m`: the
    /// control period in plant steps). Empty: the true speeds (plus the run's white noise).
    pub velocity_taps: Vec<f64>,
    /// The passive joints' IMU.
    pub imu: Option<Imu>,
}

impl Sensors {
    /// Whether these sensors change the measurement at all.
    pub fn is_ideal(&self) -> bool {
        self.encoder_counts.is_none() && self.velocity_taps.is_empty() && self.imu.is_none()
    }

    pub(super) fn validate(&self) -> Result<()> {
        if self.encoder_counts == Some(0) {
            return Err(Error::param(
                "sensors.encoder_counts",
                "must be a positive count per revolution (None for exact angles)",
            ));
        }
        if self.velocity_taps.len() > 1000 || !self.velocity_taps.iter().all(|t| t.is_finite()) {
            return Err(Error::param(
                "sensors.velocity_taps",
                "must be at most 1000 finite taps",
            ));
        }
        if self.velocity_taps.len() == 1 {
            return Err(Error::param(
                "sensors.velocity_taps",
                "a speed from positions needs at least 2 taps",
            ));
        }
        if !self.velocity_taps.is_empty() {
            // A derivative filter is blind to a constant: its taps sum to zero.
            let scale = self.velocity_taps.iter().map(|t| t.abs()).sum::<f64>();
            if self.velocity_taps.iter().sum::<f64>().abs() > 1e-9 * scale {
                return Err(Error::param(
                    "sensors.velocity_taps",
                    "must sum to zero (a derivative filter sees no constant)",
                ));
            }
        }
        if let Some(imu) = &self.imu {
            for (name, v) in [
                ("sensors.imu.angle_bias", imu.angle_bias),
                ("sensors.imu.rate_bias", imu.rate_bias),
            ] {
                if !v.is_finite() {
                    return Err(Error::NonFinite {
                        arg: name.to_string(),
                    });
                }
            }
            for (name, v) in [
                ("sensors.imu.angle_noise", imu.angle_noise),
                ("sensors.imu.rate_noise", imu.rate_noise),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(Error::param(
                        name,
                        format!("standard deviations must be finite and ≥ 0, got {v}"),
                    ));
                }
            }
        }
        Ok(())
    }

    /// The angle an encoder of `counts` per revolution reads for `q`.
    pub fn quantise(q: f64, counts: u32) -> f64 {
        let step = std::f64::consts::TAU / counts as f64;
        (q / step).round() * step
    }
}

/// The motors of a run: lag, torque response, noise. Saturation is at the plant's limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Actuators {
    /// Time constant of the first-order lag, s (0: none).
    pub lag: f64,
    /// Torque-response factor `r` ∈ (0, 2): the share of the gap to the command closed per
    /// plant step (times the lag's share).
    pub response: f64,
    /// Torque noise standard deviation, N·m, added after the lag, before saturation.
    pub noise: f64,
}

impl Default for Actuators {
    fn default() -> Self {
        Actuators {
            lag: 0.0,
            response: 1.0,
            noise: 0.0,
        }
    }
}

impl Actuators {
    /// Whether these motors apply the command exactly.
    pub fn is_ideal(&self) -> bool {
        *self == Actuators::default()
    }

    pub(super) fn validate(&self) -> Result<()> {
        if !(self.response.is_finite() && self.response > 0.0 && self.response < 2.0) {
            return Err(Error::param(
                "actuators.response",
                format!(
                    "the torque-response factor must lie in (0, 2) (2 or more diverges), got {}",
                    self.response
                ),
            ));
        }
        for (name, v) in [("actuators.lag", self.lag), ("actuators.noise", self.noise)] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::param(
                    name,
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        if self.lag > 10.0 {
            return Err(Error::param(
                "actuators.lag",
                format!("{} s is no motor's time constant (at most 10 s)", self.lag),
            ));
        }
        Ok(())
    }

    /// The share `α` of the gap to the command closed in one plant step of `dt`:
    /// `r·(1 − e^{−dt/T})` (the lag's share is exact for a command held over the step).
    pub fn blend(&self, dt: f64) -> f64 {
        let lag = if self.lag > 0.0 {
            -(-dt / self.lag).exp_m1()
        } else {
            1.0
        };
        self.response * lag
    }

    /// One step of the motor state `a` toward the command.
    pub fn advance(alpha: f64, command: &[f64], a: &mut [f64]) {
        for (ai, &u) in a.iter_mut().zip(command) {
            *ai += alpha * (u - *ai);
        }
    }
}

/// The controller's compensation of a known measurement delay (and of the motor lag it
/// believes in): see the module documentation.
#[derive(Debug, Clone, PartialEq)]
pub struct Compensation {
    /// The controller's model.
    pub model: Robot,
    /// The delay it knows, plant steps.
    pub delay: usize,
    /// The motors it believes the robot has (noise is not predicted).
    pub actuators: Actuators,
}

/// The state of a [`Compensation`] during a run: the commands of the last `delay` steps and
/// the believed motor torque before each of them.
#[derive(Debug, Clone)]
pub(super) struct Predictor {
    comp: Compensation,
    alpha: f64,
    /// Ring of `delay` commands (`nu` each), step `k` in slot `k % delay`.
    commands: Vec<f64>,
    /// Ring of the believed motor torque *before* step `k`'s command, same slots.
    motor: Vec<f64>,
    /// Believed motor torque now.
    a: Vec<f64>,
    /// The motor torque rolled over the delay by `predict` (a buffer: no allocation per step).
    a_pred: Vec<f64>,
    x: Vec<f64>,
    tau: Vec<f64>,
    rk4: Rk4,
}

impl Predictor {
    pub(super) fn new(comp: &Compensation, plant: &Robot, dt: f64) -> Result<Self> {
        comp.actuators.validate()?;
        let (n, nu) = (plant.n(), plant.nu());
        if comp.model.n() != n || comp.model.actuated_joints() != plant.actuated_joints() {
            return Err(Error::param(
                "compensation.model",
                "must have the plant's links and actuated joints",
            ));
        }
        let d = comp.delay.max(1);
        Ok(Predictor {
            comp: comp.clone(),
            alpha: comp.actuators.blend(dt),
            commands: vec![0.0; d * nu],
            motor: vec![0.0; d * nu],
            a: vec![0.0; nu],
            a_pred: vec![0.0; nu],
            x: vec![0.0; 2 * n],
            tau: vec![0.0; nu],
            rk4: Rk4::new(&comp.model),
        })
    }

    /// Records the command held over step `k` (after the controller, or held between updates).
    pub(super) fn record(&mut self, k: usize, command: &[f64]) {
        let nu = command.len();
        let d = self.comp.delay.max(1);
        let s = k % d;
        self.motor[s * nu..(s + 1) * nu].copy_from_slice(&self.a);
        self.commands[s * nu..(s + 1) * nu].copy_from_slice(command);
        Actuators::advance(self.alpha, command, &mut self.a);
    }

    /// The command that brings the believed motor torque to the controller's `tau` (nu, N·m)
    /// at the end of the `hold` steps it is held: `u = a + (τ − a)/(1 − (1 − α)^hold)`, the
    /// first-order lag inverted (the caller saturates `u`; ideal motors leave `tau` as it is).
    pub(super) fn invert(&self, tau: &mut [f64], hold: usize) {
        let share = 1.0 - (1.0 - self.alpha).powi(hold.max(1) as i32);
        if (share - 1.0).abs() <= 1e-15 || share <= 0.0 {
            return;
        }
        for (t, a) in tau.iter_mut().zip(&self.a) {
            *t = a + (*t - a) / share;
        }
    }

    /// The state at step `k` predicted from the measurement `meas` of step `k − delay` (2n)
    /// with the commands of steps `k − delay … k − 1` (fewer at the start of the run). A
    /// prediction that fails or leaves the finite numbers returns the measurement itself.
    pub(super) fn predict<'a>(&'a mut self, k: usize, meas: &'a [f64], dt: f64) -> &'a [f64] {
        let d = self.comp.delay;
        let back = d.min(k);
        if back == 0 {
            return meas;
        }
        let nu = self.tau.len();
        let slots = d.max(1);
        self.x.copy_from_slice(meas);
        let first = k - back;
        let s0 = first % slots;
        self.a_pred
            .copy_from_slice(&self.motor[s0 * nu..(s0 + 1) * nu]);
        for j in first..k {
            let s = j % slots;
            let u = &self.commands[s * nu..(s + 1) * nu];
            Actuators::advance(self.alpha, u, &mut self.a_pred);
            let limits = self.comp.model.torque_limits();
            for ((t, ai), l) in self.tau.iter_mut().zip(&self.a_pred).zip(limits) {
                *t = ai.clamp(-l, *l);
            }
            if self
                .rk4
                .step(&self.comp.model, &mut self.x, &self.tau, None, dt)
                .is_err()
                || !self.x.iter().all(|v| v.is_finite())
            {
                return meas;
            }
        }
        &self.x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_lag_closes_the_exact_share_of_the_gap() {
        let m = Actuators {
            lag: 0.02,
            response: 1.0,
            noise: 0.0,
        };
        let alpha = m.blend(0.001);
        let mut a = [0.0];
        for _ in 0..20 {
            Actuators::advance(alpha, &[1.0], &mut a);
        }
        // After one time constant the motor is 1 − 1/e of the way to the command.
        assert!((a[0] - (1.0 - (-1.0f64).exp())).abs() < 1e-12, "{}", a[0]);
        assert_eq!(Actuators::default().blend(0.001), 1.0);
        let fast = Actuators {
            response: 1.5,
            ..Default::default()
        };
        assert_eq!(fast.blend(0.001), 1.5); // overshoot: the benchmark's factor above 1
    }

    #[test]
    fn quantisation_rounds_to_the_nearest_count() {
        let step = std::f64::consts::TAU / 4096.0;
        assert_eq!(Sensors::quantise(0.4 * step, 4096), 0.0);
        assert!((Sensors::quantise(2.6 * step, 4096) - 3.0 * step).abs() < 1e-15);
        assert!((Sensors::quantise(-2.6 * step, 4096) + 3.0 * step).abs() < 1e-15);
    }

    #[test]
    fn bad_models_are_refused_by_name() {
        let bad = Sensors {
            velocity_taps: vec![1.0, 1.0],
            ..Default::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("sum to zero"));
        let bad = Sensors {
            encoder_counts: Some(0),
            ..Default::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("encoder_counts"));
        let bad = Actuators {
            lag: -1.0,
            ..Default::default()
        };
        assert!(bad
            .validate()
            .unwrap_err()
            .to_string()
            .contains("actuators.lag"));
        let bad = Actuators {
            response: 2.0,
            ..Default::default()
        };
        assert!(bad.validate().unwrap_err().to_string().contains("(0, 2)"));
    }
}
