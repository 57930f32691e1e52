//! Every public entry point of the dynamics core answers malformed input with `Err`, never a
//! panic (as Clarabel's `api_dimension_checks.rs` does for its solver API).

use brachiation::{rollout, Error, FreeBody, Obstacle, Rk4, Robot, Workspace};
use nalgebra::DMatrix;

fn three_link() -> Robot {
    Robot::new(
        vec![0.3, 0.25, 0.2],
        vec![0.5, 0.4, 0.3],
        vec![0.15, 0.1, 0.1],
        vec![0.01, 0.008, 0.005],
        0.02,
    )
    .unwrap()
}

/// Wrong lengths around the right one (`n`): empty, one short, one long, far too long.
fn wrong_lengths(n: usize) -> Vec<Vec<f64>> {
    [0, n - 1, n + 1, 3 * n + 2]
        .into_iter()
        .map(|k| vec![0.1; k])
        .collect()
}

#[track_caller]
fn assert_shape_err<T: std::fmt::Debug>(r: brachiation::Result<T>, arg: &str) {
    match r {
        Err(Error::Shape { arg: a, .. }) => assert_eq!(a, arg),
        other => panic!("expected a Shape error naming `{arg}`, got {other:?}"),
    }
}

#[test]
fn robot_methods_reject_wrong_lengths() {
    for r in [three_link(), Robot::paper(), Robot::paper().reversed()] {
        let n = r.n();
        let (q, qd, tau) = (vec![0.1; n], vec![0.2; n], vec![0.3; n - 1]);
        // The right lengths work.
        r.forward_dynamics(&q, &qd, &tau).unwrap();
        for bad in wrong_lengths(n) {
            assert_shape_err(r.mass_matrix(&bad), "q");
            assert_shape_err(r.bias(&bad, &qd), "q");
            assert_shape_err(r.bias(&q, &bad), "qd");
            assert_shape_err(r.gravity(&bad), "q");
            assert_shape_err(r.forward_dynamics(&bad, &qd, &tau), "q");
            assert_shape_err(r.forward_dynamics(&q, &bad, &tau), "qd");
            assert_shape_err(r.inverse_dynamics(&bad, &qd, &q), "q");
            assert_shape_err(r.inverse_dynamics(&q, &bad, &q), "qd");
            assert_shape_err(r.inverse_dynamics(&q, &qd, &bad), "qdd");
            assert_shape_err(r.energy(&bad, &qd), "q");
            assert_shape_err(r.energy(&q, &bad), "qd");
            assert_shape_err(r.joint_positions(&bad), "q");
            assert_shape_err(r.tip(&bad), "q");
            assert_shape_err(r.tip_jacobian(&bad), "q");
            assert_shape_err(r.point_jacobian(&bad, 0, 0.1), "q");
            assert_shape_err(r.tip_velocity(&bad, &qd), "q");
            assert_shape_err(r.tip_velocity(&q, &bad), "qd");
            assert_shape_err(r.generalized_force(&bad, 0, 0.1, [1.0, 0.0]), "q");
            assert_shape_err(r.linearize(&bad, &qd, &tau), "q");
            assert_shape_err(r.linearize(&q, &bad, &tau), "qd");
            // The allocation-free energy cannot return Err: it answers NaN, never a panic.
            let mut ws = Workspace::new(&r);
            let (k, p) = r.energy_ws(&bad, &qd, &mut ws);
            assert!(k.is_nan() && p.is_nan());
            let (k, p) = r.energy_ws(&q, &bad, &mut ws);
            assert!(k.is_nan() && p.is_nan());
        }
        for bad in wrong_lengths(n - 1) {
            assert_shape_err(r.forward_dynamics(&q, &qd, &bad), "tau");
            assert_shape_err(r.linearize(&q, &qd, &bad), "tau");
        }
        // A link index past the chain is a parameter error naming `link`.
        for link in [n, n + 5, usize::MAX] {
            match r.point_jacobian(&q, link, 0.1) {
                Err(Error::InvalidParameter { field, .. }) => assert_eq!(field, "link"),
                other => panic!("{other:?}"),
            }
            assert!(r.generalized_force(&q, link, 0.1, [1.0, 0.0]).is_err());
        }
    }
}

