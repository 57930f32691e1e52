//! Physics identities of the core, on the paper's robot and on random 2- to 7-link chains.
//!
//! Every test here fails if the physics is wrong: the mass matrix is compared with one assembled
//! independently from link Jacobians, the bias with the Lagrangian computed by finite
//! differences, and the integrator with energy conservation and the work–energy theorem.

use brachiation::{rollout, Rk4, Robot, Workspace, GRAVITY};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use proptest::prelude::*;

const Q0: [f64; 4] = [-2.35, 0.0, -1.55, 0.0];

/// A random physical chain with `n` links (lengths 0.1–0.6 m, masses 0.1–1.5 kg, COM anywhere on
/// the link, inertias 1e-4–0.05 kg·m²).
fn robot_n(n: usize) -> impl Strategy<Value = Robot> {
    proptest::collection::vec((0.1..0.6f64, 0.1..1.5f64, 0.0..=1.0f64, 1e-4..0.05f64), n).prop_map(
        |links| {
            let lengths: Vec<f64> = links.iter().map(|l| l.0).collect();
            let masses = links.iter().map(|l| l.1).collect();
            let coms = links.iter().map(|l| l.2 * l.0).collect();
            let inertias = links.iter().map(|l| l.3).collect();
            Robot::new(lengths, masses, coms, inertias, 0.02).expect("valid by construction")
        },
    )
}

/// A random robot with 2, 3, 4, 5 or 7 links, or 9 or 12 (past the fixed-size fast path, so
/// the workspace path is checked by the same identities).
fn any_robot() -> impl Strategy<Value = Robot> {
    prop_oneof![
        robot_n(2),
        robot_n(3),
        robot_n(4),
        robot_n(5),
        robot_n(7),
        robot_n(9),
        robot_n(12)
    ]
}

/// A random chain with link-like inertias (`I = f·m·L²`, f ∈ [0.02, 0.2]; a thin rod has 1/12)
/// for the integration tests, where a near-massless flywheel would make 1 ms steps inaccurate.
fn physical_robot() -> impl Strategy<Value = Robot> {
    (2usize..=7).prop_flat_map(|n| {
        proptest::collection::vec((0.1..0.6f64, 0.1..1.5f64, 0.1..0.9f64, 0.02..0.2f64), n)
            .prop_map(|links| {
                let lengths: Vec<f64> = links.iter().map(|l| l.0).collect();
                let masses = links.iter().map(|l| l.1).collect();
                let coms = links.iter().map(|l| l.2 * l.0).collect();
                let inertias = links.iter().map(|l| l.3 * l.1 * l.0 * l.0).collect();
                Robot::new(lengths, masses, coms, inertias, 0.02).expect("valid by construction")
            })
    })
}

/// A robot with a random state `(q, qd, tau)`: angles in ±π, rates in ±5 rad/s, torques ±5 N·m.
fn robot_state() -> impl Strategy<Value = (Robot, Vec<f64>, Vec<f64>, Vec<f64>)> {
    state_of(any_robot())
}

/// As [`robot_state`], a fifth of the chains with 20 links: past the 16-link stack buffers of
/// the control path, so the heap fallback is exercised too.
fn robot_state_with_long_chains() -> impl Strategy<Value = (Robot, Vec<f64>, Vec<f64>, Vec<f64>)> {
    state_of(prop_oneof![4 => any_robot().boxed(), 1 => robot_n(20).boxed()])
}

fn state_of(
    robots: impl Strategy<Value = Robot>,
) -> impl Strategy<Value = (Robot, Vec<f64>, Vec<f64>, Vec<f64>)> {
    robots.prop_flat_map(|r| {
        let n = r.n();
        (
            Just(r),
            proptest::collection::vec(-std::f64::consts::PI..std::f64::consts::PI, n),
            proptest::collection::vec(-5.0..5.0f64, n),
            proptest::collection::vec(-5.0..5.0f64, n - 1),
        )
    })
}

fn cfg(cases: u32) -> ProptestConfig {
    ProptestConfig {
        cases,
        ..ProptestConfig::default()
    }
}

fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0, |a, x| a.max(x.abs()))
}

/// Absolute link angles `θ_i = q_1 + … + q_i`.
fn absolute(q: &[f64]) -> Vec<f64> {
    q.iter()
        .scan(0.0, |th, qi| {
            *th += qi;
            Some(*th)
        })
        .collect()
}

