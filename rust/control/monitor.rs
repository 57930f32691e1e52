//! Event detection from measurements only: the trigger of in-loop re-planning.
//!
//! A real robot knows its measured state, the torque it commanded and its own model; it does
//! not know the simulator's contact list. [`Monitor`] watches two signals built from those:
//!
//! - the **prediction error** `e_k = ‖q̇̃_k − q̇̂_k‖_∞`, where `q̇̂_k` is the model's RK4 step from
//!   the previous measurement under the torque applied since then. An impact or a push changes
//!   the joint rates within one step (an impulse), which no smooth mismatch does: at 1 kHz a
//!   ±30 % mass error moves the prediction by ≈ 10 mrad/s, sensor noise of σ = 20 mrad/s by
//!   ≈ 0.1 rad/s at most, a 0.4 kg disc hit at 1–4 m/s by ≈ 1–10 rad/s;
//! - the **tip deviation** `‖tip(q̃_k) − tip_ref(t_k)‖`, which catches slow divergence.
//!
//! When either exceeds its threshold the monitor is *armed*; it fires `settle` seconds later
//! (so a cluster of impulses from one collision is over and the re-plan starts from the
//! post-impact state), and then stays quiet for `min_interval` seconds.

use crate::error::{check_finite, check_len, Error, Result};
use crate::integrate::Rk4;
use crate::kinematics::tip_and_jacobian;
use crate::model::Robot;

/// Thresholds of the [`Monitor`] (SI units): the one owner of them (the Python
/// `MonitorSettings` wraps this, the config's `[monitor]` table and the `--monitor-*` flags
/// fill it). The defaults are chosen from the figures in the module documentation: silent on
/// the nominal swing, sensor noise of σ = 2 mrad / 20 mrad/s and ±10 % mass mismatch; firing
/// on every impact that tracking alone cannot absorb.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonitorSettings {
    /// Largest joint-rate prediction error tolerated, rad/s.
    pub rate_jump: f64,
    /// Largest tip deviation from the reference tolerated, m.
    pub tip_deviation: f64,
    /// Delay between arming and firing, s.
    pub settle: f64,
    /// Quiet time after firing, s.
    pub min_interval: f64,
}

impl Default for MonitorSettings {
    fn default() -> Self {
        MonitorSettings {
            rate_jump: Self::RATE_JUMP,
            tip_deviation: Self::TIP_DEVIATION,
            settle: Self::SETTLE,
            min_interval: Self::MIN_INTERVAL,
        }
    }
}

impl MonitorSettings {
    /// Default largest joint-rate prediction error, rad/s.
    pub const RATE_JUMP: f64 = 0.5;
    /// Default largest tip deviation, m.
    pub const TIP_DEVIATION: f64 = 0.03;
    /// Default delay between arming and firing, s.
    pub const SETTLE: f64 = 0.01;
    /// Default quiet time after firing, s.
    pub const MIN_INTERVAL: f64 = 0.05;

    /// Rejects non-finite or negative thresholds, naming the field.
    pub fn validate(&self) -> Result<()> {
        for (name, v) in [
            ("rate_jump", self.rate_jump),
            ("tip_deviation", self.tip_deviation),
            ("settle", self.settle),
            ("min_interval", self.min_interval),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(Error::param(
                    name,
                    format!("must be finite and ≥ 0, got {v}"),
                ));
            }
        }
        for (name, v) in [
            ("rate_jump", self.rate_jump),
            ("tip_deviation", self.tip_deviation),
        ] {
            if v == 0.0 {
                return Err(Error::param(
                    name,
                    "must be positive (0 would fire on every step)",
                ));
            }
        }
        Ok(())
    }
}

/// Why the monitor fired.
#[derive(Debug, Clone, PartialEq)]
pub struct Trigger {
    /// Time the monitor fired (the measurement the re-plan starts from), s.
    pub t: f64,
    /// Time it was armed (first threshold crossing), s.
    pub t_detect: f64,
    /// `"rate_jump"` or `"tip_deviation"`.
    pub reason: &'static str,
    /// The signal at detection (rad/s or m).
    pub value: f64,
}

