//! The sensors and motors of a real robot in the closed loop, against what they must do:
//! quantised angles, IMU bias, filtered speeds, the exact lag response, the control period's
//! zero-order hold, and a delay compensation that sees the true state when its model is exact.

use std::sync::{Arc, Mutex};

use brachiation::control::{
    run_closed_loop, Actuators, Compensation, Controller, Imu, OpenLoop, PdFeedforward, Pulse,
    Reference, RunOptions, Sensors, StepInfo,
};
use brachiation::{rollout, Result, Robot};

const DT: f64 = 1e-3;

/// A physically consistent reference: RK4 at 1 ms under smooth torques from the paper's start.
fn reference(robot: &Robot, steps: usize) -> Arc<Reference> {
    let (n, nu) = (robot.n(), robot.nu());
    let mut tau = Vec::with_capacity((steps + 1) * nu);
    for i in 0..=steps {
        let t = i as f64 * DT;
        for j in 0..nu {
            tau.push(0.4 * ((2.0 + j as f64) * t + j as f64).sin());
        }
    }
    let mut x0 = vec![0.0; 2 * n];
    x0[0] = -2.35;
    x0[2] = -1.55;
    let xs = rollout(robot, &x0, &tau[..steps * nu], DT, None).unwrap();
    let (mut q, mut qd) = (Vec::new(), Vec::new());
    for row in xs.chunks(2 * n) {
        q.extend_from_slice(&row[..n]);
        qd.extend_from_slice(&row[n..]);
    }
    Arc::new(Reference::uniform(robot, DT, q, qd, tau).unwrap())
}

/// A reference that stands still at the tracking pose under `torque` N·m on every motor.
fn constant_torque(robot: &Robot, steps: usize, torque: f64) -> Arc<Reference> {
    let n = robot.n();
    let mut q = Vec::new();
    let mut qd = Vec::new();
    for _ in 0..=steps {
        q.extend_from_slice(&[-2.35, 0.0, -1.55, 0.0]);
        qd.extend_from_slice(&vec![0.0; n]);
    }
    let tau = vec![torque; (steps + 1) * robot.nu()];
    Arc::new(Reference::uniform(robot, DT, q, qd, tau).unwrap())
}

/// Every (t, q, q̇) a controller was given.
type Seen = Arc<Mutex<Vec<(f64, Vec<f64>, Vec<f64>)>>>;

/// A PD controller that records every (t, q, q̇) it is given.
struct Recording {
    inner: PdFeedforward,
    seen: Seen,
}

impl Controller for Recording {
    fn name(&self) -> &'static str {
        "recording"
    }
    fn reset(&mut self, reference: &Arc<Reference>) -> Result<()> {
        self.inner.reset(reference)
    }
    fn step(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> Result<StepInfo> {
        self.seen.lock().unwrap().push((t, q.to_vec(), qd.to_vec()));
        self.inner.step(t, q, qd, tau)
    }
    fn duplicate(&self) -> Result<Box<dyn Controller>> {
        unreachable!("not used by these runs")
    }
}

fn recording(robot: &Robot) -> (Recording, Seen) {
    let seen = Arc::new(Mutex::new(Vec::new()));
    let pd = PdFeedforward::new(robot, &vec![20.0; robot.nu()], &vec![1.0; robot.nu()]).unwrap();
    (
        Recording {
            inner: pd,
            seen: Arc::clone(&seen),
        },
        seen,
    )
}

#[test]
fn encoders_quantise_and_the_imu_reads_the_passive_joint() {
    let robot = Robot::paper();
    let r = reference(&robot, 300);
    let (mut c, seen) = recording(&robot);
    let imu = Imu {
        angle_bias: 0.01,
        angle_noise: 0.0,
        rate_bias: -0.2,
        rate_noise: 0.0,
    };
    let opts = RunOptions {
        sensors: Sensors {
            encoder_counts: Some(4096),
            velocity_taps: Vec::new(),
            imu: Some(imu),
        },
        ..RunOptions::new(DT, 300)
    };
    let res = run_closed_loop(&robot, &r, &mut c, &opts, None).unwrap();
    let step = std::f64::consts::TAU / 4096.0;
    let n = robot.n();
    for (k, (_, q, qd)) in seen.lock().unwrap().iter().enumerate() {
        let (qt, qdt) = (&res.q[k * n..(k + 1) * n], &res.qd[k * n..(k + 1) * n]);
        assert!(
            (q[0] - (qt[0] + 0.01)).abs() < 1e-15,
            "the IMU angle has its bias"
        );
        assert!(
            (qd[0] - (qdt[0] - 0.2)).abs() < 1e-15,
            "the IMU rate has its bias"
        );
        for i in 1..n {
            let counts = q[i] / step;
            assert!(
                (counts - counts.round()).abs() < 1e-9,
                "joint {i}: {counts}"
            );
            assert!((q[i] - qt[i]).abs() <= 0.5 * step + 1e-15);
            assert_eq!(qd[i], qdt[i], "no speed filter: the true speed");
        }
    }
}