/// Mass matrix and potential energy from first principles, independent of the crate's closed
/// form: `M = Σ m_i J_iᵀ J_i + I_i ω_iᵀ ω_i` with `J_i` the COM Jacobian of link `i` and `ω_i`
/// its angular-velocity row; `V = Σ m_i g y_i`.
fn reference_mass_and_potential(r: &Robot, q: &[f64]) -> (DMatrix<f64>, f64) {
    let n = r.n();
    let th = absolute(q);
    let (l, m, c, inertia) = (r.lengths(), r.masses(), r.coms(), r.inertias());
    let mut mm = DMatrix::zeros(n, n);
    let mut pot = 0.0;
    for i in 0..n {
        // ∂COM_i/∂θ_j, then ∂θ_j/∂q_k = 1 for k ≤ j.
        let mut jth = DMatrix::zeros(2, n);
        let mut y = 0.0;
        for j in 0..=i {
            let a = if j == i { c[i][0] } else { l[j] };
            jth[(0, j)] = -a * th[j].sin();
            jth[(1, j)] = a * th[j].cos();
            y += a * th[j].sin();
        }
        let mut jq = DMatrix::zeros(2, n);
        let mut w = DMatrix::zeros(1, n);
        for k in 0..n {
            for j in k..n {
                jq[(0, k)] += jth[(0, j)];
                jq[(1, k)] += jth[(1, j)];
            }
            if k <= i {
                w[(0, k)] = 1.0;
            }
        }
        mm += m[i] * jq.transpose() * &jq + inertia[i] * w.transpose() * &w;
        pot += m[i] * GRAVITY * y;
    }
    (mm, pot)
}

fn shifted(v: &[f64], dir: &[f64], h: f64) -> Vec<f64> {
    v.iter().zip(dir).map(|(a, b)| a + h * b).collect()
}

fn unit(n: usize, k: usize) -> Vec<f64> {
    let mut e = vec![0.0; n];
    e[k] = 1.0;
    e
}

fn total_energy(r: &Robot, x: &[f64]) -> f64 {
    let n = r.n();
    let (k, p) = r.energy(&x[..n], &x[n..]).unwrap();
    k + p
}