/// The measurement-only event detector; see the module documentation.
#[derive(Debug, Clone)]
pub struct Monitor {
    model: Robot,
    settings: MonitorSettings,
    rk4: Rk4,
    prev: Option<(f64, Vec<f64>)>,
    armed: Option<(f64, &'static str, f64)>,
    quiet_until: f64,
    pred: Vec<f64>,
    tip: [f64; 2],
    jac: Vec<f64>,
    last_error: f64,
    last_tip_deviation: f64,
}

impl Monitor {
    /// A monitor that predicts with `model` (the controller's model, never the plant).
    pub fn new(model: &Robot, settings: MonitorSettings) -> Result<Self> {
        settings.validate()?;
        let n = model.n();
        Ok(Monitor {
            model: model.clone(),
            settings,
            rk4: Rk4::new(model),
            prev: None,
            armed: None,
            quiet_until: f64::NEG_INFINITY,
            pred: vec![0.0; 2 * n],
            tip: [0.0; 2],
            jac: vec![0.0; 2 * n],
            last_error: 0.0,
            last_tip_deviation: 0.0,
        })
    }

    /// The thresholds in use.
    pub fn settings(&self) -> MonitorSettings {
        self.settings
    }

    /// Forgets the previous measurement and any armed event (e.g. after a new plan).
    pub fn reset(&mut self) {
        self.prev = None;
        self.armed = None;
    }

    /// Prediction error and tip deviation of the last update (rad/s, m).
    pub fn last_signals(&self) -> (f64, f64) {
        (self.last_error, self.last_tip_deviation)
    }

