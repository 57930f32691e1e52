//! Model files of the robot for other simulators: URDF (Pinocchio, Drake, ROS) and MJCF (MuJoCo).
//!
//! Both describe exactly the chain of [`Robot`] (see `shared/CONVENTIONS.md`): the plane is the
//! world's x–y plane with the grip at the origin, every joint is a revolute joint about `z`,
//! and joint `i` sits at its placement `(x, y)` in link `i−1`'s frame, turned by its fixed angle
//! `α` (URDF `rpy="0 0 α"`, MJCF `euler="0 0 α"`), so the file's joint angles are the robot's.
//! Link `i`'s COM is at `(cx, cy, 0)` in its frame; the tip is a massless link (URDF) or a site
//! (MJCF) at the tip offset. The actuated joints carry motors limited to their torque limits,
//! the passive ones none. Each joint carries the robot's viscous damping and Coulomb friction
//! (URDF `<dynamics damping friction>`, MJCF `damping` and `frictionloss`) and its rotor
//! armature (MJCF `armature`; URDF has none: an actuated joint's is written as Drake's
//! `<drake:rotor_inertia>` with `<drake:gear_ratio value="1"/>`, a passive joint's cannot be
//! written), so a simulator loading these files integrates the same equations of motion as
//! [`crate::dynamics`].
//!
//! Out-of-plane inertia: the table gives only the planar moment (about `z`). The two other
//! diagonal entries never enter the dynamics of a chain whose joints all turn about `z`; they are
//! set equal to the planar one, which is a valid rigid body for every robot (simulators reject
//! zero entries and entries that break the triangle inequality, which a slender-rod value such as
//! `½·m·r²` about the link axis would do for `link_radius = 0` or very light, wide links).
//!
//! Numbers are written with Rust's shortest round-trip formatting, so a parser reads back the
//! very `f64` values of the model.

use std::fmt::Write;

use crate::error::{Error, Result};
use crate::model::Robot;

/// MuJoCo's integrators, spelled as `<option integrator=…>` expects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MjIntegrator {
    /// Semi-implicit Euler.
    Euler,
    /// Classical fourth-order Runge–Kutta (the project's own integrator).
    #[default]
    Rk4,
    /// Implicit in velocity.
    Implicit,
    /// Implicit in velocity, without Coriolis derivatives.
    ImplicitFast,
}

impl MjIntegrator {
    /// Parses MuJoCo's names (`"Euler"`, `"RK4"`, `"implicit"`, `"implicitfast"`), ignoring case.
    pub fn parse(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "euler" => Ok(Self::Euler),
            "rk4" => Ok(Self::Rk4),
            "implicit" => Ok(Self::Implicit),
            "implicitfast" => Ok(Self::ImplicitFast),
            _ => Err(Error::param(
                "integrator",
                format!(
                    "unknown MuJoCo integrator {s:?}; use Euler, RK4, implicit or implicitfast"
                ),
            )),
        }
    }

    /// The attribute value MuJoCo reads.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::Euler => "Euler",
            Self::Rk4 => "RK4",
            Self::Implicit => "implicit",
            Self::ImplicitFast => "implicitfast",
        }
    }
}

/// Options of [`Robot::to_mjcf`].
#[derive(Debug, Clone, PartialEq)]
pub struct MjcfOptions {
    /// Model name; `None` gives `brachiation_<n>link`. Letters, digits, `_`, `-`, `.` only.
    pub name: Option<String>,
    /// Integration step, s (default 1 ms, the project's plant rate).
    pub timestep: f64,
    /// Integrator (default RK4, as the project's plant).
    pub integrator: MjIntegrator,
    /// Write the robot's joint ranges (`Robot::q_min`, `q_max`) as MuJoCo limits. A MuJoCo limit only acts once
    /// the joint leaves its range (zero margin), so inside the range the dynamics are unchanged;
    /// `false` leaves every joint unlimited.
    pub joint_limits: bool,
    /// Bars (x, y) in the grip's frame, m: a site `bar{k}` each and a disabled `connect`
    /// equality `catch{k}` between the site `tip` and it (see [`Robot::to_mjcf`]).
    pub bars: Vec<[f64; 2]>,
}

impl Default for MjcfOptions {
    fn default() -> Self {
        MjcfOptions {
            name: None,
            timestep: 1e-3,
            integrator: MjIntegrator::Rk4,
            joint_limits: true,
            bars: Vec::new(),
        }
    }
}