proptest! {
    #![proptest_config(cfg(64))]

    #[test]
    fn mass_matrix_is_symmetric_positive_definite((r, q, _qd, _tau) in robot_state()) {
        let m = r.mass_matrix(&q).unwrap();
        let scale = max_abs(&m);
        prop_assert!(max_abs(&(&m - m.transpose())) <= 1e-14 * scale);
        let eig = SymmetricEigen::new(m.clone()).eigenvalues;
        let min = eig.iter().cloned().fold(f64::INFINITY, f64::min);
        prop_assert!(min > 0.0, "eigenvalues {eig}");
        prop_assert!(m.clone().cholesky().is_some());
    }

    #[test]
    fn mass_matrix_and_energy_match_first_principles((r, q, qd, _tau) in robot_state()) {
        let (m_ref, v_ref) = reference_mass_and_potential(&r, &q);
        let m = r.mass_matrix(&q).unwrap();
        prop_assert!(max_abs(&(&m - &m_ref)) <= 1e-12 * max_abs(&m_ref), "{m} vs {m_ref}");
        let (kin, pot) = r.energy(&q, &qd).unwrap();
        let qdv = DVector::from_column_slice(&qd);
        let kin_ref = 0.5 * qdv.dot(&(&m_ref * &qdv));
        prop_assert!((kin - kin_ref).abs() <= 1e-12 * (1.0 + kin_ref));
        prop_assert!((pot - v_ref).abs() <= 1e-12 * (1.0 + v_ref.abs()));
    }

    #[test]
    fn gravity_is_gradient_of_potential((r, q, _qd, _tau) in robot_state()) {
        let n = r.n();
        let g = r.gravity(&q).unwrap();
        let zero = vec![0.0; n];
        let h = 1e-6;
        for k in 0..n {
            let e = unit(n, k);
            let vp = r.energy(&shifted(&q, &e, h), &zero).unwrap().1;
            let vm = r.energy(&shifted(&q, &e, -h), &zero).unwrap().1;
            let fd = (vp - vm) / (2.0 * h);
            prop_assert!((g[k] - fd).abs() <= 1e-7 * (1.0 + g.amax()), "G[{k}] {} vs {fd}", g[k]);
        }
        // And the bias at rest is exactly gravity.
        let b0 = r.bias(&q, &zero).unwrap();
        prop_assert!((&b0 - &g).amax() <= 1e-14 * (1.0 + g.amax()));
    }

    #[test]
    fn inverse_of_forward_is_the_actuator_torque((r, q, qd, tau) in robot_state()) {
        let n = r.n();
        let qdd = r.forward_dynamics(&q, &qd, &tau).unwrap();
        let f = r.inverse_dynamics(&q, &qd, qdd.as_slice()).unwrap();
        let m = r.mass_matrix(&q).unwrap();
        let b = r.bias(&q, &qd).unwrap();
        let scale = max_abs(&m) * qdd.amax() + b.amax() + 5.0;
        prop_assert!(f[0].abs() <= 1e-11 * scale, "passive residual {}", f[0]);
        for i in 1..n {
            prop_assert!((f[i] - tau[i - 1]).abs() <= 1e-11 * scale);
        }
        // The same through the separately computed M and bias: M q̈ + b = [0, τ].
        let lhs = &m * &qdd + &b;
        prop_assert!(lhs[0].abs() <= 1e-11 * scale);
        for i in 1..n {
            prop_assert!((lhs[i] - tau[i - 1]).abs() <= 1e-11 * scale);
        }
    }

    #[test]
    fn external_force_enters_as_a_generalised_force((r, q, qd, tau) in robot_state()) {
        let n = r.n();
        let mut ws = Workspace::new(&r);
        let f_ext: Vec<f64> = (0..n).map(|i| 0.3 * i as f64 - 0.4).collect();
        let mut qdd = vec![0.0; n];
        r.forward_dynamics_into(&q, &qd, &tau, Some(&f_ext), &mut ws, &mut qdd).unwrap();
        let f = r.inverse_dynamics(&q, &qd, &qdd).unwrap();
        let m = r.mass_matrix(&q).unwrap();
        let scale = max_abs(&m) * qdd.iter().fold(0.0f64, |a, x| a.max(x.abs())) + 10.0;
        for i in 0..n {
            let u = if i == 0 { 0.0 } else { tau[i - 1] } + f_ext[i];
            prop_assert!((f[i] - u).abs() <= 1e-11 * scale);
        }
    }

    /// `qdᵀ(½Ṁ − C)qd = 0` (Ṁ − 2C skew-symmetric), with Ṁ by central differences along qd and
    /// `C qd = bias − gravity`.
    #[test]
    fn power_identity_mdot_minus_2c((r, q, qd, _tau) in robot_state()) {
        let h = 1e-6;
        let mdot = (r.mass_matrix(&shifted(&q, &qd, h)).unwrap()
            - r.mass_matrix(&shifted(&q, &qd, -h)).unwrap())
            / (2.0 * h);
        let cqd = r.bias(&q, &qd).unwrap() - r.gravity(&q).unwrap();
        let v = DVector::from_column_slice(&qd);
        let half_mdot = 0.5 * v.dot(&(&mdot * &v));
        let vc = v.dot(&cqd);
        let scale = max_abs(&r.mass_matrix(&q).unwrap()) * v.amax().powi(3) * (q.len() as f64);
        prop_assert!((half_mdot - vc).abs() <= 1e-7 * scale, "{half_mdot} vs {vc}");
    }

    /// The whole Coriolis vector from the Lagrangian: `C qd = Ṁ qd − ½ ∂(qdᵀ M qd)/∂q`.
    #[test]
    fn coriolis_matches_lagrangian((r, q, qd, _tau) in robot_state()) {
        let n = r.n();
        let h = 1e-6;
        let v = DVector::from_column_slice(&qd);
        let mdot = (r.mass_matrix(&shifted(&q, &qd, h)).unwrap()
            - r.mass_matrix(&shifted(&q, &qd, -h)).unwrap())
            / (2.0 * h);
        let mut expected = &mdot * &v;
        for k in 0..n {
            let e = unit(n, k);
            let tp = r.energy(&shifted(&q, &e, h), &qd).unwrap().0;
            let tm = r.energy(&shifted(&q, &e, -h), &qd).unwrap().0;
            expected[k] -= (tp - tm) / (2.0 * h);
        }
        let cqd = r.bias(&q, &qd).unwrap() - r.gravity(&q).unwrap();
        let scale = max_abs(&r.mass_matrix(&q).unwrap()) * v.amax().powi(2) * (n as f64);
        prop_assert!((&cqd - &expected).amax() <= 1e-7 * (1.0 + scale), "{cqd} vs {expected}");
    }

    #[test]
    fn linearisation_matches_central_differences((r, q, qd, tau) in robot_state_with_long_chains()) {
        let n = r.n();
        let (a, b) = r.linearize(&q, &qd, &tau).unwrap();
        prop_assert_eq!(a.shape(), (2 * n, 2 * n));
        prop_assert_eq!(b.shape(), (2 * n, n - 1));
        let f = |q: &[f64], qd: &[f64], tau: &[f64]| -> DVector<f64> {
            let qdd = r.forward_dynamics(q, qd, tau).unwrap();
            DVector::from_iterator(2 * n, qd.iter().copied().chain(qdd.iter().copied()))
        };
        let h = 1e-6;
        let mut a_fd = DMatrix::zeros(2 * n, 2 * n);
        let mut b_fd = DMatrix::zeros(2 * n, n - 1);
        for k in 0..n {
            let e = unit(n, k);
            let col = (f(&shifted(&q, &e, h), &qd, &tau) - f(&shifted(&q, &e, -h), &qd, &tau))
                / (2.0 * h);
            a_fd.set_column(k, &col);
            let col = (f(&q, &shifted(&qd, &e, h), &tau) - f(&q, &shifted(&qd, &e, -h), &tau))
                / (2.0 * h);
            a_fd.set_column(n + k, &col);
        }
        for k in 0..n - 1 {
            let e = unit(n - 1, k);
            let col = (f(&q, &qd, &shifted(&tau, &e, h)) - f(&q, &qd, &shifted(&tau, &e, -h)))
                / (2.0 * h);
            b_fd.set_column(k, &col);
        }
        let tol_a = 1e-6 * (1.0 + max_abs(&a_fd));
        let tol_b = 1e-6 * (1.0 + max_abs(&b_fd));
        prop_assert!(max_abs(&(&a - &a_fd)) <= tol_a, "A {a} vs {a_fd}");
        prop_assert!(max_abs(&(&b - &b_fd)) <= tol_b, "B {b} vs {b_fd}");
        // The structure is exact, not approximate: ∂q̇/∂q = 0, ∂q̇/∂q̇ = I, ∂q̇/∂τ = 0.
        for i in 0..n {
            for k in 0..2 * n {
                prop_assert_eq!(a[(i, k)], if k == n + i { 1.0 } else { 0.0 });
            }
            for k in 0..n - 1 {
                prop_assert_eq!(b[(i, k)], 0.0);
            }
        }
    }

    #[test]
    fn tip_jacobian_matches_finite_differences((r, q, qd, _tau) in robot_state()) {
        let n = r.n();
        let j = r.tip_jacobian(&q).unwrap();
        prop_assert_eq!(j.shape(), (2, n));
        let h = 1e-6;
        for k in 0..n {
            let e = unit(n, k);
            let p = r.tip(&shifted(&q, &e, h)).unwrap();
            let m = r.tip(&shifted(&q, &e, -h)).unwrap();
            for d in 0..2 {
                let fd = (p[d] - m[d]) / (2.0 * h);
                prop_assert!((j[(d, k)] - fd).abs() <= 1e-8, "J[{d},{k}] {} vs {fd}", j[(d, k)]);
            }
        }
        let v = r.tip_velocity(&q, &qd).unwrap();
        let jv = &j * DVector::from_column_slice(&qd);
        prop_assert!((v[0] - jv[0]).abs() <= 1e-14 * (1.0 + jv.amax()));
        prop_assert!((v[1] - jv[1]).abs() <= 1e-14 * (1.0 + jv.amax()));
    }

    /// Point Jacobians of every link vs finite differences of the point's position, and the
    /// generalised force of a planar force equals its virtual work `fᵀ J`.
    #[test]
    fn point_jacobian_and_generalised_force((r, q, _qd, _tau) in robot_state(), frac in 0.0..=1.0f64) {
        let n = r.n();
        let point = |q: &[f64], link: usize, s: f64| -> [f64; 2] {
            let pts = r.joint_positions(q).unwrap();
            let th = absolute(q)[link];
            [pts[link][0] + s * th.cos(), pts[link][1] + s * th.sin()]
        };
        let h = 1e-6;
        let force = [0.7, -1.3];
        for link in 0..n {
            let s = frac * r.lengths()[link];
            let j = r.point_jacobian(&q, link, s).unwrap();
            for k in 0..n {
                let e = unit(n, k);
                let p = point(&shifted(&q, &e, h), link, s);
                let m = point(&shifted(&q, &e, -h), link, s);
                for d in 0..2 {
                    let fd = (p[d] - m[d]) / (2.0 * h);
                    prop_assert!((j[(d, k)] - fd).abs() <= 1e-8);
                }
            }
            let g = r.generalized_force(&q, link, s, force).unwrap();
            for k in 0..n {
                let w = force[0] * j[(0, k)] + force[1] * j[(1, k)];
                prop_assert!((g[k] - w).abs() <= 1e-14);
            }
        }
    }

    #[test]
    fn joint_positions_are_the_chain((r, q, _qd, _tau) in robot_state()) {
        let pts = r.joint_positions(&q).unwrap();
        prop_assert_eq!(pts.len(), r.n() + 1);
        prop_assert_eq!(pts[0], [0.0, 0.0]);
        let th = absolute(&q);
        for i in 0..r.n() {
            let dx = pts[i + 1][0] - pts[i][0];
            let dy = pts[i + 1][1] - pts[i][1];
            prop_assert!((dx - r.lengths()[i] * th[i].cos()).abs() <= 1e-14);
            prop_assert!((dy - r.lengths()[i] * th[i].sin()).abs() <= 1e-14);
        }
        prop_assert_eq!(r.tip(&q).unwrap(), pts[r.n()]);
    }
}