#[test]
fn into_variants_reject_wrong_outputs_and_workspaces() {
    let r = Robot::paper();
    let other = three_link();
    let n = r.n();
    let (q, qd, tau, f) = (vec![0.1; n], vec![0.2; n], vec![0.3; n - 1], vec![0.5; n]);
    let mut ws = Workspace::new(&r);
    let mut qdd = vec![0.0; n];
    r.forward_dynamics_into(&q, &qd, &tau, Some(&f), &mut ws, &mut qdd)
        .unwrap();
    for bad in wrong_lengths(n) {
        let mut out = bad.clone();
        assert_shape_err(
            r.forward_dynamics_into(&q, &qd, &tau, None, &mut ws, &mut out),
            "qdd",
        );
        assert_shape_err(
            r.forward_dynamics_into(&bad, &qd, &tau, None, &mut ws, &mut qdd),
            "q",
        );
        assert_shape_err(
            r.forward_dynamics_into(&q, &bad, &tau, None, &mut ws, &mut qdd),
            "qd",
        );
        assert_shape_err(
            r.forward_dynamics_into(&q, &qd, &tau, Some(&bad), &mut ws, &mut qdd),
            "f_ext",
        );
    }
    // A workspace built for another robot is an error, not an out-of-bounds panic.
    let mut ws3 = Workspace::new(&other);
    assert_shape_err(
        r.forward_dynamics_into(&q, &qd, &tau, None, &mut ws3, &mut qdd),
        "ws",
    );
    let (k, p) = r.energy_ws(&q, &qd, &mut ws3);
    assert!(k.is_nan() && p.is_nan());

    let mut a = DMatrix::zeros(2 * n, 2 * n);
    let mut b = DMatrix::zeros(2 * n, n - 1);
    r.linearize_into(&q, &qd, &tau, &mut ws, &mut a, &mut b)
        .unwrap();
    assert_shape_err(
        r.linearize_into(&q, &qd, &tau, &mut ws3, &mut a, &mut b),
        "ws",
    );
    for (ra, ca) in [(2 * n, 2 * n - 1), (n, 2 * n), (0, 0)] {
        let mut bad_a = DMatrix::zeros(ra, ca);
        assert_shape_err(
            r.linearize_into(&q, &qd, &tau, &mut ws, &mut bad_a, &mut b),
            "A",
        );
    }
    for (rb, cb) in [(2 * n, n), (n, n - 1), (0, 0)] {
        let mut bad_b = DMatrix::zeros(rb, cb);
        assert_shape_err(
            r.linearize_into(&q, &qd, &tau, &mut ws, &mut a, &mut bad_b),
            "B",
        );
    }
    for bad in wrong_lengths(n) {
        assert_shape_err(
            r.linearize_into(&bad, &qd, &tau, &mut ws, &mut a, &mut b),
            "q",
        );
    }
}

