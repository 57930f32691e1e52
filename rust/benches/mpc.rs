//! Criterion benches of the MPC step and its parts, for the paper's robot mid-swing.
//!
//! `cargo bench --bench mpc` (add `-- --quick` for a fast look). `benchmarks/bench_mpc.py`
//! measures the same step from the closed loop and side by side with quadprog and Clarabel's
//! Python package.

use std::hint::black_box;
use std::sync::Arc;

use brachiation::control::{Controller, Reference};
use brachiation::linear::{Discretization, Discretizer};
use brachiation::mpc::{Mpc, MpcConfig};
use brachiation::{rollout, Robot};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;

/// A physically consistent 1 ms reference: the passive swing from the paper's start pose with
/// small sinusoidal torques, 1.0 s.
fn reference(robot: &Robot) -> Arc<Reference> {
    let (n, nu) = (robot.n(), robot.nu());
    let k = 1000;
    let mut tau = Vec::with_capacity((k + 1) * nu);
    for i in 0..=k {
        let t = i as f64 * 1e-3;
        tau.extend([0.3 * (3.0 * t).sin(), -0.2 * t, 0.1 * (5.0 * t).cos()]);
    }
    let x0 = [-2.35, 0.0, -1.55, 0.0, 0.0, 0.0, 0.0, 0.0];
    let xs = rollout(robot, &x0, &tau[..k * nu], 1e-3, None).unwrap();
    let mut q = Vec::new();
    let mut qd = Vec::new();
    for row in xs.chunks(2 * n) {
        q.extend_from_slice(&row[..n]);
        qd.extend_from_slice(&row[n..]);
    }
    Arc::new(Reference::uniform(robot, 1e-3, q, qd, tau).unwrap())
}

fn mpc(c: &mut Criterion) {
    let robot = Robot::paper();
    let r = reference(&robot);
    let n = robot.n();
    let i = 500;
    let q: Vec<f64> = r.q()[i * n..(i + 1) * n].iter().map(|v| v + 0.01).collect();
    let qd = r.qd()[i * n..(i + 1) * n].to_vec();
    let t = r.times()[i];

    for (name, blocks) in [
        ("mpc_step_default", None),
        ("mpc_step_unblocked", Some(vec![1; 20])),
    ] {
        let mut cfg = MpcConfig::paper_defaults(&robot);
        if let Some(b) = blocks {
            cfg.blocks = Some(b);
        }
        let mut m = Mpc::new(&robot, cfg).unwrap();
        m.reset(&r).unwrap();
        let mut tau = [0.0; 3];
        // Split of the step (the controller's own timers), printed next to criterion's total.
        let (mut tb, mut tq) = (Vec::new(), Vec::new());
        for _ in 0..2000 {
            m.step(t, &q, &qd, &mut tau).unwrap();
            tb.push(m.stats().build_time);
            tq.push(m.stats().qp_time);
        }
        tb.sort_by(f64::total_cmp);
        tq.sort_by(f64::total_cmp);
        eprintln!(
            "{name}: {} QP variables, {} interior-point iterations; median build {:.1} µs, QP {:.1} µs",
            m.n_variables(),
            m.stats().iterations,
            tb[1000] * 1e6,
            tq[1000] * 1e6
        );
        c.bench_function(name, |b| {
            b.iter(|| {
                m.step(black_box(t), black_box(&q), black_box(&qd), &mut tau)
                    .unwrap();
                black_box(tau[0])
            })
        });
    }

    let (a, _) = robot.linearize(&q, &qd, &[0.0; 3]).unwrap();
    let mut d = Discretizer::new(2 * n);
    for (name, method) in [
        ("discretize_exact_1ms", Discretization::Exact),
        ("discretize_euler_1ms", Discretization::Euler),
    ] {
        c.bench_function(name, |b| {
            b.iter(|| {
                d.run(black_box(&a), 1e-3, method);
                black_box(d.phi[(0, 0)])
            })
        });
    }
    let x = DMatrix::<f64>::from_fn(8, 8, |i, j| (i + 2 * j) as f64 * 0.1);
    let y = DMatrix::<f64>::from_fn(8, 9, |i, j| (i * j) as f64 * 0.1);
    let mut z = DMatrix::<f64>::zeros(8, 9);
    c.bench_function("gemm_8x8x9", |b| {
        b.iter(|| {
            z.gemm(1.0, black_box(&x), black_box(&y), 0.0);
            black_box(z[(0, 0)])
        })
    });
}

criterion_group!(benches, mpc);
criterion_main!(benches);
