//! Collision queries: cross-checks with an independent closed form and rigid-motion invariance.

use brachiation::{Error, Obstacle, Robot};
use proptest::prelude::*;

fn point_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let ab = [b[0] - a[0], b[1] - a[1]];
    let ap = [p[0] - a[0], p[1] - a[1]];
    let t = ((ap[0] * ab[0] + ap[1] * ab[1]) / (ab[0] * ab[0] + ab[1] * ab[1])).clamp(0.0, 1.0);
    let c = [a[0] + t * ab[0] - p[0], a[1] + t * ab[1] - p[1]];
    c[0].hypot(c[1])
}

fn rotate(p: [f64; 2], phi: f64) -> [f64; 2] {
    let (s, c) = phi.sin_cos();
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// parry's signed capsule–disc distance is the point–segment distance minus both radii.
    #[test]
    fn distances_are_point_segment_minus_radii(
        q in proptest::collection::vec(-3.2f64..3.2, 4),
        centers in proptest::collection::vec((-1.5f64..1.5, -1.5f64..1.5, 0.01f64..0.4), 1..6),
    ) {
        let r = Robot::paper();
        let obs: Vec<Obstacle> =
            centers.iter().map(|&(x, y, rad)| Obstacle::new([x, y], rad).unwrap()).collect();
        let d = r.distances(&q, &obs).unwrap();
        let p = r.joint_positions(&q).unwrap();
        let m = obs.len();
        for i in 0..4 {
            for (k, o) in obs.iter().enumerate() {
                let want = point_segment(o.center, p[i], p[i + 1]) - r.link_radius() - o.radius;
                prop_assert!((d[i * m + k] - want).abs() < 1e-12, "{} vs {}", d[i * m + k], want);
            }
        }
        let c = r.clearance(&q, &obs).unwrap();
        prop_assert_eq!(c, d.iter().cloned().fold(f64::INFINITY, f64::min));
    }

    /// Rotating the whole scene about the grip (q1 and every obstacle) changes no distance.
    #[test]
    fn rotation_about_the_grip_is_an_invariance(
        q in proptest::collection::vec(-3.2f64..3.2, 4),
        phi in -3.2f64..3.2,
        x in -1.0f64..1.0, y in -1.0f64..1.0,
    ) {
        let r = Robot::paper();
        let obs = [Obstacle::new([x, y], 0.1).unwrap()];
        let obs_rot = [Obstacle::new(rotate([x, y], phi), 0.1).unwrap()];
        let mut q_rot = q.clone();
        q_rot[0] += phi;
        let a = r.distances(&q, &obs).unwrap();
        let b = r.distances(&q_rot, &obs_rot).unwrap();
        for (u, v) in a.iter().zip(&b) {
            prop_assert!((u - v).abs() < 1e-12);
        }
        let s = r.self_clearance(&q).unwrap() - r.self_clearance(&q_rot).unwrap();
        prop_assert!(s.abs() < 1e-12);
    }

    /// The reversed chain is the same physical body: same self-clearance.
    #[test]
    fn self_clearance_of_reversed_chain(q in proptest::collection::vec(-3.2f64..3.2, 4)) {
        let r = Robot::paper();
        let p = r.joint_positions(&q).unwrap();
        // Absolute angles of the reversed chain, rooted at the old tip, links walked backwards.
        let mut th: Vec<f64> = (0..4)
            .map(|i| (p[i][1] - p[i + 1][1]).atan2(p[i][0] - p[i + 1][0]))
            .collect();
        th.reverse();
        let mut qr = vec![th[0]];
        qr.extend(th.windows(2).map(|w| w[1] - w[0]));
        let a = r.self_clearance(&q).unwrap();
        let b = r.reversed().self_clearance(&qr).unwrap();
        prop_assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }
}

