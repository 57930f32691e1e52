//! MJCF → [`Tree`].
//!
//! Read: `<compiler angle eulerseq inertiafromgeom autolimits>` (MuJoCo's defaults: angles in
//! **degrees**, `eulerseq="xyz"`, `inertiafromgeom="auto"`, `autolimits="true"`), `<option
//! gravity>` (default `0 0 −9.81`), `<default>` classes (nested, with `class` and `childclass`),
//! bodies' `pos` and orientation (`quat`, `axisangle`, `euler`, `xyaxes`, `zaxis`), one
//! `hinge` joint per moving body (`pos axis range limited damping frictionloss armature`;
//! `stiffness` and `ref` must be 0: a spring or a reference angle would change the meaning of
//! the angles), `<inertial pos quat… mass diaginertia|fullinertia>` (required on moving bodies;
//! a body whose mass MuJoCo would take from its geoms is refused), sites (tip candidates), and
//! `<actuator>` `<motor>` or `<general>` (fixed gain, no bias, no dynamics) on a joint: its
//! torque limit is the smallest of `|gear·gain|·min(|ctrlrange|)`, `|gear|·min(|forcerange|)`
//! and the joint's `actuatorfrcrange`, whichever are limited. A joint without an actuator is
//! passive. MJCF has no speed limit: every joint gets the core's default 15 rad/s.
//! `<include>`, `<frame>`, `<replicate>`, `<attach>`, `<composite>` and `<flexcomp>` are
//! refused (expand them first, e.g. load in MuJoCo and `mj_saveLastXML`).
//!
//! Over 600 lines, one concern: MJCF's compiler rules (angles, euler sequences, defaults
//! classes, inertia from geoms) that a faithful reader must apply before the tree exists.

use std::collections::HashMap;

use nalgebra::{Matrix3, Rotation3, UnitQuaternion, Vector3};
use roxmltree::Node;

use super::{
    axis_angle, bad, elementary, number, numbers, parse_xml, vec3, Body, GeomMass, Inertial, Joint,
    JointKind, Tree, UNLIMITED_RANGE,
};
use crate::error::Result;

/// Compiler settings that change how numbers read.
struct Compiler {
    /// Radians per unit of angle in the file.
    angle: f64,
    eulerseq: Vec<char>,
    autolimits: bool,
}

/// The default classes: name → (the `<default>` element, its parent class).
struct Defaults<'a, 'i> {
    classes: HashMap<String, (Node<'a, 'i>, Option<String>)>,
}

impl<'a, 'i> Defaults<'a, 'i> {
    fn new(root: Node<'a, 'i>) -> Result<Self> {
        let mut classes = HashMap::new();
        let mut stack: Vec<(Node, Option<String>)> = root
            .children()
            .filter(|n| n.is_element() && n.tag_name().name() == "default")
            .map(|n| (n, None))
            .collect();
        while let Some((d, parent)) = stack.pop() {
            let name = d
                .attribute("class")
                .unwrap_or(if parent.is_none() { "main" } else { "" })
                .to_string();
            if name.is_empty() {
                return Err(bad("<default>", "a nested <default> needs a class name"));
            }
            for c in d
                .children()
                .filter(|n| n.is_element() && n.tag_name().name() == "default")
            {
                stack.push((c, Some(name.clone())));
            }
            if classes.insert(name.clone(), (d, parent)).is_some() {
                return Err(bad(format!("default class `{name}`"), "is defined twice"));
            }
        }
        Ok(Defaults { classes })
    }

    /// The class of an element: its own `class`, else the nearest enclosing `childclass`.
    fn class_of(&self, node: Node<'_, '_>) -> Result<String> {
        let name = node.attribute("class").map(str::to_string).or_else(|| {
            node.ancestors()
                .skip(1)
                .find_map(|a| a.attribute("childclass"))
                .map(str::to_string)
        });
        match name {
            None => Ok("main".to_string()),
            Some(c) if self.classes.contains_key(&c) || c == "main" => Ok(c),
            Some(c) => Err(bad(
                format!("<{} class=\"{c}\">", node.tag_name().name()),
                "no <default> class has this name",
            )),
        }
    }

