//! The MPC's obstacle clearance rows: without obstacles the QP and the runs are exactly the
//! plain MPC's; with a disc across the predicted path the QP keeps the clearance, checked on
//! the linear rows and on a nonlinear rollout of the QP's torques; bad settings name the field.

use std::sync::Arc;

use brachiation::control::{run_closed_loop, Controller, Push, Reference, RunOptions};
use brachiation::mpc::{Mpc, MpcConfig};
use brachiation::{rollout, Error, Obstacle, Robot};

const DT: f64 = 1e-3;

/// An exactly feasible reference of the paper's robot (RK4 under smooth torques), `steps` long.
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

/// A disc of radius `radius` ahead of the tip of `(q, qd)` (along its velocity, turned away
/// from the last link so that the tip is the link's closest point), its surface `clearance` m
/// from the tip capsule's surface (margin not included).
fn disc_ahead_of_tip(
    robot: &Robot,
    q: &[f64],
    qd: &[f64],
    radius: f64,
    clearance: f64,
) -> Obstacle {
    let j = robot.joint_positions(q).unwrap();
    let (a, b) = (j[j.len() - 2], j[j.len() - 1]);
    let l = (b[0] - a[0]).hypot(b[1] - a[1]);
    let u = [(b[0] - a[0]) / l, (b[1] - a[1]) / l];
    let v = robot.tip_velocity(q, qd).unwrap();
    let s = v[0].hypot(v[1]);
    let (vx, vy) = (v[0] / s, v[1] / s);
    let along = (vx * u[0] + vy * u[1]).min(0.0);
    let (wx, wy) = (vx - along * u[0], vy - along * u[1]);
    let w = wx.hypot(wy);
    let d = radius + robot.link_radius() + clearance;
    Obstacle::new([b[0] + d * wx / w, b[1] + d * wy / w], radius).unwrap()
}

#[test]
fn without_obstacles_the_qp_and_the_runs_are_the_plain_ones() {
    let robot = Robot::paper();
    let r = reference(&robot, 300);
    let plain = MpcConfig::paper_defaults(&robot);
    // Every clearance option changed, but no obstacle: no rows, no slack, same numbers.
    let mut other = plain.clone();
    other.clearance_margin = 0.05;
    other.slack_weight = 3.0;
    other.clearance_steps = Some(vec![1, 2, 3]);
    other.activation_distance = 1.0;
    other.max_clearance_rows = 17;
    let opts = {
        let mut o = RunOptions::new(DT, 300);
        o.pushes = vec![Push::new(&robot, 0.1, 2, [20.0, -10.0], 0.01, None).unwrap()];
        o.noise_q = 0.002;
        o.noise_qd = 0.02;
        o.seed = 3;
        o
    };
    let mut runs = Vec::new();
    for cfg in [plain, other] {
        let mut m = Mpc::new(&robot, cfg).unwrap();
        assert_eq!(m.n_variables(), 9);
        m.reset(&r).unwrap();
        let snap = m
            .qp_snapshot(0.1, &r.q()[400..404], &r.qd()[400..404])
            .unwrap();
        assert!(snap.clearance.is_empty() && snap.slack == 0.0);
        assert_eq!(snap.x.len(), 9);
        let res = run_closed_loop(&robot, &r, &mut m, &opts, None).unwrap();
        runs.push((snap, res));
    }
    assert_eq!(runs[0].0, runs[1].0);
    assert_eq!(runs[0].1.q, runs[1].1.q);
    assert_eq!(runs[0].1.tau, runs[1].1.tau);
}

