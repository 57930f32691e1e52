//! Detection (parry queries, speculative contacts) and positional correction of overlaps.

use nalgebra::DMatrix;
use parry2d_f64::query::Contact;

use super::body::{dot, vec2};
use super::{BodyState, Candidate, ContactModel, Participant, Row};
use crate::collision::{capsule_disc, disc_disc};
use crate::error::Result;

impl ContactModel {
    /// Positional correction of overlaps deeper than `slop`: a fraction `recovery` of the excess
    /// depth is removed by moving the configuration along the contact normal, weighted by the
    /// inverse masses (`Δq = −M⁻¹Jᵀn·λ` for the robot, `Δc = n·λ/m` for a disc). Velocities are
    /// untouched, so no kinetic energy is injected (a velocity bias would be: Baumgarte).
    pub(super) fn push_apart(&mut self, x: &mut [f64]) {
        let n = self.robot.n();
        let p = self.params;
        for i in 0..self.rows.len() {
            let r = &self.rows[i];
            let excess = -r.gap - p.slop;
            if excess <= 0.0 || p.recovery == 0.0 {
                continue;
            }
            let inv = |side: Participant| -> f64 {
                match side {
                    Participant::Link(_) => r.jn.iter().zip(&r.wn).map(|(a, b)| a * b).sum(),
                    Participant::Body(b) => 1.0 / self.bodies[b].mass,
                    Participant::Obstacle(_) => 0.0,
                }
            };
            let k = inv(r.first) + inv(r.second);
            if k <= 1e-14 {
                continue;
            }
            let lambda = p.recovery * excess / k;
            let nrm = r.n;
            match r.first {
                Participant::Link(_) => {
                    for (qc, w) in x[..n].iter_mut().zip(&r.wn) {
                        *qc -= w * lambda;
                    }
                }
                Participant::Body(b) => {
                    let m = self.bodies[b].mass;
                    self.bodies[b].center[0] -= nrm[0] * lambda / m;
                    self.bodies[b].center[1] -= nrm[1] * lambda / m;
                }
                Participant::Obstacle(_) => {}
            }
            if let Participant::Body(b) = r.second {
                let m = self.bodies[b].mass;
                self.bodies[b].center[0] += nrm[0] * lambda / m;
                self.bodies[b].center[1] += nrm[1] * lambda / m;
            }
        }
    }

    /// Fills `self.rows` with the pairs that touch or will close their gap within `h`.
    pub(super) fn detect(&mut self, x: &[f64], h: f64) -> Result<()> {
        self.rows.clear();
        let n = self.robot.n();
        let (q, qd) = x.split_at(n);
        let slop = self.params.slop;
        self.robot.joints_into(q, &mut self.joints);
        // Speed bound of any robot point: Σ_j |q̇_j| · (distance from joint j to the tip + r).
        let reach = self.robot.reach() + self.robot.link_radius();
        let robot_speed: f64 = qd.iter().map(|w| w.abs()).sum::<f64>() * reach;
        let body_speed =
            |b: &BodyState| dot(b.velocity, b.velocity).sqrt() + b.omega.abs() * b.radius;
        // Pairs within reach of each other over the next step (or touching).
        let mut cand: Vec<Candidate> = Vec::new();
        let mut consider = |first, second, c: Contact, speed: f64| {
            if c.dist <= slop || c.dist <= speed * h {
                cand.push(Candidate {
                    first,
                    second,
                    n: vec2(c.normal1),
                    p: vec2((c.point1 + c.point2) * 0.5),
                    gap: c.dist,
                });
            }
        };
        for l in 0..n {
            let cap = self.robot.link_capsule(&self.joints, l);
            for (i, b) in self.bodies.iter().enumerate() {
                let c = capsule_disc(&cap, b.center, b.radius)?;
                consider(
                    Participant::Link(l),
                    Participant::Body(i),
                    c,
                    robot_speed + body_speed(b),
                );
            }
            for (k, o) in self.obstacles.iter().enumerate() {
                let c = capsule_disc(&cap, o.center, o.radius)?;
                consider(
                    Participant::Link(l),
                    Participant::Obstacle(k),
                    c,
                    robot_speed,
                );
            }
        }
        for (i, a) in self.bodies.iter().enumerate() {
            for (k, o) in self.obstacles.iter().enumerate() {
                let c = disc_disc(a.center, a.radius, o.center, o.radius)?;
                consider(
                    Participant::Body(i),
                    Participant::Obstacle(k),
                    c,
                    body_speed(a),
                );
            }
            for (j, b) in self.bodies.iter().enumerate().skip(i + 1) {
                let c = disc_disc(a.center, a.radius, b.center, b.radius)?;
                consider(
                    Participant::Body(i),
                    Participant::Body(j),
                    c,
                    body_speed(a) + body_speed(b),
                );
            }
        }
        for Candidate {
            first,
            second,
            n: nrm,
            p,
            gap,
        } in cand
        {
            let t = [-nrm[1], nrm[0]];
            let mut row = Row {
                first,
                second,
                n: nrm,
                t,
                p,
                gap,
                jn: Vec::new(),
                jt: Vec::new(),
                wn: Vec::new(),
                wt: Vec::new(),
                k: [0.0; 3],
                target: 0.0,
                imp: [0.0; 2],
            };
            if let Participant::Link(l) = first {
                let j = self.material_point_jacobian(q, l, p)?;
                row.jn = (0..n)
                    .map(|c| j[(0, c)] * nrm[0] + j[(1, c)] * nrm[1])
                    .collect();
                row.jt = (0..n)
                    .map(|c| j[(0, c)] * t[0] + j[(1, c)] * t[1])
                    .collect();
            }
            let u = self.rel_velocity(&row, qd);
            // Touching, or closing the gap before the next step.
            if gap <= slop || gap + u[0] * h <= 0.0 {
                self.rows.push(row);
            }
        }
        Ok(())
    }

    /// Jacobian (2×n) of the material point of link `l` currently at `p`: the axis point's
    /// Jacobian from [`Robot::point_jacobian`] plus the rotation of the offset from the axis.
    pub(super) fn material_point_jacobian(
        &self,
        q: &[f64],
        l: usize,
        p: [f64; 2],
    ) -> Result<DMatrix<f64>> {
        let a = self.joints[l];
        let b = self.joints[l + 1];
        let len = self.robot.lengths()[l];
        // A zero-length bone (a joint on the next joint, or a tip on the last joint) is a
        // sphere: every point is an offset from the joint.
        let e = if len > 0.0 {
            [(b[0] - a[0]) / len, (b[1] - a[1]) / len]
        } else {
            [0.0, 0.0]
        };
        let s = dot([p[0] - a[0], p[1] - a[1]], e).clamp(0.0, len);
        let mut j = self.robot.point_jacobian(q, l, s)?;
        let off = [p[0] - a[0] - s * e[0], p[1] - a[1] - s * e[1]];
        for c in 0..=l {
            j[(0, c)] -= off[1];
            j[(1, c)] += off[0];
        }
        Ok(j)
    }
}