#[test]
fn batches_equal_loops() {
    let r = Robot::paper();
    let obs = [
        Obstacle::new([0.55, -0.2], 0.1).unwrap(),
        Obstacle::new([-0.3, -0.9], 0.05).unwrap(),
    ];
    let qs: Vec<f64> = (0..40).map(|i| (i as f64 * 0.37).sin() * 2.5).collect();
    let c = r.clearance_batch(&qs, &obs).unwrap();
    let d = r.distances_batch(&qs, &obs).unwrap();
    let s = r.self_clearance_batch(&qs).unwrap();
    assert_eq!((c.len(), d.len(), s.len()), (10, 80, 10));
    for (k, q) in qs.chunks(4).enumerate() {
        assert_eq!(c[k], r.clearance(q, &obs).unwrap());
        assert_eq!(&d[k * 8..(k + 1) * 8], &r.distances(q, &obs).unwrap()[..]);
        assert_eq!(s[k], r.self_clearance(q).unwrap());
    }
}

#[test]
fn bad_input_is_an_error_not_a_panic() {
    let r = Robot::paper();
    let ok = [Obstacle::new([0.5, 0.0], 0.1).unwrap()];
    assert!(matches!(
        r.clearance(&[0.0; 3], &ok),
        Err(Error::Shape { .. })
    ));
    assert!(matches!(
        r.clearance(&[0.0, f64::NAN, 0.0, 0.0], &ok),
        Err(Error::NonFinite { .. })
    ));
    assert!(matches!(
        r.clearance_batch(&[0.0; 7], &ok),
        Err(Error::Shape { .. })
    ));
    assert!(matches!(
        r.self_clearance_batch(&[f64::INFINITY; 4]),
        Err(Error::NonFinite { .. })
    ));
    // Obstacles are plain structs; hand-built bad ones are rejected by every query.
    let bad = [Obstacle {
        center: [0.0, 0.0],
        radius: -1.0,
    }];
    let e = r.distances(&[0.0; 4], &bad).unwrap_err();
    assert!(e.to_string().contains("obstacles[0].radius"), "{e}");
    let bad = [Obstacle {
        center: [f64::NAN, 0.0],
        radius: 0.1,
    }];
    let e = r.clearance(&[0.0; 4], &bad).unwrap_err();
    assert!(e.to_string().contains("obstacles[0].center"), "{e}");
    assert_eq!(r.clearance(&[0.0; 4], &[]).unwrap(), f64::INFINITY);
}

// --- contact -----------------------------------------------------------------------------------

mod contact {
    use brachiation::rollout;
    use brachiation::{ContactModel, ContactParams, FreeBody, Obstacle, Participant, Robot};
    use nalgebra::{DMatrix, DVector};
    use proptest::prelude::*;

    const DT: f64 = 1e-3;

    /// Absolute angles and rates.
    fn theta(q: &[f64], qd: &[f64]) -> (Vec<f64>, Vec<f64>) {
        let mut th = Vec::new();
        let mut w = Vec::new();
        let (mut a, mut b) = (0.0, 0.0);
        for (x, y) in q.iter().zip(qd) {
            a += x;
            b += y;
            th.push(a);
            w.push(b);
        }
        (th, w)
    }

    /// Angular momentum (kg·m²/s) of the chain about the grip, from each link's COM velocity and
    /// spin: independent of the mass-matrix code.
    fn robot_angular_momentum(r: &Robot, q: &[f64], qd: &[f64]) -> f64 {
        let (th, w) = theta(q, qd);
        let (mut px, mut py, mut vx, mut vy) = (0.0, 0.0, 0.0, 0.0);
        let mut l = 0.0;
        for i in 0..r.n() {
            let (s, c) = th[i].sin_cos();
            let com = r.coms()[i][0];
            let (cx, cy) = (px + com * c, py + com * s);
            let (cvx, cvy) = (vx - com * s * w[i], vy + com * c * w[i]);
            l += r.masses()[i] * (cx * cvy - cy * cvx) + r.inertias()[i] * w[i];
            let len = r.lengths()[i];
            px += len * c;
            py += len * s;
            vx -= len * s * w[i];
            vy += len * c * w[i];
        }
        l
    }

