//! The MPC, the baselines and the closed-loop runner against independent computations.
//!
//! The condensed QP is compared with a direct rollout of the linear prediction model; its
//! solution with the KKT conditions and with random feasible points; closed-loop runs with
//! replays through `rollout`, the work–energy theorem and the impulse–momentum theorem.

use std::sync::Arc;

use brachiation::control::{
    run_closed_loop, Controller, OpenLoop, PdFeedforward, Push, Reference, RunOptions, Tvlqr,
    TvlqrConfig,
};
use brachiation::linear::{Discretization, Discretizer};
use brachiation::mpc::{LinearizeAbout, Mpc, MpcConfig, Prediction, Weight};
use brachiation::{rollout, Error, Robot};
use nalgebra::{DMatrix, DVector};

const DT: f64 = 1e-3;

/// The paper's robot and an exactly feasible reference of `steps` steps for it.
fn paper_reference(steps: usize) -> (Robot, Arc<Reference>) {
    let robot = Robot::paper();
    let r = consistent_reference(&robot, steps);
    (robot, r)
}

/// A physically consistent reference: RK4 at 1 ms under smooth torques from the paper's start
/// pose, `steps` steps (the final torque row repeats the last one).
fn consistent_reference(robot: &Robot, steps: usize) -> Arc<Reference> {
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
    if n > 2 {
        x0[2] = -1.55;
    }
    let xs = rollout(robot, &x0, &tau[..steps * nu], DT, None).unwrap();
    let (mut q, mut qd) = (Vec::new(), Vec::new());
    for row in xs.chunks(2 * n) {
        q.extend_from_slice(&row[..n]);
        qd.extend_from_slice(&row[n..]);
    }
    Arc::new(Reference::uniform(robot, DT, q, qd, tau).unwrap())
}

fn row(v: &[f64], i: usize, w: usize) -> &[f64] {
    &v[i * w..(i + 1) * w]
}

/// `J` of the MPC by rolling the prediction out step by step (independent of the condensing
/// recursions), for the per-step torque deviations `dev` from the plan (`u = u_d + dev`).
#[allow(clippy::too_many_arguments)]
fn direct_cost(
    robot: &Robot,
    cfg: &MpcConfig,
    r: &Reference,
    t: f64,
    q: &[f64],
    qd: &[f64],
    u_star: &[f64],
    dev: &[Vec<f64>],
) -> f64 {
    let (n, nu) = (robot.n(), robot.nu());
    let nx = 2 * n;
    let weights = cfg.weights(robot).unwrap();
    let steps = dev.len();
    let (a, b) = robot.linearize(q, qd, u_star).unwrap();
    let qdd = robot.forward_dynamics(q, qd, u_star).unwrap();
    let mut f0 = DVector::zeros(nx);
    for i in 0..n {
        f0[i] = qd[i];
        f0[n + i] = qdd[i];
    }
    let mut d = Discretizer::new(nx);
    d.run(&a, cfg.dt, cfg.discretization);
    let j = robot.tip_jacobian(q).unwrap();
    let tip = robot.tip(q).unwrap();
    // Shrinking horizon at the end of the swing: no joint-state cost past T (the tip cost only
    // if the reference's tip rests at its end), torque held at T's.
    let t_end = r.duration();
    let mut ud = vec![vec![0.0; nu]; steps];
    for (k, row) in ud.iter_mut().enumerate() {
        r.tau_at((t + k as f64 * cfg.dt).min(t_end), row);
    }
    // Nominal: x* held (linear, with the affine term) or the model's RK4 under u_d.
    let x_star: Vec<f64> = q.iter().chain(qd).copied().collect();
    let nominal = match cfg.prediction {
        Prediction::Linear => vec![x_star.clone(); steps],
        Prediction::Nonlinear => {
            let flat: Vec<f64> = ud.iter().flatten().copied().collect();
            let xs = rollout(robot, &x_star, &flat, cfg.dt, None).unwrap();
            xs.chunks(nx).skip(1).map(|c| c.to_vec()).collect()
        }
    };
    let mut dx = DVector::zeros(nx);
    let mut cost = 0.0;
    let (mut xq, mut xv) = (vec![0.0; n], vec![0.0; n]);
    for (k, vk) in dev.iter().enumerate() {
        match cfg.prediction {
            Prediction::Linear => {
                let du = DVector::from_iterator(nu, (0..nu).map(|i| ud[k][i] + vk[i] - u_star[i]));
                dx = &d.phi * &dx + &d.gamma * (&b * &du + &f0);
            }
            Prediction::Nonlinear => {
                let du = DVector::from_column_slice(vk);
                dx = &d.phi * &dx + &d.gamma * (&b * &du);
            }
        }
        let tj = t + (k + 1) as f64 * cfg.dt;
        let eu = DVector::from_column_slice(vk);
        cost += (eu.transpose() * &weights.2 * &eu)[0];
        let past_end = tj > t_end + 1e-12;
        if past_end && !r.tip_rests_at_end() {
            continue;
        }
        let xb = &nominal[k];
        if !past_end {
            r.state_at(tj, &mut xq, &mut xv);
            let mut ex = DVector::zeros(nx);
            for i in 0..n {
                ex[i] = xb[i] + dx[i] - xq[i];
                ex[n + i] = xb[n + i] + dx[n + i] - xv[i];
            }
            cost += (ex.transpose() * &weights.0 * &ex)[0];
        }
        let yb = match cfg.prediction {
            Prediction::Linear => tip,
            Prediction::Nonlinear => robot.tip(&xb[..n]).unwrap(),
        };
        let yd = r.tip_at(tj);
        let jy = &j * dx.rows(0, n).into_owned();
        let ey = DVector::from_vec(vec![yb[0] + jy[0] - yd[0], yb[1] + jy[1] - yd[1]]);
        cost += (ey.transpose() * &weights.1 * &ey)[0];
    }
    cost
}