    /// Attribute `attr` of `node`, else of the first default (of `tags`) in its class chain.
    fn get<'n>(&'n self, node: Node<'n, 'n>, tags: &[&str], attr: &str) -> Result<Option<&'n str>>
    where
        'a: 'n,
        'i: 'n,
    {
        if let Some(v) = node.attribute(attr) {
            return Ok(Some(v));
        }
        let mut class = Some(self.class_of(node)?);
        while let Some(c) = class {
            let Some((d, parent)) = self.classes.get(&c) else {
                break;
            };
            for tag in tags {
                if let Some(v) = d
                    .children()
                    .find(|n| n.is_element() && n.tag_name().name() == *tag)
                    .and_then(|n| n.attribute(attr))
                {
                    return Ok(Some(v));
                }
            }
            class = parent.clone();
        }
        Ok(None)
    }
}

/// Re-labels a model-file error with the element's description, computed only on error
/// (an unnamed element's line number costs a scan of the text).
fn at<T>(node: Node<'_, '_>, r: Result<T>) -> Result<T> {
    r.map_err(|e| match e {
        crate::error::Error::ModelFile { reason, .. } => bad(what_of(node), reason),
        other => other,
    })
}

fn what_of(node: Node<'_, '_>) -> String {
    match node.attribute("name") {
        Some(n) => format!("{} `{n}`", node.tag_name().name()),
        None => format!(
            "<{}> (line {})",
            node.tag_name().name(),
            node.document().text_pos_at(node.range().start).row
        ),
    }
}

/// The orientation of a body, inertial or frame-like element.
fn orientation(c: &Compiler, node: Node<'_, '_>) -> Result<Matrix3<f64>> {
    at(node, orientation_of(c, node))
}

fn orientation_of(c: &Compiler, node: Node<'_, '_>) -> Result<Matrix3<f64>> {
    let what = "";
    let given: Vec<&str> = ["quat", "axisangle", "euler", "xyaxes", "zaxis"]
        .into_iter()
        .filter(|a| node.attribute(*a).is_some())
        .collect();
    if given.len() > 1 {
        return Err(bad(
            what,
            format!("has several orientations ({}); give one", given.join(", ")),
        ));
    }
    let Some(kind) = given.first() else {
        return Ok(Matrix3::identity());
    };
    let v = node.attribute(*kind).unwrap_or("");
    match *kind {
        "quat" => {
            let q = numbers(what, "quat", v, 4)?;
            let qn = nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]);
            if qn.norm() == 0.0 {
                return Err(bad(what, "its quat is zero"));
            }
            Ok(UnitQuaternion::from_quaternion(qn)
                .to_rotation_matrix()
                .into_inner())
        }
        "axisangle" => {
            let a = numbers(what, "axisangle", v, 4)?;
            let axis = Vector3::new(a[0], a[1], a[2]);
            if axis.norm() == 0.0 {
                return Err(bad(what, "its axisangle has a zero axis"));
            }
            Ok(axis_angle(axis, a[3] * c.angle))
        }
        "euler" => {
            let e = numbers(what, "euler", v, 3)?;
            let mut r = Matrix3::identity();
            for (k, ch) in c.eulerseq.iter().enumerate() {
                let axis = match ch.to_ascii_lowercase() {
                    'x' => 0,
                    'y' => 1,
                    _ => 2,
                };
                let step = elementary(axis, e[k] * c.angle);
                // Lower case: rotating (intrinsic) axes; upper case: fixed (extrinsic) axes.
                r = if ch.is_ascii_lowercase() {
                    r * step
                } else {
                    step * r
                };
            }
            Ok(r)
        }
        "xyaxes" => {
            let a = numbers(what, "xyaxes", v, 6)?;
            let x = Vector3::new(a[0], a[1], a[2]);
            let y = Vector3::new(a[3], a[4], a[5]);
            let x = x
                .try_normalize(0.0)
                .ok_or_else(|| bad(what, "its xyaxes x is zero"))?;
            let y = (y - x * x.dot(&y))
                .try_normalize(1e-14)
                .ok_or_else(|| bad(what, "its xyaxes y is parallel to x"))?;
            Ok(Matrix3::from_columns(&[x, y, x.cross(&y)]))
        }
        _ => {
            let z = vec3(what, "zaxis", v)?
                .try_normalize(0.0)
                .ok_or_else(|| bad(what, "its zaxis is zero"))?;
            Ok(match Rotation3::rotation_between(&Vector3::z(), &z) {
                Some(r) => r.into_inner(),
                None => elementary(0, std::f64::consts::PI),
            })
        }
    }
}

fn pos(what: &str, v: Option<&str>) -> Result<Vector3<f64>> {
    v.map(|v| vec3(what, "pos", v))
        .transpose()
        .map(|p| p.unwrap_or_else(Vector3::zeros))
}

