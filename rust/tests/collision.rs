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