fn expand(v: &[f64], blocks: &[usize], nu: usize) -> Vec<Vec<f64>> {
    let mut u = Vec::new();
    for (b, &len) in blocks.iter().enumerate() {
        for _ in 0..len {
            u.push(v[b * nu..(b + 1) * nu].to_vec());
        }
    }
    u
}

/// Deterministic pseudo-random numbers in [−1, 1] (no RNG crate needed here).
fn noise(i: usize) -> f64 {
    ((i as f64 * 12.9898).sin() * 43758.5453).fract() * 2.0 - 1.0
}

/// The robot hanging still (q1 = −π/2, the rest 0, no torque) for `steps` steps: an
/// equilibrium, whose tip rests at its end.
fn rest_reference(robot: &Robot, steps: usize) -> Arc<Reference> {
    let (n, nu) = (robot.n(), robot.nu());
    let mut pose = vec![0.0; n];
    pose[0] = -std::f64::consts::FRAC_PI_2;
    let q = pose.repeat(steps + 1);
    let qd = vec![0.0; (steps + 1) * n];
    let tau = vec![0.0; (steps + 1) * nu];
    Arc::new(Reference::uniform(robot, DT, q, qd, tau).unwrap())
}

#[test]
fn only_a_reference_ending_at_rest_holds_its_tip() {
    let robot = Robot::paper();
    assert!(!consistent_reference(&robot, 400).tip_rests_at_end());
    assert!(rest_reference(&robot, 400).tip_rests_at_end());
}

#[test]
fn condensed_qp_equals_the_direct_rollout_cost() {
    let robot = Robot::paper();
    for r in [
        consistent_reference(&robot, 400),
        rest_reference(&robot, 400),
    ] {
        condensed_matches_direct(&robot, &r);
    }
}

