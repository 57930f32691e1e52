//! Criterion benches of the collision queries for the paper's robot.
//!
//! `cargo bench --bench collision` (add `-- --quick` for a fast look). The target is "well under
//! a microsecond per link pair": `clearance_10_discs` covers 4 links × 10 discs = 40 pairs.

use std::hint::black_box;

use brachiation::{ContactModel, ContactParams, FreeBody, Obstacle, Robot};
use criterion::{criterion_group, criterion_main, BatchSize, Criterion};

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

/// The contact model's per-step work: detection only (the usual case), and a full impact.
fn contact(c: &mut Criterion) {
    let robot = Robot::paper();
    let x: Vec<f64> = Q0.iter().copied().chain([0.3, -0.7, 1.1, -0.4]).collect();
    let far = FreeBody::new([2.0, 2.0], 0.05, 0.4, [0.0, 0.0], false).unwrap();
    let model = ContactModel::new(&robot, &[far], &[], ContactParams::default(), 0.0).unwrap();
    c.bench_function("contact_detect_1_body", |b| {
        b.iter_batched_ref(
            || (model.clone(), x.clone()),
            |(m, x)| m.resolve(black_box(x), 1e-3).unwrap(),
            BatchSize::SmallInput,
        )
    });
    // A disc 1 mm from link 3, closing at 2 m/s: one impact with friction.
    let p = robot.joint_positions(&Q0).unwrap();
    let e = [p[3][0] - p[2][0], p[3][1] - p[2][1]];
    let len = e[0].hypot(e[1]);
    let nrm = [-e[1] / len, e[0] / len];
    let off = 0.02 + 0.05 + 1e-3;
    let center = [
        0.5 * (p[2][0] + p[3][0]) + off * nrm[0],
        0.5 * (p[2][1] + p[3][1]) + off * nrm[1],
    ];
    let near = FreeBody::new(center, 0.05, 0.4, [-2.0 * nrm[0], -2.0 * nrm[1]], false).unwrap();
    let model = ContactModel::new(&robot, &[near], &[], ContactParams::default(), 0.0).unwrap();
    c.bench_function("contact_impact_1_body", |b| {
        b.iter_batched_ref(
            || (model.clone(), x.clone()),
            |(m, x)| assert_eq!(m.resolve(black_box(x), 1e-3).unwrap(), 1),
            BatchSize::SmallInput,
        )
    });
}

criterion_group!(benches, collision, contact);
criterion_main!(benches);
