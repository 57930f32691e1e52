//! The two simplest baselines: replay of the planned torques, and PD plus feedforward.

use std::sync::Arc;

use crate::control::{
    check_reference, check_step_args, no_reference, saturate, Controller, Reference, StepInfo,
};
use crate::error::{Error, Result};
use crate::model::Robot;

/// Open-loop replay: `τ(t) = τ_ref(t)` whatever the state (the plan's own torques; the runner
/// saturates them to the plant's limit like every other controller's output).
#[derive(Debug, Clone, Default)]
pub struct OpenLoop {
    reference: Option<Arc<Reference>>,
}

impl OpenLoop {
    /// A controller with no reference yet.
    pub fn new() -> Self {
        Self::default()
    }
    /// Links of the reference's robot, once reset.
    pub fn n(&self) -> Option<usize> {
        self.reference.as_ref().map(|r| r.n())
    }
}

impl Controller for OpenLoop {
    fn name(&self) -> &'static str {
        "open_loop"
    }
    fn reset(&mut self, reference: &Arc<Reference>) -> Result<()> {
        self.reference = Some(reference.clone());
        Ok(())
    }
    fn step(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> Result<StepInfo> {
        let r = self.reference.as_ref().ok_or_else(no_reference)?;
        check_step_args((r.n(), r.nu()), q, qd, tau)?;
        r.tau_at(t, tau);
        Ok(StepInfo::default())
    }
    fn duplicate(&self) -> Result<Box<dyn Controller>> {
        Ok(Box::new(self.clone()))
    }
}

/// PD on the actuated joints plus the planned torque:
/// `τ_i = τ_ref,i + kp_i (q_ref − q)_{i+1} + kd_i (q̇_ref − q̇)_{i+1}`, saturated. The passive
/// joint 1 gets no feedback (it has no motor), which is why this baseline drifts.
#[derive(Debug, Clone)]
pub struct PdFeedforward {
    robot: Robot,
    kp: Vec<f64>,
    kd: Vec<f64>,
    reference: Option<Arc<Reference>>,
    q_ref: Vec<f64>,
    qd_ref: Vec<f64>,
}

fn gains(name: &str, g: &[f64], nu: usize) -> Result<Vec<f64>> {
    let v = match g.len() {
        1 => vec![g[0]; nu],
        l if l == nu => g.to_vec(),
        l => {
            return Err(Error::shape(
                name,
                format!("a scalar or ({nu},)"),
                format!("({l},)"),
            ))
        }
    };
    if let Some(x) = v.iter().find(|x| !x.is_finite() || **x < 0.0) {
        return Err(Error::param(
            name,
            format!("gains must be finite and non-negative, got {x}"),
        ));
    }
    Ok(v)
}

impl PdFeedforward {
    /// Gains `kp` (N·m/rad) and `kd` (N·m·s/rad): one value for all actuated joints or one per
    /// joint (n − 1).
    pub fn new(robot: &Robot, kp: &[f64], kd: &[f64]) -> Result<Self> {
        let nu = robot.nu();
        Ok(PdFeedforward {
            robot: robot.clone(),
            kp: gains("kp", kp, nu)?,
            kd: gains("kd", kd, nu)?,
            reference: None,
            q_ref: vec![0.0; robot.n()],
            qd_ref: vec![0.0; robot.n()],
        })
    }
    /// Proportional gains (n − 1).
    pub fn kp(&self) -> &[f64] {
        &self.kp
    }
    /// Derivative gains (n − 1).
    pub fn kd(&self) -> &[f64] {
        &self.kd
    }
}

impl Controller for PdFeedforward {
    fn name(&self) -> &'static str {
        "pd_feedforward"
    }
    fn reset(&mut self, reference: &Arc<Reference>) -> Result<()> {
        check_reference(&self.robot, reference)?;
        self.reference = Some(reference.clone());
        Ok(())
    }
    fn step(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> Result<StepInfo> {
        let r = self.reference.as_ref().ok_or_else(no_reference)?;
        check_step_args((self.robot.n(), self.robot.nu()), q, qd, tau)?;
        r.tau_at(t, tau);
        if !(q.iter().chain(qd).all(|x| x.is_finite())) {
            saturate(tau, self.robot.torque_limits());
            return Ok(StepInfo { fallback: true });
        }
        r.state_at(t, &mut self.q_ref, &mut self.qd_ref);
        for (i, &j) in self.robot.actuated_joints().iter().enumerate() {
            tau[i] += self.kp[i] * (self.q_ref[j] - q[j]) + self.kd[i] * (self.qd_ref[j] - qd[j]);
        }
        saturate(tau, self.robot.torque_limits());
        Ok(StepInfo::default())
    }
    fn duplicate(&self) -> Result<Box<dyn Controller>> {
        Ok(Box::new(self.clone()))
    }
}
