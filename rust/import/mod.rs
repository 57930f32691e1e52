//! Robots read from model files: URDF ([`urdf`]) and MJCF ([`mjcf`]).
//!
//! Both parsers build the same small 3-D kinematic tree ([`Tree`]: bodies, each with its pose
//! in its parent's frame at the file's zero pose, an optional joint and an optional inertial),
//! and [`Tree::to_robot`] turns it into a planar [`Robot`]:
//!
//! - **Chain.** The hinge joints (URDF revolute/continuous, MJCF hinge) on the path from the
//!   world to the tip, in order. The tip is the origin of a named link/body or site, or by
//!   default the tree's unique leaf (a body without children that moves; MJCF: its one site if
//!   it has exactly one, else its origin). A tree with several leaves and no `tip` is refused,
//!   listing the leaves; so is a joint that branches off the chain (a second moving branch).
//! - **Plane.** The joint axes, in the world at the zero pose, must be parallel and point the
//!   same way; the plane is normal to that axis `n`. Gravity (URDF: `(0, 0, −9.81)`, or the
//!   `(0, −g, 0)` that this project's `to_urdf` records in its header comment; MJCF: `<option
//!   gravity>`, default `(0, 0, −9.81)`) is projected into the plane: its direction is the
//!   plane's −y, `x = y × n`, the origin is joint 1, and `g` is its in-plane magnitude.
//! - **Zero pose.** Every link's planar frame is the plane's frame moved to its joint (all
//!   fixed angles `α = 0`); placements, COMs and the tip are differences of projected points.
//!   So the file's joint angles are the robot's angles.
//! - **Folding.** Bodies fixed to a chain body (URDF fixed joints, MJCF bodies without joints)
//!   add their mass, COM and planar inertia `nᵀ R I Rᵀ n` plus the parallel-axis term of their
//!   in-plane offset; bodies fixed to the world are ignored. Geometry (meshes, collision and
//!   visual shapes) never enters: the capsules come from the joint placements.
//!
//! Over 600 lines, one concern: from either file's tree to the planar chain (chain selection,
//! folding of fixed bodies, projection onto the plane, and the refusals that name the body).

pub mod mjcf;
pub mod urdf;

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Matrix3, Rotation3, SymmetricEigen, Unit, Vector3};

use crate::error::{Error, Result};
use crate::model::{Link, Robot, DEFAULT_LINK_RADIUS, DEFAULT_QD_MAX, DEFAULT_TORQUE_LIMIT};

/// The largest model file read, bytes (16 MiB): larger files are refused before reading.
pub const MAX_FILE_BYTES: u64 = 16 << 20;

/// The position bound of a joint without limits (URDF continuous, MJCF unlimited), rad:
/// `±4π`, two turns either way, finite as the planner needs.
pub const UNLIMITED_RANGE: f64 = 4.0 * std::f64::consts::PI;

/// The most joints in a chain (the model's tables grow as n²).
pub const MAX_JOINTS: usize = 1000;

/// The most XML nodes read (a bound on memory for any input).
const MAX_NODES: u32 = 2_000_000;

/// Where a model comes from: a file or the XML text itself.
#[derive(Debug, Clone, Copy)]
pub enum Source<'a> {
    /// A path to the file.
    Path(&'a Path),
    /// The XML text.
    Text(&'a str),
}

/// Shorthand for the model-file error.
pub(crate) fn bad(element: impl Into<String>, reason: impl Into<String>) -> Error {
    Error::ModelFile {
        element: element.into(),
        reason: reason.into(),
    }
}

/// The XML text of `source`, refusing files and strings larger than [`MAX_FILE_BYTES`].
pub(crate) fn read_source(source: Source<'_>) -> Result<String> {
    let too_big = |len: u64| {
        bad(
            "file",
            format!("is {len} bytes, more than the {MAX_FILE_BYTES} bytes a model file may have"),
        )
    };
    match source {
        Source::Text(t) => {
            if t.len() as u64 > MAX_FILE_BYTES {
                return Err(too_big(t.len() as u64));
            }
            // Text may start with whitespace; an XML declaration must come first.
            Ok(t.trim_start().to_string())
        }
        Source::Path(p) => {
            let name = p.display().to_string();
            let meta = std::fs::metadata(p).map_err(|e| bad(&name, format!("cannot read: {e}")))?;
            if !meta.is_file() {
                return Err(bad(&name, "is not a file"));
            }
            if meta.len() > MAX_FILE_BYTES {
                return Err(too_big(meta.len()));
            }
            std::fs::read_to_string(p).map_err(|e| bad(&name, format!("cannot read: {e}")))
        }
    }
}

/// Parses XML with a node limit; errors carry roxmltree's line and column.
pub(crate) fn parse_xml(text: &str) -> Result<roxmltree::Document<'_>> {
    let opts = roxmltree::ParsingOptions {
        allow_dtd: false,
        nodes_limit: MAX_NODES,
        ..Default::default()
    };
    roxmltree::Document::parse_with_options(text, opts)
        .map_err(|e| bad("XML", format!("malformed: {e}")))
}