    /// Position of the material point of link `l` that sits at `p0` when `q = q0`.
    fn material_point(r: &Robot, q0: &[f64], l: usize, p0: [f64; 2], q: &[f64]) -> [f64; 2] {
        let (th0, _) = theta(q0, q0);
        let j0 = r.joint_positions(q0).unwrap()[l];
        let (s0, c0) = th0[l].sin_cos();
        let d = [p0[0] - j0[0], p0[1] - j0[1]];
        let local = [c0 * d[0] + s0 * d[1], -s0 * d[0] + c0 * d[1]];
        let (th, _) = theta(q, q);
        let j = r.joint_positions(q).unwrap()[l];
        let (s, c) = th[l].sin_cos();
        [
            j[0] + c * local[0] - s * local[1],
            j[1] + s * local[0] + c * local[1],
        ]
    }

    /// Central-difference Jacobian of that material point.
    fn numeric_jacobian(r: &Robot, q: &[f64], l: usize, p: [f64; 2]) -> DMatrix<f64> {
        let n = r.n();
        let mut j = DMatrix::zeros(2, n);
        let h = 1e-6;
        for c in 0..n {
            let mut qp = q.to_vec();
            let mut qm = q.to_vec();
            qp[c] += h;
            qm[c] -= h;
            let a = material_point(r, q, l, p, &qp);
            let b = material_point(r, q, l, p, &qm);
            j[(0, c)] = (a[0] - b[0]) / (2.0 * h);
            j[(1, c)] = (a[1] - b[1]) / (2.0 * h);
        }
        j
    }

    /// The paper's robot at `q` with rates `qd`, and a disc of `radius` just off link `l` (gap
    /// 1 mm at fraction `frac` of the link, on the left side), coming in at `speed` m/s along
    /// `−normal` plus `slip` m/s along the link.
    struct Hit {
        robot: Robot,
        x: Vec<f64>,
        body: FreeBody,
    }

    fn hit(q: [f64; 4], qd: [f64; 4], l: usize, frac: f64, speed: f64, slip: f64) -> Hit {
        let robot = Robot::paper();
        let p = robot.joint_positions(&q).unwrap();
        let e = [p[l + 1][0] - p[l][0], p[l + 1][1] - p[l][1]];
        let len = e[0].hypot(e[1]);
        let e = [e[0] / len, e[1] / len];
        let nrm = [-e[1], e[0]];
        let radius = 0.05;
        let off = robot.link_radius() + radius + 1e-3;
        let c = [
            p[l][0] + frac * len * e[0] + off * nrm[0],
            p[l][1] + frac * len * e[1] + off * nrm[1],
        ];
        let v = [-speed * nrm[0] + slip * e[0], -speed * nrm[1] + slip * e[1]];
        let body = FreeBody::new(c, radius, 0.4, v, false).unwrap();
        let mut x = q.to_vec();
        x.extend_from_slice(&qd);
        Hit { robot, x, body }
    }

    fn params(e: f64, mu: f64) -> ContactParams {
        ContactParams {
            restitution: e,
            friction: mu,
            ..Default::default()
        }
    }