/// Net actuator work `Σ_k Σ_i τ_ik (q_i(k+1) − q_i(k))` and the energy change `E(T) − E(0)` of an
/// RK4 rollout from rest at `q1 = −1.2` under the ZOH torques `tau` (one row per `hold` steps).
fn work_and_energy_change(r: &Robot, tau: &[f64], hold: usize, dt: f64) -> (f64, f64, f64) {
    let (n, nu) = (r.n(), r.nu());
    let steps = tau.len() / nu * hold;
    let fine: Vec<f64> = (0..steps)
        .flat_map(|k| tau[(k / hold) * nu..(k / hold + 1) * nu].iter().copied())
        .collect();
    let mut x0 = vec![0.0; 2 * n];
    x0[0] = -1.2;
    let xs = rollout(r, &x0, &fine, dt, None).unwrap();
    let state = |k: usize| &xs[k * 2 * n..(k + 1) * 2 * n];
    let (mut work, mut work_abs) = (0.0, 0.0);
    for k in 0..steps {
        for i in 0..nu {
            let w = fine[k * nu + i] * (state(k + 1)[1 + i] - state(k)[1 + i]);
            work += w;
            work_abs += w.abs();
        }
    }
    let de = total_energy(r, state(steps)) - total_energy(r, state(0));
    (de, work, work_abs)
}