fn condensed_matches_direct(robot: &Robot, r: &Arc<Reference>) {
    let nu = robot.nu();
    for blocks in [vec![1, 3, 4], vec![2, 6], vec![8], vec![1; 8], vec![3, 5]] {
        for (disc, pred) in [
            (Discretization::Exact, Prediction::Nonlinear),
            (Discretization::Exact, Prediction::Linear),
            (Discretization::Euler, Prediction::Linear),
            (Discretization::Euler, Prediction::Nonlinear),
        ] {
            let mut cfg = MpcConfig::paper_defaults(robot);
            cfg.prediction = pred;
            cfg.horizon = 8;
            cfg.dt = 2e-3;
            cfg.blocks = Some(blocks.clone());
            cfg.discretization = disc;
            let mut m = Mpc::new(robot, cfg.clone()).unwrap();
            m.reset(r).unwrap();
            let mut u_star = vec![0.0; nu];
            r.tau_at(0.0, &mut u_star);
            // Snapshots in a row (the second must not see the first's buffers), the last one
            // with the horizon reaching past the end of the reference.
            for (s, i) in [(0usize, 100usize), (1, 250), (2, 395)] {
                let n = robot.n();
                let q: Vec<f64> = row(r.q(), i, n)
                    .iter()
                    .enumerate()
                    .map(|(k, v)| v + 0.02 * noise(10 * s + k))
                    .collect();
                let qd: Vec<f64> = row(r.qd(), i, n)
                    .iter()
                    .enumerate()
                    .map(|(k, v)| v + 0.1 * noise(10 * s + k + 5))
                    .collect();
                let t = r.times()[i];
                let snap = m.qp_snapshot(t, &q, &qd).unwrap();
                let nv = blocks.len() * nu;
                assert_eq!(snap.p.shape(), (nv, nv));
                let cost = |v: &[f64]| {
                    direct_cost(robot, &cfg, r, t, &q, &qd, &u_star, &expand(v, &blocks, nu))
                };
                let j0 = cost(&vec![0.0; nv]);
                for trial in 0..4 {
                    let v: Vec<f64> = (0..nv).map(|k| 3.0 * noise(100 * trial + k + 7)).collect();
                    let jv = cost(&v);
                    let vv = DVector::from_vec(v.clone());
                    let quad = 0.5 * (vv.transpose() * &snap.p * &vv)[0]
                        + snap.q.iter().zip(&v).map(|(a, b)| a * b).sum::<f64>();
                    let scale = jv.abs().max(j0.abs()).max(1.0);
                    assert!(
                        ((jv - j0) - quad).abs() < 1e-9 * scale,
                        "blocks {blocks:?} {disc:?} {pred:?}: direct ΔJ = {}, condensed = {quad}",
                        jv - j0
                    );
                }
            }
        }
    }
}

#[test]
fn qp_solution_satisfies_kkt_with_active_bounds() {
    let (robot, r) = paper_reference(400);
    let mut m = Mpc::new(&robot, MpcConfig::paper_defaults(&robot)).unwrap();
    m.reset(&r).unwrap();
    let n = robot.n();
    let lim = robot.torque_limits()[0];
    let mut active_seen = 0;
    for (case, off) in [0.0, 0.05, 0.3].into_iter().enumerate() {
        let i = 200;
        let mut q = row(r.q(), i, n).to_vec();
        q[1] += off;
        q[2] -= off;
        let qd = row(r.qd(), i, n).to_vec();
        let s = m.qp_snapshot(r.times()[i], &q, &qd).unwrap();
        assert!(s.info.ok(), "case {case}: {:?}", s.info.status);
        let nv = s.x.len();
        let x = DVector::from_vec(s.x.clone());
        let grad = &s.p * &x + DVector::from_vec(s.q.clone());
        let scale = grad.amax().max(s.p.amax()).max(1.0);
        for k in 0..nv {
            // Stationarity: P x + q + z_u − z_l = 0.
            let st = grad[k] + s.z_upper[k] - s.z_lower[k];
            assert!(st.abs() < 1e-5 * scale, "case {case}: stationarity {st}");
            // Primal and dual feasibility, complementarity.
            assert!(s.x[k] <= s.ub[k] + 1e-6 && s.x[k] >= s.lb[k] - 1e-6);
            assert!(s.z_upper[k] >= -1e-9 && s.z_lower[k] >= -1e-9);
            assert!((s.z_upper[k] * (s.ub[k] - s.x[k])).abs() < 1e-5 * scale);
            assert!((s.z_lower[k] * (s.x[k] - s.lb[k])).abs() < 1e-5 * scale);
            // The torque bounds hold at every step of the block, so lb < 0 < ub here.
            assert!(s.lb[k] < 0.0 && s.ub[k] > 0.0 && s.ub[k] - s.lb[k] <= 2.0 * lim + 1e-12);
            if (s.x[k] - s.ub[k]).abs() < 1e-4 || (s.x[k] - s.lb[k]).abs() < 1e-4 {
                active_seen += 1;
            }
        }
        // Optimality against random feasible points (convexity makes KKT sufficient; this
        // checks it independently).
        let f = |v: &DVector<f64>| {
            0.5 * (v.transpose() * &s.p * v)[0]
                + s.q.iter().zip(v.iter()).map(|(a, b)| a * b).sum::<f64>()
        };
        let fx = f(&x);
        for trial in 0..200 {
            let y = DVector::from_iterator(
                nv,
                (0..nv).map(|k| (s.x[k] + 0.5 * noise(trial * 31 + k)).clamp(s.lb[k], s.ub[k])),
            );
            assert!(
                f(&y) >= fx - 1e-6 * fx.abs().max(1.0),
                "case {case}: a better point"
            );
        }
    }
    assert!(
        active_seen > 0,
        "the large offset should saturate some torque"
    );
}