#[test]
fn rows_keep_the_predicted_clearance() {
    let robot = Robot::paper();
    let (n, nu) = (robot.n(), robot.nu());
    let r = reference(&robot, 300);
    let i = 100;
    let (q, qd) = (&r.q()[i * n..(i + 1) * n], &r.qd()[i * n..(i + 1) * n]);
    let t = r.times()[i];
    // Nominal prediction = the reference (exact model, exact state): put a disc 2 mm inside
    // the margin of the tip's nominal position 20 steps ahead.
    let k_end = i + 20;
    let (qe, qde) = (
        &r.q()[k_end * n..(k_end + 1) * n],
        &r.qd()[k_end * n..(k_end + 1) * n],
    );
    let disc = disc_ahead_of_tip(&robot, qe, qde, 0.05, 0.008);
    let mut cfg = MpcConfig::paper_defaults(&robot);
    cfg.obstacles = vec![disc];
    let margin = cfg.clearance_margin;
    let mut with = Mpc::new(&robot, cfg.clone()).unwrap();
    let mut plain = Mpc::new(&robot, MpcConfig::paper_defaults(&robot)).unwrap();
    with.reset(&r).unwrap();
    plain.reset(&r).unwrap();
    let snap = with.qp_snapshot(t, q, qd).unwrap();
    let base = plain.qp_snapshot(t, q, qd).unwrap();
    assert!(snap.info.ok(), "{:?}", snap.info);
    assert!(
        !snap.clearance.is_empty(),
        "the disc is within the activation distance"
    );
    let last = snap.clearance.iter().find(|c| c.step == 20).unwrap();
    assert_eq!(last.link, n - 1);
    assert!(
        (last.nominal + 0.002).abs() < 1e-9,
        "nominal {}",
        last.nominal
    );
    // The rows hold in the QP's solution (linear prediction)…
    for c in &snap.clearance {
        let pred = c.b + c.a.iter().zip(&snap.x).map(|(a, v)| a * v).sum::<f64>();
        assert!(pred >= -snap.slack - 1e-7, "step {}: {pred}", c.step);
    }
    let rows: Vec<_> = snap
        .clearance
        .iter()
        .map(|c| (c.step, c.link, c.nominal, c.b))
        .collect();
    assert!(
        snap.slack < 1e-6,
        "feasible rows need no slack: {} {rows:?}",
        snap.slack
    );
    // …and on the model's own rollout of the QP's torques (linearisation error only), while
    // the plain MPC's torques run into the margin.
    let blocks = &cfg.blocks();
    let clearance_after = |v: &[f64]| {
        let mut tau = Vec::new();
        for (b, &len) in blocks.iter().enumerate() {
            for _ in 0..len {
                let mut ud = vec![0.0; nu];
                r.tau_at(t + (tau.len() / nu) as f64 * DT, &mut ud);
                tau.extend(
                    ud.iter()
                        .zip(&v[b * nu..(b + 1) * nu])
                        .map(|(u, dv)| u + dv),
                );
            }
        }
        let x0: Vec<f64> = q.iter().chain(qd).copied().collect();
        let xs = rollout(&robot, &x0, &tau, DT, None).unwrap();
        let qk = &xs[20 * 2 * n..20 * 2 * n + n];
        robot.clearance(qk, &[disc]).unwrap() - margin
    };
    let kept = clearance_after(&snap.x);
    let hit = clearance_after(&base.x);
    assert!(hit < -0.0015, "the plain MPC keeps the plan: {hit}");
    assert!(kept > -1e-4, "with rows: {kept}");
}

#[test]
fn clearance_settings_are_checked_by_name() {
    let robot = Robot::paper();
    let base = MpcConfig::paper_defaults(&robot);
    let disc = Obstacle::new([0.5, -0.2], 0.1).unwrap();
    type Edit = Box<dyn Fn(&mut MpcConfig)>;
    let cases: Vec<(&str, Edit)> = vec![
        ("clearance_margin", Box::new(|c| c.clearance_margin = -0.01)),
        ("slack_weight", Box::new(|c| c.slack_weight = 0.0)),
        ("slack_weight", Box::new(|c| c.slack_weight = f64::NAN)),
        (
            "activation_distance",
            Box::new(|c| c.activation_distance = 0.0),
        ),
        (
            "clearance_steps",
            Box::new(|c| c.clearance_steps = Some(vec![])),
        ),
        (
            "clearance_steps",
            Box::new(|c| c.clearance_steps = Some(vec![0, 5])),
        ),
        (
            "clearance_steps",
            Box::new(|c| c.clearance_steps = Some(vec![5, 5])),
        ),
        (
            "clearance_steps",
            Box::new(|c| c.clearance_steps = Some(vec![10, 21])),
        ),
        ("max_clearance_rows", Box::new(|c| c.max_clearance_rows = 0)),
        (
            "obstacles[1].radius",
            Box::new(move |c| {
                c.obstacles = vec![
                    disc,
                    Obstacle {
                        center: [0.0, 0.0],
                        radius: -1.0,
                    },
                ]
            }),
        ),
    ];
    for (field, edit) in cases {
        let mut cfg = base.clone();
        cfg.obstacles = vec![disc];
        edit(&mut cfg);
        match Mpc::new(&robot, cfg) {
            Err(Error::InvalidParameter { field: f, .. }) => assert_eq!(f, field),
            other => panic!("{field}: expected a parameter error, got {other:?}"),
        }
    }
    // A new horizon resets the clearance steps to its default.
    let mut cfg = base;
    cfg.set_horizon(8);
    assert_eq!(cfg.clearance_steps(), vec![2, 4, 6, 8]);
    cfg.obstacles = vec![disc];
    assert!(Mpc::new(&robot, cfg).is_ok());
}