#[test]
fn the_speed_filter_differences_the_measured_angles() {
    let robot = Robot::paper();
    let r = reference(&robot, 200);
    let (mut c, seen) = recording(&robot);
    let every = 4;
    // A backward difference over one control period: (q_k − q_{k−m}) / (m·dt).
    let h = every as f64 * DT;
    let opts = RunOptions {
        sensors: Sensors {
            velocity_taps: vec![1.0 / h, -1.0 / h],
            ..Default::default()
        },
        control_every: every,
        ..RunOptions::new(DT, 200)
    };
    let res = run_closed_loop(&robot, &r, &mut c, &opts, None).unwrap();
    let n = robot.n();
    let seen = seen.lock().unwrap();
    assert_eq!(
        seen.len(),
        200 / every,
        "one controller call per control period"
    );
    for (j, (_, _, qd)) in seen.iter().enumerate().skip(1) {
        let k = j * every;
        for (i, v) in qd.iter().enumerate() {
            let fd = (res.q[k * n + i] - res.q[(k - every) * n + i]) / h;
            assert!((v - fd).abs() < 1e-9, "step {k} joint {i}: {v} vs {fd}");
        }
    }
    // Zero-order hold: the applied torque changes only at the control updates.
    let nu = robot.nu();
    for k in 0..200 {
        if k % every != 0 {
            assert_eq!(res.tau[k * nu..(k + 1) * nu], res.tau[(k - 1) * nu..k * nu]);
        }
    }
    assert_eq!(res.solve_times.len(), 200);
}

#[test]
fn the_lag_gives_the_first_order_step_response() {
    let robot = Robot::paper();
    let steps = 100;
    // A constant 1 N·m command on every motor.
    let r = constant_torque(&robot, steps, 1.0);
    let (lag, response) = (0.02, 0.7);
    let opts = RunOptions {
        actuators: Actuators {
            lag,
            response,
            noise: 0.0,
        },
        ..RunOptions::new(DT, steps)
    };
    let res = run_closed_loop(&robot, &r, &mut OpenLoop::new(), &opts, None).unwrap();
    // a_k = u·(1 − (1 − α)^{k+1}), α = r·(1 − e^{−dt/T}).
    let alpha = response * (1.0 - (-DT / lag).exp());
    for k in 0..steps {
        let want = 1.0 - (1.0 - alpha).powi(k as i32 + 1);
        for i in 0..robot.nu() {
            let got = res.tau[k * robot.nu() + i];
            assert!((got - want).abs() < 1e-12, "step {k}: {got} vs {want}");
        }
    }
}

#[test]
fn a_compensation_with_the_exact_model_sees_the_true_state() {
    let robot = Robot::paper();
    let steps = 300;
    let r = reference(&robot, steps);
    let n = robot.n();
    let delay = 25;
    let motors = Actuators {
        lag: 0.015,
        response: 0.9,
        noise: 0.0,
    };
    for compensated in [false, true] {
        let (mut c, seen) = recording(&robot);
        let opts = RunOptions {
            delay,
            actuators: motors,
            compensation: compensated.then(|| Compensation {
                model: robot.clone(),
                delay,
                actuators: motors,
            }),
            ..RunOptions::new(DT, steps)
        };
        let res = run_closed_loop(&robot, &r, &mut c, &opts, None).unwrap();
        let seen = seen.lock().unwrap();
        let mut worst = 0.0f64;
        for (k, (_, q, _)) in seen.iter().enumerate().skip(delay) {
            for (i, v) in q.iter().enumerate() {
                worst = worst.max((v - res.q[k * n + i]).abs());
            }
        }
        if compensated {
            assert!(
                worst < 1e-9,
                "the prediction misses the true state by {worst} rad"
            );
        } else {
            assert!(
                worst > 1e-3,
                "a 25 ms old measurement should be off: {worst} rad"
            );
        }
    }
}