/// A list of numbers from an attribute value (whitespace separated), exactly `k` of them.
pub(crate) fn numbers(element: &str, attr: &str, value: &str, k: usize) -> Result<Vec<f64>> {
    let v: Vec<f64> = value
        .split_whitespace()
        .map(|s| s.parse::<f64>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|_| {
            bad(
                element,
                format!("`{attr}=\"{value}\"` is not a list of numbers"),
            )
        })?;
    if v.len() != k {
        return Err(bad(
            element,
            format!("`{attr}=\"{value}\"` needs {k} numbers, has {}", v.len()),
        ));
    }
    if let Some(x) = v.iter().find(|x| !x.is_finite()) {
        return Err(bad(element, format!("`{attr}` has a non-finite value {x}")));
    }
    Ok(v)
}

/// A 3-vector attribute value.
pub(crate) fn vec3(element: &str, attr: &str, value: &str) -> Result<Vector3<f64>> {
    let v = numbers(element, attr, value, 3)?;
    Ok(Vector3::new(v[0], v[1], v[2]))
}

/// One number.
pub(crate) fn number(element: &str, attr: &str, value: &str) -> Result<f64> {
    Ok(numbers(element, attr, value, 1)?[0])
}

/// The kind of joint that carries a body.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum JointKind {
    /// A revolute joint (URDF revolute/continuous, MJCF hinge).
    Hinge,
    /// Anything else (prismatic, floating, planar, ball, free, slide): refused in the chain.
    Other(String),
}

/// A joint and its properties (SI units, radians).
#[derive(Debug, Clone)]
pub(crate) struct Joint {
    pub name: String,
    pub kind: JointKind,
    /// The joint's point, in its body's frame, m.
    pub pos: Vector3<f64>,
    /// Its axis, in its body's frame (any length > 0).
    pub axis: Vector3<f64>,
    pub q_min: f64,
    pub q_max: f64,
    pub qd_max: f64,
    pub damping: f64,
    pub friction: f64,
    pub armature: f64,
    pub actuated: bool,
    /// Torque limit of its motor, N·m (read only if actuated).
    pub torque_limit: f64,
}

impl Joint {
    /// A joint with no limits, no losses and no motor.
    pub fn new(name: &str, kind: JointKind) -> Self {
        Joint {
            name: name.to_string(),
            kind,
            pos: Vector3::zeros(),
            axis: Vector3::z(),
            q_min: -UNLIMITED_RANGE,
            q_max: UNLIMITED_RANGE,
            qd_max: DEFAULT_QD_MAX,
            damping: 0.0,
            friction: 0.0,
            armature: 0.0,
            actuated: false,
            torque_limit: DEFAULT_TORQUE_LIMIT,
        }
    }
}

/// Mass properties of a body in its own frame.
#[derive(Debug, Clone)]
pub(crate) struct Inertial {
    pub mass: f64,
    /// COM in the body's frame, m.
    pub com: Vector3<f64>,
    /// Inertia about the COM, in the body's axes, kg·m².
    pub inertia: Matrix3<f64>,
}

