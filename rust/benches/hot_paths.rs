//! Criterion benches of the hot paths for the paper's robot at its start pose.
//!
//! `cargo bench --bench hot_paths` (add `-- --quick` for a fast look). The Python benchmark
//! `benchmarks/bench_dynamics.py` reads the medians back from `target/criterion` so that both
//! numbers appear side by side.

use std::hint::black_box;

use brachiation::{rollout, Rk4, Robot, Workspace};
use criterion::{criterion_group, criterion_main, Criterion};
use nalgebra::DMatrix;

const Q0: [f64; 4] = [-2.35, 0.0, -1.55, 0.0];
const QD0: [f64; 4] = [0.3, -0.7, 1.1, -0.4];
const TAU: [f64; 3] = [0.5, -1.0, 0.25];

fn hot_paths(c: &mut Criterion) {
    let robot = Robot::paper();
    let n = robot.n();

    c.bench_function("mass_matrix", |b| {
        b.iter(|| robot.mass_matrix(black_box(&Q0)).unwrap())
    });

    let mut ws = Workspace::new(&robot);
    let mut qdd = [0.0; 4];
    c.bench_function("forward_dynamics_into", |b| {
        b.iter(|| {
            robot
                .forward_dynamics_into(
                    black_box(&Q0),
                    black_box(&QD0),
                    black_box(&TAU),
                    None,
                    &mut ws,
                    &mut qdd,
                )
                .unwrap();
            black_box(qdd[0])
        })
    });

    let mut a = DMatrix::zeros(2 * n, 2 * n);
    let mut bm = DMatrix::zeros(2 * n, n - 1);
    c.bench_function("linearize_into", |b| {
        b.iter(|| {
            robot
                .linearize_into(
                    black_box(&Q0),
                    black_box(&QD0),
                    black_box(&TAU),
                    &mut ws,
                    &mut a,
                    &mut bm,
                )
                .unwrap();
            black_box(a[(4, 0)])
        })
    });

    let mut rk = Rk4::new(&robot);
    let x0: Vec<f64> = Q0.iter().chain(&QD0).copied().collect();
    let mut x = x0.clone();
    c.bench_function("rk4_step", |b| {
        b.iter(|| {
            // Restart from the same state so every iteration does the same work.
            x.copy_from_slice(&x0);
            rk.step(&robot, &mut x, black_box(&TAU), None, 1e-3)
                .unwrap();
            black_box(x[0])
        })
    });

    // The benchmark scenario: 2 s at 1 kHz, unforced, from the paper's start pose at rest.
    let mut x_rest = [0.0; 8];
    x_rest[..4].copy_from_slice(&Q0);
    let tau_zero = vec![0.0; 2000 * (n - 1)];
    c.bench_function("rollout_2000", |b| {
        b.iter(|| rollout(&robot, black_box(&x_rest), black_box(&tau_zero), 1e-3, None).unwrap())
    });
}

criterion_group!(benches, hot_paths);
criterion_main!(benches);