/// Smooth torques `amp·sin(w t)` sampled every `dt` (K rows of n−1).
fn sine_torques(nu: usize, steps: usize, dt: f64, amp: &[f64], w: &[f64]) -> Vec<f64> {
    let mut tau = vec![0.0; steps * nu];
    for k in 0..steps {
        for i in 0..nu {
            tau[k * nu + i] = amp[i % amp.len()] * (w[i % w.len()] * k as f64 * dt).sin();
        }
    }
    tau
}

/// With zero-order-hold torques the actuator work over a step is exactly `τ·Δq` per joint, so
/// `E(T) − E(0)` equals the work up to RK4's error, which must shrink at fourth order.
#[test]
fn energy_change_equals_actuator_work_for_the_paper_robot() {
    let r = Robot::paper();
    let tau = sine_torques(3, 2000, 1e-3, &[1.5, -2.0, 1.0], &[3.0, 4.5, 6.0]);
    let (de, work, work_abs) = work_and_energy_change(&r, &tau, 1, 1e-3);
    assert!(work_abs > 1.0, "the torques must do work ({work_abs} J)");
    assert!((de - work).abs() < 1e-7, "ΔE {de} J vs work {work} J");
}

proptest! {
    #![proptest_config(cfg(12))]

    #[test]
    fn energy_change_converges_to_actuator_work(
        r in physical_robot(),
        amp in proptest::collection::vec(0.2..1.0f64, 6),
        w in proptest::collection::vec(1.0..6.0f64, 6),
    ) {
        // Torques that accelerate the smallest link inertia (about its joint) by ≤ 20 rad/s², so
        // the motion stays a swing that 1 ms steps resolve.
        let scale = 20.0
            * (0..r.n())
                .map(|i| r.inertias()[i] + r.masses()[i] * r.coms()[i][0].powi(2))
                .fold(f64::INFINITY, f64::min);
        let amp: Vec<f64> = amp.iter().map(|a| a * scale).collect();
        let tau = sine_torques(r.nu(), 500, 1e-3, &amp, &w);
        let (de1, w1, work_abs) = work_and_energy_change(&r, &tau, 1, 1e-3);
        let (de2, w2, _) = work_and_energy_change(&r, &tau, 2, 0.5e-3);
        let (e1, e2) = ((de1 - w1).abs(), (de2 - w2).abs());
        prop_assert!(work_abs > 1e-6, "the torques must do work ({work_abs} J)");
        prop_assert!(e1 <= 1e-3 * (1.0 + work_abs), "ΔE {de1} vs work {w1}");
        // Halving the step must cut the gap ~16× (fourth order), unless it is at round-off.
        prop_assert!(e2 <= 1e-10 * (1.0 + work_abs) || e2 <= e1 / 10.0, "gap {e1} → {e2}");
    }
}