#[test]
fn perfect_model_reproduces_a_consistent_reference() {
    let steps = 800;
    let (robot, r) = paper_reference(steps);
    let n = robot.n();
    for (name, mut c) in [
        (
            "mpc",
            Box::new(Mpc::new(&robot, MpcConfig::paper_defaults(&robot)).unwrap())
                as Box<dyn Controller>,
        ),
        (
            "tvlqr",
            Box::new(Tvlqr::new(&robot, TvlqrConfig::defaults(&robot)).unwrap()),
        ),
    ] {
        let res =
            run_closed_loop(&robot, &r, c.as_mut(), &RunOptions::new(DT, steps), None).unwrap();
        assert_eq!(res.fallbacks, 0, "{name}");
        let mut worst_q: f64 = 0.0;
        let mut worst_tip: f64 = 0.0;
        for k in 0..=steps {
            for i in 0..n {
                worst_q = worst_q.max((res.q[k * n + i] - res.q_ref[k * n + i]).abs());
            }
            for a in 0..2 {
                worst_tip = worst_tip.max((res.tip[2 * k + a] - res.tip_ref[2 * k + a]).abs());
            }
        }
        // Only rounding separates the prediction from the plant here.
        assert!(worst_q < 1e-8, "{name}: joint error {worst_q} rad");
        assert!(worst_tip < 1e-8, "{name}: tip error {worst_tip} m");
    }
}

#[test]
fn open_loop_and_pd_replay_the_reference_exactly() {
    // tau[k] is held over [t_k, t_{k+1}): with the same RK4 the replay is the reference, bit for
    // bit, and PD sees zero error so it adds nothing.
    let steps = 300;
    let (robot, r) = paper_reference(steps);
    let mut ol = OpenLoop::new();
    let mut pd = PdFeedforward::new(&robot, &[30.0], &[3.0]).unwrap();
    for c in [&mut ol as &mut dyn Controller, &mut pd] {
        let res = run_closed_loop(&robot, &r, c, &RunOptions::new(DT, steps), None).unwrap();
        assert_eq!(res.q, r.q()[..res.q.len()].to_vec());
        assert_eq!(res.tau, r.tau()[..steps * robot.nu()].to_vec());
    }
}

