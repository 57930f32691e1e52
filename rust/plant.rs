//! The plant's extension point, below the integrator's users: the open-loop [`rollout`]
//! and the closed-loop runner call a [`PlantHook`] around every RK4 step, the contact model
//! ([`crate::contact::ContactModel`]) is one.
//!
//! [`rollout`]: crate::integrate::rollout

use crate::error::Result;
use crate::model::Robot;

/// Per-step extension point of the plant (contacts with free bodies and walls live here).
pub trait PlantHook: Send {
    /// Adds a generalised force (n) acting on the plant during `[t, t + dt)` at state `x`
    /// into `f_ext`; returns whether it added anything.
    fn external_force(
        &mut self,
        _plant: &Robot,
        _t: f64,
        _dt: f64,
        _x: &[f64],
        _f_ext: &mut [f64],
    ) -> Result<bool> {
        Ok(false)
    }
    /// Called after the plant stepped to `t` with the new state `x = [q, q̇]` (mutable, e.g. for
    /// contact impulses).
    fn after_step(&mut self, _plant: &Robot, _t: f64, _x: &mut [f64]) -> Result<()> {
        Ok(())
    }
    /// The hook's clock: the time of the last state it saw (where an open-loop
    /// [`crate::integrate::rollout`] starts counting).
    fn time(&self) -> f64 {
        0.0
    }
    /// Called before a rollout of `steps` steps (e.g. to reserve the histories).
    fn reserve(&mut self, _steps: usize) {}
}
