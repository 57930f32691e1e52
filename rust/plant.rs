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
    /// with the actuated torques `tau` (n−1) held over the step into `f_ext` (which already
    /// holds the forces of pushes and earlier hooks); returns whether it added anything.
    fn external_force(
        &mut self,
        _plant: &Robot,
        _t: f64,
        _dt: f64,
        _x: &[f64],
        _tau: &[f64],
        _f_ext: &mut [f64],
    ) -> Result<bool> {
        Ok(false)
    }
    /// Called after the plant stepped to `t` with the new state `x = [q, q̇]` (mutable, e.g. for
    /// contact impulses).
    fn after_step(&mut self, _plant: &Robot, _t: f64, _x: &mut [f64]) -> Result<()> {
        Ok(())
    }
    /// Lets the hook take over the actuators for the step at `t` (a gripper holding on after a
    /// catch): given the measurement `x_meas` (2n) and the reference pose `q_ref` (n) and
    /// torque `tau_ref` (n−1), it may overwrite `tau` (n−1, saturated afterwards) and returns
    /// whether it did.
    fn hold_torque(
        &mut self,
        _plant: &Robot,
        _x_meas: &[f64],
        _q_ref: &[f64],
        _tau_ref: &[f64],
        _tau: &mut [f64],
    ) -> bool {
        false
    }
    /// The hook's clock: the time of the last state it saw (where an open-loop
    /// [`crate::integrate::rollout`] starts counting).
    fn time(&self) -> f64 {
        0.0
    }
    /// Called before a rollout of `steps` steps (e.g. to reserve the histories).
    fn reserve(&mut self, _steps: usize) {}
}

/// Several hooks acting in one run, in order: forces are summed, `after_step` runs each in
/// turn (contacts before the grasp, so that the grasp's constraint projection comes last), the
/// clock is the first hook's.
pub struct Hooks<'a>(pub Vec<&'a mut dyn PlantHook>);

impl PlantHook for Hooks<'_> {
    fn external_force(
        &mut self,
        plant: &Robot,
        t: f64,
        dt: f64,
        x: &[f64],
        tau: &[f64],
        f_ext: &mut [f64],
    ) -> Result<bool> {
        let mut any = false;
        for h in self.0.iter_mut() {
            any |= h.external_force(plant, t, dt, x, tau, f_ext)?;
        }
        Ok(any)
    }
    fn after_step(&mut self, plant: &Robot, t: f64, x: &mut [f64]) -> Result<()> {
        self.0
            .iter_mut()
            .try_for_each(|h| h.after_step(plant, t, x))
    }
    fn hold_torque(
        &mut self,
        plant: &Robot,
        x_meas: &[f64],
        q_ref: &[f64],
        tau_ref: &[f64],
        tau: &mut [f64],
    ) -> bool {
        let mut held = false;
        for h in self.0.iter_mut() {
            held |= h.hold_torque(plant, x_meas, q_ref, tau_ref, tau);
        }
        held
    }
    fn time(&self) -> f64 {
        self.0.first().map_or(0.0, |h| h.time())
    }
    fn reserve(&mut self, steps: usize) {
        self.0.iter_mut().for_each(|h| h.reserve(steps));
    }
}