/// Bars must be finite points.
fn check_bars(bars: &[[f64; 2]]) -> Result<()> {
    if bars.iter().flatten().all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite {
            arg: "bars".to_string(),
        })
    }
}

/// Shortest decimal that parses back to the same `f64`.
fn num(x: f64) -> String {
    // `{}` never uses exponents; `{:?}` does for very large/small values and is still exact.
    if x == 0.0 {
        "0".to_string()
    } else {
        format!("{x:?}")
    }
}

fn model_name(robot: &Robot, name: Option<&str>) -> Result<String> {
    let Some(name) = name else {
        return Ok(format!("brachiation_{}link", robot.n()));
    };
    let valid = !name.is_empty()
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.'));
    if valid {
        Ok(name.to_string())
    } else {
        Err(Error::param(
            "name",
            format!("{name:?} must be non-empty and use only letters, digits, '_', '-' and '.'"),
        ))
    }
}

/// Comment opening both files: what a reader of the XML needs and the XML cannot say.
fn header_comment(robot: &Robot) -> String {
    [
        format!(
            "Generated by brachiation {} from a {}-link robot.",
            env!("CARGO_PKG_VERSION"),
            robot.n()
        ),
        "Planar chain in the x-y plane (x toward the target bar, y up), every joint".to_string(),
        format!(
            "revolute about z, gravity (0, -{}, 0) m/s^2, joint1 at the grip (world origin).",
            num(robot.g())
        ),
        format!(
            "Actuated: {}; the others are passive. Inertias are about",
            actuated_list(robot)
        ),
        "each link's COM; the planar moment is izz; ixx = iyy = izz are placeholders".to_string(),
        "that do not enter planar dynamics.".to_string(),
    ]
    .join("\n     ")
}