#[test]
fn integrators_reject_wrong_lengths() {
    for r in [three_link(), Robot::paper()] {
        let n = r.n();
        let nu = r.nu();
        let mut rk = Rk4::new(&r);
        let mut x = vec![0.1; 2 * n];
        let tau = vec![0.0; nu];
        rk.step(&r, &mut x, &tau, None, 1e-3).unwrap();
        for bad in wrong_lengths(2 * n) {
            let mut xb = bad.clone();
            assert_shape_err(rk.step(&r, &mut xb, &tau, None, 1e-3), "x");
            assert_shape_err(rollout(&r, &bad, &vec![0.0; 5 * nu], 1e-3, None), "x0");
        }
        for bad in wrong_lengths(nu) {
            assert_shape_err(rk.step(&r, &mut x, &bad, None, 1e-3), "tau");
        }
        for bad in wrong_lengths(n) {
            assert_shape_err(rk.step(&r, &mut x, &tau, Some(&bad), 1e-3), "f_ext");
        }
        // tau must hold whole rows of n − 1 torques.
        assert_shape_err(rollout(&r, &x, &vec![0.0; 5 * nu + 1], 1e-3, None), "tau");
        // An empty torque sequence is a rollout of zero steps.
        assert_eq!(rollout(&r, &x, &[], 1e-3, None).unwrap(), x);
        for dt in [0.0, -1e-3, f64::NAN, f64::INFINITY] {
            match rollout(&r, &x, &vec![0.0; nu], dt, None) {
                Err(Error::InvalidParameter { field, .. }) => assert_eq!(field, "dt"),
                other => panic!("{other:?}"),
            }
        }
        for bad_x in [f64::NAN, f64::INFINITY] {
            let mut x0 = x.clone();
            x0[1] = bad_x;
            assert!(matches!(
                rollout(&r, &x0, &vec![0.0; nu], 1e-3, None),
                Err(Error::NonFinite { .. })
            ));
            let mut t = vec![0.0; 2 * nu];
            t[nu] = bad_x;
            assert!(matches!(
                rollout(&r, &x, &t, 1e-3, None),
                Err(Error::NonFinite { .. })
            ));
        }
    }
    // A stepper built for one robot, handed another.
    let (p, t) = (Robot::paper(), three_link());
    let mut rk = Rk4::new(&p);
    let mut x = vec![0.0; 8];
    assert_shape_err(rk.step(&t, &mut x, &[0.0; 2], None, 1e-3), "robot");
}

#[test]
fn non_finite_states_never_panic() {
    // Through the core (the Python layer rejects these up front): an Err or a NaN, no panic.
    let r = Robot::paper();
    let mut ws = Workspace::new(&r);
    let mut qdd = [0.0; 4];
    for v in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e308] {
        let q = [v, 0.0, 0.1, 0.2];
        let _ = r.forward_dynamics_into(&q, &[0.0; 4], &[0.0; 3], None, &mut ws, &mut qdd);
        let _ = r.forward_dynamics(&[0.0; 4], &[v; 4], &[v; 3]);
        let _ = r.linearize(&q, &[0.0; 4], &[0.0; 3]);
        let _ = r.mass_matrix(&q);
        let _ = r.inverse_dynamics(&q, &[v; 4], &[v; 4]);
        let _ = r.tip_jacobian(&q);
        let _ = r.point_jacobian(&[0.0; 4], 2, v);
        let mut x = [v; 8];
        let _ = Rk4::new(&r).step(&r, &mut x, &[0.0; 3], None, 1e-3);
    }
    let q = [f64::NAN, 0.0, 0.0, 0.0];
    assert_eq!(
        r.forward_dynamics(&q, &[0.0; 4], &[0.0; 3]),
        Err(Error::SingularMassMatrix)
    );
}

#[test]
fn scene_constructors_name_the_field() {
    let field = |e: Error| match e {
        Error::InvalidParameter { field, .. } => field,
        other => panic!("{other:?}"),
    };
    assert!(Obstacle::new([0.5, -0.2], 0.1).is_ok());
    assert_eq!(
        field(Obstacle::new([f64::NAN, 0.0], 0.1).unwrap_err()),
        "center"
    );
    for r in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        assert_eq!(field(Obstacle::new([0.0, 0.0], r).unwrap_err()), "radius");
        assert_eq!(
            field(FreeBody::new([0.0, 0.0], 0.05, r, [0.0, 0.0], false).unwrap_err()),
            "mass"
        );
    }
    assert_eq!(
        field(FreeBody::new([0.0, 0.0], 0.05, 0.4, [f64::INFINITY, 0.0], false).unwrap_err()),
        "velocity"
    );
    assert!(FreeBody::new([-1.2, 0.2], 0.05, 0.4, [0.0, 0.0], false).is_ok());
}
