//! The robot's surroundings: fixed obstacle discs and free (knockable) rigid discs.

use crate::error::{Error, Result};

/// Extra clearance kept from obstacle discs, m: by the planner's avoidance constraint and the
/// MPC's clearance rows (CONVENTIONS.md, "Collision primitives"; the one place it is written).
pub const DEFAULT_MARGIN: f64 = 0.01;

/// A fixed disc in the swing plane (a wall the robot must avoid or may touch). SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obstacle {
    /// Centre (x, y), m, in the frame of the current grip.
    pub center: [f64; 2],
    /// Radius, m (> 0).
    pub radius: f64,
}

impl Obstacle {
    /// Validating constructor: finite centre, finite positive radius.
    pub fn new(center: [f64; 2], radius: f64) -> Result<Self> {
        if !center.iter().all(|c| c.is_finite()) {
            return Err(Error::param(
                "center",
                format!("must be finite, got {center:?}"),
            ));
        }
        if !radius.is_finite() || radius <= 0.0 {
            return Err(Error::param(
                "radius",
                format!("must be finite and positive, got {radius}"),
            ));
        }
        crate::model::check_bounded("center", &center)?;
        crate::model::check_bounded("radius", &[radius])?;
        Ok(Obstacle { center, radius })
    }
}

/// A free rigid disc the robot can hit and knock away (the paper's robustness experiment).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeBody {
    /// Centre (x, y), m.
    pub center: [f64; 2],
    /// Linear velocity, m/s.
    pub velocity: [f64; 2],
    /// Radius, m (> 0).
    pub radius: f64,
    /// Mass, kg (> 0).
    pub mass: f64,
    /// Whether gravity acts on it (floating by default).
    pub gravity: bool,
}

impl FreeBody {
    /// Validating constructor: finite centre and velocity, positive radius and mass.
    pub fn new(
        center: [f64; 2],
        radius: f64,
        mass: f64,
        velocity: [f64; 2],
        gravity: bool,
    ) -> Result<Self> {
        let obs = Obstacle::new(center, radius)?;
        if !velocity.iter().all(|v| v.is_finite()) {
            return Err(Error::param(
                "velocity",
                format!("must be finite, got {velocity:?}"),
            ));
        }
        if !mass.is_finite() || mass <= 0.0 {
            return Err(Error::param(
                "mass",
                format!("must be finite and positive, got {mass}"),
            ));
        }
        Ok(FreeBody {
            center: obs.center,
            velocity,
            radius,
            mass,
            gravity,
        })
    }
}