/// `joint2 (|tau| <= 5 N m), joint3 (…)`: the motors and their limits.
fn actuated_list(robot: &Robot) -> String {
    robot
        .actuated_joints()
        .iter()
        .zip(robot.torque_limits())
        .map(|(j, t)| format!("joint{} (|tau| <= {} N m)", j + 1, num(*t)))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Torque limit of joint `i`, 0 when it is passive.
fn effort(robot: &Robot, i: usize) -> f64 {
    robot
        .actuated_joints()
        .iter()
        .position(|&j| j == i)
        .map_or(0.0, |k| robot.torque_limits()[k])
}

/// The end of link `i`'s bone in its frame: the next joint or the tip.
fn bone_end(robot: &Robot, i: usize) -> [f64; 2] {
    if i + 1 < robot.n() {
        let p = robot.placements()[i + 1];
        [p[0], p[1]]
    } else {
        robot.tip_offset()
    }
}

impl Robot {
    /// URDF of this robot (Pinocchio `buildModelFromXML`, Drake, ROS).
    ///
    /// Root link `world` (the grip), links `link1…linkN`, revolute joints `joint1…jointN` about
    /// `z`, and a massless `tip` link on a fixed joint at the end of link n. Joint 1 has
    /// `effort="0"` and no transmission (passive); joints `2…n` have `effort = torque_limit` and a
    /// `SimpleTransmission` (Drake builds its actuators from these). URDF carries no gravity:
    /// set `(0, −9.81, 0)` in the simulator. Capsules are written as a cylinder plus two spheres
    /// (URDF has no capsule primitive), omitted when `link_radius` is 0.
    ///
    /// Frames: a fixed link `grip` at the world origin (the bar the robot hangs from) and one
    /// fixed link `bar{k}` per entry of `bars` ((x, y) in m, the grip's frame), for planners and
    /// visualisers; the catch itself is a simulator's business (MJCF has the equality).
    pub fn to_urdf(&self, name: Option<&str>, bars: &[[f64; 2]]) -> Result<String> {
        let name = model_name(self, name)?;
        check_bars(bars)?;
        let n = self.n();
        let r = self.link_radius();
        let mut s = String::new();
        // `write!` into a String cannot fail.
        let _ = writeln!(s, "<?xml version=\"1.0\"?>");
        let _ = writeln!(s, "<!-- {} -->", header_comment(self));
        let _ = writeln!(
            s,
            "<robot name=\"{name}\" xmlns:drake=\"http://drake.mit.edu\">"
        );
        let _ = writeln!(s, "  <link name=\"world\"/>");
        for i in 0..n {
            let parent = if i == 0 {
                "world".to_string()
            } else {
                format!("link{i}")
            };
            let [px, py, alpha] = self.placements()[i];
            let (lo, hi) = (self.q_min()[i], self.q_max()[i]);
            let effort = effort(self, i);
            let j = i + 1;
            let _ = writeln!(s, "  <joint name=\"joint{j}\" type=\"revolute\">");
            let _ = writeln!(s, "    <parent link=\"{parent}\"/>");
            let _ = writeln!(s, "    <child link=\"link{j}\"/>");
            let _ = writeln!(
                s,
                "    <origin xyz=\"{} {} 0\" rpy=\"0 0 {}\"/>",
                num(px),
                num(py),
                num(alpha)
            );
            let _ = writeln!(s, "    <axis xyz=\"0 0 1\"/>");
            let _ = writeln!(
                s,
                "    <limit lower=\"{}\" upper=\"{}\" effort=\"{}\" velocity=\"{}\"/>",
                num(lo),
                num(hi),
                num(effort),
                num(self.qd_max()[i])
            );
            let _ = writeln!(
                s,
                "    <dynamics damping=\"{}\" friction=\"{}\"/>",
                num(self.damping()[i]),
                num(self.friction()[i])
            );
            let _ = writeln!(s, "  </joint>");

            let (l, m, c, iz) = (
                self.lengths()[i],
                self.masses()[i],
                self.coms()[i],
                self.inertias()[i],
            );
            let _ = writeln!(s, "  <link name=\"link{j}\">");
            let _ = writeln!(s, "    <inertial>");
            let _ = writeln!(
                s,
                "      <origin xyz=\"{} {} 0\" rpy=\"0 0 0\"/>",
                num(c[0]),
                num(c[1])
            );
            let _ = writeln!(s, "      <mass value=\"{}\"/>", num(m));
            let _ = writeln!(
                s,
                "      <inertia ixx=\"{0}\" ixy=\"0\" ixz=\"0\" iyy=\"{0}\" iyz=\"0\" izz=\"{0}\"/>",
                num(iz)
            );
            let _ = writeln!(s, "    </inertial>");
            let end = bone_end(self, i);
            if r > 0.0 {
                for tag in ["visual", "collision"] {
                    // Cylinder axis is local z: pitch by π/2 lays it along +x, yaw along the bone.
                    let _ = writeln!(s, "    <{tag}>");
                    let _ = writeln!(
                        s,
                        "      <origin xyz=\"{} {} 0\" rpy=\"0 {} {}\"/>",
                        num(0.5 * end[0]),
                        num(0.5 * end[1]),
                        num(std::f64::consts::FRAC_PI_2),
                        num(end[1].atan2(end[0]))
                    );
                    let _ = writeln!(
                        s,
                        "      <geometry><cylinder radius=\"{}\" length=\"{}\"/></geometry>",
                        num(r),
                        num(l)
                    );
                    let _ = writeln!(s, "    </{tag}>");
                    for [x, y] in [[0.0, 0.0], end] {
                        let _ = writeln!(s, "    <{tag}>");
                        let _ = writeln!(
                            s,
                            "      <origin xyz=\"{} {} 0\" rpy=\"0 0 0\"/>",
                            num(x),
                            num(y)
                        );
                        let _ = writeln!(
                            s,
                            "      <geometry><sphere radius=\"{}\"/></geometry>",
                            num(r)
                        );
                        let _ = writeln!(s, "    </{tag}>");
                    }
                }
            }
            let _ = writeln!(s, "  </link>");
        }
        let _ = writeln!(s, "  <joint name=\"tip_joint\" type=\"fixed\">");
        let _ = writeln!(s, "    <parent link=\"link{n}\"/>");
        let _ = writeln!(s, "    <child link=\"tip\"/>");
        let [tx, ty] = self.tip_offset();
        let _ = writeln!(
            s,
            "    <origin xyz=\"{} {} 0\" rpy=\"0 0 0\"/>",
            num(tx),
            num(ty)
        );
        let _ = writeln!(s, "  </joint>");
        let _ = writeln!(s, "  <link name=\"tip\"/>");
        let frames = std::iter::once(("grip".to_string(), [0.0, 0.0])).chain(
            bars.iter()
                .enumerate()
                .map(|(k, b)| (format!("bar{k}"), *b)),
        );
        for (frame, [x, y]) in frames {
            let _ = writeln!(s, "  <joint name=\"{frame}_joint\" type=\"fixed\">");
            let _ = writeln!(s, "    <parent link=\"world\"/>");
            let _ = writeln!(s, "    <child link=\"{frame}\"/>");
            let _ = writeln!(
                s,
                "    <origin xyz=\"{} {} 0\" rpy=\"0 0 0\"/>",
                num(x),
                num(y)
            );
            let _ = writeln!(s, "  </joint>");
            let _ = writeln!(s, "  <link name=\"{frame}\"/>");
        }
        for &i in self.actuated_joints() {
            let j = i + 1;
            let _ = writeln!(s, "  <transmission name=\"transmission{j}\">");
            let _ = writeln!(
                s,
                "    <type>transmission_interface/SimpleTransmission</type>"
            );
            let _ = writeln!(s, "    <joint name=\"joint{j}\">");
            let _ = writeln!(
                s,
                "      <hardwareInterface>hardware_interface/EffortJointInterface</hardwareInterface>"
            );
            let _ = writeln!(s, "    </joint>");
            let _ = writeln!(s, "    <actuator name=\"motor{j}\">");
            let _ = writeln!(s, "      <mechanicalReduction>1</mechanicalReduction>");
            if self.armature()[i] != 0.0 {
                let _ = writeln!(
                    s,
                    "      <drake:rotor_inertia value=\"{}\"/>",
                    num(self.armature()[i])
                );
                let _ = writeln!(s, "      <drake:gear_ratio value=\"1\"/>");
            }
            let _ = writeln!(s, "    </actuator>");
            let _ = writeln!(s, "  </transmission>");
        }
        let _ = writeln!(s, "</robot>");
        Ok(s)
    }

    /// MJCF of this robot (MuJoCo `MjModel.from_xml_string`).
    ///
    /// Nested bodies `link1…linkN` with hinge joints `joint1…jointN` about `z`, explicit
    /// `<inertial>` (geoms carry no mass: `inertiafromgeom="false"`), sites `grip` and `tip`,
    /// `<motor gear="1" ctrlrange="±torque_limit">` on joints `2…n` only (so `data.ctrl` has
    /// `n − 1` entries, in joint order), gravity `(0, −9.81, 0)`, contacts disabled (the capsule
    /// geoms, `link_radius`, are visual and for distance queries), and a camera `side` looking
    /// at the x–y plane.
    ///
    /// Each bar `k` of `opts.bars` gets a world site `bar{k}` and an equality
    /// `<connect name="catch{k}" site1="tip" site2="bar{k}" active="false"/>`: a MuJoCo loop
    /// closes the gripper by switching it on,
    /// `data.eq_active[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_EQUALITY, "catch0")] = 1`
    /// (and opens it with 0); the connect pins the two sites' positions (a soft constraint
    /// with MuJoCo's default `solref`, so the tip sits on the bar within a fraction of a mm).
    pub fn to_mjcf(&self, opts: &MjcfOptions) -> Result<String> {
        let name = model_name(self, opts.name.as_deref())?;
        check_bars(&opts.bars)?;
        if !(opts.timestep.is_finite() && opts.timestep > 0.0) {
            return Err(Error::param(
                "timestep",
                format!("must be finite and positive, got {}", opts.timestep),
            ));
        }
        let n = self.n();
        let r = self.link_radius();
        let reach = self.reach();
        let mut s = String::new();
        let _ = writeln!(s, "<!-- {} -->", header_comment(self));
        let _ = writeln!(s, "<mujoco model=\"{name}\">");
        let _ = writeln!(
            s,
            "  <compiler angle=\"radian\" inertiafromgeom=\"false\" autolimits=\"false\"/>"
        );
        let _ = writeln!(
            s,
            "  <option timestep=\"{}\" integrator=\"{}\" gravity=\"0 {} 0\">",
            num(opts.timestep),
            opts.integrator.as_str(),
            num(-self.g())
        );
        let _ = writeln!(s, "    <flag contact=\"disable\"/>");
        let _ = writeln!(s, "  </option>");
        let _ = writeln!(s, "  <default>");
        let _ = writeln!(
            s,
            "    <joint type=\"hinge\" axis=\"0 0 1\" damping=\"0\" stiffness=\"0\" \
             armature=\"0\" frictionloss=\"0\"/>"
        );
        let _ = writeln!(
            s,
            "    <geom type=\"capsule\" contype=\"0\" conaffinity=\"0\" rgba=\"0.3 0.5 0.8 1\"/>"
        );
        let _ = writeln!(s, "  </default>");
        let _ = writeln!(s, "  <worldbody>");
        let _ = writeln!(
            s,
            "    <camera name=\"side\" pos=\"0 {} {}\" xyaxes=\"1 0 0 0 1 0\"/>",
            num(-0.5 * reach),
            num(3.0 * reach)
        );
        let site = num(if r > 0.0 { 1.5 * r } else { 0.01 });
        let _ = writeln!(s, "    <site name=\"grip\" pos=\"0 0 0\" size=\"{site}\"/>");
        for (k, [x, y]) in opts.bars.iter().enumerate() {
            let _ = writeln!(
                s,
                "    <site name=\"bar{k}\" pos=\"{} {} 0\" size=\"{site}\"/>",
                num(*x),
                num(*y)
            );
        }
        for i in 0..n {
            let j = i + 1;
            let indent = "  ".repeat(i + 2);
            let [px, py, alpha] = self.placements()[i];
            let (m, c, iz) = (self.masses()[i], self.coms()[i], self.inertias()[i]);
            let end = bone_end(self, i);
            let _ = writeln!(
                s,
                "{indent}<body name=\"link{j}\" pos=\"{} {} 0\" euler=\"0 0 {}\">",
                num(px),
                num(py),
                num(alpha)
            );
            let limits = if opts.joint_limits {
                let (lo, hi) = (self.q_min()[i], self.q_max()[i]);
                format!("limited=\"true\" range=\"{} {}\"", num(lo), num(hi))
            } else {
                "limited=\"false\"".to_string()
            };
            // MuJoCo's `frictionloss` is dry friction as a constraint (it sticks exactly), the
            // core's Coulomb law is its smooth version `c·tanh(q̇/ε)`: equal while sliding.
            let _ = writeln!(
                s,
                "{indent}  <joint name=\"joint{j}\" {limits} damping=\"{}\" frictionloss=\"{}\" \
                 armature=\"{}\"/>",
                num(self.damping()[i]),
                num(self.friction()[i]),
                num(self.armature()[i])
            );
            let _ = writeln!(
                s,
                "{indent}  <inertial pos=\"{} {} 0\" mass=\"{}\" diaginertia=\"{3} {3} {3}\"/>",
                num(c[0]),
                num(c[1]),
                num(m),
                num(iz)
            );
            // A zero-length bone has no capsule axis: MuJoCo rejects a degenerate `fromto`.
            if r > 0.0 && end != [0.0, 0.0] {
                let _ = writeln!(
                    s,
                    "{indent}  <geom name=\"link{j}\" fromto=\"0 0 0 {} {} 0\" size=\"{}\"/>",
                    num(end[0]),
                    num(end[1]),
                    num(r)
                );
            }
            if i == n - 1 {
                let [tx, ty] = self.tip_offset();
                let _ = writeln!(
                    s,
                    "{indent}  <site name=\"tip\" pos=\"{} {} 0\" size=\"{site}\"/>",
                    num(tx),
                    num(ty)
                );
            }
        }
        for i in (0..n).rev() {
            let _ = writeln!(s, "{}</body>", "  ".repeat(i + 2));
        }
        let _ = writeln!(s, "  </worldbody>");
        let _ = writeln!(s, "  <actuator>");
        for (&i, &t) in self.actuated_joints().iter().zip(self.torque_limits()) {
            let (j, lim) = (i + 1, num(t));
            let _ = writeln!(
                s,
                "    <motor name=\"motor{j}\" joint=\"joint{j}\" gear=\"1\" \
                 ctrllimited=\"true\" ctrlrange=\"-{lim} {lim}\"/>"
            );
        }
        let _ = writeln!(s, "  </actuator>");
        if !opts.bars.is_empty() {
            let _ = writeln!(s, "  <equality>");
            for k in 0..opts.bars.len() {
                let _ = writeln!(
                    s,
                    "    <connect name=\"catch{k}\" site1=\"tip\" site2=\"bar{k}\" active=\"false\"/>"
                );
            }
            let _ = writeln!(s, "  </equality>");
        }
        let _ = writeln!(s, "</mujoco>");
        Ok(s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_round_trip_exactly() {
        for x in [
            0.1 + 0.2,
            1e-300,
            1e300,
            -2.5,
            -1.5 * std::f64::consts::PI,
            0.0,
        ] {
            assert_eq!(num(x).parse::<f64>().unwrap(), x);
        }
    }
}