#[test]
fn unforced_rk4_conserves_energy_of_the_paper_robot() {
    let r = Robot::paper();
    let mut x0 = [0.0; 8];
    x0[..4].copy_from_slice(&Q0);
    let xs = rollout(&r, &x0, &vec![0.0; 2000 * 3], 1e-3, None).unwrap();
    assert_eq!(xs.len(), 2001 * 8);
    let e0 = total_energy(&r, &x0);
    let mut drift: f64 = 0.0;
    for x in xs.chunks(8) {
        drift = drift.max((total_energy(&r, x) - e0).abs());
    }
    assert!(drift < 1e-7, "energy drift {drift} J");
    // The robot really swings (a frozen rollout would conserve energy trivially).
    let last = &xs[2000 * 8..];
    let speed: f64 = last[4..].iter().map(|v| v * v).sum::<f64>().sqrt();
    let moved: f64 = (0..4).map(|i| (last[i] - x0[i]).abs()).sum();
    assert!(speed > 0.1 || moved > 0.1, "{last:?}");
}

#[test]
fn step_by_step_equals_rollout_and_f_ext_is_used() {
    let r = Robot::paper();
    let mut x = [0.0; 8];
    x[..4].copy_from_slice(&Q0);
    let tau: Vec<f64> = (0..300).map(|k| (k as f64 * 0.01).sin()).collect();
    let xs = rollout(&r, &x, &tau, 1e-3, None).unwrap();
    let mut rk = Rk4::new(&r);
    for k in 0..100 {
        rk.step(&r, &mut x, &tau[3 * k..3 * k + 3], None, 1e-3)
            .unwrap();
    }
    assert_eq!(&x[..], &xs[100 * 8..101 * 8]);
    // A constant external force changes the motion, as its generalised force predicts.
    let mut y = x;
    let f = r.generalized_force(&x[..4], 3, 0.355, [0.0, 5.0]).unwrap();
    rk.step(&r, &mut x, &[0.0; 3], None, 1e-3).unwrap();
    rk.step(&r, &mut y, &[0.0; 3], Some(f.as_slice()), 1e-3)
        .unwrap();
    assert!(x.iter().zip(&y).any(|(a, b)| (a - b).abs() > 1e-9));
}

#[test]
fn tip_of_the_paper_start_pose() {
    let t = Robot::paper().tip(&Q0).unwrap();
    assert!((t[0] + 1.014).abs() < 1e-3, "{t:?}");
    assert!((t[1] + 0.017).abs() < 1e-3, "{t:?}");
    // Hanging straight down: tip at (0, −Σ L), zero gravity torque, minimum potential.
    let r = Robot::paper();
    let down = [-std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0];
    let t = r.tip(&down).unwrap();
    assert!(t[0].abs() < 1e-15 && (t[1] + 1.42).abs() < 1e-12, "{t:?}");
    assert!(r.gravity(&down).unwrap().amax() < 1e-12);
    let (_, v_down) = r.energy(&down, &[0.0; 4]).unwrap();
    let (_, v0) = r.energy(&Q0, &[0.0; 4]).unwrap();
    assert!(v_down < v0);
}