fn num_or(what: &str, attr: &str, v: Option<&str>, default: f64) -> Result<f64> {
    v.map(|v| number(what, attr, v))
        .transpose()
        .map(|x| x.unwrap_or(default))
}

/// Whether a `limited`-style attribute (`true`/`false`/`auto`) turns the range on.
fn limited(
    what: &str,
    attr: &str,
    v: Option<&str>,
    has_range: bool,
    autolimits: bool,
) -> Result<bool> {
    match v.unwrap_or("auto") {
        "true" => Ok(true),
        "false" => Ok(false),
        "auto" => Ok(has_range && autolimits),
        other => Err(bad(
            what,
            format!("`{attr}=\"{other}\"` is not true, false or auto"),
        )),
    }
}

/// The smaller magnitude of a range's two ends.
fn half_range(what: &str, attr: &str, v: &str) -> Result<f64> {
    let r = numbers(what, attr, v, 2)?;
    Ok(r[0].abs().min(r[1].abs()))
}

fn hinge(c: &Compiler, d: &Defaults, j: Node<'_, '_>) -> Result<Joint> {
    let what = what_of(j);
    let name = j.attribute("name").unwrap_or("");
    let get = |a: &str| d.get(j, &["joint"], a);
    let kind = get("type")?.unwrap_or("hinge");
    if kind != "hinge" {
        return Ok(Joint::new(
            name,
            JointKind::Other(format!("a {kind} joint")),
        ));
    }
    let mut jt = Joint::new(name, JointKind::Hinge);
    jt.pos = pos(&what, get("pos")?)?;
    jt.axis = get("axis")?
        .map(|v| vec3(&what, "axis", v))
        .transpose()?
        .unwrap_or_else(Vector3::z);
    let range = get("range")?;
    if limited(
        &what,
        "limited",
        get("limited")?,
        range.is_some(),
        c.autolimits,
    )? {
        let r = numbers(&what, "range", range.unwrap_or("0 0"), 2)?;
        jt.q_min = r[0] * c.angle;
        jt.q_max = r[1] * c.angle;
    } else {
        jt.q_min = -UNLIMITED_RANGE;
        jt.q_max = UNLIMITED_RANGE;
    }
    jt.damping = num_or(&what, "damping", get("damping")?, 0.0)?;
    jt.friction = num_or(&what, "frictionloss", get("frictionloss")?, 0.0)?;
    jt.armature = num_or(&what, "armature", get("armature")?, 0.0)?;
    for attr in ["stiffness", "ref"] {
        let v = num_or(&what, attr, get(attr)?, 0.0)?;
        if v != 0.0 {
            return Err(bad(
                &what,
                format!(
                    "has {attr}=\"{v}\"; only joints without springs and with ref=\"0\" are \
                     read (the file's angles must be the robot's)"
                ),
            ));
        }
    }
    // The joint's own bound on the sum of its actuators' forces (MuJoCo ≥ 3.0).
    let frc = get("actuatorfrcrange")?;
    if limited(
        &what,
        "actuatorfrclimited",
        get("actuatorfrclimited")?,
        frc.is_some(),
        c.autolimits,
    )? {
        jt.torque_limit = half_range(&what, "actuatorfrcrange", frc.unwrap_or("0 0"))?;
    } else {
        jt.torque_limit = f64::INFINITY;
    }
    Ok(jt)
}

fn inertial(c: &Compiler, node: Node<'_, '_>) -> Result<Inertial> {
    let what = format!(
        "the <inertial> of {}",
        what_of(node.parent().unwrap_or(node))
    );
    let r = orientation(c, node)?;
    let com = pos(&what, node.attribute("pos"))?;
    let mass = number(&what, "mass", node.attribute("mass").unwrap_or("nan"))
        .map_err(|_| bad(&what, "needs a numeric `mass`"))?;
    let local = match (node.attribute("diaginertia"), node.attribute("fullinertia")) {
        (Some(v), None) => Matrix3::from_diagonal(&vec3(&what, "diaginertia", v)?),
        (None, Some(v)) => {
            let e = numbers(&what, "fullinertia", v, 6)?;
            Matrix3::new(e[0], e[3], e[4], e[3], e[1], e[5], e[4], e[5], e[2])
        }
        _ => {
            return Err(bad(
                &what,
                "needs exactly one of diaginertia and fullinertia",
            ))
        }
    };
    Ok(Inertial {
        mass,
        com,
        inertia: r * local * r.transpose(),
    })
}

