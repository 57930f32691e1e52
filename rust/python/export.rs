//! `Robot.to_urdf` and `Robot.to_mjcf`: model files for Pinocchio, Drake, ROS and MuJoCo.

use pyo3::prelude::*;

use super::convert::CoreResult;
use super::robot::PyRobot;
use crate::export::{MjIntegrator, MjcfOptions};

#[pymethods]
impl PyRobot {
    /// URDF of this robot as a string: revolute joints about z, inertias about the COM,
    /// joint 1 passive (effort 0), joints 2..n with effort = torque_limit and a transmission.
    /// URDF has no gravity: set (0, -9.81, 0) m/s² in the simulator. Fixed frames `grip` (the
    /// origin) and `bar0…` at `bars` ((x, y) m, the grip's frame).
    #[pyo3(signature = (*, name=None, bars=Vec::new()))]
    fn to_urdf(&self, name: Option<&str>, bars: Vec<(f64, f64)>) -> CoreResult<String> {
        let bars: Vec<[f64; 2]> = bars.into_iter().map(|(x, y)| [x, y]).collect();
        Ok(self.inner.to_urdf(name, &bars)?)
    }

    /// MJCF of this robot as a string: hinge joints about z, gravity (0, -9.81, 0) m/s²,
    /// motors (gear 1, ctrlrange ±torque_limit) on joints 2..n only, contacts disabled.
    /// `timestep` in s; `integrator` is one of "Euler", "RK4", "implicit", "implicitfast";
    /// `joint_limits` writes the joint ranges (inactive inside the range). `bars` ((x, y) m,
    /// the grip's frame): a site `bar{k}` each and a disabled `connect` equality `catch{k}`
    /// tip↔bar; switch it on at a catch with `data.eq_active[mujoco.mj_name2id(model,
    /// mujoco.mjtObj.mjOBJ_EQUALITY, "catch0")] = 1`.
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