    /// Feeds the measurement `x = [q, q̇]` (2n) taken at `t` (s), the torque `applied` (n − 1,
    /// N·m) that acts from `t` on, and the reference tip at `t` (m). Returns the trigger when
    /// the monitor fires. Non-finite measurements are skipped (a sensor glitch is the
    /// controller's fallback, not an event).
    pub fn update(
        &mut self,
        t: f64,
        x: &[f64],
        applied: &[f64],
        tip_ref: [f64; 2],
    ) -> Result<Option<Trigger>> {
        let n = self.model.n();
        check_len("x", x, 2 * n)?;
        check_len("applied", applied, self.model.nu())?;
        if !t.is_finite() {
            return Err(Error::NonFinite {
                arg: "t".to_string(),
            });
        }
        if check_finite("x", x).is_err() || check_finite("applied", applied).is_err() {
            self.prev = None;
            return Ok(None);
        }
        // Prediction error against the model's step from the previous measurement.
        let mut err = 0.0f64;
        if let Some((t_prev, tau_prev)) = &self.prev {
            let h = t - *t_prev;
            if h > 0.0
                && self
                    .rk4
                    .step(&self.model, &mut self.pred, tau_prev, None, h)
                    .is_ok()
            {
                for i in 0..n {
                    err = err.max((x[n + i] - self.pred[n + i]).abs());
                }
            }
        }
        tip_and_jacobian(&self.model, &x[..n], &mut self.tip, &mut self.jac);
        let dev = ((self.tip[0] - tip_ref[0]).powi(2) + (self.tip[1] - tip_ref[1]).powi(2)).sqrt();
        self.last_error = err;
        self.last_tip_deviation = dev;
        self.pred.copy_from_slice(x);
        self.prev = Some((t, applied.to_vec()));

        if t < self.quiet_until {
            return Ok(None);
        }
        if self.armed.is_none() {
            if err > self.settings.rate_jump {
                self.armed = Some((t, "rate_jump", err));
            } else if dev > self.settings.tip_deviation {
                self.armed = Some((t, "tip_deviation", dev));
            }
        }
        match self.armed {
            Some((t_detect, reason, value)) if t >= t_detect + self.settings.settle - 1e-12 => {
                self.armed = None;
                self.quiet_until = t + self.settings.min_interval;
                Ok(Some(Trigger {
                    t,
                    t_detect,
                    reason,
                    value,
                }))
            }
            _ => Ok(None),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn free_fall(robot: &Robot, x: &mut [f64], dt: f64) {
        let mut rk4 = Rk4::new(robot);
        rk4.step(robot, x, &vec![0.0; robot.nu()], None, dt)
            .unwrap();
    }

    #[test]
    fn silent_on_the_model_and_fires_after_settle_on_a_rate_jump() {
        let robot = Robot::paper();
        let mut m = Monitor::new(&robot, MonitorSettings::default()).unwrap();
        let mut x = vec![-2.35, 0.0, -1.55, 0.0, 0.0, 0.0, 0.0, 0.0];
        let tau = [0.0; 3];
        let dt = 1e-3;
        let tip = robot.tip(&x[..4]).unwrap();
        for k in 0..200 {
            let tip_ref = robot.tip(&x[..4]).unwrap();
            assert!(m
                .update(k as f64 * dt, &x, &tau, tip_ref)
                .unwrap()
                .is_none());
            free_fall(&robot, &mut x, dt);
        }
        assert!(m.last_signals().0 < 1e-9, "{:?}", m.last_signals());
        // An impulse: joint 4 rate jumps by 1 rad/s.
        x[7] += 1.0;
        let mut fired = None;
        for k in 200..260 {
            if let Some(tr) = m.update(k as f64 * dt, &x, &tau, tip).unwrap() {
                fired = Some(tr);
                break;
            }
            free_fall(&robot, &mut x, dt);
        }
        let tr = fired.expect("the jump must fire");
        assert_eq!(tr.reason, "rate_jump");
        assert!((tr.t_detect - 0.2).abs() < 1e-9 && (tr.t - 0.21).abs() < 1e-9);
        assert!(tr.value > 0.9 && tr.value < 1.1, "{}", tr.value);
    }

    #[test]
    fn rejects_bad_settings_and_shapes() {
        let robot = Robot::paper();
        let bad = MonitorSettings {
            rate_jump: f64::NAN,
            ..MonitorSettings::default()
        };
        assert!(Monitor::new(&robot, bad).is_err());
        let mut m = Monitor::new(&robot, MonitorSettings::default()).unwrap();
        assert!(m.update(0.0, &[0.0; 3], &[0.0; 3], [0.0; 2]).is_err());
        assert!(m.update(f64::NAN, &[0.0; 8], &[0.0; 3], [0.0; 2]).is_err());
        // A NaN measurement is skipped, not an error and not an event.
        let mut x = [0.0; 8];
        x[0] = f64::NAN;
        assert!(m.update(0.0, &x, &[0.0; 3], [0.0; 2]).unwrap().is_none());
    }

    /// The chain at rest hanging straight down (no rate error) with the reference tip offset by
    /// `gap` m along `dir`: the first trigger within 0.2 s at 1 kHz, if any.
    fn tip_trigger(gap: f64, dir: [f64; 2]) -> (Option<Trigger>, f64) {
        let robot = Robot::paper();
        let mut m = Monitor::new(&robot, MonitorSettings::default()).unwrap();
        let x = [
            -std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ];
        let tip = robot.tip(&x[..4]).unwrap();
        let norm = dir[0].hypot(dir[1]);
        let tip_ref = [tip[0] + gap * dir[0] / norm, tip[1] + gap * dir[1] / norm];
        for k in 0..200 {
            if let Some(tr) = m.update(k as f64 * 1e-3, &x, &[0.0; 3], tip_ref).unwrap() {
                return (Some(tr), m.last_signals().1);
            }
            assert!(m.last_signals().0 < 1e-9, "{:?}", m.last_signals());
        }
        (None, m.last_signals().1)
    }

    /// The tip trigger fires (after `settle`, reason `tip_deviation`, value the gap) when the
    /// measured tip is more than `tip_deviation` = 3 cm from the reference, in any direction,
    /// and never at 2.9 cm; the deviation it reports is the distance itself, whichever side
    /// the reference lies on (a sign error in `tip − tip_ref` or in the comparison fails here).
    #[test]
    fn the_tip_trigger_fires_beyond_its_threshold_and_only_there() {
        let thr = MonitorSettings::default().tip_deviation;
        for dir in [
            [1.0, 0.0],
            [-1.0, 0.0],
            [0.0, 1.0],
            [0.0, -1.0],
            [0.6, -0.8],
        ] {
            let (quiet, dev) = tip_trigger(thr - 1e-3, dir);
            assert!(quiet.is_none(), "{dir:?}: fired at {dev} m");
            assert!(
                (dev - (thr - 1e-3)).abs() < 1e-12,
                "{dir:?}: deviation {dev}"
            );
            let (fired, dev) = tip_trigger(thr + 1e-3, dir);
            let tr = fired.unwrap_or_else(|| panic!("{dir:?}: silent at {dev} m"));
            assert_eq!(tr.reason, "tip_deviation");
            assert!(
                (tr.value - (thr + 1e-3)).abs() < 1e-12,
                "{dir:?}: {}",
                tr.value
            );
            assert!(
                tr.t_detect.abs() < 1e-12 && (tr.t - 0.01).abs() < 1e-9,
                "{tr:?}"
            );
        }
    }
}