    fn arb_hit() -> impl Strategy<Value = ([f64; 4], [f64; 4], usize, f64, f64, f64)> {
        (
            proptest::array::uniform4(-2.5f64..2.5),
            proptest::array::uniform4(-2.0f64..2.0),
            0usize..4,
            0.05f64..0.95,
            1.5f64..5.0,
            -3.0f64..3.0,
        )
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(128))]

        /// Through one impact: `M Δq̇ = −Jᵀ P` with an independently differentiated `J`,
        /// `m Δv = P`, angular momentum about the grip conserved (the grip's reaction has no
        /// moment about it), kinetic energy never created.
        #[test]
        fn impact_momentum_identities(
            (q, qd, l, frac, speed, slip) in arb_hit(),
            e in 0.0f64..1.0,
            mu in 0.0f64..1.0,
        ) {
            let Hit { robot, mut x, body } = hit(q, qd, l, frac, speed, slip);
            let disc = [Obstacle::new(body.center, body.radius).unwrap()];
            prop_assume!(robot.clearance(&x[..4], &disc).unwrap() > 0.0);
            let mut m = ContactModel::new(&robot, &[body], &[], params(e, mu), 0.0).unwrap();
            let x0 = x.clone();
            let ke0 = m.kinetic_energy(&x).unwrap();
            let b0 = m.bodies()[0];
            let la0 = robot_angular_momentum(&robot, &x[..4], &x[4..])
                + 0.4 * (b0.center[0] * b0.velocity[1] - b0.center[1] * b0.velocity[0])
                + b0.inertia * b0.omega;
            let count = m.resolve(&mut x, DT).unwrap();
            // One impact (a disc near a joint may hit the neighbouring link instead, fine).
            prop_assume!(count == 1);
            let ev = m.events()[0];
            let l = ev.link().unwrap();
            prop_assert_eq!(ev.second, Participant::Body(0));
            let b1 = m.bodies()[0];
            // Disc: m Δv = P.
            for c in 0..2 {
                let dp = 0.4 * (b1.velocity[c] - b0.velocity[c]);
                prop_assert!((dp - ev.impulse[c]).abs() < 1e-12, "{} vs {}", dp, ev.impulse[c]);
            }
            // Robot: M Δq̇ = −Jᵀ P.
            let mm = robot.mass_matrix(&x0[..4]).unwrap();
            let dqd = DVector::from_iterator(4, (0..4).map(|i| x[4 + i] - x0[4 + i]));
            let j = numeric_jacobian(&robot, &x0[..4], l, ev.point);
            let lhs = &mm * dqd;
            let rhs = -(j.transpose() * DVector::from_column_slice(&ev.impulse));
            for i in 0..4 {
                prop_assert!((lhs[i] - rhs[i]).abs() < 1e-7, "{} vs {}", lhs, rhs);
            }
            let la1 = robot_angular_momentum(&robot, &x[..4], &x[4..])
                + 0.4 * (b1.center[0] * b1.velocity[1] - b1.center[1] * b1.velocity[0])
                + b1.inertia * b1.omega;
            prop_assert!((la1 - la0).abs() < 1e-12 * (1.0 + la0.abs()), "{la0} → {la1}");
            let ke1 = m.kinetic_energy(&x).unwrap();
            prop_assert!(ke1 <= ke0 * (1.0 + 1e-11), "{ke0} → {ke1}");
            // Newton's law on the normal velocity (always met; friction only bends the tangent).
            let n = ev.normal;
            let jp = j.clone() * DVector::from_column_slice(&x0[4..]);
            let un0 = (b0.velocity[0] - jp[0]) * n[0] + (b0.velocity[1] - jp[1]) * n[1];
            let jp1 = j * DVector::from_column_slice(&x[4..]);
            let vb1 = [
                b1.velocity[0] - b1.omega * (ev.point[1] - b1.center[1]),
                b1.velocity[1] + b1.omega * (ev.point[0] - b1.center[0]),
            ];
            let un1 = (vb1[0] - jp1[0]) * n[0] + (vb1[1] - jp1[1]) * n[1];
            prop_assert!(un0 < 0.0);
            prop_assert!((un1 + e * un0).abs() < 1e-9 * (1.0 + un0.abs()), "{un0} → {un1}");
        }

        /// Elastic and frictionless: kinetic energy is conserved exactly.
        #[test]
        fn elastic_frictionless_impact_conserves_energy((q, qd, l, frac, speed, slip) in arb_hit()) {
            let Hit { robot, mut x, body } = hit(q, qd, l, frac, speed, slip);
            let disc = [Obstacle::new(body.center, body.radius).unwrap()];
            prop_assume!(robot.clearance(&x[..4], &disc).unwrap() > 0.0);
            let mut m = ContactModel::new(&robot, &[body], &[], params(1.0, 0.0), 0.0).unwrap();
            let ke0 = m.kinetic_energy(&x).unwrap();
            let count = m.resolve(&mut x, DT).unwrap();
            prop_assume!(count == 1);
            let ke1 = m.kinetic_energy(&x).unwrap();
            prop_assert!((ke1 - ke0).abs() < 1e-12 * ke0, "{ke0} → {ke1}");
        }
    }

    #[test]
    fn plastic_impact_dissipates_and_leaves_no_normal_rebound() {
        let Hit { robot, mut x, body } = hit([-1.2, 0.3, -0.8, 0.4], [0.0; 4], 2, 0.5, 3.0, 0.0);
        let mut m = ContactModel::new(&robot, &[body], &[], params(0.0, 0.0), 0.0).unwrap();
        let ke0 = m.kinetic_energy(&x).unwrap();
        assert_eq!(m.resolve(&mut x, DT).unwrap(), 1);
        let ke1 = m.kinetic_energy(&x).unwrap();
        assert!(ke1 < 0.9 * ke0, "{ke0} → {ke1}");
        // Pushed along −normal: the impulse on the disc points back out along the normal.
        let ev = m.events()[0];
        let along = ev.impulse[0] * ev.normal[0] + ev.impulse[1] * ev.normal[1];
        assert!(along > 0.0);
        assert!((ev.impulse[0] * ev.normal[1] - ev.impulse[1] * ev.normal[0]).abs() < 1e-12);
    }

    /// A case (found by random search) where Newton restitution with the full friction
    /// coefficient would create kinetic energy: the model lowers μ for this impact so that it
    /// does not, keeps Newton's normal law, stays inside the cone and still conserves angular
    /// momentum about the grip.
    #[test]
    fn friction_never_creates_energy() {
        let q = [
            -1.925552530457149,
            0.2977608815220414,
            -0.22236007992506845,
            -0.2751581739165685,
        ];
        let qd = [
            1.8897680385894837,
            2.1114786841203994,
            -2.69104641637116,
            1.9838184152075264,
        ];
        let Hit { robot, mut x, body } = hit(
            q,
            qd,
            1,
            0.08840658786943967,
            2.6283117031914864,
            -1.2724972789907407,
        );
        let body = FreeBody {
            mass: 2.653878073242009,
            ..body
        };
        let (mu, e) = (0.5243937617587273, 0.9627307749081372);
        let mut m = ContactModel::new(&robot, &[body], &[], params(e, mu), 0.0).unwrap();
        let ke0 = m.kinetic_energy(&x).unwrap();
        let la = |m: &ContactModel, x: &[f64]| {
            let b = m.bodies()[0];
            robot_angular_momentum(&robot, &x[..4], &x[4..])
                + b.mass * (b.center[0] * b.velocity[1] - b.center[1] * b.velocity[0])
                + b.inertia * b.omega
        };
        let la0 = la(&m, &x);
        assert_eq!(m.resolve(&mut x, DT).unwrap(), 1);
        let ke1 = m.kinetic_energy(&x).unwrap();
        assert!(ke1 <= ke0 * (1.0 + 1e-11), "{ke0} → {ke1}");
        assert!((la(&m, &x) - la0).abs() < 1e-12 * la0.abs().max(1.0));
        let ev = m.events()[0];
        let pn = ev.impulse[0] * ev.normal[0] + ev.impulse[1] * ev.normal[1];
        let pt = -ev.impulse[0] * ev.normal[1] + ev.impulse[1] * ev.normal[0];
        assert!(pn > 0.0 && pt.abs() <= mu * pn * (1.0 + 1e-12));
        assert!(
            pt.abs() > 0.1 * mu * pn,
            "friction reduced, not dropped: {pt} vs {pn}"
        );
    }

    /// A disc shot at a resting, hanging robot from every speed up to 5 m/s, thin links and
    /// small discs included: it never passes through, and bounces back.
    #[test]
    fn no_tunnelling_up_to_five_metres_per_second() {
        for (link_radius, radius) in [(0.02, 0.05), (0.0, 0.005), (0.0, 0.001)] {
            let robot = Robot::new(
                vec![0.355; 4],
                vec![0.35, 0.56, 0.56, 0.35],
                vec![0.2059, 0.1832, 0.1718, 0.1491],
                vec![0.015, 0.024, 0.024, 0.015],
                link_radius,
            )
            .unwrap();
            let q = [-std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0]; // hanging along x = 0
            let mut x = q.to_vec();
            x.extend_from_slice(&[0.0; 4]);
            for speed in [0.5, 1.0, 2.0, 3.7, 5.0] {
                // Starts an odd fraction of a step's travel away, so contact falls mid-step.
                let start = 0.2 + 0.37 * speed * DT;
                let body = FreeBody::new([start, -0.6], radius, 0.4, [-speed, 0.0], false).unwrap();
                let mut m = ContactModel::new(&robot, &[body], &[], params(0.8, 0.3), 0.0).unwrap();
                let steps = (2.0 * start / speed / DT) as usize + 50;
                let tau = vec![0.0; 3 * steps];
                let states = rollout(&robot, &x, &tau, DT, Some(&mut m)).unwrap();
                let (pos, vel, _) = m.history(0).unwrap();
                let mut min_gap = f64::INFINITY;
                for k in 0..=steps {
                    let qk = &states[k * 8..k * 8 + 4];
                    let c = [pos[2 * k], pos[2 * k + 1]];
                    let obs = [Obstacle::new(c, radius).unwrap()];
                    min_gap = min_gap.min(robot.clearance(qk, &obs).unwrap());
                    assert!(pos[2 * k] > 0.0, "tunnelled at step {k}, speed {speed}");
                }
                assert!(
                    min_gap > -1e-6,
                    "overlap {min_gap} at {speed} m/s, radii {link_radius}/{radius}"
                );
                assert!(!m.events().is_empty());
                assert!(vel[2 * steps] > 0.0, "the disc bounced back");
                // The impact happens no earlier than one step before touching.
                let t_touch = (start - radius - link_radius) / speed;
                let t_hit = m.events()[0].t;
                assert!(t_hit <= t_touch + 1e-12 && t_hit > t_touch - DT - 1e-12);
            }
        }
    }

    /// The robot swings into a wall at speed (no gravity help: the shoulder is spun up): it stops
    /// at the wall instead of passing it.
    #[test]
    fn swinging_link_does_not_pass_a_wall() {
        let robot = Robot::paper();
        let wall = Obstacle::new([0.8, -0.8], 0.05).unwrap();
        let x = vec![-2.6, 0.0, 0.0, 0.0, 5.0, 0.0, 0.0, 0.0]; // tip speed ≈ 7 m/s
        let mut m = ContactModel::new(&robot, &[], &[wall], params(0.3, 0.3), 0.0).unwrap();
        let steps = 600;
        let states = rollout(&robot, &x, &vec![0.0; 3 * steps], DT, Some(&mut m)).unwrap();

        let mut min_gap = f64::INFINITY;
        for k in 0..=steps {
            let c = robot.clearance(&states[k * 8..k * 8 + 4], &[wall]).unwrap();
            min_gap = min_gap.min(c);
        }
        assert!(!m.events().is_empty());
        assert!(m
            .events()
            .iter()
            .all(|e| e.second == Participant::Obstacle(0)));
        assert!(min_gap > -1e-6, "{min_gap}");
    }

    /// A resting disc knocked by the swinging robot leaves along the impulse, away from the link.
    #[test]
    fn disc_at_rest_is_knocked_away_along_the_normal() {
        let robot = Robot::paper();
        // Passive swing from the paper's start pose, tau = 0; find where the tip is at 0.3 s.
        let x0 = vec![-2.35, 0.0, -1.55, 0.0, 0.0, 0.0, 0.0, 0.0];
        let free = brachiation::rollout(&robot, &x0, &vec![0.0; 3 * 300], DT, None).unwrap();
        let tip = robot.tip(&free[300 * 8..300 * 8 + 4]).unwrap();
        let body = FreeBody::new(tip, 0.05, 0.4, [0.0, 0.0], false).unwrap();
        let mut m = ContactModel::new(&robot, &[body], &[], params(0.5, 0.0), 0.0).unwrap();
        let states = rollout(&robot, &x0, &vec![0.0; 3 * 600], DT, Some(&mut m)).unwrap();
        let ev = *m.events().first().expect("the swing hits the disc");
        assert!(ev.t < 0.3);
        let (_, vel, _) = m.history(0).unwrap();
        let v = [vel[vel.len() - 2], vel[vel.len() - 1]];
        let k = (ev.t / DT).round() as usize;
        // Frictionless: the disc leaves along the contact normal (away from the link), and in
        // the direction the robot's point was moving.
        let speed = v[0].hypot(v[1]);
        assert!(speed > 0.1);
        let cos = (v[0] * ev.normal[0] + v[1] * ev.normal[1]) / speed;
        assert!(cos > 0.999, "{cos}");
        assert_eq!(ev.link(), Some(3), "the disc sits on the tip's path");
        let pv = {
            let q = &states[(k - 1) * 8..(k - 1) * 8 + 4];
            let q1 = &states[(k - 2) * 8..(k - 2) * 8 + 4];
            let a = robot.tip(q).unwrap();
            let b = robot.tip(q1).unwrap();
            [a[0] - b[0], a[1] - b[1]]
        };
        assert!(
            pv[0] * v[0] + pv[1] * v[1] > 0.0,
            "pushed the way the robot moved"
        );
    }

    /// A disc dropped on a wall (gravity on) bounces, settles and rests without sinking in.
    #[test]
    fn disc_comes_to_rest_on_a_wall() {
        let robot = Robot::paper();
        let floor = Obstacle::new([1.5, -3.0], 1.0).unwrap(); // top at y = −2, far from the robot
        let body = FreeBody::new([1.5, -1.7], 0.05, 0.4, [0.0, 0.0], true).unwrap();
        let mut m = ContactModel::new(&robot, &[body], &[floor], params(0.5, 0.3), 0.0).unwrap();
        let x0 = vec![
            -std::f64::consts::FRAC_PI_2,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
            0.0,
        ];
        rollout(&robot, &x0, &vec![0.0; 3 * 3000], DT, Some(&mut m)).unwrap();
        let (pos, vel, _) = m.history(0).unwrap();
        let s = pos.len() / 2;
        let mut lowest = f64::INFINITY;
        for k in 0..s {
            lowest = lowest.min(pos[2 * k + 1]);
        }
        assert!(lowest > -1.95 - 1e-3, "sank to {lowest}");
        assert!(
            (pos[2 * s - 1] + 1.95).abs() < 1e-3,
            "rests on top: {}",
            pos[2 * s - 1]
        );
        assert!(vel[2 * s - 1].abs() < 0.02);
        assert!(m.events().iter().all(|e| e.first == Participant::Body(0)));
        // The first bounce returns e times the impact speed (fall of 0.25 m).
        let v_in = (2.0 * brachiation::GRAVITY * 0.25).sqrt();
        let first = m.events()[0];
        assert!((first.impulse[1] + 0.4 * 1.5 * v_in).abs() < 0.4 * 1.5 * 0.02 * v_in + 0.01);
    }

    /// The contact model as the closed-loop runner's plant hook: open-loop replay of a passive
    /// swing with a disc on the tip's path.
    #[test]
    fn closed_loop_runner_with_a_disc() {
        use brachiation::control::{run_closed_loop, OpenLoop, RunOptions};
        use brachiation::Reference;
        use std::sync::Arc;

        let robot = Robot::paper();
        let steps = 500;
        let x0 = vec![-2.35, 0.0, -1.55, 0.0, 0.0, 0.0, 0.0, 0.0];
        let free = brachiation::rollout(&robot, &x0, &vec![0.0; 3 * steps], DT, None).unwrap();
        let (mut q, mut qd) = (Vec::new(), Vec::new());
        for k in 0..=steps {
            q.extend_from_slice(&free[k * 8..k * 8 + 4]);
            qd.extend_from_slice(&free[k * 8 + 4..k * 8 + 8]);
        }
        let t: Vec<f64> = (0..=steps).map(|k| k as f64 * DT).collect();
        let reference =
            Arc::new(Reference::new(&robot, t, q, qd, vec![0.0; 3 * (steps + 1)]).unwrap());
        let tip = robot.tip(&free[300 * 8..300 * 8 + 4]).unwrap();
        let body = FreeBody::new(tip, 0.05, 0.4, [0.0, 0.0], false).unwrap();
        let opts = RunOptions::new(DT, steps);
        let plain = run_closed_loop(&robot, &reference, &mut OpenLoop::new(), &opts, None).unwrap();
        let mut m = ContactModel::new(&robot, &[body], &[], params(0.5, 0.3), 0.0).unwrap();
        let hit = run_closed_loop(
            &robot,
            &reference,
            &mut OpenLoop::new(),
            &opts,
            Some(&mut m),
        )
        .unwrap();
        assert_eq!(hit.failure, None);
        assert_eq!(m.history_len(), hit.t.len());
        let first = m.events()[0];
        assert_eq!(first.link(), Some(3));
        let k = (first.t / DT).round() as usize;
        assert!(k < 300 && k > 200, "{}", first.t);
        // Identical until the hit, different after.
        assert_eq!(&hit.q[..(k + 1) * 4 - 4], &plain.q[..(k + 1) * 4 - 4]);
        assert!((hit.q[steps * 4] - plain.q[steps * 4]).abs() > 1e-3);
        // The disc's momentum is the sum of the impulses it received.
        let (_, vel, _) = m.history(0).unwrap();
        let total = m.events().iter().fold([0.0, 0.0], |a, e| {
            [a[0] + e.impulse[0], a[1] + e.impulse[1]]
        });
        let v_end = [vel[2 * steps], vel[2 * steps + 1]];
        assert!((0.4 * v_end[0] - total[0]).abs() < 1e-12);
        assert!((0.4 * v_end[1] - total[1]).abs() < 1e-12);
    }

    #[test]
    fn bad_bodies_and_parameters_are_errors() {
        let robot = Robot::paper();
        let ok = FreeBody::new([0.5, 0.0], 0.05, 0.4, [0.0, 0.0], false).unwrap();
        assert!(FreeBody::new([0.5, 0.0], 0.0, 0.4, [0.0, 0.0], false)
            .unwrap_err()
            .to_string()
            .contains("radius"));
        assert!(FreeBody::new([0.5, 0.0], 0.05, -1.0, [0.0, 0.0], false)
            .unwrap_err()
            .to_string()
            .contains("mass"));
        assert!(FreeBody::new([f64::NAN, 0.0], 0.05, 0.4, [0.0, 0.0], false)
            .unwrap_err()
            .to_string()
            .contains("center"));
        let hand_built = FreeBody { mass: 0.0, ..ok };
        let e = ContactModel::new(
            &robot,
            &[ok, hand_built],
            &[],
            ContactParams::default(),
            0.0,
        )
        .unwrap_err();
        assert!(e.to_string().contains("bodies[1].mass"), "{e}");
        let e = ContactModel::new(
            &robot,
            &[ok],
            &[],
            ContactParams {
                restitution: -0.1,
                ..Default::default()
            },
            0.0,
        )
        .unwrap_err();
        assert!(e.to_string().contains("restitution"), "{e}");
        let mut m = ContactModel::new(&robot, &[ok], &[], ContactParams::default(), 0.0).unwrap();
        let mut x = vec![0.0; 8];
        assert!(m.step(&robot, 0.0, &mut x).is_err()); // time must advance
        let mut short = vec![0.0; 7];
        assert!(m.step(&robot, 0.001, &mut short).is_err());
        x[2] = f64::NAN;
        assert!(m.step(&robot, 0.001, &mut x).is_err());
    }
}
