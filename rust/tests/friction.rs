//! Joint friction in the core's dynamics: the force it adds opposes the joint speeds and equals
//! the documented law, and an unforced chain with friction loses energy at every step. Checked
//! on the fixed-size path (4 links) and the workspace path (10 links), forward and inverse.

use brachiation::model::FRICTION_SMOOTHING;
use brachiation::{Rk4, Robot};

const DAMPING: [f64; 4] = [0.01, 0.05, 0.04, 0.03];
const COULOMB: [f64; 4] = [0.02, 0.1, 0.08, 0.06];

/// `r` with the damping and Coulomb friction above (cycled over its joints).
fn rough(r: Robot) -> Robot {
    let n = r.n();
    let b = (0..n).map(|i| DAMPING[i % 4]).collect();
    let c = (0..n).map(|i| COULOMB[i % 4]).collect();
    r.with_joint_friction(b, c).unwrap()
}

/// A 10-link chain (past the fixed-size fast path).
fn long_chain() -> Robot {
    let n = 10;
    Robot::new(
        vec![0.1; n],
        vec![0.2; n],
        vec![0.05; n],
        vec![2e-4; n],
        0.02,
    )
    .unwrap()
}

/// The law of `Robot::with_joint_friction`, written out again: `−b q̇ − c tanh(q̇/ε)`.
fn law(r: &Robot, qd: &[f64]) -> Vec<f64> {
    (0..r.n())
        .map(|i| -r.damping()[i] * qd[i] - r.friction()[i] * (qd[i] / FRICTION_SMOOTHING).tanh())
        .collect()
}

/// A state with joint speeds of both signs, none near zero.
fn state(n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let q = (0..n)
        .map(|i| if i == 0 { -2.0 } else { 0.3 * (i as f64).sin() })
        .collect();
    let qd = (0..n)
        .map(|i| (if i % 2 == 0 { 1.0 } else { -1.0 }) * (0.5 + 0.1 * i as f64))
        .collect();
    let tau = (0..n - 1).map(|i| 0.2 * (i as f64).cos()).collect();
    (q, qd, tau)
}

/// The friction force the forward dynamics applies, `M (q̈_rough − q̈_smooth)`, and the one the
/// inverse dynamics overcomes, `ID_smooth − ID_rough` at the same `q̈`: both equal the law and
/// oppose every joint speed.
#[test]
fn friction_opposes_the_joint_speeds() {
    for smooth in [Robot::paper(), long_chain()] {
        let r = rough(smooth.clone());
        let n = r.n();
        let (q, qd, tau) = state(n);
        let expected = law(&r, &qd);
        let m = smooth.mass_matrix(&q).unwrap();
        let a_rough = r.forward_dynamics(&q, &qd, &tau).unwrap();
        let a_smooth = smooth.forward_dynamics(&q, &qd, &tau).unwrap();
        let f_fd = &m * (&a_rough - &a_smooth);
        let f_id = smooth
            .inverse_dynamics(&q, &qd, a_rough.as_slice())
            .unwrap()
            - r.inverse_dynamics(&q, &qd, a_rough.as_slice()).unwrap();
        for i in 0..n {
            assert!(
                expected[i] * qd[i] < 0.0,
                "n = {n}, joint {i}: the law itself"
            );
            for (what, f) in [("forward", f_fd[i]), ("inverse", f_id[i])] {
                assert!(
                    (f - expected[i]).abs() < 1e-9,
                    "n = {n}, joint {i}, {what}: {f} vs {}",
                    expected[i]
                );
                assert!(
                    f * qd[i] < 0.0,
                    "n = {n}, joint {i}, {what}: f = {f}, qd = {}",
                    qd[i]
                );
            }
        }
    }
}

/// Unforced (τ = 0) and swinging, the chain with friction loses energy at every step, at the
/// rate the friction's power predicts (`Σ f_i q̇_i < 0`, trapezoidal mean over the step);
/// without friction it keeps it. Steps of 1 ms for the paper's robot, 0.1 ms for the light
/// 10-link chain (its Coulomb law, 0.1 N·m over ε = 0.01 rad/s on 7e-4 kg·m², is stiff).
#[test]
fn friction_dissipates_an_unforced_swing_monotonically() {
    for (smooth, h) in [(Robot::paper(), 1e-3), (long_chain(), 1e-4)] {
        let r = rough(smooth.clone());
        let n = r.n();
        let (q, qd, _) = state(n);
        let zero = vec![0.0; n - 1];
        let total = |r: &Robot, x: &[f64]| {
            let (k, v) = r.energy(&x[..n], &x[n..]).unwrap();
            k + v
        };
        let (mut x, mut x_smooth) = ([q.clone(), qd.clone()].concat(), [q, qd].concat());
        let mut rk = Rk4::new(&r);
        let e_smooth0 = total(&smooth, &x_smooth);
        let mut e = total(&r, &x);
        let e0 = e;
        let power = |x: &[f64]| -> f64 {
            law(&r, &x[n..])
                .iter()
                .zip(&x[n..])
                .map(|(f, v)| f * v)
                .sum()
        };
        for s in 1..=1000 {
            let p0 = power(&x);
            rk.step(&r, &mut x, &zero, None, h).unwrap();
            let power = 0.5 * (p0 + power(&x));
            rk.step(&smooth, &mut x_smooth, &zero, None, h).unwrap();
            let e1 = total(&r, &x);
            assert!(e1 < e, "n = {n}, step {s}: energy rose from {e} to {e1}");
            // dE/dt = Σ f q̇ (loosely: the Coulomb law is stiff where a joint speed crosses 0).
            let rate = (e1 - e) / h;
            assert!(
                (rate - power).abs() < 0.2 * power.abs() + 1e-3,
                "n = {n}, step {s}: dE/dt {rate} vs power {power}"
            );
            e = e1;
        }
        assert!(e0 - e > 1e-4, "n = {n}: lost only {} J", e0 - e);
        let drift = (total(&smooth, &x_smooth) - e_smooth0).abs();
        assert!(
            drift < 1e-6,
            "n = {n}: the frictionless chain drifted {drift} J"
        );
    }
}
