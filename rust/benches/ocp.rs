//! Criterion benches of the swing optimal-control solver (`brachiation::ocp`) on the paper's
//! robot: a warm re-plan of the rest of the swing from a perturbed state (hits at knots 8, 16 and 24 of
//! 40 that changed the joint rates by a few tenths of a rad/s), on the remaining knots,
//! warm-started from the rest of the nominal solution, at its time and with the time free
//! (the re-planner's bounds); and the cold solve of the whole swing. Median and p95 over 200
//! solves are printed before criterion's means.
//!
//! `cargo bench --bench ocp` (add `-- --quick` for a fast look). Iteration counts are printed
//! before the timings.

use std::hint::black_box;
use std::time::Instant;

use brachiation::ocp::{Solver, SolverSettings, SwingProblem};
use brachiation::{Rk4, Robot};
use criterion::{criterion_group, criterion_main, Criterion};

const Q0: [f64; 4] = [-2.35, 0.0, -1.55, 0.0];
const TARGET: [f64; 2] = [0.8, 0.0];
const KNOTS: usize = 40;

/// `2·T_freefall` to the 1 ms step (CONVENTIONS.md).
fn swing_time(robot: &Robot) -> f64 {
    let mut x = [Q0[0], Q0[1], Q0[2], Q0[3], 0.0, 0.0, 0.0, 0.0];
    let x_mid = 0.5 * (robot.tip(&Q0).unwrap()[0] + TARGET[0]);
    let mut rk = Rk4::new(robot);
    for i in 1..10_000 {
        rk.step(robot, &mut x, &[0.0; 3], None, 1e-3).unwrap();
        if robot.tip(&x[..4]).unwrap()[0] >= x_mid {
            return 2.0 * i as f64 * 1e-3;
        }
    }
    unreachable!("the passive swing reaches x_mid")
}

fn ocp(c: &mut Criterion) {
    let robot = Robot::paper();
    let t = swing_time(&robot);
    let x0: Vec<f64> = Q0.iter().copied().chain([0.0; 4]).collect();
    let s = SolverSettings::default();
    let full_problem = SwingProblem::new(&robot, &x0, TARGET, KNOTS, t);
    let full = Solver::new().solve(&full_problem, None, &s).unwrap();
    println!(
        "cold: {:?}, {} iterations, {} outer, cost {:.4}",
        full.status, full.iterations, full.outer_iterations, full.cost
    );
    let (nx, nu) = (8, 3);
    let mut cases = Vec::new();
    for (shift, dqd) in [
        (8, [0.5, 0.0, -0.3, 0.0]),
        (16, [-0.3, 0.4, 0.0, 0.2]),
        (24, [0.2, -0.2, 0.3, 0.0]),
    ] {
        let mut x0 = full.xs[shift * nx..(shift + 1) * nx].to_vec();
        for i in 0..4 {
            x0[4 + i] += dqd[i];
        }
        // The rest of the plan on its own knots (h unchanged): the warm start.
        let xs = full.xs[shift * nx..].to_vec();
        let us = full.us[shift * nu..].to_vec();
        let rest = t * (KNOTS - shift) as f64 / KNOTS as f64;
        let p = SwingProblem::new(&robot, &x0, TARGET, KNOTS - shift, rest);
        let sol = Solver::new().solve(&p, Some((&xs, &us)), &s).unwrap();
        println!(
            "warm re-plan at knot {shift}: {:?}, {} iterations, {} outer, cost {:.4}",
            sol.status, sol.iterations, sol.outer_iterations, sol.cost
        );
        cases.push((shift, x0, xs, us, rest));
    }
    let mut solver = Solver::new();
    let mut problems = Vec::new();
    for (shift, x0, xs, us, rest) in &cases {
        let p = SwingProblem::new(&robot, x0, TARGET, KNOTS - shift, *rest);
        problems.push((format!("ocp_warm_replan_knot{shift}"), p.clone(), xs, us));
        // The re-planner's free time: T in [rest/2, rest + 0.6 s], from T = rest.
        let free = p.with_free_time(0.5 * rest, rest + 0.6);
        let sol = solver.solve(&free, Some((xs, us)), &s).unwrap();
        println!(
            "warm free-time re-plan at knot {shift}: {:?}, {} iterations, T = {:.3} s (rest {rest:.3})",
            sol.status, sol.iterations, sol.t
        );
        problems.push((
            format!("ocp_warm_replan_free_time_knot{shift}"),
            free,
            xs,
            us,
        ));
    }
    // Median and p95 over 200 solves each (criterion reports means).
    for (name, p, xs, us) in &problems {
        let mut times: Vec<f64> = (0..200)
            .map(|_| {
                let t0 = Instant::now();
                black_box(solver.solve(p, Some((xs, us)), &s).unwrap());
                t0.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        times.sort_by(f64::total_cmp);
        println!(
            "{name}: median {:.3} ms, p95 {:.3} ms (200 solves)",
            times[100], times[190]
        );
    }
    for (name, p, xs, us) in &problems {
        c.bench_function(name, |b| {
            b.iter(|| black_box(solver.solve(p, Some((xs, us)), &s).unwrap()))
        });
    }
    c.bench_function("ocp_cold_full_swing", |b| {
        b.iter(|| black_box(solver.solve(&full_problem, None, &s).unwrap()))
    });
}

criterion_group!(benches, ocp);
criterion_main!(benches);
