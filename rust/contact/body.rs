//! Free discs: state, ballistic motion, impulses.

use crate::model::GRAVITY;
use crate::scene::FreeBody;

/// State of one free disc during a simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BodyState {
    /// Centre, m.
    pub center: [f64; 2],
    /// Velocity of the centre, m/s.
    pub velocity: [f64; 2],
    /// Spin, rad/s (counter-clockwise); only friction changes it.
    pub omega: f64,
    /// Radius, m.
    pub radius: f64,
    /// Mass, kg.
    pub mass: f64,
    /// Moment of inertia about the centre, kg·m² (uniform disc, `m r²/2`).
    pub inertia: f64,
    /// Whether gravity acts on it.
    pub gravity: bool,
}

impl BodyState {
    pub(super) fn from_free(b: &FreeBody) -> Self {
        BodyState {
            center: b.center,
            velocity: b.velocity,
            omega: 0.0,
            radius: b.radius,
            mass: b.mass,
            inertia: 0.5 * b.mass * b.radius * b.radius,
            gravity: b.gravity,
        }
    }

    /// Exact ballistic motion over `h` seconds.
    pub(super) fn advance(&mut self, h: f64) {
        let g = if self.gravity { GRAVITY } else { 0.0 };
        self.center[0] += self.velocity[0] * h;
        self.center[1] += self.velocity[1] * h - 0.5 * g * h * h;
        self.velocity[1] -= g * h;
    }

    pub(super) fn velocity_at(&self, p: [f64; 2]) -> [f64; 2] {
        let r = [p[0] - self.center[0], p[1] - self.center[1]];
        [
            self.velocity[0] - self.omega * r[1],
            self.velocity[1] + self.omega * r[0],
        ]
    }

    /// Applies the impulse `imp` (world) at `p`.
    pub(super) fn apply(&mut self, imp: [f64; 2], p: [f64; 2]) {
        let r = [p[0] - self.center[0], p[1] - self.center[1]];
        self.velocity[0] += imp[0] / self.mass;
        self.velocity[1] += imp[1] / self.mass;
        self.omega += (r[0] * imp[1] - r[1] * imp[0]) / self.inertia;
    }

    /// Contact-frame inverse inertia `[[nn, nt], [nt, tt]]` at `p`.
    pub(super) fn k_block(&self, p: [f64; 2], n: [f64; 2], t: [f64; 2]) -> [f64; 3] {
        let r = [p[0] - self.center[0], p[1] - self.center[1]];
        let rp = [-r[1], r[0]];
        let (an, at) = (dot(rp, n), dot(rp, t));
        let im = 1.0 / self.mass;
        let ii = 1.0 / self.inertia;
        [im + ii * an * an, ii * an * at, im + ii * at * at]
    }

    pub(super) fn kinetic(&self) -> f64 {
        0.5 * self.mass * dot(self.velocity, self.velocity)
            + 0.5 * self.inertia * self.omega * self.omega
    }
}

pub(super) fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

pub(super) fn vec2(v: parry2d_f64::math::Vector) -> [f64; 2] {
    [v.x, v.y]
}