/// One body (URDF link, MJCF body) of the tree.
#[derive(Debug, Clone)]
pub(crate) struct Body {
    pub name: String,
    /// Index of the parent body (`None` for the world, body 0); parents precede children.
    pub parent: Option<usize>,
    /// Orientation and position in the parent's frame at the zero pose.
    pub rot: Matrix3<f64>,
    pub pos: Vector3<f64>,
    /// The joint to the parent (`None`: fixed to it).
    pub joint: Option<Joint>,
    pub inertial: Option<Inertial>,
    /// Whether the body has geoms (MJCF: their mass would count without an inertial).
    pub has_geom: bool,
    /// Named points of the body (MJCF sites), in its frame.
    pub sites: Vec<(String, Vector3<f64>)>,
}

impl Body {
    pub fn new(name: &str, parent: Option<usize>) -> Self {
        Body {
            name: name.to_string(),
            parent,
            rot: Matrix3::identity(),
            pos: Vector3::zeros(),
            joint: None,
            inertial: None,
            has_geom: false,
            sites: Vec::new(),
        }
    }
}

/// When the simulator would take a body's mass from its geoms (MJCF `inertiafromgeom`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum GeomMass {
    /// Never (URDF; MJCF `inertiafromgeom="false"`).
    Never,
    /// For bodies without an inertial (MJCF `"auto"`, the default).
    IfNoInertial,
    /// Always (MJCF `"true"`).
    Always,
}

/// A kinematic tree at the file's zero pose.
#[derive(Debug, Clone)]
pub(crate) struct Tree {
    /// Body 0 is the world (the URDF root link); parents precede children.
    pub bodies: Vec<Body>,
    /// Gravity in the world, m/s².
    pub gravity: Vector3<f64>,
    pub geom_mass: GeomMass,
    /// "link" (URDF) or "body" (MJCF), for messages.
    pub body_word: &'static str,
}

/// Rotation about a unit axis by `angle` (rad).
pub(crate) fn axis_angle(axis: Vector3<f64>, angle: f64) -> Matrix3<f64> {
    Rotation3::from_axis_angle(&Unit::new_normalize(axis), angle).into_inner()
}

/// Elementary rotation about x, y or z (0, 1, 2).
pub(crate) fn elementary(k: usize, angle: f64) -> Matrix3<f64> {
    let mut a = Vector3::zeros();
    a[k] = 1.0;
    axis_angle(a, angle)
}

/// Checks an inertial: finite, mass > 0 (≥ 0 if `may_be_massless`), inertia symmetric
/// positive definite with principal moments obeying the triangle inequality.
fn check_inertial(body: &str, word: &str, inr: &Inertial, may_be_massless: bool) -> Result<()> {
    let what = format!("{word} `{body}`");
    let m = inr.mass;
    if !m.is_finite() || m < 0.0 || (m == 0.0 && !may_be_massless) {
        return Err(bad(
            &what,
            format!("mass must be positive, got {m} kg (a moving body needs mass)"),
        ));
    }
    let i = inr.inertia;
    if i.iter().any(|x| !x.is_finite()) || inr.com.iter().any(|x| !x.is_finite()) {
        return Err(bad(&what, "its inertial has a non-finite value"));
    }
    if m == 0.0 && i.iter().all(|x| *x == 0.0) {
        return Ok(());
    }
    let scale = i.abs().max().max(f64::MIN_POSITIVE);
    if (i - i.transpose()).abs().max() > 1e-12 * scale {
        return Err(bad(&what, "its inertia matrix is not symmetric"));
    }
    let e = SymmetricEigen::new(i).eigenvalues;
    let (a, b, c) = (e[0], e[1], e[2]);
    if e.min() <= 0.0 {
        return Err(bad(
            &what,
            format!("its inertia is not positive definite (principal moments {a}, {b}, {c} kg·m²)"),
        ));
    }
    let tol = 1e-9 * (a + b + c);
    if a + b < c - tol || a + c < b - tol || b + c < a - tol {
        return Err(bad(
            &what,
            format!(
                "its principal moments {a}, {b}, {c} kg·m² break the triangle inequality \
                 (no rigid body has them)"
            ),
        ));
    }
    Ok(())
}