/// Reads an MJCF document into a tree.
pub(crate) fn parse(text: &str) -> Result<Tree> {
    let doc = parse_xml(text)?;
    let root = doc.root_element();
    if root.tag_name().name() != "mujoco" {
        return Err(bad(
            format!("<{}>", root.tag_name().name()),
            "the root element of an MJCF file is <mujoco> (a URDF? use from_urdf)",
        ));
    }
    for tag in [
        "include",
        "frame",
        "replicate",
        "attach",
        "composite",
        "flexcomp",
    ] {
        if let Some(n) = root
            .descendants()
            .find(|n| n.is_element() && n.tag_name().name() == tag)
        {
            return Err(bad(
                what_of(n),
                format!(
                    "<{tag}> is not supported; expand the model first (load it in MuJoCo and \
                     write it back with mujoco.mj_saveLastXML)"
                ),
            ));
        }
    }
    let mut c = Compiler {
        angle: std::f64::consts::PI / 180.0,
        eulerseq: vec!['x', 'y', 'z'],
        autolimits: true,
    };
    let mut geom_mass = GeomMass::IfNoInertial;
    for comp in root
        .children()
        .filter(|n| n.is_element() && n.tag_name().name() == "compiler")
    {
        if let Some(a) = comp.attribute("angle") {
            c.angle = match a {
                "degree" => std::f64::consts::PI / 180.0,
                "radian" => 1.0,
                _ => {
                    return Err(bad(
                        "<compiler>",
                        format!("angle=\"{a}\" is not degree or radian"),
                    ))
                }
            };
        }
        if let Some(s) = comp.attribute("eulerseq") {
            let seq: Vec<char> = s.chars().collect();
            if seq.len() != 3 || !seq.iter().all(|ch| "xyzXYZ".contains(*ch)) {
                return Err(bad(
                    "<compiler>",
                    format!("eulerseq=\"{s}\" is not three of xyzXYZ"),
                ));
            }
            c.eulerseq = seq;
        }
        if let Some(a) = comp.attribute("autolimits") {
            c.autolimits = a == "true";
        }
        if let Some(a) = comp.attribute("inertiafromgeom") {
            geom_mass = match a {
                "false" => GeomMass::Never,
                "true" => GeomMass::Always,
                _ => GeomMass::IfNoInertial,
            };
        }
        for attr in ["settotalmass", "balanceinertia", "coordinate"] {
            if let Some(v) = comp.attribute(attr) {
                let harmless = matches!(
                    (attr, v),
                    ("balanceinertia", "false") | ("coordinate", "local")
                ) || (attr == "settotalmass"
                    && v.trim().parse::<f64>().is_ok_and(|x| x <= 0.0));
                if !harmless {
                    return Err(bad(
                        "<compiler>",
                        format!("{attr}=\"{v}\" is not supported (it rewrites the inertias)"),
                    ));
                }
            }
        }
    }
    let mut gravity = Vector3::new(0.0, 0.0, -crate::model::GRAVITY);
    for opt in root
        .children()
        .filter(|n| n.is_element() && n.tag_name().name() == "option")
    {
        if let Some(g) = opt.attribute("gravity") {
            gravity = vec3("<option>", "gravity", g)?;
        }
    }
    let defaults = Defaults::new(root)?;
    let mut tree = Tree {
        bodies: vec![Body::new("world", None)],
        gravity,
        geom_mass,
        body_word: "body",
    };
    let Some(world) = root
        .children()
        .find(|n| n.is_element() && n.tag_name().name() == "worldbody")
    else {
        return Err(bad("<mujoco>", "has no <worldbody>"));
    };
    let mut joint_body: HashMap<String, usize> = HashMap::new();
    let mut stack = vec![(world, 0usize)];
    while let Some((node, b)) = stack.pop() {
        let mut joints = Vec::new();
        for ch in node.children().filter(|n| n.is_element()) {
            match ch.tag_name().name() {
                "body" => {
                    let idx = tree.bodies.len();
                    let name = ch
                        .attribute("name")
                        .map_or_else(|| format!("(unnamed body {idx})"), str::to_string);
                    let mut body = Body::new(&name, Some(b));
                    body.pos = at(ch, pos("", ch.attribute("pos")))?;
                    body.rot = orientation(&c, ch)?;
                    if ch
                        .attribute("gravcomp")
                        .is_some_and(|v| v.trim().parse::<f64>() != Ok(0.0))
                    {
                        return Err(bad(what_of(ch), "gravcomp is not supported"));
                    }
                    tree.bodies.push(body);
                    stack.push((ch, idx));
                }
                "joint" if b != 0 => joints.push(hinge(&c, &defaults, ch)?),
                "freejoint" if b != 0 => joints.push(Joint::new(
                    ch.attribute("name").unwrap_or(""),
                    JointKind::Other("a free joint".to_string()),
                )),
                "inertial" if b != 0 => tree.bodies[b].inertial = Some(inertial(&c, ch)?),
                "geom" => tree.bodies[b].has_geom = true,
                "site" => {
                    if let Some(name) = ch.attribute("name") {
                        let p = pos(&what_of(ch), defaults.get(ch, &["site"], "pos")?)?;
                        tree.bodies[b].sites.push((name.to_string(), p));
                    }
                }
                _ => {}
            }
        }
        if joints.len() > 1 {
            return Err(bad(
                format!("body `{}`", tree.bodies[b].name),
                format!(
                    "has {} joints; a planar chain has one hinge per body",
                    joints.len()
                ),
            ));
        }
        if let Some(j) = joints.pop() {
            if !j.name.is_empty() && joint_body.insert(j.name.clone(), b).is_some() {
                return Err(bad(format!("joint `{}`", j.name), "the name is used twice"));
            }
            tree.bodies[b].joint = Some(j);
        }
    }
    // Actuators: torque limits; a hinge with no actuator is passive.
    let mut driven: HashMap<usize, String> = HashMap::new();
    for act in root
        .children()
        .filter(|n| n.is_element() && n.tag_name().name() == "actuator")
        .flat_map(|a| a.children().filter(|n| n.is_element()))
    {
        let what = what_of(act);
        let tag = act.tag_name().name();
        if tag != "motor" && tag != "general" {
            return Err(bad(
                &what,
                format!(
                    "<{tag}> actuators are not read; only torque motors: <motor>, or <general> \
                     with fixed gain and no bias or dynamics"
                ),
            ));
        }
        let get = |a: &str| defaults.get(act, &[tag, "general"], a);
        if tag == "general" {
            for (attr, want) in [
                ("gaintype", "fixed"),
                ("biastype", "none"),
                ("dyntype", "none"),
            ] {
                let v = get(attr)?.unwrap_or(want);
                if v != want {
                    return Err(bad(
                        &what,
                        format!("has {attr}=\"{v}\"; only {attr}=\"{want}\" is a torque motor"),
                    ));
                }
            }
        }
        let Some(jname) = act.attribute("joint") else {
            return Err(bad(
                &what,
                "does not drive a joint (joint=…); tendon, site and body transmissions are not read",
            ));
        };
        let Some(&b) = joint_body.get(jname) else {
            return Err(bad(
                &what,
                format!("drives the joint `{jname}`, which does not exist"),
            ));
        };
        if let Some(other) = driven.insert(b, what.clone()) {
            return Err(bad(
                &what,
                format!(
                    "drives joint `{jname}`, which {other} drives already; one motor per joint"
                ),
            ));
        }
        let gear = match get("gear")? {
            Some(v) => v
                .split_whitespace()
                .next()
                .map(|s| number(&what, "gear", s))
                .transpose()?
                .unwrap_or(1.0),
            None => 1.0,
        };
        let gain = if tag == "general" {
            match get("gainprm")? {
                Some(v) => number(&what, "gainprm", v.split_whitespace().next().unwrap_or(""))?,
                None => 1.0,
            }
        } else {
            1.0
        };
        let mut limit = f64::INFINITY;
        let ctrl = get("ctrlrange")?;
        if limited(
            &what,
            "ctrllimited",
            get("ctrllimited")?,
            ctrl.is_some(),
            c.autolimits,
        )? {
            limit = limit
                .min((gear * gain).abs() * half_range(&what, "ctrlrange", ctrl.unwrap_or("0 0"))?);
        }
        let force = get("forcerange")?;
        if limited(
            &what,
            "forcelimited",
            get("forcelimited")?,
            force.is_some(),
            c.autolimits,
        )? {
            limit =
                limit.min(gear.abs() * half_range(&what, "forcerange", force.unwrap_or("0 0"))?);
        }
        let joint = tree.bodies[b]
            .joint
            .as_mut()
            .expect("joint_body maps to a body with a joint");
        limit = limit.min(joint.torque_limit);
        if limit.is_infinite() {
            return Err(bad(
                &what,
                format!(
                    "has no ctrlrange or forcerange (and joint `{jname}` no actuatorfrcrange): \
                     its torque is unbounded; give a range"
                ),
            ));
        }
        joint.actuated = true;
        joint.torque_limit = limit;
    }
    Ok(tree)
}
