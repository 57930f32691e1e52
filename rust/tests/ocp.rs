//! The swing optimal-control solver (`brachiation::ocp`): step derivatives, convergence on the
//! paper's swing and on general chains, refusals, obstacle clearance and bad input.

use brachiation::model::Link;
use brachiation::ocp::Solution;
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
        #[allow(clippy::needless_range_loop)]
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
        let j = rk4_step_jacobians(&robot, &x, &u, h).unwrap();
        let (x_next, fx, fu, fh) = (j.x_next, j.fx, j.fu, j.fh);
        let mut plant = x.clone();
        Rk4::new(&robot)
            .step(&robot, &mut plant, &u, None, h)
            .unwrap();
        for j in 0..nx {
            assert!((plant[j] - x_next[j]).abs() < 1e-12);
        }
        let step = |x: &[f64], u: &[f64], h: f64| {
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
            let (yp, ym) = (step(&xp, &up, h), step(&xm, &um, h));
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
        let (yp, ym) = (step(&x, &u, h + eps), step(&x, &u, h - eps));
        for r in 0..nx {
            let fd = (yp[r] - ym[r]) / (2.0 * eps);
            assert!(
                (fd - fh[r]).abs() <= 1e-6 * (1.0 + fd.abs()),
                "n = {n}, row {r}, ∂/∂h: finite differences {fd}, chain rule {}",
                fh[r]
            );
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

#[test]
fn a_swing_too_short_for_the_torque_limits_is_not_reported_converged() {
    let robot = Robot::paper();
    let p = SwingProblem::new(&robot, &x0_of(&Q0), TARGET, 40, 0.25);
    let sol = Solver::new()
        .solve(&p, None, &SolverSettings::default())
        .unwrap();
    println!(
        "T = 0.25 s: {:?} after {} iterations, violation {:.3}",
        sol.status, sol.iterations, sol.max_violation
    );
    assert_ne!(sol.status, Status::Converged);
    assert!(sol.max_violation > 1e-3, "{}", sol.max_violation);
    // The torques still respect their box: the solver bends the constraints, never the limits.
    assert!(sol.us.iter().all(|u| u.abs() <= 5.0));
}

/// Smallest link–obstacle clearance over the knots `k ≥ 1`, m (margin not subtracted).
fn min_clearance(robot: &Robot, xs: &[f64], obstacles: &[Obstacle]) -> f64 {
    let n = robot.n();
    xs.chunks(2 * n)
        .skip(1)
        .map(|x| robot.clearance(&x[..n], obstacles).unwrap())
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn an_obstacle_across_the_free_path_is_kept_at_the_margin() {
    // CONVENTIONS.md's obstacle scenario: target (0.5, 0), a 0.1 m disc at (0.55, −0.2).
    let robot = Robot::paper();
    let target = [0.5, 0.0];
    let obstacles = [Obstacle::new([0.55, -0.2], 0.1).unwrap()];
    let t = swing_time(&robot, &Q0, target);
    let free = SwingProblem::new(&robot, &x0_of(&Q0), target, 40, t);
    let mut solver = Solver::new();
    let s = SolverSettings::default();
    let sol_free = solver.solve(&free, None, &s).unwrap();
    assert_eq!(sol_free.status, Status::Converged);
    let free_clear = min_clearance(&robot, &sol_free.xs, &obstacles);
    assert!(
        free_clear < 0.0,
        "the unconstrained swing must hit the disc: {free_clear}"
    );
    let p = free.clone().with_obstacles(&obstacles);
    let sol = solver.solve(&p, None, &s).unwrap();
    println!(
        "obstacle: {} iterations, {} outer, cost {:.3} (free {:.3}), clearance {:.5} (free {:.4})",
        sol.iterations,
        sol.outer_iterations,
        sol.cost,
        sol_free.cost,
        min_clearance(&robot, &sol.xs, &obstacles),
        free_clear
    );
    check_solution(&robot, &p, &sol);
    let clear = min_clearance(&robot, &sol.xs, &obstacles);
    assert!(
        clear >= p.margin - 1e-6,
        "clearance {clear} below the margin {}",
        p.margin
    );
}

#[test]
fn general_chains_of_two_and_six_links_converge() {
    for n in [2, 6] {
        let robot = chain(n);
        // Hanging bent toward −x; the bar where the mirrored pose puts the tip (where the
        // passive swing nearly arrives).
        let mut q0 = vec![0.0; n];
        q0[0] = -2.2;
        q0[n / 2] = -0.6;
        let tip0 = robot.tip(&q0).unwrap();
        let target = [-tip0[0], tip0[1]];
        let t = swing_time(&robot, &q0, target);
        let p = SwingProblem::new(&robot, &x0_of(&q0), target, 40, t);
        let sol = Solver::new()
            .solve(&p, None, &SolverSettings::default())
            .unwrap();
        println!(
            "n = {n}: T = {t:.3} s, {:?}, {} iterations, {} outer, cost {:.3}",
            sol.status, sol.iterations, sol.outer_iterations, sol.cost
        );
        check_solution(&robot, &p, &sol);
    }
}

/// The paper's swing solved cold, and a state 0.2 s into it with its joint rates perturbed
/// (a hit): the problem of the remaining swing and the warm start from the rest of the
/// solution (shifted by the elapsed knots, its end held).
fn replan_case(robot: &Robot) -> (Solution, Vec<f64>, Vec<f64>, Vec<f64>, f64) {
    let t = swing_time(robot, &Q0, TARGET);
    let p = SwingProblem::new(robot, &x0_of(&Q0), TARGET, 40, t);
    let full = Solver::new()
        .solve(&p, None, &SolverSettings::default())
        .unwrap();
    let (nx, nu) = (2 * robot.n(), robot.nu());
    let shift = 8;
    let mut x0 = full.xs[shift * nx..(shift + 1) * nx].to_vec();
    x0[4] += 0.5;
    x0[6] -= 0.3;
    let mut xs = full.xs[shift * nx..].to_vec();
    let mut us = full.us[shift * nu..].to_vec();
    for _ in 0..shift {
        xs.extend_from_slice(&full.xs[40 * nx..]);
        us.extend_from_slice(&full.us[39 * nu..]);
    }
    let rest = t * (40 - shift) as f64 / 40.0;
    (full, x0, xs, us, rest)
}

#[test]
fn a_warm_replan_of_the_rest_of_the_swing_converges_in_few_iterations() {
    let robot = Robot::paper();
    let (_, x0, xs, us, rest) = replan_case(&robot);
    let p = SwingProblem::new(&robot, &x0, TARGET, 40, rest);
    let s = SolverSettings::default();
    let warm = Solver::new().solve(&p, Some((&xs, &us)), &s).unwrap();
    let cold = Solver::new().solve(&p, None, &s).unwrap();
    println!(
        "re-plan: warm {} iterations / {} outer (cost {:.4}), cold {} / {} (cost {:.4})",
        warm.iterations,
        warm.outer_iterations,
        warm.cost,
        cold.iterations,
        cold.outer_iterations,
        cold.cost
    );
    check_solution(&robot, &p, &warm);
    check_solution(&robot, &p, &cold);
    assert!(
        (warm.cost - cold.cost).abs() <= 1e-3 * cold.cost,
        "{} vs {}",
        warm.cost,
        cold.cost
    );
}

#[test]
fn free_time_is_a_minimum_of_the_cost_over_the_swing_time() {
    let robot = Robot::paper();
    let t = swing_time(&robot, &Q0, TARGET);
    let s = SolverSettings::default();
    let fixed = |t: f64| {
        let p = SwingProblem::new(&robot, &x0_of(&Q0), TARGET, 40, t);
        Solver::new().solve(&p, None, &s).unwrap()
    };
    let p = SwingProblem::new(&robot, &x0_of(&Q0), TARGET, 40, t).with_free_time(0.8 * t, 1.5 * t);
    let sol = Solver::new().solve(&p, None, &s).unwrap();
    let at_guess = fixed(t);
    println!(
        "free time: T = {:.4} s from {t:.4} s: cost {:.3} (fixed at the guess {:.3}), {} iterations",
        sol.t, sol.cost, at_guess.cost, sol.iterations
    );
    check_solution(&robot, &p, &sol);
    assert!(sol.t >= 0.8 * t && sol.t <= 1.5 * t);
    assert!(
        sol.cost < at_guess.cost - 1.0,
        "the swing time did not move off its guess"
    );
    // A stationary point in T: fixed-time solves 20 ms either side cost no less.
    for dt in [-0.02, 0.02] {
        let other = fixed(sol.t + dt);
        assert_eq!(other.status, Status::Converged);
        assert!(
            sol.cost <= other.cost + 1e-3 * sol.cost,
            "T = {:.4}: {} < {}",
            sol.t + dt,
            other.cost,
            sol.cost
        );
    }
    // And the same as the fixed-time solve at the time it found.
    let same = fixed(sol.t);
    assert!(
        (same.cost - sol.cost).abs() <= 1e-4 * sol.cost,
        "{} vs {}",
        same.cost,
        sol.cost
    );
}

#[test]
fn bad_inputs_give_typed_errors() {
    let robot = Robot::paper();
    let x0 = x0_of(&Q0);
    let s = SolverSettings::default();
    let mut solver = Solver::new();
    let base = SwingProblem::new(&robot, &x0, TARGET, 40, 1.0);
    let solve = |solver: &mut Solver, p: &SwingProblem<'_>| solver.solve(p, None, &s);

    let mut p = base.clone();
    p.x0.pop();
    assert!(matches!(solve(&mut solver, &p), Err(Error::Shape { .. })));
    let mut p = base.clone();
    p.x0[2] = f64::NAN;
    assert!(matches!(
        solve(&mut solver, &p),
        Err(Error::NonFinite { .. })
    ));
    let mut p = base.clone();
    p.target = [1.5, 0.3];
    match solve(&mut solver, &p) {
        Err(Error::Unreachable { field, reason }) => {
            assert_eq!(field, "target");
            assert!(reason.contains("beyond the chain's reach"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    let p = base.clone().with_free_time(1.2, 0.8);
    match solve(&mut solver, &p) {
        Err(Error::InvalidParameter { field, .. }) => assert_eq!(field, "T_bounds"),
        other => panic!("{other:?}"),
    }
    let mut p = base.clone();
    p.torque_limits = vec![0.0; 3];
    match solve(&mut solver, &p) {
        Err(Error::InvalidParameter { field, reason }) => {
            assert_eq!(field, "torque_limits");
            assert!(reason.contains("every limit is 0"), "{reason}");
        }
        other => panic!("{other:?}"),
    }
    let mut p = base.clone();
    p.torque_limits = vec![6.0, 1.0, 1.0];
    assert!(matches!(
        solve(&mut solver, &p),
        Err(Error::InvalidParameter { .. })
    ));
    for t in [0.0, -1.0, f64::INFINITY] {
        let p = SwingProblem::new(&robot, &x0, TARGET, 40, t);
        assert!(
            matches!(solve(&mut solver, &p), Err(Error::InvalidParameter { .. })),
            "T = {t}"
        );
    }
    let p = SwingProblem::new(&robot, &x0, TARGET, 1, 1.0);
    assert!(matches!(
        solve(&mut solver, &p),
        Err(Error::InvalidParameter { .. })
    ));
    let mut p = base.clone();
    p.r1[0] = 0.0;
    assert!(matches!(
        solve(&mut solver, &p),
        Err(Error::InvalidParameter { .. })
    ));
    let mut p = base.clone();
    p.q1[1] = 0.5;
    assert!(matches!(
        solve(&mut solver, &p),
        Err(Error::InvalidParameter { .. })
    ));
    let mut p = base.clone();
    p.x0[4] = 20.0; // beyond qd_max = 15 rad/s
    assert!(matches!(
        solve(&mut solver, &p),
        Err(Error::InvalidParameter { .. })
    ));
    let p = base.clone().with_obstacles(&[Obstacle {
        center: [0.8, 0.05],
        radius: 0.1,
    }]);
    match solve(&mut solver, &p) {
        Err(Error::Unreachable { field, .. }) => assert_eq!(field, "target"),
        other => panic!("{other:?}"),
    }
    let p = base.clone().with_obstacles(&[Obstacle {
        center: [0.3, f64::NAN],
        radius: 0.1,
    }]);
    assert!(matches!(
        solve(&mut solver, &p),
        Err(Error::InvalidParameter { .. })
    ));
    // Warm starts of the wrong shape or with NaN.
    let xs = vec![0.0; 41 * 8];
    let us = vec![0.0; 40 * 3];
    assert!(matches!(
        solver.solve(&base, Some((&xs[8..], &us)), &s),
        Err(Error::Shape { .. })
    ));
    assert!(matches!(
        solver.solve(&base, Some((&xs, &us[3..])), &s),
        Err(Error::Shape { .. })
    ));
    let mut bad = us.clone();
    bad[5] = f64::NAN;
    assert!(matches!(
        solver.solve(&base, Some((&xs, &bad)), &s),
        Err(Error::NonFinite { .. })
    ));
    let bad_settings = SolverSettings {
        tol_constraint: 0.0,
        ..SolverSettings::default()
    };
    assert!(matches!(
        solver.solve(&base, None, &bad_settings),
        Err(Error::InvalidParameter { .. })
    ));
    // Step Jacobians: shapes, NaN, step.
    assert!(rk4_step_jacobians(&robot, &x0[1..], &[0.0; 3], 0.01).is_err());
    assert!(rk4_step_jacobians(&robot, &x0, &[0.0; 2], 0.01).is_err());
    assert!(rk4_step_jacobians(&robot, &x0, &[0.0; 3], -0.01).is_err());
}

#[test]
fn a_slow_final_approach_bounds_the_tip_speed_at_its_knots() {
    use brachiation::ocp::Approach;
    let robot = Robot::paper();
    let free = SwingProblem::new(&robot, &x0_of(&Q0), TARGET, 40, 1.0);
    let mut slow = free.clone();
    slow.approach = Some(Approach {
        knots: 4,
        speed: 0.05,
    });
    let mut solver = Solver::new();
    let a = solver
        .solve(&free, None, &SolverSettings::default())
        .unwrap();
    let b = solver
        .solve(&slow, None, &SolverSettings::default())
        .unwrap();
    println!(
        "approach: cost {:.2} ({} iterations) against {:.2} ({})",
        b.cost, b.iterations, a.cost, a.iterations
    );
    check_solution(&robot, &slow, &b);
    let speed = |k: usize| {
        let x = &b.xs[k * 8..(k + 1) * 8];
        let v = robot.tip_velocity(&x[..4], &x[4..]).unwrap();
        v[0].hypot(v[1])
    };
    for k in 36..40 {
        assert!(speed(k) <= 0.05 + 1e-6, "knot {k}: {} m/s", speed(k));
    }
    // Without the bound the tip comes in far faster; with it the swing costs more.
    let x = &a.xs[36 * 8..37 * 8];
    let v = robot.tip_velocity(&x[..4], &x[4..]).unwrap();
    assert!(v[0].hypot(v[1]) > 0.5);
    assert!(b.cost > a.cost);
    // A bound over more knots than the swing has is refused by name.
    slow.approach = Some(Approach {
        knots: 41,
        speed: 0.05,
    });
    let e = solver
        .solve(&slow, None, &SolverSettings::default())
        .unwrap_err();
    assert!(e.to_string().contains("approach"), "{e}");
}