/// Names for a message: at most 12, then "…".
fn name_list<'a>(names: impl Iterator<Item = &'a str>) -> String {
    let v: Vec<String> = names.map(|s| format!("`{s}`")).collect();
    if v.len() > 12 {
        format!("{}, … ({} in all)", v[..12].join(", "), v.len())
    } else {
        v.join(", ")
    }
}

impl Tree {
    fn children(&self) -> Vec<Vec<usize>> {
        let mut ch = vec![Vec::new(); self.bodies.len()];
        for (b, body) in self.bodies.iter().enumerate() {
            if let Some(p) = body.parent {
                ch[p].push(b);
            }
        }
        ch
    }

    /// The tip: a body and a point in its frame.
    fn find_tip(&self, tip: Option<&str>, moving: &[bool]) -> Result<(usize, Vector3<f64>)> {
        let word = self.body_word;
        if let Some(name) = tip {
            if let Some(b) = self.bodies.iter().position(|b| b.name == name) {
                return Ok((b, Vector3::zeros()));
            }
            for (b, body) in self.bodies.iter().enumerate() {
                if let Some((_, p)) = body.sites.iter().find(|(s, _)| s == name) {
                    return Ok((b, *p));
                }
            }
            let names = self
                .bodies
                .iter()
                .filter(|b| !b.name.is_empty())
                .map(|b| b.name.as_str())
                .chain(
                    self.bodies
                        .iter()
                        .flat_map(|b| b.sites.iter().map(|(s, _)| s.as_str())),
                );
            return Err(bad(
                format!("tip `{name}`"),
                format!(
                    "no {word} or site has this name; the file has {}",
                    name_list(names)
                ),
            ));
        }
        let children = self.children();
        let leaves: Vec<usize> = (0..self.bodies.len())
            .filter(|&b| moving[b] && children[b].is_empty())
            .collect();
        match leaves.as_slice() {
            [] => Err(bad(
                "tree",
                "no body moves: the file has no revolute/hinge joint",
            )),
            [b] => {
                let sites = &self.bodies[*b].sites;
                match sites.as_slice() {
                    [] => Ok((*b, Vector3::zeros())),
                    [(_, p)] => Ok((*b, *p)),
                    _ => Err(bad(
                        "tree",
                        format!(
                            "the leaf {word} `{}` has several sites ({}); pass tip= to choose one",
                            self.bodies[*b].name,
                            name_list(sites.iter().map(|(s, _)| s.as_str()))
                        ),
                    )),
                }
            }
            _ => Err(bad(
                "tree",
                format!(
                    "the tree branches: it has the leaves {}; pass tip= to choose the gripper",
                    name_list(leaves.iter().map(|&b| self.bodies[b].name.as_str()))
                ),
            )),
        }
    }