#[test]
fn runs_are_physically_consistent() {
    let robot = Robot::paper();
    // A different plant, so that the MPC works hard.
    let plant = Robot::new(
        robot.lengths().to_vec(),
        robot.masses().iter().map(|m| m * 1.08).collect(),
        robot.coms().iter().map(|c| c[0] * 0.95).collect(),
        robot.inertias().to_vec(),
        0.02,
    )
    .unwrap();
    let steps = 600;
    let r = consistent_reference(&robot, steps);
    let mut m = Mpc::new(&robot, MpcConfig::paper_defaults(&robot)).unwrap();
    let res = run_closed_loop(&plant, &r, &mut m, &RunOptions::new(DT, steps), None).unwrap();
    let n = plant.n();
    // Replaying the applied torques through the plain rollout reproduces the states.
    let x0: Vec<f64> = res.q[..n].iter().chain(&res.qd[..n]).copied().collect();
    let xs = rollout(&plant, &x0, &res.tau, DT, None).unwrap();
    for k in 0..=steps {
        for i in 0..n {
            assert_eq!(xs[k * 2 * n + i], res.q[k * n + i]);
            assert_eq!(xs[k * 2 * n + n + i], res.qd[k * n + i]);
        }
    }
    // Work–energy: the actuator work equals the change of mechanical energy (RK4 error only).
    let e = |k: usize| {
        let (kin, pot) = plant
            .energy(&res.q[k * n..(k + 1) * n], &res.qd[k * n..(k + 1) * n])
            .unwrap();
        kin + pot
    };
    let de = e(steps) - e(0);
    assert!(
        (res.energy() - de).abs() < 1e-6,
        "work {} vs ΔE {de}",
        res.energy()
    );
    assert!(res.energy_abs() >= res.energy().abs());
    assert!(res.tau.iter().all(|u| u.abs() <= plant.torque_limits()[0]));
}

#[test]
fn a_push_delivers_its_impulse() {
    let steps = 400;
    let (robot, r) = paper_reference(steps);
    let n = robot.n();
    // 2 ms starting half-way into a step: overlaps of ½, 1, 1, ½ … exactly 2 ms in total.
    let (t0, d, f) = (0.2005, 0.002, [30.0, -20.0]);
    for link in 0..n {
        let push = Push::new(&robot, t0, link, f, d, None).unwrap();
        let mut opts = RunOptions::new(DT, steps);
        let free = run_closed_loop(&robot, &r, &mut OpenLoop::new(), &opts, None).unwrap();
        opts.pushes = vec![push];
        let hit = run_closed_loop(&robot, &r, &mut OpenLoop::new(), &opts, None).unwrap();
        let k0 = 200;
        let k1 = 203; // first sample after the push window
        assert_eq!(free.q[..k0 * n], hit.q[..k0 * n]);
        let q1 = &hit.q[k1 * n..(k1 + 1) * n];
        let mm = robot.mass_matrix(q1).unwrap();
        let dv =
            DVector::from_iterator(n, (0..n).map(|i| hit.qd[k1 * n + i] - free.qd[k1 * n + i]));
        let dp = &mm * dv;
        let jt = robot
            .generalized_force(
                &hit.q[k0 * n..(k0 + 1) * n],
                link,
                robot.coms()[link][0],
                [f[0] * d, f[1] * d],
            )
            .unwrap();
        let err = (&dp - &jt).amax();
        assert!(
            err < 0.05 * jt.amax(),
            "link {link}: Δp = {dp}, Jᵀ·F·d = {jt}"
        );
    }
}

#[test]
fn noise_and_delay_are_seeded_and_exact() {
    let steps = 200;
    let (robot, r) = paper_reference(steps);
    let cfg = MpcConfig::paper_defaults(&robot);
    let run = |noise: f64, delay: usize, seed: u64| {
        let mut m = Mpc::new(&robot, cfg.clone()).unwrap();
        let mut o = RunOptions::new(DT, steps);
        o.noise_q = noise;
        o.noise_qd = 10.0 * noise;
        o.delay = delay;
        o.seed = seed;
        run_closed_loop(&robot, &r, &mut m, &o, None).unwrap()
    };
    let a = run(1e-3, 0, 7);
    let b = run(1e-3, 0, 7);
    let c = run(1e-3, 0, 8);
    assert_eq!(a.q, b.q);
    assert_ne!(a.q, c.q);
    assert_eq!(run(0.0, 0, 1).q, run(0.0, 0, 2).q);
    // With a delay of d steps, the controller saw the state d steps back: stepping a fresh
    // controller through the recorded states reproduces the recorded torques.
    for delay in [0usize, 1, 3] {
        let res = run(0.0, delay, 0);
        let mut m = Mpc::new(&robot, cfg.clone()).unwrap();
        m.reset(&r).unwrap();
        let n = robot.n();
        let mut tau = vec![0.0; robot.nu()];
        for k in 0..steps {
            let s = k.saturating_sub(delay);
            m.step(
                k as f64 * DT,
                &res.q[s * n..(s + 1) * n],
                &res.qd[s * n..(s + 1) * n],
                &mut tau,
            )
            .unwrap();
            assert_eq!(
                tau[..],
                res.tau[k * 3..(k + 1) * 3],
                "delay {delay}, step {k}"
            );
        }
    }
}

