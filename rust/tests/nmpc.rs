//! The nonlinear MPC (`control::Nmpc`): it tracks an exact plan onto the bar, re-plans from a
//! push that the linear MPC alone does not recover from, keeps its update period, and refuses
//! bad settings by name.

use std::sync::Arc;

use brachiation::control::{
    run_closed_loop, Controller, Nmpc, NmpcConfig, Push, Reference, RunOptions,
};
use brachiation::mpc::{Mpc, MpcConfig};
use brachiation::ocp::{Solver, SolverSettings, SwingProblem};
use brachiation::Robot;

const Q0: [f64; 4] = [-2.35, 0.0, -1.55, 0.0];
const TARGET: [f64; 2] = [0.8, 0.0];

/// The paper's swing, free time, by the Rust solver, as a 1 ms reference.
fn paper_plan(robot: &Robot) -> Arc<Reference> {
    let mut x0 = Q0.to_vec();
    x0.extend([0.0; 4]);
    let p = SwingProblem::new(robot, &x0, TARGET, 40, 1.1).with_free_time(0.8, 1.6);
    let sol = Solver::new()
        .solve(&p, None, &SolverSettings::default())
        .unwrap();
    let h = sol.t / 40.0;
    Arc::new(Reference::from_knots(robot, &sol.xs, &sol.us, h, 1e-3).unwrap())
}

/// Tip error (m) at the reference's end and at the run's end.
fn tip_error(robot: &Robot, run: &brachiation::control::RunResult, k: usize) -> f64 {
    let n = robot.n();
    let tip = robot.tip(&run.q[k * n..(k + 1) * n]).unwrap();
    (tip[0] - TARGET[0]).hypot(tip[1] - TARGET[1])
}

fn run(
    robot: &Robot,
    reference: &Arc<Reference>,
    c: &mut dyn Controller,
    pushes: Vec<Push>,
) -> brachiation::control::RunResult {
    let steps = (reference.duration() / 1e-3).round() as usize + 200;
    let mut opts = RunOptions::new(1e-3, steps);
    opts.pushes = pushes;
    run_closed_loop(robot, reference, c, &opts, None).unwrap()
}

#[test]
fn nominal_swing_lands_on_the_bar_with_an_update_every_period() {
    let robot = Robot::paper();
    let reference = paper_plan(&robot);
    let mut nmpc = Nmpc::new(&robot, NmpcConfig::new(TARGET)).unwrap();
    let out = run(&robot, &reference, &mut nmpc, vec![]);
    let end = (reference.duration() / 1e-3).round() as usize;
    let err = tip_error(&robot, &out, end);
    let ups = nmpc.updates();
    // Updates every period from 0 until less than `min_remaining` of the NMPC's own swing
    // (its last solution's end) is left.
    let (t0, h, _, us) = nmpc.solution();
    let own_end = t0 + h * (us.len() / robot.nu()) as f64;
    let expected = ((own_end - NmpcConfig::MIN_REMAINING) / NmpcConfig::PERIOD).ceil();
    let mut walls: Vec<f64> = ups.iter().map(|u| u.wall).collect();
    walls.sort_by(f64::total_cmp);
    println!(
        "nominal: tip error {:.3} mm at T, {} updates, wall median {:.3} ms, max {:.3} ms",
        err * 1e3,
        ups.len(),
        walls[walls.len() / 2] * 1e3,
        walls[walls.len() - 1] * 1e3
    );
    assert!(err < 1e-3, "tip error {err} m at T");
    assert!(
        (ups.len() as f64 - expected).abs() <= 1.0,
        "{} updates, {expected} expected (swing ends at {own_end} s)",
        ups.len()
    );
    assert!(ups.iter().all(|u| u.adopted));
    for w in ups.windows(2) {
        assert!(
            (w[1].t - w[0].t - NmpcConfig::PERIOD).abs() < 1.5e-3,
            "{:?}",
            w
        );
    }
}

#[test]
fn a_push_the_linear_mpc_does_not_recover_from_is_replanned_onto_the_bar() {
    let robot = Robot::paper();
    let reference = paper_plan(&robot);
    let push = || vec![Push::new(&robot, 0.45, 3, [-120.0, 0.0], 0.02, None).unwrap()];
    let mut mpc = Mpc::new(&robot, MpcConfig::default()).unwrap();
    let lin = run(&robot, &reference, &mut mpc, push());
    let mut nmpc = Nmpc::new(&robot, NmpcConfig::new(TARGET)).unwrap();
    let non = run(&robot, &reference, &mut nmpc, push());
    // The linear MPC at the plan's end; the NMPC's swing time is its own: its closest approach
    // from 0.1 s before the plan's end on.
    let end = (reference.duration() / 1e-3).round() as usize;
    let e_lin = tip_error(&robot, &lin, end);
    let best = (end - 100..lin.t.len())
        .map(|k| tip_error(&robot, &non, k))
        .fold(f64::INFINITY, f64::min);
    println!(
        "push: linear MPC misses by {:.1} mm at T, NMPC comes within {:.2} mm",
        e_lin * 1e3,
        best * 1e3
    );
    assert!(
        e_lin > 0.01,
        "the push must defeat the linear MPC: {e_lin} m"
    );
    assert!(best < 2e-3, "NMPC tip error {best} m");
}

#[test]
fn bad_settings_are_refused_by_name() {
    let robot = Robot::paper();
    type Edit = Box<dyn Fn(&mut NmpcConfig)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("period", Box::new(|c| c.period = 0.0)),
        ("period", Box::new(|c| c.period = 1e-4)),
        ("iterations", Box::new(|c| c.iterations = 0)),
        ("knot_step", Box::new(|c| c.knot_step = f64::NAN)),
        ("torque_headroom", Box::new(|c| c.torque_headroom = 1.5)),
        ("target", Box::new(|c| c.target = [5.0, 0.0])),
        ("R1", Box::new(|c| c.r1 = Some(vec![0.0; 9]))),
        ("margin", Box::new(|c| c.margin = -1.0)),
    ];
    for (name, f) in cases {
        let mut cfg = NmpcConfig::new(TARGET);
        f(&mut cfg);
        let e = Nmpc::new(&robot, cfg).unwrap_err().to_string();
        assert!(e.contains(name), "{name}: {e}");
    }
    let mut c = Nmpc::new(&robot, NmpcConfig::new(TARGET)).unwrap();
    let mut tau = [0.0; 3];
    let e = c
        .step(0.0, &Q0, &[0.0; 4], &mut tau)
        .unwrap_err()
        .to_string();
    assert!(e.contains("reset"), "{e}");
}