#[test]
fn reversed_robot_is_the_same_body() {
    // The chain hung from its other end in the mirrored pose has the same kinetic energy for the
    // same motion: compare with the first-principles mass matrix of the reversed parameters.
    let r = Robot::paper_with_ratio(0.3).unwrap();
    let rev = r.reversed();
    assert_eq!(rev.n(), r.n());
    assert!((rev.total_mass() - r.total_mass()).abs() < 1e-15);
    let q = [0.4, -0.3, 1.1, 0.2];
    let (m_ref, _) = reference_mass_and_potential(&rev, &q);
    let m = rev.mass_matrix(&q).unwrap();
    assert!(max_abs(&(&m - &m_ref)) < 1e-12);
    for (c, l) in rev.coms().iter().zip(rev.lengths()) {
        assert!(c[0] >= 0.0 && c[0] <= *l && c[1] == 0.0);
    }
}

fn base() -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    (vec![0.3; 3], vec![0.5; 3], vec![0.1; 3], vec![0.01; 3])
}

fn assert_names(e: brachiation::Error, field: &str) {
    match &e {
        brachiation::Error::InvalidParameter { field: f, .. } => assert_eq!(f, field, "{e}"),
        other => panic!("expected InvalidParameter for {field}, got {other:?}"),
    }
    assert!(e.to_string().contains(field), "{e}");
}

#[test]
fn bad_parameters_are_errors_naming_the_field() {
    let bad = [0.0, -0.1, f64::NAN, f64::INFINITY];
    for x in bad {
        let (mut l, m, c, i) = base();
        l[1] = x;
        assert_names(Robot::new(l, m, c, i, 0.02).unwrap_err(), "lengths");
        let (l, mut m, c, i) = base();
        m[2] = x;
        assert_names(Robot::new(l, m, c, i, 0.02).unwrap_err(), "masses");
        let (l, m, c, mut i) = base();
        i[0] = x;
        assert_names(Robot::new(l, m, c, i, 0.02).unwrap_err(), "inertias");
        let (l, m, c, i) = base();
        assert_names(
            Robot::with_torque_limit(l, m, c, i, 0.02, x).unwrap_err(),
            "torque_limit",
        );
    }
    for x in [-0.01, 0.31, f64::NAN, f64::NEG_INFINITY] {
        let (l, m, mut c, i) = base();
        c[1] = x;
        assert_names(Robot::new(l, m, c, i, 0.02).unwrap_err(), "coms");
    }
    for x in [-0.01, f64::NAN, f64::INFINITY] {
        let (l, m, c, i) = base();
        assert_names(Robot::new(l, m, c, i, x).unwrap_err(), "link_radius");
    }
    // Mismatched lengths name the array that disagrees with `lengths`; one link is too few.
    let (l, _, c, i) = base();
    assert_names(
        Robot::new(l, vec![0.5; 4], c, i, 0.02).unwrap_err(),
        "masses",
    );
    let (l, m, _, i) = base();
    assert_names(Robot::new(l, m, vec![0.1; 2], i, 0.02).unwrap_err(), "coms");
    let (l, m, c, _) = base();
    assert_names(Robot::new(l, m, c, vec![], 0.02).unwrap_err(), "inertias");
    assert_names(
        Robot::new(vec![0.3], vec![0.5], vec![0.1], vec![0.01], 0.02).unwrap_err(),
        "lengths",
    );
    assert_names(
        Robot::new(vec![], vec![], vec![], vec![], 0.02).unwrap_err(),
        "lengths",
    );
    for r2 in [0.0, 1.0, -0.5, f64::NAN] {
        assert_names(Robot::paper_with_ratio(r2).unwrap_err(), "r2");
    }
    // A COM exactly at either end, and zero radius, are physical.
    let (l, m, _, i) = base();
    assert!(Robot::new(l, m, vec![0.0, 0.3, 0.15], i, 0.0).is_ok());
}