    /// The planar robot of this tree (see the module documentation).
    pub fn to_robot(&self, tip: Option<&str>, link_radius: Option<f64>) -> Result<Robot> {
        let word = self.body_word;
        let nb = self.bodies.len();
        // World poses at the zero pose (parents precede children).
        let mut rot = vec![Matrix3::identity(); nb];
        let mut pos = vec![Vector3::zeros(); nb];
        let mut moving = vec![false; nb];
        for (b, body) in self.bodies.iter().enumerate() {
            if let Some(p) = body.parent {
                rot[b] = rot[p] * body.rot;
                pos[b] = pos[p] + rot[p] * body.pos;
                moving[b] = body.joint.is_some() || moving[p];
            }
        }
        let (tip_body, tip_point) = self.find_tip(tip, &moving)?;
        if !moving[tip_body] {
            return Err(bad(
                format!("tip `{}`", tip.unwrap_or(&self.bodies[tip_body].name)),
                "is fixed to the world: no joint moves it",
            ));
        }
        // The path from the world to the tip body.
        let mut on_path = vec![false; nb];
        let mut b = tip_body;
        loop {
            on_path[b] = true;
            match self.bodies[b].parent {
                Some(p) => b = p,
                None => break,
            }
        }
        // Chain link of every body (None: fixed to the world, or off the chain's subtree).
        let mut link_of: Vec<Option<usize>> = vec![None; nb];
        let mut hinges: Vec<usize> = Vec::new();
        for (b, body) in self.bodies.iter().enumerate() {
            let Some(p) = body.parent else { continue };
            match &body.joint {
                Some(j) if on_path[b] => {
                    if let JointKind::Other(kind) = &j.kind {
                        return Err(bad(
                            format!("joint `{}`", j.name),
                            format!(
                                "is {kind}; the chain to the tip may hold only revolute \
                                 (hinge) joints"
                            ),
                        ));
                    }
                    link_of[b] = Some(hinges.len());
                    hinges.push(b);
                }
                Some(j) => {
                    if moving[p] {
                        return Err(bad(
                            format!("joint `{}`", j.name),
                            format!(
                                "moves {word} `{}`, a branch off the chain to the tip at {word} \
                                 `{}`; a planar chain has no branches (pass tip= to choose \
                                 another gripper, or fix this joint)",
                                body.name, self.bodies[p].name
                            ),
                        ));
                    }
                }
                None => link_of[b] = link_of[p],
            }
        }
        let n = hinges.len();
        if n > MAX_JOINTS {
            return Err(bad(
                "tree",
                format!("the chain to the tip has {n} joints; at most {MAX_JOINTS} are read"),
            ));
        }
        if n < 2 {
            return Err(bad(
                "tree",
                format!(
                    "the chain to the tip has {n} revolute joint(s); a brachiation robot needs \
                     at least 2"
                ),
            ));
        }
        // Inertials.
        for (b, body) in self.bodies.iter().enumerate() {
            if link_of[b].is_none() {
                continue;
            }
            let hinge = body.joint.is_some();
            if self.geom_mass == GeomMass::Always && body.has_geom {
                return Err(bad(
                    format!("{word} `{}`", body.name),
                    "has geoms and the file sets inertiafromgeom=\"true\", so MuJoCo takes its \
                     mass from them; set inertiafromgeom=\"false\" and give <inertial> elements",
                ));
            }
            match &body.inertial {
                Some(inr) => check_inertial(&body.name, word, inr, !hinge)?,
                None if hinge => {
                    return Err(bad(
                        format!("{word} `{}`", body.name),
                        format!(
                            "has no <inertial>: a moving {word} needs its mass, COM and inertia \
                             (add an <inertial> element; masses from geometry are not read)"
                        ),
                    ))
                }
                None if body.has_geom && self.geom_mass == GeomMass::IfNoInertial => {
                    return Err(bad(
                        format!("{word} `{}`", body.name),
                        "has geoms but no <inertial>, so MuJoCo would take its mass from the \
                         geoms (inertiafromgeom=\"auto\"); add an <inertial> element, or set \
                         inertiafromgeom=\"false\" if it is massless",
                    ))
                }
                None => {}
            }
        }
        // Axes and the plane.
        let axis_world = |b: usize| -> Result<Vector3<f64>> {
            let j = self.bodies[b].joint.as_ref().expect("a hinge body");
            let a = rot[b] * j.axis;
            let norm = a.norm();
            if !(norm > 0.0 && norm.is_finite()) {
                return Err(bad(format!("joint `{}`", j.name), "has a zero axis"));
            }
            Ok(a / norm)
        };
        let nz = axis_world(hinges[0])?;
        for &b in &hinges[1..] {
            let a = axis_world(b)?;
            let name = &self.bodies[b].joint.as_ref().expect("hinge").name;
            let first = &self.bodies[hinges[0]].joint.as_ref().expect("hinge").name;
            if a.cross(&nz).norm() > 1e-9 {
                return Err(bad(
                    format!("joint `{name}`"),
                    format!(
                        "its axis ({:.6}, {:.6}, {:.6}) in the world is not parallel to joint \
                         `{first}`'s ({:.6}, {:.6}, {:.6}): a planar chain needs parallel axes",
                        a[0], a[1], a[2], nz[0], nz[1], nz[2]
                    ),
                ));
            }
            if a.dot(&nz) < 0.0 {
                return Err(bad(
                    format!("joint `{name}`"),
                    format!(
                        "its axis points opposite to joint `{first}`'s; flip its axis (and \
                         negate its angle, limits and torques) so all axes point the same way"
                    ),
                ));
            }
        }
        let gvec = self.gravity;
        let gp = gvec - nz * gvec.dot(&nz);
        let g = gp.norm();
        if g.is_nan() || g <= 1e-9 * gvec.norm().max(1.0) {
            return Err(bad(
                "gravity",
                format!(
                    "({}, {}, {}) m/s² has no component in the plane normal to the joint axes \
                     ({:.6}, {:.6}, {:.6}): the robot would not swing",
                    gvec[0], gvec[1], gvec[2], nz[0], nz[1], nz[2]
                ),
            ));
        }
        let ey = -gp / g;
        let ex = ey.cross(&nz);
        let joint_world: Vec<Vector3<f64>> = hinges
            .iter()
            .map(|&b| pos[b] + rot[b] * self.bodies[b].joint.as_ref().expect("hinge").pos)
            .collect();
        let plane = |v: Vector3<f64>| [v.dot(&ex), v.dot(&ey)];
        // Mass properties of each link, folded, in the world.
        let mut mass = vec![0.0; n];
        let mut first = vec![Vector3::zeros(); n];
        for (b, body) in self.bodies.iter().enumerate() {
            if let (Some(k), Some(inr)) = (link_of[b], &body.inertial) {
                mass[k] += inr.mass;
                first[k] += (pos[b] + rot[b] * inr.com) * inr.mass;
            }
        }
        let com: Vec<Vector3<f64>> = (0..n).map(|k| first[k] / mass[k]).collect();
        let mut inertia = vec![0.0; n];
        for (b, body) in self.bodies.iter().enumerate() {
            if let (Some(k), Some(inr)) = (link_of[b], &body.inertial) {
                let c = pos[b] + rot[b] * inr.com;
                let d = plane(c - com[k]);
                let nb_ = rot[b].transpose() * nz;
                inertia[k] +=
                    nb_.dot(&(inr.inertia * nb_)) + inr.mass * (d[0] * d[0] + d[1] * d[1]);
            }
        }
        for k in 0..n {
            let finite = mass[k].is_finite()
                && inertia[k].is_finite()
                && com[k].iter().all(|x| x.is_finite());
            if !finite {
                return Err(bad(
                    format!("{word} `{}`", self.bodies[hinges[k]].name),
                    "its mass properties (with the bodies folded into it) overflow",
                ));
            }
        }
        let tip_world = pos[tip_body] + rot[tip_body] * tip_point;
        let mut links = Vec::with_capacity(n);
        for k in 0..n {
            let j = self.bodies[hinges[k]].joint.as_ref().expect("hinge");
            let what = format!("joint `{}`", j.name);
            if j.q_min >= j.q_max {
                return Err(bad(
                    what,
                    format!(
                        "its lower limit {} is not below its upper limit {} rad",
                        j.q_min, j.q_max
                    ),
                ));
            }
            for (field, v) in [
                ("damping", j.damping),
                ("friction", j.friction),
                ("armature", j.armature),
            ] {
                if !(v.is_finite() && v >= 0.0) {
                    return Err(bad(what, format!("its {field} must be ≥ 0, got {v}")));
                }
            }
            if !(j.qd_max.is_finite() && j.qd_max > 0.0) {
                return Err(bad(
                    what,
                    format!(
                        "its velocity limit must be positive, got {} rad/s",
                        j.qd_max
                    ),
                ));
            }
            if j.actuated && !(j.torque_limit.is_finite() && j.torque_limit > 0.0) {
                return Err(bad(
                    what,
                    format!(
                        "is actuated but its torque limit is {} N·m; give a positive effort \
                         limit",
                        j.torque_limit
                    ),
                ));
            }
            let origin = if k == 0 {
                joint_world[0]
            } else {
                joint_world[k - 1]
            };
            links.push(Link {
                joint_xy: plane(joint_world[k] - origin),
                joint_angle: 0.0,
                mass: mass[k],
                com: plane(com[k] - joint_world[k]),
                inertia: inertia[k],
                armature: j.armature,
                damping: j.damping,
                friction: j.friction,
                actuated: j.actuated,
                torque_limit: if j.actuated {
                    j.torque_limit
                } else {
                    DEFAULT_TORQUE_LIMIT
                },
                q_min: j.q_min,
                q_max: j.q_max,
                qd_max: j.qd_max,
            });
        }
        if !links.iter().any(|l| l.actuated) {
            return Err(bad(
                "tree",
                "no joint of the chain is actuated (URDF: <transmission>; MJCF: <actuator>); a \
                 brachiation robot needs at least one motor",
            ));
        }
        let tip_offset = plane(tip_world - joint_world[n - 1]);
        let v3 = |v: Vector3<f64>| [v[0], v[1], v[2]];
        // Where the plane sits in the file's world: `plane_point`/`world_point` map bars.
        Robot::from_links(
            links,
            tip_offset,
            link_radius.unwrap_or(DEFAULT_LINK_RADIUS),
            g,
        )?
        .with_plane(v3(joint_world[0]), v3(ex), v3(ey))
    }
}

