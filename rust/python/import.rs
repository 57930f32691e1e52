//! `Robot.from_urdf` and `Robot.from_mjcf` (the core's `import` module).

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyString;

use super::convert::CoreResult;
use super::robot::PyRobot;
use crate::import::Source;
use crate::model::Robot;

/// The source argument: XML text (a `str` starting with `<` after whitespace) or a path.
enum Owned {
    Text(String),
    Path(PathBuf),
}

fn source(obj: &Bound<'_, PyAny>) -> PyResult<Owned> {
    if let Ok(s) = obj.cast::<PyString>() {
        let s = s.to_str()?;
        return Ok(if s.trim_start().starts_with('<') {
            Owned::Text(s.to_string())
        } else {
            Owned::Path(PathBuf::from(s))
        });
    }
    let os = obj.py().import("os")?;
    let path = os
        .call_method1("fspath", (obj,))
        .ok()
        .and_then(|p| p.extract::<String>().ok())
        .ok_or_else(|| {
            super::ParameterError::new_err(format!(
                "`source` must be XML text or a path (str or os.PathLike with a str path), \
                 got {}",
                obj.get_type()
                    .name()
                    .map_or("?".to_string(), |n| n.to_string())
            ))
        })?;
    Ok(Owned::Path(PathBuf::from(path)))
}