#[test]
fn failures_fall_back_and_are_counted() {
    let steps = 50;
    let (robot, r) = paper_reference(steps);
    let mut cfg = MpcConfig::paper_defaults(&robot);
    cfg.qp.max_iter = 1;
    let mut m = Mpc::new(&robot, cfg).unwrap();
    let res = run_closed_loop(&robot, &r, &mut m, &RunOptions::new(DT, steps), None).unwrap();
    assert_eq!(res.steps(), steps);
    assert_eq!(
        res.fallbacks, steps,
        "one interior-point iteration cannot converge"
    );
    assert!(res.status().contains("fell back"), "{}", res.status());
    // The fallback is the saturated reference torque.
    assert_eq!(res.tau, res.tau_ref);

    let mut m = Mpc::new(&robot, MpcConfig::paper_defaults(&robot)).unwrap();
    m.reset(&r).unwrap();
    let mut tau = vec![0.0; 3];
    let info = m
        .step(0.01, &[f64::NAN, 0.0, 0.0, 0.0], &[0.0; 4], &mut tau)
        .unwrap();
    assert!(info.fallback);
    let mut want = vec![0.0; 3];
    r.tau_at(0.01, &mut want);
    assert_eq!(tau, want);
    let mut t = Tvlqr::new(&robot, TvlqrConfig::defaults(&robot)).unwrap();
    t.reset(&r).unwrap();
    assert!(
        t.step(0.01, &[0.0; 4], &[f64::INFINITY; 4], &mut tau)
            .unwrap()
            .fallback
    );
}

