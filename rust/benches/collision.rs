//! Criterion benches of the collision queries for the paper's robot.
//!
//! `cargo bench --bench collision` (add `-- --quick` for a fast look). The target is "well under
//! a microsecond per link pair": `clearance_10_discs` covers 4 links × 10 discs = 40 pairs.

use std::hint::black_box;

use brachiation::{Obstacle, Robot};
use criterion::{criterion_group, criterion_main, Criterion};

const Q0: [f64; 4] = [-2.35, 0.0, -1.55, 0.0];

fn discs(m: usize) -> Vec<Obstacle> {
    (0..m)
        .map(|k| {
            let a = k as f64 * 0.63;
            Obstacle::new(
                [0.8 * a.cos(), -0.6 + 0.5 * a.sin()],
                0.05 + 0.01 * k as f64,
            )
            .unwrap()
        })
        .collect()
}

fn collision(c: &mut Criterion) {
    let robot = Robot::paper();
    let obs = discs(10);

    c.bench_function("clearance_10_discs", |b| {
        b.iter(|| robot.clearance(black_box(&Q0), black_box(&obs)).unwrap())
    });
    c.bench_function("distances_10_discs", |b| {
        b.iter(|| robot.distances(black_box(&Q0), black_box(&obs)).unwrap())
    });
    c.bench_function("self_clearance", |b| {
        b.iter(|| robot.self_clearance(black_box(&Q0)).unwrap())
    });

    // A 1 ms resampled 1.6 s plan against the paper's obstacle: the plan-validation workload.
    let k = 1600;
    let qs: Vec<f64> = (0..k)
        .flat_map(|i| {
            let s = i as f64 / k as f64;
            [-2.35 + 2.0 * s, 0.3 * s, -1.55 + 2.5 * s, 0.2 * s]
        })
        .collect();
    let paper = [Obstacle::new([0.55, -0.2], 0.1).unwrap()];
    c.bench_function("clearance_batch_1600x1", |b| {
        b.iter(|| {
            robot
                .clearance_batch(black_box(&qs), black_box(&paper))
                .unwrap()
        })
    });
}

criterion_group!(benches, collision);
criterion_main!(benches);
