//! `Robot.to_urdf` and `Robot.to_mjcf`: model files for Pinocchio, Drake, ROS and MuJoCo.

use pyo3::prelude::*;

use super::convert::CoreResult;
use super::robot::PyRobot;
use crate::export::{MjIntegrator, MjcfOptions};

#[pymethods]
impl PyRobot {
    /// URDF of this robot (Pinocchio ``buildModelFromXML``, Drake, ROS).
    ///
    /// Root link ``world`` (the grip), links ``link1…linkN``, revolute joints ``joint1…jointN``
    /// about z at the robot's placements (``xyz="x y 0" rpy="0 0 α"``), a massless ``tip`` link
    /// at ``tip_offset``; inertias about each COM (planar moment on ``izz``, ``ixx = iyy =
    /// izz``); passive joints ``effort="0"``, actuated ones ``effort`` = their torque limit with
    /// a ``SimpleTransmission`` (and Drake's ``<drake:rotor_inertia>`` for their armature; URDF
    /// cannot carry a passive joint's); limits from ``q_min``, ``q_max`` and ``qd_max``,
    /// ``<dynamics>`` from ``damping`` and ``friction``. URDF has no gravity: set (0, −g, 0)
    /// m/s² in the simulator.
    ///
    /// Args:
    ///     name: model name (default ``brachiation_<n>link``; letters, digits, ``_-.``).
    ///     bars: (x, y) m in the grip's frame; fixed frames ``grip`` (the origin) and
    ///         ``bar0…`` are written.
    ///
    /// Raises:
    ///     ParameterError: an invalid ``name``.
    ///     NonFiniteError: naming ``bars``.
    #[pyo3(signature = (*, name=None, bars=Vec::new()))]
    fn to_urdf(&self, name: Option<&str>, bars: Vec<(f64, f64)>) -> CoreResult<String> {
        let bars: Vec<[f64; 2]> = bars.into_iter().map(|(x, y)| [x, y]).collect();
        Ok(self.inner.to_urdf(name, &bars)?)
    }

    /// MJCF of this robot (MuJoCo ``MjModel.from_xml_string``).
    ///
    /// Bodies at the robot's placements (``pos="x y 0" euler="0 0 α"``) with hinge joints
    /// ``joint1…jointN`` about z, gravity (0, −g, 0) m/s², one motor ``motor<j>`` (gear 1,
    /// ctrlrange ± its torque limit) per actuated joint ``j``, so ``data.ctrl`` is ``tau``
    /// (n_actuated,); each joint's ``damping``, ``frictionloss`` and ``armature`` from the
    /// robot's ``damping``, ``friction`` (MuJoCo's dry friction, the smooth law's limit) and
    /// ``armature``; contacts disabled; sites ``grip`` and ``tip`` (at ``tip_offset``); camera
    /// ``side``.
    ///
    /// Args:
    ///     timestep: integration step, s, > 0.
    ///     integrator: ``"Euler"``, ``"RK4"``, ``"implicit"`` or ``"implicitfast"``.
    ///     joint_limits: write ``q_min``/``q_max`` as joint ranges (MuJoCo limits act only
    ///         outside them).
    ///     name: model name (default ``brachiation_<n>link``).
    ///     bars: (x, y) m in the grip's frame: a site ``bar{k}`` each and a disabled
    ///         ``connect`` equality ``catch{k}`` between the sites ``tip`` and ``bar{k}``;
    ///         a MuJoCo loop closes the gripper with ``data.eq_active[mujoco.mj_name2id(
    ///         model, mujoco.mjtObj.mjOBJ_EQUALITY, "catch0")] = 1``.
    ///
    /// Raises:
    ///     ParameterError: naming ``timestep``, ``integrator`` or ``name``.
    ///     NonFiniteError: naming ``bars``.
    #[pyo3(signature = (*, timestep=1e-3, integrator="RK4", joint_limits=true, name=None,
                        bars=Vec::new()))]
    fn to_mjcf(
        &self,
        timestep: f64,
        integrator: &str,
        joint_limits: bool,
        name: Option<String>,
        bars: Vec<(f64, f64)>,
    ) -> CoreResult<String> {
        let opts = MjcfOptions {
            name,
            timestep,
            integrator: MjIntegrator::parse(integrator)?,
            joint_limits,
            bars: bars.into_iter().map(|(x, y)| [x, y]).collect(),
        };
        Ok(self.inner.to_mjcf(&opts)?)
    }
}