/// Name → index map that refuses duplicates.
pub(crate) fn unique_names<'a>(
    what: &str,
    names: impl Iterator<Item = &'a str>,
) -> Result<HashMap<&'a str, usize>> {
    let mut map = HashMap::new();
    for (i, name) in names.enumerate() {
        if map.insert(name, i).is_some() {
            return Err(bad(format!("{what} `{name}`"), "the name is used twice"));
        }
    }
    Ok(map)
}

impl Robot {
    /// The robot of a URDF file or text (see [`urdf`] and the module documentation).
    pub fn from_urdf(
        source: Source<'_>,
        tip: Option<&str>,
        link_radius: Option<f64>,
    ) -> Result<Self> {
        let text = read_source(source)?;
        urdf::parse(&text)?.to_robot(tip, link_radius)
    }

    /// The robot of an MJCF file or text (see [`mjcf`] and the module documentation).
    pub fn from_mjcf(
        source: Source<'_>,
        tip: Option<&str>,
        link_radius: Option<f64>,
    ) -> Result<Self> {
        let text = read_source(source)?;
        mjcf::parse(&text)?.to_robot(tip, link_radius)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mjcf(bodies: &str, extra: &str) -> String {
        format!(
            "<mujoco><compiler angle=\"radian\" inertiafromgeom=\"false\"/>{extra}<worldbody>\
             {bodies}</worldbody><actuator><motor joint=\"b\" ctrlrange=\"-2 3\"/></actuator>\
             </mujoco>"
        )
    }

    #[test]
    fn exporters_round_trip() {
        let r = Robot::paper();
        let u = Robot::from_urdf(Source::Text(&r.to_urdf(None, &[]).unwrap()), None, None);
        let m = Robot::from_mjcf(
            Source::Text(&r.to_mjcf(&Default::default()).unwrap()),
            None,
            None,
        );
        for back in [u.unwrap(), m.unwrap()] {
            let q = [0.3, -0.2, 0.5, 0.1];
            let d = back.mass_matrix(&q).unwrap() - r.mass_matrix(&q).unwrap();
            assert!(d.abs().max() < 1e-14);
            assert_eq!(back.actuated(), r.actuated());
            assert_eq!(back.torque_limits(), r.torque_limits());
        }
    }

    /// A hinge body and a fixed child: mass, COM and planar inertia by hand.
    #[test]
    fn fixed_bodies_fold_with_the_parallel_axis_term() {
        let xml = mjcf(
            "<body name=\"a\"><joint name=\"a\" axis=\"0 1 0\"/>\
             <inertial pos=\"0 0 -0.5\" mass=\"1\" diaginertia=\"0.1 0.2 0.3\"/>\
             <body name=\"b\" pos=\"0 0 -1\"><joint name=\"b\" axis=\"0 1 0\"/>\
             <inertial pos=\"0 0 -0.5\" mass=\"1\" diaginertia=\"0.1 0.2 0.3\"/>\
             <body name=\"w\" pos=\"0.2 0.7 -0.4\">\
             <inertial pos=\"0 0 0\" mass=\"3\" diaginertia=\"0.01 0.02 0.03\"/></body>\
             </body></body>",
            "",
        );
        let r = Robot::from_mjcf(Source::Text(&xml), Some("b"), None).unwrap();
        // Axis +y, gravity −z: the plane's y is world +z, x = y × n = z × y = −x.
        assert_eq!(r.masses(), &[1.0, 4.0]);
        let com = r.coms()[1];
        // COM: (1·(0,0,−0.5) + 3·(0.2,0.7,−0.4)) / 4 in world, relative to joint 2 (at z = 0).
        let (cx, cz) = ((0.6) / 4.0, (-0.5 - 1.2) / 4.0);
        assert!((com[0] + cx).abs() < 1e-15 && (com[1] - cz).abs() < 1e-15);
        // Planar (about y) inertia: 0.2 + 0.02 + Σ m·d² in the x–z plane about the COM.
        let d2 = |x: f64, z: f64| (x - cx).powi(2) + (z - cz).powi(2);
        let want = 0.2 + 0.02 + 1.0 * d2(0.0, -0.5) + 3.0 * d2(0.2, -0.4);
        assert!((r.inertias()[1] - want).abs() < 1e-15);
        assert!((r.g() - 9.81).abs() < 1e-15);
        assert_eq!(r.torque_limits(), &[2.0]); // min |ctrlrange|
    }

    #[test]
    fn zaxis_and_nested_default_classes() {
        let xml = mjcf(
            "<body name=\"a\" zaxis=\"1 0 0\" childclass=\"outer\"><joint name=\"a\"/>\
             <inertial pos=\"0 0 0.1\" mass=\"1\" diaginertia=\"0.1 0.1 0.1\"/>\
             <body name=\"b\" pos=\"0.5 0 0\"><joint name=\"b\" class=\"inner\"/>\
             <inertial pos=\"0 0 0\" mass=\"1\" diaginertia=\"0.1 0.1 0.1\"/></body></body>",
            "<default><default class=\"outer\"><joint damping=\"0.5\" axis=\"0 0 1\"/>\
             <default class=\"inner\"><joint armature=\"0.25\"/></default></default></default>",
        );
        let r = Robot::from_mjcf(Source::Text(&xml), None, None).unwrap();
        assert_eq!(r.damping(), &[0.5, 0.5]);
        assert_eq!(r.armature(), &[0.0, 0.25]);
        // The zaxis turns both axes (b inherits a's frame) to world x.
        assert!(r.placements()[1][0].hypot(r.placements()[1][1]) > 0.49);
    }

    #[test]
    fn deep_nesting_does_not_overflow_the_stack() {
        let depth = 100_000;
        let mut xml = String::from("<mujoco><worldbody>");
        for _ in 0..depth {
            xml.push_str("<body pos=\"0 0 -1\">");
        }
        for _ in 0..depth {
            xml.push_str("</body>");
        }
        xml.push_str("</worldbody></mujoco>");
        let e = Robot::from_mjcf(Source::Text(&xml), None, None).unwrap_err();
        assert!(e.to_string().contains("no body moves"), "{e}");
    }

    #[test]
    fn antiparallel_axes_name_the_joint() {
        let xml = mjcf(
            "<body name=\"a\"><joint name=\"a\" axis=\"0 1 0\"/>\
             <inertial pos=\"0 0 -0.5\" mass=\"1\" diaginertia=\"0.1 0.2 0.3\"/>\
             <body name=\"b\" pos=\"0 0 -1\"><joint name=\"b\" axis=\"0 -1 0\"/>\
             <inertial pos=\"0 0 -0.5\" mass=\"1\" diaginertia=\"0.1 0.2 0.3\"/></body></body>",
            "",
        );
        let e = Robot::from_mjcf(Source::Text(&xml), None, None).unwrap_err();
        assert!(
            matches!(e, Error::ModelFile { ref element, .. } if element == "joint `b`"),
            "{e}"
        );
    }
}
