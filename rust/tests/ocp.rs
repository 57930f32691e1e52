//! The swing optimal-control solver (`brachiation::ocp`): step derivatives, convergence on the
//! paper's swing and on general chains, refusals, obstacle clearance and bad input.

use brachiation::model::Link;
use brachiation::ocp::{rk4_step_jacobians, Solver, SolverSettings, Status, SwingProblem};
use brachiation::{Error, Obstacle, Rk4, Robot};

const Q0: [f64; 4] = [-2.35, 0.0, -1.55, 0.0];
const TARGET: [f64; 2] = [0.8, 0.0];

fn x0_of(q: &[f64]) -> Vec<f64> {
    let mut x = q.to_vec();
    x.extend(std::iter::repeat(0.0).take(q.len()));
    x
}

/// CONVENTIONS.md's swing time `2·T_freefall`: the passive swing's time to bring the tip to
/// `x_mid`, here located to the 1 ms RK4 step.
fn swing_time(robot: &Robot, q0: &[f64], target: [f64; 2]) -> f64 {
    let mut x = x0_of(q0);
    let n = robot.n();
    let x_mid = 0.5 * (robot.tip(q0).unwrap()[0] + target[0]);
    let mut rk = Rk4::new(robot);
    let zero = vec![0.0; robot.nu()];
    for i in 1..10_000 {
        rk.step(robot, &mut x, &zero, None, 1e-3).unwrap();
        if robot.tip(&x[..n]).unwrap()[0] >= x_mid {
            return 2.0 * i as f64 * 1e-3;
        }
    }
    panic!("the passive swing never reaches x_mid");
}

/// Re-simulates `us` from the first state with the plant's RK4 and returns the largest
/// deviation from `xs`.
fn replay_error(robot: &Robot, xs: &[f64], us: &[f64], h: f64) -> f64 {
    let (nx, nu) = (2 * robot.n(), robot.nu());
    let mut x = xs[..nx].to_vec();
    let mut rk = Rk4::new(robot);
    let mut err: f64 = 0.0;
    for k in 0..us.len() / nu {
        rk.step(robot, &mut x, &us[k * nu..(k + 1) * nu], None, h)
            .unwrap();
        for j in 0..nx {
            err = err.max((x[j] - xs[(k + 1) * nx + j]).abs());
        }
    }
    err
}

/// Final tip error (m) and tip speed (m/s) of a solution.
fn arrival(robot: &Robot, xs: &[f64], target: [f64; 2]) -> (f64, f64) {
    let n = robot.n();
    let x = &xs[xs.len() - 2 * n..];
    let tip = robot.tip(&x[..n]).unwrap();
    let v = robot.tip_velocity(&x[..n], &x[n..]).unwrap();
    (
        (tip[0] - target[0]).hypot(tip[1] - target[1]),
        v[0].hypot(v[1]),
    )
}

fn check_solution(robot: &Robot, p: &SwingProblem<'_>, sol: &brachiation::ocp::Solution) {
    assert_eq!(sol.status, Status::Converged, "{sol:?}");
    let (err, speed) = arrival(robot, &sol.xs, p.target);
    assert!(err <= 1e-4, "tip error {err} m");
    assert!(speed <= 1e-3, "tip speed {speed} m/s");
    let nu = robot.nu();
    for (i, u) in sol.us.iter().enumerate() {
        assert!(
            u.abs() <= p.torque_limits[i % nu] + 1e-12,
            "torque {u} at {i}"
        );
    }
    let h = sol.t / p.knots as f64;
    let replay = replay_error(robot, &sol.xs, &sol.us, h);
    assert!(replay < 1e-9, "re-simulation differs by {replay}");
    let n = robot.n();
    for x in sol.xs.chunks(2 * n).skip(1) {
        for i in 0..n {
            assert!(x[i] >= robot.q_min()[i] - 1e-6 && x[i] <= robot.q_max()[i] + 1e-6);
            assert!(x[n + i].abs() <= robot.qd_max()[i] + 1e-6);
        }
    }
}

#[test]
fn step_jacobians_match_central_differences_of_the_rk4_step() {
    for robot in [Robot::paper(), chain(2), chain(6)] {
        let n = robot.n();
        let nu = robot.nu();
        let nx = 2 * n;
        let x: Vec<f64> = (0..nx)
            .map(|i| 0.3 * (i as f64 + 1.0).sin() - 0.4)
            .collect();
        let u: Vec<f64> = (0..nu).map(|j| 0.7 * (j as f64 + 0.5).cos()).collect();
        let h = 0.03;
        let (x_next, fx, fu) = rk4_step_jacobians(&robot, &x, &u, h).unwrap();
        let mut plant = x.clone();
        Rk4::new(&robot)
            .step(&robot, &mut plant, &u, None, h)
            .unwrap();
        for j in 0..nx {
            assert!((plant[j] - x_next[j]).abs() < 1e-12);
        }
        let step = |x: &[f64], u: &[f64]| {
            let mut y = x.to_vec();
            Rk4::new(&robot).step(&robot, &mut y, u, None, h).unwrap();
            y
        };
        let eps = 1e-6;
        for c in 0..nx + nu {
            let (mut xp, mut xm, mut up, mut um) = (x.clone(), x.clone(), u.clone(), u.clone());
            if c < nx {
                xp[c] += eps;
                xm[c] -= eps;
            } else {
                up[c - nx] += eps;
                um[c - nx] -= eps;
            }
            let (yp, ym) = (step(&xp, &up), step(&xm, &um));
            for r in 0..nx {
                let fd = (yp[r] - ym[r]) / (2.0 * eps);
                let an = if c < nx {
                    fx[r * nx + c]
                } else {
                    fu[r * nu + c - nx]
                };
                assert!(
                    (fd - an).abs() <= 1e-6 * (1.0 + fd.abs()),
                    "n = {n}, row {r}, column {c}: finite differences {fd}, chain rule {an}"
                );
            }
        }
    }
}

#[test]
fn paper_swing_converges_onto_the_bar_within_every_bound() {
    let robot = Robot::paper();
    let t = swing_time(&robot, &Q0, TARGET);
    let p = SwingProblem::new(&robot, &x0_of(&Q0), TARGET, 40, t);
    let sol = Solver::new()
        .solve(&p, None, &SolverSettings::default())
        .unwrap();
    println!(
        "paper swing T = {t:.3} s: cost {:.4}, {} iterations, {} outer, violation {:.2e}",
        sol.cost, sol.iterations, sol.outer_iterations, sol.max_violation
    );
    check_solution(&robot, &p, &sol);
}

fn chain(n: usize) -> Robot {
    let l = 1.42 / n as f64;
    let links = (0..n)
        .map(|i| {
            Link::rod(
                i,
                if i == 0 { 0.0 } else { l },
                1.82 / n as f64,
                0.5 * l,
                0.02 * l,
                5.0,
            )
        })
        .collect();
    Robot::from_links(links, [l, 0.0], 0.02, 9.81).unwrap()
}
