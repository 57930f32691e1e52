//! The general planar chain (issue 22): identities on random general chains, `from_links`
//! validation, and the paper's robot unchanged by the generalisation.
//!
//! General chains here have joint placements `(x, y, α)` with rotated frames, off-axis COMs,
//! armature, any set of actuated joints (joint 1 included), a tip anywhere in the last link's
//! frame and any gravity. The references are written from first principles (frame composition,
//! COM Jacobians `ẑ × (c_i − o_k)`), independently of the crate's closed form. The
//! cross-checks against Pinocchio and MuJoCo are in `tests/test_general_chain.py`.

use brachiation::model::Link;
use brachiation::{rollout, Robot};
use nalgebra::{DMatrix, DVector, SymmetricEigen};
use proptest::prelude::*;

/// One link's random parameters: placement, mass, COM, inertia, armature, actuated.
type LinkParams = (f64, f64, f64, f64, f64, f64, f64, f64, bool);

fn link_params() -> impl Strategy<Value = LinkParams> {
    (
        -0.4..0.4f64,
        -0.4..0.4f64,
        -std::f64::consts::PI..std::f64::consts::PI,
        0.1..1.5f64,
        -0.3..0.3f64,
        -0.3..0.3f64,
        1e-3..0.05f64,
        prop_oneof![Just(0.0), 0.0..0.02f64],
        any::<bool>(),
    )
}

fn general_link(i: usize, p: &LinkParams) -> Link {
    let mut link = Link::rod(i, 0.0, p.3, 0.0, p.6, 1.0 + i as f64);
    link.joint_xy = if i == 0 { [0.0, 0.0] } else { [p.0, p.1] };
    link.joint_angle = p.2;
    link.com = [p.4, p.5];
    link.armature = p.7;
    link.actuated = p.8;
    link
}

/// A random general chain with 2…8 links (at least one of them actuated).
fn general_robot() -> impl Strategy<Value = Robot> {
    (
        proptest::collection::vec(link_params(), 2..=8),
        (-0.4..0.4f64, -0.4..0.4f64),
        prop_oneof![Just(9.81), Just(0.0), 0.0..20.0f64],
    )
        .prop_map(|(params, tip, g)| {
            let mut links: Vec<Link> = params
                .iter()
                .enumerate()
                .map(|(i, p)| general_link(i, p))
                .collect();
            if !links.iter().any(|l| l.actuated) {
                links.last_mut().expect("n ≥ 2").actuated = true;
            }
            Robot::from_links(links, [tip.0, tip.1], 0.02, g).expect("valid by construction")
        })
}