type Loader = fn(Source<'_>, Option<&str>, Option<f64>) -> crate::error::Result<Robot>;

fn load(
    py: Python<'_>,
    src: &Bound<'_, PyAny>,
    tip: Option<&str>,
    link_radius: Option<f64>,
    loader: Loader,
) -> CoreResult<PyRobot> {
    let owned = source(src)?;
    let inner = py.detach(|| {
        let s = match &owned {
            Owned::Text(t) => Source::Text(t),
            Owned::Path(p) => Source::Path(p),
        };
        loader(s, tip, link_radius)
    })?;
    Ok(PyRobot { inner })
}

#[pymethods]
impl PyRobot {
    /// The planar robot of a URDF (a path, or the XML text itself).
    ///
    /// The chain is the revolute and continuous joints from the world (the root link) to
    /// ``tip``; the file's joint angles are the robot's angles, so a state logged on the
    /// robot, or read from Pinocchio or Drake loaded from the same file, is used as it is.
    ///
    /// - **Tip**: ``tip`` names a link (typically a fixed child link, e.g. a hook) whose
    ///   origin is the gripper. Default: the tree's unique leaf; a branched tree (an IMU
    ///   link next to the hook, say) needs ``tip``, and the error lists the leaves.
    /// - **Plane**: the joint axes, in the world at the zero pose, must be parallel and
    ///   point the same way (an antiparallel axis is refused: flip it and negate its
    ///   angle). The plane is normal to the axis n. Gravity (0, 0, −9.81) m/s² (or the
    ///   (0, −g, 0) this project's ``to_urdf`` records in its header comment) is projected
    ///   into the plane: the plane's −y is along it, x = y × n, the origin is joint 1, and
    ///   ``g`` is its in-plane magnitude. Gravity along the axis is refused.
    /// - **Zero pose**: every link's frame is the plane's frame moved to its joint
    ///   (``placements[:, 2] = 0``); placements, COMs and the tip are the projected
    ///   differences of the file's points at q = 0.
    /// - **Folding**: links on fixed joints (sensors, batteries, hooks) add their mass,
    ///   COM and planar inertia (nᵀ R I Rᵀ n plus the parallel-axis term) to their
    ///   parent's; links fixed to the world are ignored. Meshes and all geometry are
    ///   ignored for the dynamics; the capsules run along the bones, radius
    ///   ``link_radius`` (default 0.02 m, the core's ``DEFAULT_LINK_RADIUS``).
    /// - **Joints**: ``<limit lower upper effort velocity>`` (continuous: ±4π rad, the
    ///   core's ``UNLIMITED_RANGE``; no or non-positive velocity: 15 rad/s),
    ///   ``<dynamics damping friction>``. A joint named in a ``<transmission>`` is actuated
    ///   with its ``effort`` as torque limit, and Drake's ``<drake:rotor_inertia>`` ·
    ///   ``<drake:gear_ratio>`` squared in it is its armature (URDF cannot carry a passive joint's
    ///   armature). A file without transmissions actuates every joint with effort > 0
    ///   except joint 1.
    ///
    /// Args:
    ///     source: path (str or os.PathLike) or XML text (a str starting with ``<``); at
    ///         most 16 MiB (``MAX_FILE_BYTES``), checked before reading.
    ///     tip: name of the link whose origin is the gripper (default: the unique leaf).
    ///     link_radius: capsule radius, m, ≥ 0 (default 0.02).
    ///
    /// Raises:
    ///     ModelFileError: naming the joint or link: malformed XML (with line and column),
    ///         prismatic, floating or planar joints in the chain, a branch off the chain,
    ///         axes that are not parallel, a moving link without ``<inertial>``, a
    ///         non-positive mass, an inertia that is not positive definite or breaks the
    ///         triangle inequality, fewer than two joints, no actuated joint, a ``<mimic>``
    ///         joint, a xacro file, or a file that is too large.
    ///     ParameterError: ``source`` is neither text nor a path, or a bad ``link_radius``.
    #[staticmethod]
    #[pyo3(signature = (source, *, tip=None, link_radius=None))]
    fn from_urdf(
        py: Python<'_>,
        source: &Bound<'_, PyAny>,
        tip: Option<&str>,
        link_radius: Option<f64>,
    ) -> CoreResult<Self> {
        load(py, source, tip, link_radius, Robot::from_urdf)
    }

    /// The planar robot of an MJCF model (a path, or the XML text itself).
    ///
    /// The chain is the hinge joints from the world to ``tip``; the file's joint angles
    /// are the robot's angles (MuJoCo's ``qpos``, ``qvel`` and, for motors with
    /// ``gear="1"``, ``ctrl`` are used as they are).
    ///
    /// - **Tip**: ``tip`` names a site or a body whose origin is the gripper. Default:
    ///   the tree's unique leaf body: its one site if it has exactly one, else its origin;
    ///   a branched tree needs ``tip``, and the error lists the leaves.
    /// - **Plane**, **zero pose** and **folding** as in :meth:`from_urdf`: parallel axes
    ///   pointing the same way, the plane normal to them, ``<option gravity>`` (default
    ///   0 0 −9.81) projected into it as −y, the origin at joint 1, every fixed angle 0.
    ///   Bodies without joints fold into their parent; geoms never enter the dynamics.
    /// - **Read**: ``<compiler angle>`` (MuJoCo's default is **degree**) for ``euler``,
    ///   ``axisangle`` and ``range``; ``eulerseq``; body ``pos`` and ``quat``,
    ///   ``axisangle``, ``euler``, ``xyaxes`` or ``zaxis``; ``<default>`` classes (nested,
    ///   ``class`` and ``childclass``); joint ``pos axis range limited damping
    ///   frictionloss armature`` (unlimited: ±4π rad; MJCF has no speed limit: 15 rad/s);
    ///   ``<inertial pos quat… mass diaginertia|fullinertia>``, required on every moving
    ///   body (a body MuJoCo would weigh from its geoms is refused: add ``<inertial>``).
    /// - **Actuators**: ``<motor>`` or ``<general>`` (fixed gain, no bias) on a joint; the
    ///   torque limit is the smallest of ``|gear·gain|·min|ctrlrange|``,
    ///   ``|gear|·min|forcerange|`` and the joint's ``actuatorfrcrange``, whichever are
    ///   limited. A joint without an
    ///   actuator is passive.
    /// - **Refused**: joint ``stiffness`` or ``ref`` ≠ 0 (they would change what the angles
    ///   mean), several joints in one body, ``<include>``, ``<frame>``, ``<replicate>``,
    ///   ``<attach>``, ``<composite>``, ``<flexcomp>`` (save the expanded model with
    ///   ``mujoco.mj_saveLastXML`` first), other actuator types, ``inertiafromgeom="true"``.
    ///
    /// Args:
    ///     source: path (str or os.PathLike) or XML text (a str starting with ``<``); at
    ///         most 16 MiB (``MAX_FILE_BYTES``), checked before reading.
    ///     tip: name of the site or body whose origin is the gripper.
    ///     link_radius: capsule radius, m, ≥ 0 (default 0.02).
    ///
    /// Raises:
    ///     ModelFileError: naming the joint, body or element: malformed XML (with line and
    ///         column), slide, ball or free joints in the chain, a branch off the chain,
    ///         axes that are not parallel, a missing inertial, a non-positive mass, an
    ///         inertia that is not positive definite or breaks the triangle inequality, an
    ///         unbounded actuator, or one of the refusals above.
    ///     ParameterError: ``source`` is neither text nor a path, or a bad ``link_radius``.
    #[staticmethod]
    #[pyo3(signature = (source, *, tip=None, link_radius=None))]
    fn from_mjcf(
        py: Python<'_>,
        source: &Bound<'_, PyAny>,
        tip: Option<&str>,
        link_radius: Option<f64>,
    ) -> CoreResult<Self> {
        load(py, source, tip, link_radius, Robot::from_mjcf)
    }
}
