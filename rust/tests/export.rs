//! URDF and MJCF export: well-formed XML, parameters round-trip, actuators on the actuated
//! joints only, options validated.

use brachiation::{MjIntegrator, MjcfOptions, Robot};

/// Minimal well-formedness check of the generated subset of XML: tags balance and nest.
fn balanced(xml: &str) -> std::result::Result<(), String> {
    let mut stack: Vec<String> = Vec::new();
    let mut rest = xml;
    while let Some(start) = rest.find('<') {
        let end = rest[start..].find('>').ok_or("unterminated tag")? + start;
        let tag = &rest[start + 1..end];
        rest = &rest[end + 1..];
        if tag.starts_with('?') || tag.starts_with("!--") {
            continue;
        }
        if let Some(close) = tag.strip_prefix('/') {
            match stack.pop() {
                Some(open) if open == close => {}
                other => return Err(format!("</{close}> closes {other:?}")),
            }
        } else if !tag.ends_with('/') {
            let name = tag.split_whitespace().next().ok_or("empty tag")?;
            stack.push(name.to_string());
        }
    }
    if stack.is_empty() {
        Ok(())
    } else {
        Err(format!("unclosed {stack:?}"))
    }
}

/// All values of `attr="…"` in document order.
fn attrs<'a>(xml: &'a str, attr: &str) -> Vec<&'a str> {
    let key = format!(" {attr}=\"");
    xml.match_indices(&key)
        .map(|(i, _)| {
            let v = &xml[i + key.len()..];
            &v[..v.find('"').unwrap()]
        })
        .collect()
}

#[test]
fn urdf_is_balanced_and_round_trips_parameters() {
    let r = Robot::paper();
    let u = r.to_urdf(None, &[]).unwrap();
    balanced(&u).unwrap();
    assert!(u.contains("<robot name=\"brachiation_4link\""));
    let masses: Vec<f64> = attrs(&u, "value")
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(masses, r.masses());
    let izz: Vec<f64> = attrs(&u, "izz")
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(izz, r.inertias());
    let efforts: Vec<f64> = attrs(&u, "effort")
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(efforts, vec![0.0, 5.0, 5.0, 5.0]);
    let lower: Vec<f64> = attrs(&u, "lower")
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(lower, r.q_min());
    assert_eq!(u.matches("<transmission ").count(), 3);
    // The transmission's `<joint name=…>` has no `type`: joint 1 must have none.
    assert!(!u.contains("<joint name=\"joint1\">"));
    assert!(u.contains("<joint name=\"joint2\">"));
}

#[test]
fn mjcf_is_balanced_with_motors_on_actuated_joints_only() {
    let r = Robot::paper();
    let x = r.to_mjcf(&MjcfOptions::default()).unwrap();
    balanced(&x).unwrap();
    let joints = attrs(&x, "joint");
    assert_eq!(joints, vec!["joint2", "joint3", "joint4"]);
    let masses: Vec<f64> = attrs(&x, "mass")
        .iter()
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(masses, r.masses());
    assert!(x.contains("integrator=\"RK4\""));
    assert!(x.contains("gravity=\"0 -9.81 0\""));
    let free = r
        .to_mjcf(&MjcfOptions {
            joint_limits: false,
            integrator: MjIntegrator::parse("implicitFast").unwrap(),
            ..Default::default()
        })
        .unwrap();
    assert!(!free.contains(" range="));
    assert!(x.contains(" range=\"-2.8 2.8\""));
    assert!(free.contains("integrator=\"implicitfast\""));
}

#[test]
fn zero_radius_omits_geometry() {
    let r = Robot::new(vec![0.3; 2], vec![0.5; 2], vec![0.1; 2], vec![0.01; 2], 0.0).unwrap();
    let u = r.to_urdf(None, &[]).unwrap();
    balanced(&u).unwrap();
    assert!(!u.contains("<geometry>"));
    let x = r.to_mjcf(&MjcfOptions::default()).unwrap();
    balanced(&x).unwrap();
    assert!(!x.contains("<geom name="));
}

#[test]
fn bad_options_name_the_field() {
    let r = Robot::paper();
    let e = r.to_urdf(Some("a\"b"), &[]).unwrap_err();
    assert!(e.to_string().contains("`name`"), "{e}");
    let e = r.to_urdf(Some(""), &[]).unwrap_err();
    assert!(e.to_string().contains("`name`"), "{e}");
    let e = MjIntegrator::parse("rk45").unwrap_err();
    assert!(e.to_string().contains("`integrator`"), "{e}");
    for dt in [0.0, -1e-3, f64::NAN] {
        let e = r
            .to_mjcf(&MjcfOptions {
                timestep: dt,
                ..Default::default()
            })
            .unwrap_err();
        assert!(e.to_string().contains("`timestep`"), "{e}");
    }
    assert!(r.to_urdf(Some("my_robot-1.0"), &[]).is_ok());
}