#[test]
fn bad_sensor_and_motor_models_are_refused() {
    let robot = Robot::paper();
    let r = reference(&robot, 10);
    let mut ol = OpenLoop::new();
    for o in [
        RunOptions {
            control_every: 0,
            ..RunOptions::new(DT, 10)
        },
        RunOptions {
            actuators: Actuators {
                response: f64::NAN,
                ..Default::default()
            },
            ..RunOptions::new(DT, 10)
        },
        RunOptions {
            sensors: Sensors {
                velocity_taps: vec![3.0],
                ..Default::default()
            },
            ..RunOptions::new(DT, 10)
        },
        RunOptions {
            compensation: Some(Compensation {
                model: Robot::paper(),
                delay: 11,
                actuators: Actuators::default(),
            }),
            ..RunOptions::new(DT, 10)
        },
    ] {
        assert!(run_closed_loop(&robot, &r, &mut ol, &o, None).is_err());
    }
}

#[test]
fn a_pulse_on_a_motor_joint_is_that_motors_torque() {
    let robot = Robot::paper();
    let steps = 200;
    let r = reference(&robot, steps);
    let nu = robot.nu();
    // Joint 2 (0-based) is the second motor; the pulse covers steps 50…69.
    let pulse = Pulse::new(&robot, 0.05, 0.02, 2, 0.8).unwrap();
    let opts = RunOptions {
        pulses: vec![pulse],
        ..RunOptions::new(DT, steps)
    };
    let pulsed = run_closed_loop(&robot, &r, &mut OpenLoop::new(), &opts, None).unwrap();
    let mut tau = r.tau().to_vec();
    for k in 50..70 {
        tau[k * nu + 1] += 0.8;
    }
    let (q, qd) = (r.q().to_vec(), r.qd().to_vec());
    let r2 = Arc::new(Reference::uniform(&robot, DT, q, qd, tau).unwrap());
    let by_motor = run_closed_loop(
        &robot,
        &r2,
        &mut OpenLoop::new(),
        &RunOptions::new(DT, steps),
        None,
    )
    .unwrap();
    for (a, b) in pulsed.q.iter().zip(&by_motor.q) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
    assert!(
        (pulsed.q[steps * 4 + 2] - r.q()[steps * 4 + 2]).abs() > 1e-3,
        "it acted"
    );
    assert!(Pulse::new(&robot, 0.0, 0.01, 4, 1.0).is_err());
    assert!(Pulse::new(&robot, 0.0, 0.0, 1, 1.0).is_err());
}

#[test]
fn a_compensation_inverts_the_known_motor_lag() {
    let robot = Robot::paper();
    let steps = 100;
    // 0.1 N·m on every motor: the inverted command (0.1/α ≈ 2 N·m) stays within the limits.
    let r = constant_torque(&robot, steps, 0.1);
    let motors = Actuators {
        lag: 0.02,
        response: 1.0,
        noise: 0.0,
    };
    let alpha = 1.0 - (-DT / motors.lag).exp();
    for every in [1usize, 4] {
        let opts = RunOptions {
            actuators: motors,
            control_every: every,
            compensation: Some(Compensation {
                model: robot.clone(),
                delay: 0,
                actuators: motors,
            }),
            ..RunOptions::new(DT, steps)
        };
        let res = run_closed_loop(&robot, &r, &mut OpenLoop::new(), &opts, None).unwrap();
        for k in 0..steps {
            // Held over `every` steps, the motors reach 0.1 N·m at the end of each hold.
            if (k + 1) % every == 0 {
                for i in 0..robot.nu() {
                    let got = res.tau[k * robot.nu() + i];
                    assert!((got - 0.1).abs() < 1e-12, "every {every}, step {k}: {got}");
                }
            }
        }
    }
    // Without the compensation the motors only approach it: 0.1·α after the first step.
    let opts = RunOptions {
        actuators: motors,
        ..RunOptions::new(DT, steps)
    };
    let res = run_closed_loop(&robot, &r, &mut OpenLoop::new(), &opts, None).unwrap();
    assert!((res.tau[0] - 0.1 * alpha).abs() < 1e-12);
}