/// A general robot with a state: angles in ±π, rates in ±3 rad/s, torques in ±5 N·m.
fn robot_state() -> impl Strategy<Value = (Robot, Vec<f64>, Vec<f64>, Vec<f64>)> {
    general_robot().prop_flat_map(|r| {
        let (n, nu) = (r.n(), r.nu());
        (
            Just(r),
            proptest::collection::vec(-std::f64::consts::PI..std::f64::consts::PI, n),
            proptest::collection::vec(-3.0..3.0f64, n),
            proptest::collection::vec(-5.0..5.0f64, nu),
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

/// World frames of the links: origin `o_i` and absolute angle `θ_i` (by composing the
/// placements `(x, y, α)` with the joint angles).
fn frames(r: &Robot, q: &[f64]) -> Vec<([f64; 2], f64)> {
    let (mut o, mut th) = ([0.0, 0.0], 0.0);
    let mut out = Vec::new();
    for (i, p) in r.placements().iter().enumerate() {
        let (s, c) = f64::sin_cos(th);
        o = [o[0] + c * p[0] - s * p[1], o[1] + s * p[0] + c * p[1]];
        th += p[2] + q[i];
        out.push((o, th));
    }
    out
}

fn local_to_world(frame: &([f64; 2], f64), p: [f64; 2]) -> [f64; 2] {
    let (o, th) = frame;
    let (s, c) = th.sin_cos();
    [o[0] + c * p[0] - s * p[1], o[1] + s * p[0] + c * p[1]]
}

/// `M = Σ m_i J_iᵀ J_i + I_i w_iᵀ w_i + diag(armature)` with the COM Jacobian column
/// `∂c_i/∂q_k = ẑ × (c_i − o_k)` for `k ≤ i`; and `V = Σ m_i g y_i` (reference at the grip).
fn reference_mass_and_potential(r: &Robot, q: &[f64]) -> (DMatrix<f64>, f64) {
    let n = r.n();
    let fr = frames(r, q);
    let mut mm = DMatrix::from_diagonal(&DVector::from_column_slice(r.armature()));
    let mut pot = 0.0;
    for i in 0..n {
        let c = local_to_world(&fr[i], r.coms()[i]);
        let mut j = DMatrix::zeros(2, n);
        let mut w = DMatrix::zeros(1, n);
        for k in 0..=i {
            let o = fr[k].0;
            j[(0, k)] = -(c[1] - o[1]);
            j[(1, k)] = c[0] - o[0];
            w[(0, k)] = 1.0;
        }
        mm += r.masses()[i] * j.transpose() * &j + r.inertias()[i] * w.transpose() * &w;
        pot += r.masses()[i] * r.g() * c[1];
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

/// `Bτ`: the actuated torques spread over the joints.
fn spread(r: &Robot, tau: &[f64]) -> DVector<f64> {
    let mut u = DVector::zeros(r.n());
    for (t, &j) in tau.iter().zip(r.actuated_joints()) {
        u[j] += t;
    }
    u
}

proptest! {
    #![proptest_config(cfg(96))]

    #[test]
    fn mass_matrix_is_spd_and_matches_first_principles((r, q, qd, _tau) in robot_state()) {
        let m = r.mass_matrix(&q).unwrap();
        prop_assert_eq!(&m, &m.transpose());
        let eig = SymmetricEigen::new(m.clone()).eigenvalues;
        prop_assert!(eig.min() > 0.0, "eigenvalues {}", eig);
        let (m_ref, v_ref) = reference_mass_and_potential(&r, &q);
        prop_assert!(max_abs(&(&m - &m_ref)) <= 1e-12 * max_abs(&m_ref), "{} vs {}", m, m_ref);
        let (kin, pot) = r.energy(&q, &qd).unwrap();
        let qdv = DVector::from_column_slice(&qd);
        let kin_ref = 0.5 * qdv.dot(&(&m_ref * &qdv));
        prop_assert!((kin - kin_ref).abs() <= 1e-12 * (1.0 + kin_ref), "{} vs {}", kin, kin_ref);
        prop_assert!((pot - v_ref).abs() <= 1e-12 * (1.0 + v_ref.abs()), "{} vs {}", pot, v_ref);
    }

    #[test]
    fn kinematics_match_frame_composition((r, q, qd, _tau) in robot_state()) {
        let n = r.n();
        let fr = frames(&r, &q);
        let pts = r.joint_positions(&q).unwrap();
        for i in 0..n {
            prop_assert!((pts[i][0] - fr[i].0[0]).abs() + (pts[i][1] - fr[i].0[1]).abs() < 1e-14);
        }
        let tip = local_to_world(&fr[n - 1], r.tip_offset());
        prop_assert!((pts[n][0] - tip[0]).abs() + (pts[n][1] - tip[1]).abs() < 1e-14);
        // Tip Jacobian column k: ẑ × (tip − o_k).
        let jac = r.tip_jacobian(&q).unwrap();
        for k in 0..n {
            let o = fr[k].0;
            prop_assert!((jac[(0, k)] + (tip[1] - o[1])).abs() < 1e-14);
            prop_assert!((jac[(1, k)] - (tip[0] - o[0])).abs() < 1e-14);
        }
        let v = r.tip_velocity(&q, &qd).unwrap();
        let v_ref = &jac * DVector::from_column_slice(&qd);
        prop_assert!((v[0] - v_ref[0]).abs() + (v[1] - v_ref[1]).abs() < 1e-13);
    }

    #[test]
    fn bias_is_the_lagrangian_one((r, q, qd, _tau) in robot_state()) {
        // Gravity: G = ∂V/∂q. Velocity terms: C q̇ = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q, by central
        // differences of the first-principles mass matrix and potential.
        let n = r.n();
        let h = 1e-5;
        let qdv = DVector::from_column_slice(&qd);
        let mut g_ref = DVector::zeros(n);
        let mut dkin = DVector::zeros(n);
        for k in 0..n {
            let e = unit(n, k);
            let (mp, vp) = reference_mass_and_potential(&r, &shifted(&q, &e, h));
            let (mm, vm) = reference_mass_and_potential(&r, &shifted(&q, &e, -h));
            g_ref[k] = (vp - vm) / (2.0 * h);
            dkin[k] = 0.5 * qdv.dot(&((mp - mm) * &qdv)) / (2.0 * h);
        }
        let mdot = (reference_mass_and_potential(&r, &shifted(&q, &qd, h)).0
            - reference_mass_and_potential(&r, &shifted(&q, &qd, -h)).0)
            / (2.0 * h);
        let c_ref = mdot * &qdv - dkin;
        let g = r.gravity(&q).unwrap();
        let b = r.bias(&q, &qd).unwrap();
        let scale = 1.0 + g_ref.amax() + c_ref.amax();
        prop_assert!((&g - &g_ref).amax() <= 1e-8 * scale, "G {} vs {}", g, g_ref);
        prop_assert!((&b - &g - &c_ref).amax() <= 1e-8 * scale, "C {} vs {}", b - g, c_ref);
    }

    #[test]
    fn inverse_of_forward_is_the_actuation((r, q, qd, tau) in robot_state()) {
        let qdd = r.forward_dynamics(&q, &qd, &tau).unwrap();
        let f = r.inverse_dynamics(&q, &qd, qdd.as_slice()).unwrap();
        let m = r.mass_matrix(&q).unwrap();
        let scale = 1.0 + (&m * &qdd).amax() + r.bias(&q, &qd).unwrap().amax();
        prop_assert!((&f - spread(&r, &tau)).amax() <= 1e-12 * scale, "{} vs Bτ", f);
        // And the forward dynamics solves M q̈ = Bτ − b.
        let rhs = spread(&r, &tau) - r.bias(&q, &qd).unwrap();
        prop_assert!((&m * &qdd - rhs).amax() <= 1e-12 * scale);
    }

    #[test]
    fn linearize_matches_central_differences((r, q, qd, tau) in robot_state()) {
        let n = r.n();
        let (a, b) = r.linearize(&q, &qd, &tau).unwrap();
        let h = 1e-6;
        let f = |q: &[f64], qd: &[f64], tau: &[f64]| r.forward_dynamics(q, qd, tau).unwrap();
        let scale = 1.0 + max_abs(&a) + max_abs(&b);
        for k in 0..n {
            let e = unit(n, k);
            let dq = (f(&shifted(&q, &e, h), &qd, &tau) - f(&shifted(&q, &e, -h), &qd, &tau)) / (2.0 * h);
            let dv = (f(&q, &shifted(&qd, &e, h), &tau) - f(&q, &shifted(&qd, &e, -h), &tau)) / (2.0 * h);
            for i in 0..n {
                prop_assert!((a[(n + i, k)] - dq[i]).abs() <= 1e-6 * scale);
                prop_assert!((a[(n + i, n + k)] - dv[i]).abs() <= 1e-6 * scale);
                prop_assert_eq!(a[(i, n + k)], if i == k { 1.0 } else { 0.0 });
            }
        }
        for k in 0..r.nu() {
            let e = unit(r.nu(), k);
            let du = (f(&q, &qd, &shifted(&tau, &e, h)) - f(&q, &qd, &shifted(&tau, &e, -h))) / (2.0 * h);
            for i in 0..n {
                prop_assert!((b[(n + i, k)] - du[i]).abs() <= 1e-6 * scale);
            }
        }
    }

    #[test]
    fn reversed_is_the_same_physical_chain((r, q, qd, _tau) in robot_state()) {
        let n = r.n();
        let rev = r.reversed();
        // The state map of `traversal.regrasp_state`: q'_1 = Σq + π, q'_i = −q_{n+2−i}.
        let mut q2 = vec![q.iter().sum::<f64>() + std::f64::consts::PI];
        q2.extend(q[1..].iter().rev().map(|x| -x));
        let mut qd2 = vec![qd.iter().sum::<f64>()];
        qd2.extend(qd[1..].iter().rev().map(|x| -x));
        let pts = r.joint_positions(&q).unwrap();
        let pts2 = rev.joint_positions(&q2).unwrap();
        let tip = pts[n];
        for k in 0..=n {
            let p = pts[n - k];
            prop_assert!((pts2[k][0] - (p[0] - tip[0])).abs() < 1e-13);
            prop_assert!((pts2[k][1] - (p[1] - tip[1])).abs() < 1e-13);
        }
        // The old grip, now the tip, moves relative to the old tip as minus its velocity.
        let (v, v2) = (r.tip_velocity(&q, &qd).unwrap(), rev.tip_velocity(&q2, &qd2).unwrap());
        prop_assert!((v[0] + v2[0]).abs() + (v[1] + v2[1]).abs() < 1e-12);
        // Kinetic energy agrees only seen from the same frame: with the tip at rest (a catch),
        // the reversed chain's fixed grip is the original's resting tip. Project q̇ onto the
        // null space of the tip Jacobian: q̇ ← q̇ − Jᵀ(JJᵀ)⁻¹J q̇ (or rest, if J is singular).
        let jac = r.tip_jacobian(&q).unwrap();
        let qdv = DVector::from_column_slice(&qd);
        let jjt = &jac * jac.transpose();
        let qd_rest: Vec<f64> = match jjt.clone().try_inverse() {
            Some(inv) if jjt.determinant().abs() > 1e-9 => {
                (&qdv - jac.transpose() * inv * (&jac * &qdv)).as_slice().to_vec()
            }
            _ => vec![0.0; n],
        };
        let mut qd2 = vec![qd_rest.iter().sum::<f64>()];
        qd2.extend(qd_rest[1..].iter().rev().map(|x| -x));
        let (kin, pot) = r.energy(&q, &qd_rest).unwrap();
        let (kin2, pot2) = rev.energy(&q2, &qd2).unwrap();
        // The new joint 1 keeps the grip's armature a_1 (by design), now turning at Σq̇.
        let a1 = r.armature()[0];
        let kin = kin + 0.5 * a1 * (qd2[0] * qd2[0] - qd_rest[0] * qd_rest[0]);
        prop_assert_eq!(rev.armature()[0], a1);
        prop_assert!((kin - kin2).abs() <= 1e-12 * (1.0 + kin), "{} vs {}", kin, kin2);
        let shift = r.total_mass() * r.g() * tip[1];
        prop_assert!((pot - shift - pot2).abs() <= 1e-12 * (1.0 + pot.abs()));
    }
}

proptest! {
    #![proptest_config(cfg(24))]

    #[test]
    fn unforced_rollout_conserves_energy((r, q, qd, _tau) in robot_state()) {
        let n = r.n();
        let qd: Vec<f64> = qd.iter().map(|v| 0.3 * v).collect();
        let x0: Vec<f64> = q.iter().chain(&qd).copied().collect();
        let steps = 500;
        let xs = rollout(&r, &x0, &vec![0.0; steps * r.nu()], 1e-3, None).unwrap();
        let e = |x: &[f64]| {
            let (k, p) = r.energy(&x[..n], &x[n..]).unwrap();
            k + p
        };
        let e0 = e(&x0);
        // Scale: the largest potential swing plus the start's kinetic energy.
        let reach: f64 = r
            .placements()
            .iter()
            .zip(r.coms())
            .map(|(p, c)| p[0].hypot(p[1]) + c[0].hypot(c[1]))
            .sum();
        let scale = r.g() * r.total_mass() * reach + r.energy(&q, &qd).unwrap().0 + 1e-3;
        let drift = xs
            .chunks(2 * n)
            .map(|x| (e(x) - e0).abs())
            .fold(0.0, f64::max);
        prop_assert!(drift <= 1e-6 * scale, "drift {drift:e} of scale {scale}");
    }
}

// --- from_links validation ---------------------------------------------------------------------

fn two_links() -> Vec<Link> {
    vec![
        Link::rod(0, 0.0, 1.0, 0.1, 0.01, 3.0),
        Link::rod(1, 0.3, 0.6, 0.15, 0.01, 3.0),
    ]
}

fn err_of(links: Vec<Link>, tip: [f64; 2]) -> String {
    Robot::from_links(links, tip, 0.02, 9.81)
        .expect_err("invalid robot accepted")
        .to_string()
}

#[test]
fn from_links_accepts_the_valid_base() {
    let r = Robot::from_links(two_links(), [0.3, 0.0], 0.02, 9.81).unwrap();
    assert_eq!((r.n(), r.nu()), (2, 1));
}

#[test]
fn from_links_refuses_a_grip_off_the_origin() {
    let mut links = two_links();
    links[0].joint_xy = [0.0, 0.01];
    let e = err_of(links, [0.3, 0.0]);
    assert!(e.contains("placements") && e.contains("grip"), "{e}");
}

#[test]
fn from_links_refuses_a_chain_without_a_motor() {
    let mut links = two_links();
    links[1].actuated = false;
    let e = err_of(links, [0.3, 0.0]);
    assert!(e.contains("actuated"), "{e}");
}

#[test]
fn from_links_refuses_negative_armature() {
    let mut links = two_links();
    links[1].armature = -1e-3;
    let e = err_of(links, [0.3, 0.0]);
    assert!(e.contains("armature") && e.contains("entry 1"), "{e}");
}

#[test]
fn from_links_refuses_non_finite_placements_and_tips() {
    for (k, bad) in [(0, f64::NAN), (1, f64::INFINITY), (2, f64::NEG_INFINITY)] {
        let mut links = two_links();
        match k {
            0 => links[1].joint_xy[0] = bad,
            1 => links[1].joint_xy[1] = bad,
            _ => links[1].joint_angle = bad,
        }
        let e = err_of(links, [0.3, 0.0]);
        assert!(e.contains("placements") && e.contains("not finite"), "{e}");
    }
    let e = err_of(two_links(), [0.3, f64::NAN]);
    assert!(e.contains("tip_offset"), "{e}");
    let mut links = two_links();
    links[0].com = [0.1, f64::NAN];
    assert!(err_of(links, [0.3, 0.0]).contains("coms"));
}

#[test]
fn from_links_refuses_a_bad_torque_limit_of_an_actuated_joint_only() {
    let mut links = two_links();
    links[0].torque_limit = -1.0; // passive: not read
    assert!(Robot::from_links(links.clone(), [0.3, 0.0], 0.02, 9.81).is_ok());
    links[1].torque_limit = 0.0;
    let e = err_of(links, [0.3, 0.0]);
    assert!(e.contains("torque_limit") && e.contains("joint 2"), "{e}");
}

// --- the paper's robot is unchanged ------------------------------------------------------------

/// Table I as explicit rods (CONVENTIONS.md).
fn paper_from_links() -> Robot {
    let l = 0.355;
    let masses = [0.35, 0.56, 0.56, 0.35];
    let coms = [0.2059, 0.1832, 0.1718, 0.1491];
    let inertias = [0.015, 0.024, 0.024, 0.015];
    let links = (0..4)
        .map(|i| {
            let offset = if i == 0 { 0.0 } else { l };
            Link::rod(i, offset, masses[i], coms[i], inertias[i], 5.0)
        })
        .collect();
    Robot::from_links(links, [l, 0.0], 0.02, 9.81).unwrap()
}

#[test]
fn paper_through_from_links_equals_paper() {
    let p = Robot::paper();
    assert_eq!(paper_from_links(), p);
    assert!(p.is_rod_chain());
    assert_eq!(p.actuated(), [false, true, true, true]);
    assert_eq!(p.torque_limits(), [5.0; 3]);
}

/// Values printed at commit 1d592b0 (before the general chain), full precision (Python's
/// `repr`, the shortest round-trip decimal: the same doubles), by `Robot.paper()` through the
/// binding of a release wheel of that commit. Row-major matrices.
struct Recorded {
    q: [f64; 4],
    qd: [f64; 4],
    tau: [f64; 3],
    mass_matrix: [f64; 16],
    forward_dynamics: [f64; 4],
    bias: [f64; 4],
    gravity: [f64; 4],
    inverse_dynamics: [f64; 4],
    energy: [f64; 2],
    tip: [f64; 2],
    tip_jacobian: [f64; 8],
    linearize_a_lower: [f64; 32],
    linearize_b_lower: [f64; 12],
    rollout_200_end: [f64; 8],
}

const RECORDED: [Recorded; 2] = [
    // moving
    Recorded {
        q: [-2.35, 0.0, -1.55, 0.0],
        qd: [0.3, -0.7, 1.1, -0.4],
        tau: [0.5, -1.0, 0.25],
        mass_matrix: [
            0.8272985570161402,
            0.45908801821210515,
            0.14849480850807012,
            0.0420769349431221,
            0.45908801821210515,
            0.3059724129080701,
            0.14648211320403506,
            0.04169169672156105,
            0.14849480850807012,
            0.14648211320403506,
            0.1444694179,
            0.0413064585,
            0.0420769349431221,
            0.04169169672156105,
            0.0413064585,
            0.0227807835,
        ],
        forward_dynamics: [
            -9.447865339991795,
            46.375542154923174,
            -39.88673797236412,
            32.39144631391998,
        ],
        bias: [
            -8.91420964080427,
            -4.8599954468752475,
            -1.9657905774874844,
            -0.3762604625322652,
        ],
        gravity: [
            -8.970032460750822,
            -4.875810939859642,
            -1.9415987435097202,
            -0.371630045260853,
        ],
        inverse_dynamics: [
            -8.58064116215969,
            -4.594251763227958,
            -1.6975049709374843,
            -0.3050379372822652,
        ],
        energy: [0.029671313702579992, -5.27653421056932],
        tip: [-1.0143382204913227, -0.01683210746087785],
        tip_jacobian: [
            0.016832107460877876,
            -0.23574093277987185,
            -0.4883139730206216,
            -0.2441569865103108,
            -1.0143382204913227,
            -0.764875078236711,
            -0.5154119359820993,
            -0.25770596799104967,
        ],
        linearize_a_lower: [
            -18.48434175135596,
            36.70344328695541,
            -0.1732521159175672,
            -0.314668746483804,
            -0.06950593113247822,
            -0.0689838494544979,
            -0.06967995835847164,
            -0.006417811610461999,
            17.16976730886045,
            -91.1481257269216,
            -1.56592983972593,
            -2.844116374212658,
            -0.6282255834039532,
            -0.6235067765138115,
            -0.6297985190340005,
            -0.05800704166489762,
            18.95272645942172,
            80.62259230111543,
            -5.921764542451684,
            5.1893450550232725,
            0.5305889726877628,
            -0.01966648531346482,
            0.7140074586881721,
            0.06576303238803975,
            -16.191314469213676,
            -24.03056569088704,
            7.03252777067837,
            -10.91233459603681,
            0.1534320292544525,
            0.6537396734751275,
            -0.013337185485772682,
            -0.0012284098021575636,
        ],
        linearize_b_lower: [
            -27.94965823246291,
            13.675167970348893,
            0.01001391676195756,
            61.11906217616626,
            -33.268002079382484,
            0.09051024275825835,
            -33.268002079382484,
            34.07822913462449,
            -26.165063958472643,
            0.09051024275825835,
            -26.16506395847264,
            91.15539191332488,
        ],
        rollout_200_end: [
            -2.3796566095465272,
            0.5428056238343469,
            -1.8613574702493219,
            0.4409363757861083,
            0.502283423314254,
            3.5006978115087835,
            -1.886224759563877,
            3.886343109745172,
        ],
    },
    // generic
    Recorded {
        q: [0.7, -1.3, 2.1, -0.4],
        qd: [-2.5, 1.7, 0.9, -3.1],
        tau: [-4.0, 2.5, 1.5],
        mass_matrix: [
            0.6543405684130952,
            0.32723643531236796,
            0.17123647440985554,
            0.054520405533290545,
            0.32723643531236796,
            0.21522723571164076,
            0.09964712623589478,
            0.03745712890321615,
            0.17123647440985554,
            0.09964712623589478,
            0.1415446211601488,
            0.039844060130074396,
            0.054520405533290545,
            0.03745712890321615,
            0.039844060130074396,
            0.0227807835,
        ],
        forward_dynamics: [
            21.043727951726947,
            -96.46897319380813,
            16.37937759769379,
            132.76677532285925,
        ],
        bias: [
            7.755152691916193,
            3.2712557873618775,
            0.9010219906520195,
            0.2889861117020759,
        ],
        gravity: [
            8.287627744080826,
            3.83142300452576,
            0.3851945118541701,
            0.23221166238258473,
        ],
        inverse_dynamics: [
            8.241469610167474,
            3.44825056550704,
            1.2776760460054946,
            0.37673404806915733,
        ],
        energy: [1.0129971996229288, 4.009233222604921],
        tip: [0.7506514494770437, 0.6987385339803915],
        tip_jacobian: [
            -0.6987385339803917,
            -0.47004125501101135,
            -0.6704893330662489,
            -0.31637861282180957,
            0.7506514494770435,
            0.4791324729910502,
            0.18613832969811445,
            0.16102662310607993,
        ],
        linearize_a_lower: [
            20.18340711768649,
            57.10881965981031,
            3.2422309548163466,
            3.090449780857856,
            1.4637684276475857,
            0.7794794200596029,
            -0.15483252702094646,
            -0.18632426894862641,
            -39.474021646927326,
            -114.64590816819768,
            -30.14929668070298,
            4.680427120696074,
            -6.637708539109247,
            -1.3334180990687008,
            -0.31437453216750966,
            -0.36347918538426394,
            22.70415407926286,
            30.648526181102348,
            -8.739917113756594,
            -5.988181339334242,
            6.923138613001417,
            1.595507001070461,
            0.9001835543206751,
            0.971804311060044,
            -3.0819659072369063,
            20.2345066294713,
            18.351083331965018,
            -24.675809048758943,
            -1.7608544211514006,
            -1.1099764785032888,
            -0.6236405608487725,
            -0.6561349393533604,
        ],
        linearize_b_lower: [
            -9.899997978255819,
            -2.4253976457637663,
            4.364871310834838,
            21.796134493164224,
            0.10044837857015354,
            -12.320515050974523,
            0.10044837857015132,
            16.430076888216654,
            -23.097090410149523,
            -12.320515050974521,
            -23.097090410149526,
            94.1055616275353,
        ],
        rollout_200_end: [
            0.14885045493664575,
            -2.117263739549873,
            2.206087878913547,
            1.5364812988834249,
            -5.500678342194084,
            -4.060402409590093,
            -2.1893072048415503,
            18.358902838711387,
        ],
    },
];

/// `a` equals `b` to `rtol` relative to the largest |b|.
fn assert_within(what: &str, a: &[f64], b: &[f64], rtol: f64) {
    assert_eq!(a.len(), b.len(), "{what}");
    let scale = b.iter().fold(0.0f64, |m, y| m.max(y.abs()));
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert!(
            (x - y).abs() <= rtol * scale,
            "{what}[{k}]: {x:e} now, {y:e} at 1d592b0"
        );
    }
}

/// `a` and `b` are the same doubles, bit for bit.
fn assert_bits(what: &str, a: &[f64], b: &[f64]) {
    assert_eq!(a.len(), b.len(), "{what}");
    for (k, (x, y)) in a.iter().zip(b).enumerate() {
        assert_eq!(
            x.to_bits(),
            y.to_bits(),
            "{what}[{k}]: {x:e} now, {y:e} at 1d592b0"
        );
    }
}

#[test]
fn paper_dynamics_are_bit_identical_to_before_the_general_chain() {
    // Every quantity recorded at 1d592b0 is bit-identical now, except the linearisation: it
    // solves with an in-place LDLᵀ of M instead of nalgebra's Cholesky (faster for the OCP
    // solver), which moves its last bits; it is held to the 1e-12 relative the issue allows.
    for p in [Robot::paper(), paper_from_links()] {
        for rec in &RECORDED {
            let (q, qd, tau) = (&rec.q, &rec.qd, &rec.tau);
            let m = p.mass_matrix(q).unwrap();
            let m_rows: Vec<f64> = (0..4)
                .flat_map(|i| (0..4).map(move |j| (i, j)))
                .map(|ij| m[ij])
                .collect();
            assert_bits("mass_matrix", &m_rows, &rec.mass_matrix);
            let fd = p.forward_dynamics(q, qd, tau).unwrap();
            assert_bits("forward_dynamics", fd.as_slice(), &rec.forward_dynamics);
            assert_bits("bias", p.bias(q, qd).unwrap().as_slice(), &rec.bias);
            assert_bits("gravity", p.gravity(q).unwrap().as_slice(), &rec.gravity);
            let qdd = [1.0, -2.0, 3.0, -0.5];
            let id = p.inverse_dynamics(q, qd, &qdd).unwrap();
            assert_bits("inverse_dynamics", id.as_slice(), &rec.inverse_dynamics);
            let (kin, pot) = p.energy(q, qd).unwrap();
            assert_bits("energy", &[kin, pot], &rec.energy);
            assert_bits("tip", &p.tip(q).unwrap(), &rec.tip);
            let j = p.tip_jacobian(q).unwrap();
            let j_rows: Vec<f64> = (0..2)
                .flat_map(|i| (0..4).map(move |k| (i, k)))
                .map(|ik| j[ik])
                .collect();
            assert_bits("tip_jacobian", &j_rows, &rec.tip_jacobian);
            let (a, b) = p.linearize(q, qd, tau).unwrap();
            let a_low: Vec<f64> = (4..8)
                .flat_map(|i| (0..8).map(move |k| (i, k)))
                .map(|ik| a[ik])
                .collect();
            assert_within(
                "linearize A (q̈ rows)",
                &a_low,
                &rec.linearize_a_lower,
                1e-12,
            );
            let b_low: Vec<f64> = (4..8)
                .flat_map(|i| (0..3).map(move |k| (i, k)))
                .map(|ik| b[ik])
                .collect();
            assert_within(
                "linearize B (q̈ rows)",
                &b_low,
                &rec.linearize_b_lower,
                1e-12,
            );
            let x0: Vec<f64> = q.iter().chain(qd).copied().collect();
            let taus: Vec<f64> = (0..200).flat_map(|_| tau.iter().copied()).collect();
            let xs = rollout(&p, &x0, &taus, 1e-3, None).unwrap();
            assert_bits(
                "rollout end (200 RK4 steps)",
                &xs[200 * 8..],
                &rec.rollout_200_end,
            );
        }
    }
}