#[test]
fn bad_arguments_are_errors_not_panics() {
    let robot = Robot::paper();
    let base = MpcConfig::paper_defaults(&robot);
    // Each edit of the defaults must be rejected with an error naming the field.
    type Edit = fn(&mut MpcConfig);
    let cases: [(&str, Edit); 7] = [
        ("horizon", |c| c.horizon = 0),
        ("horizon", |c| {
            c.horizon = 1 << 40;
            c.blocks = Some(vec![1 << 40]);
        }),
        ("blocks", |c| c.blocks = Some(vec![5, 5])),
        ("blocks", |c| c.blocks = Some(vec![0, 20])),
        ("dt", |c| c.dt = -1e-3),
        ("Q", |c| {
            let mut q = DMatrix::identity(8, 8);
            q[(3, 3)] = -1.0;
            c.q = Some(Weight::Matrix(q));
        }),
        ("W", |c| {
            c.w = Some(Weight::Matrix(DMatrix::from_row_slice(
                2,
                2,
                &[1.0, 2.0, 0.0, 1.0],
            )));
        }),
    ];
    for (field, edit) in cases {
        let mut c = base.clone();
        edit(&mut c);
        let e = Mpc::new(&robot, c).unwrap_err().to_string();
        assert!(e.contains(field), "{field}: {e}");
    }
    // A new horizon re-blocks in the core, so the defaults stay valid.
    let mut c = base.clone();
    c.set_horizon(7);
    assert_eq!(c.blocks().iter().sum::<usize>(), 7);
    assert!(Mpc::new(&robot, c).is_ok());
    let mut c = base.clone();
    c.r = Some(Weight::Matrix(DMatrix::identity(2, 2)));
    assert!(matches!(Mpc::new(&robot, c), Err(Error::Shape { .. })));
    let mut c = base.clone();
    c.q = Some(Weight::Scalar(f64::NAN));
    assert!(matches!(Mpc::new(&robot, c), Err(Error::NonFinite { .. })));
    let mut t = TvlqrConfig::defaults(&robot);
    t.r = Some(Weight::Matrix(DMatrix::zeros(3, 3)));
    assert!(Tvlqr::new(&robot, t).unwrap_err().to_string().contains('R'));
    assert!(PdFeedforward::new(&robot, &[1.0, 2.0], &[1.0]).is_err());
    assert!(PdFeedforward::new(&robot, &[-1.0], &[1.0]).is_err());

    // A reference for another robot, stepping before reset, wrong lengths.
    let three = Robot::new(
        vec![0.3; 3],
        vec![0.5; 3],
        vec![0.15; 3],
        vec![0.01; 3],
        0.02,
    )
    .unwrap();
    let r3 = consistent_reference(&three, 10);
    let mut m = Mpc::new(&robot, base.clone()).unwrap();
    assert!(m.reset(&r3).unwrap_err().to_string().contains("plan"));
    let mut tau = vec![0.0; 3];
    assert!(m.step(0.0, &[0.0; 4], &[0.0; 4], &mut tau).is_err());
    let r4 = consistent_reference(&robot, 10);
    m.reset(&r4).unwrap();
    assert!(matches!(
        m.step(0.0, &[0.0; 3], &[0.0; 4], &mut tau),
        Err(Error::Shape { .. })
    ));
    assert!(matches!(
        m.step(0.0, &[0.0; 4], &[0.0; 4], &mut [0.0; 2]),
        Err(Error::Shape { .. })
    ));

    // Runner options and pushes.
    assert!(Push::new(&robot, 0.1, 4, [1.0, 0.0], 0.01, None).is_err());
    assert!(Push::new(&robot, 0.1, 1, [1.0, 0.0], 0.0, None).is_err());
    assert!(Push::new(&robot, 0.1, 1, [1.0, 0.0], 0.01, Some(0.5)).is_err());
    assert!(Push::new(&robot, -0.1, 1, [1.0, 0.0], 0.01, None).is_err());
    assert!(Push::new(&robot, 0.1, 1, [f64::NAN, 0.0], 0.01, None).is_err());
    let mut ol = OpenLoop::new();
    for o in [
        RunOptions::new(0.0, 10),
        RunOptions::new(DT, 0),
        RunOptions {
            noise_q: -1.0,
            ..RunOptions::new(DT, 10)
        },
        RunOptions {
            delay: 11,
            ..RunOptions::new(DT, 10)
        },
        RunOptions::new(DT, 1 << 40),
    ] {
        assert!(run_closed_loop(&robot, &r4, &mut ol, &o, None).is_err());
    }
    assert!(run_closed_loop(&three, &r4, &mut ol, &RunOptions::new(DT, 5), None).is_err());
    let mut lin = base;
    lin.linearize_about = LinearizeAbout::Reference;
    assert!(Mpc::new(&robot, lin).is_ok());
}

#[test]
fn tvlqr_and_mpc_reject_a_push_that_open_loop_does_not() {
    let steps = 700;
    let (robot, r) = paper_reference(steps);
    let push = Push::new(&robot, 0.3, 2, [0.0, 40.0], 0.01, None).unwrap();
    let opts = RunOptions {
        pushes: vec![push],
        ..RunOptions::new(DT, steps)
    };
    // Tip errors 0.2 s after the push and at the end.
    let tip_errors = |c: &mut dyn Controller| {
        let res = run_closed_loop(&robot, &r, c, &opts, None).unwrap();
        let e = |k: usize| {
            ((res.tip[2 * k] - res.tip_ref[2 * k]).powi(2)
                + (res.tip[2 * k + 1] - res.tip_ref[2 * k + 1]).powi(2))
            .sqrt()
        };
        (e(500), e(res.steps()))
    };
    let ol = tip_errors(&mut OpenLoop::new());
    let lqr = tip_errors(&mut Tvlqr::new(&robot, TvlqrConfig::defaults(&robot)).unwrap());
    let mpc = tip_errors(&mut Mpc::new(&robot, MpcConfig::paper_defaults(&robot)).unwrap());
    assert!(
        ol.0 > 0.03,
        "the push should throw the open loop off: {ol:?}"
    );
    assert!(
        lqr.0 < 0.5 * ol.0 && mpc.0 < 0.1 * ol.0,
        "open {ol:?}, tvlqr {lqr:?}, mpc {mpc:?}"
    );
    assert!(
        lqr.1 < ol.1 && mpc.1 < ol.1,
        "open {ol:?}, tvlqr {lqr:?}, mpc {mpc:?}"
    );
}
