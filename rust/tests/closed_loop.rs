//! The resumable closed loop (`control::ClosedLoop`): pieces equal one run, the monitor fires
//! on an impulse, a switched reference is tracked in its own time, and the closed-loop
//! prediction equals the loop on the model.

use std::sync::Arc;

use brachiation::control::{
    predict_closed_loop, run_closed_loop, ClosedLoop, Controller, Monitor, MonitorSettings, Pause,
    PdFeedforward, Push, Reference, RunOptions,
};
use brachiation::integrate::{rollout, Rk4};
use brachiation::model::Robot;

/// A passive swing from the paper's start pose, as a reference of `m` steps of `dt`.
fn passive_reference(robot: &Robot, m: usize, dt: f64) -> Arc<Reference> {
    let x0 = [-2.35, 0.0, -1.55, 0.0, 0.0, 0.0, 0.0, 0.0];
    let tau = vec![0.0; m * robot.nu()];
    let xs = rollout(robot, &x0, &tau, dt, None).unwrap();
    let n = robot.n();
    let (mut q, mut qd) = (Vec::new(), Vec::new());
    for row in xs.chunks(2 * n) {
        q.extend_from_slice(&row[..n]);
        qd.extend_from_slice(&row[n..]);
    }
    Arc::new(Reference::uniform(robot, dt, q, qd, vec![0.0; (m + 1) * robot.nu()]).unwrap())
}

fn pd(robot: &Robot) -> PdFeedforward {
    PdFeedforward::new(robot, &[20.0; 3], &[1.0; 3]).unwrap()
}

#[test]
fn advancing_in_pieces_equals_one_run() {
    let robot = Robot::paper();
    let reference = passive_reference(&robot, 300, 1e-3);
    let mut opts = RunOptions::new(1e-3, 300);
    opts.noise_q = 1e-3;
    opts.noise_qd = 1e-2;
    opts.delay = 2;
    opts.seed = 7;
    opts.pushes = vec![Push::new(&robot, 0.1, 3, [5.0, 0.0], 0.01, None).unwrap()];
    let mut c1 = pd(&robot);
    let whole = run_closed_loop(&robot, &reference, &mut c1, &opts, None).unwrap();
    let mut c2 = pd(&robot);
    let mut run = ClosedLoop::new(&robot, &reference, &mut c2, &opts).unwrap();
    for until in [1, 17, 150, 151, 300] {
        assert_eq!(
            run.advance(&mut c2, None, until, None).unwrap(),
            Pause::Reached
        );
        assert_eq!(run.step_index(), until);
    }
    let pieces = run.finish();
    assert_eq!(whole.q, pieces.q);
    assert_eq!(whole.tau, pieces.tau);
    assert_eq!(whole.fallbacks, pieces.fallbacks);
}

#[test]
fn monitor_fires_on_the_push_and_not_before() {
    let robot = Robot::paper();
    let reference = passive_reference(&robot, 400, 1e-3);
    let mut opts = RunOptions::new(1e-3, 400);
    opts.pushes = vec![Push::new(&robot, 0.2, 3, [0.0, 400.0], 0.001, None).unwrap()];
    let mut c = pd(&robot);
    let mut run = ClosedLoop::new(&robot, &reference, &mut c, &opts).unwrap();
    let mut mon = Monitor::new(&robot, MonitorSettings::default()).unwrap();
    match run.advance(&mut c, None, 400, Some(&mut mon)).unwrap() {
        Pause::Event(tr) => {
            assert_eq!(tr.reason, "rate_jump", "{tr:?}");
            assert!((0.2..0.205).contains(&tr.t_detect), "{tr:?}");
            assert!((tr.t - tr.t_detect - 0.01).abs() < 1e-9, "{tr:?}");
            assert_eq!(run.step_index(), (tr.t / 1e-3).round() as usize + 1);
        }
        p => panic!("expected an event, got {p:?}"),
    }
    // The run goes on after the event.
    assert_eq!(
        run.advance(&mut c, None, 400, None).unwrap(),
        Pause::Reached
    );
}

#[test]
fn switching_reference_tracks_it_in_its_own_time() {
    let robot = Robot::paper();
    let dt = 1e-3;
    let reference = passive_reference(&robot, 200, dt);
    let mut c = pd(&robot);
    let mut run = ClosedLoop::new(&robot, &reference, &mut c, &RunOptions::new(dt, 200)).unwrap();
    run.advance(&mut c, None, 100, None).unwrap();
    // The same passive swing, restarted from the state at 0.1 s: its time 0 is run time 0.1.
    let x = run.last_measurement().to_vec();
    let n = robot.n();
    let tail = rollout(
        &robot,
        &{
            let mut x1 = x.clone();
            Rk4::new(&robot)
                .step(&robot, &mut x1, &[0.0; 3], None, dt)
                .unwrap();
            x1
        },
        &vec![0.0; 100 * 3],
        dt,
        None,
    )
    .unwrap();
    let (mut q, mut qd) = (Vec::new(), Vec::new());
    for row in tail.chunks(2 * n) {
        q.extend_from_slice(&row[..n]);
        qd.extend_from_slice(&row[n..]);
    }
    let r2 = Arc::new(Reference::uniform(&robot, dt, q, qd, vec![0.0; 101 * 3]).unwrap());
    assert!(
        run.switch_reference(&r2, 0.2, &mut c).is_err(),
        "origin after now"
    );
    run.switch_reference(&r2, 0.1, &mut c).unwrap();
    run.advance(&mut c, None, 200, None).unwrap();
    let res = run.finish();
    // A passive reference tracked from its own start: the PD adds nothing.
    let k = 150;
    for i in 0..n {
        assert!((res.q[k * n + i] - res.q_ref[k * n + i]).abs() < 1e-9);
    }
}

#[test]
fn prediction_equals_the_loop_on_the_model() {
    let robot = Robot::paper();
    let dt = 1e-3;
    let reference = passive_reference(&robot, 300, dt);
    let mut c = pd(&robot);
    let x0 = [-2.3, 0.05, -1.5, 0.1, 0.2, 0.0, -0.3, 0.1];
    let x = predict_closed_loop(&robot, &c, &reference, 0.0, &x0, 0.05, dt, 40).unwrap();
    // The same by hand.
    let mut y = x0.to_vec();
    let mut tau = [0.0; 3];
    let mut rk4 = Rk4::new(&robot);
    c.reset(&reference).unwrap();
    for k in 0..40 {
        c.step(0.05 + k as f64 * dt, &y[..4], &y[4..], &mut tau)
            .unwrap();
        rk4.step(&robot, &mut y, &tau, None, dt).unwrap();
    }
    for i in 0..8 {
        assert!((x[i] - y[i]).abs() < 1e-12);
    }
    assert!(predict_closed_loop(&robot, &c, &reference, 0.0, &x0[..3], 0.0, dt, 1).is_err());
}
