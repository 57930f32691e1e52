//! The impulse solve: one contact exactly, several by projected block Gauss–Seidel.

use super::body::dot;
use super::{ContactModel, Participant, Row};

impl ContactModel {
    pub(super) fn k_of(&self, r: &Row) -> [f64; 3] {
        let mut k = [0.0; 3];
        for side in [r.first, r.second] {
            let add = match side {
                Participant::Link(_) => {
                    let d = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
                    [d(&r.jn, &r.wn), d(&r.jn, &r.wt), d(&r.jt, &r.wt)]
                }
                Participant::Body(i) => self.bodies[i].k_block(r.p, r.n, r.t),
                Participant::Obstacle(_) => [0.0; 3],
            };
            for c in 0..3 {
                k[c] += add[c];
            }
        }
        k
    }

    /// `(u_n, u_t)`: velocity of `second` relative to `first` at the contact point.
    pub(super) fn rel_velocity(&self, r: &Row, qd: &[f64]) -> [f64; 2] {
        let vel = |side: Participant| -> [f64; 2] {
            match side {
                Participant::Link(_) => [
                    r.jn.iter().zip(qd).map(|(a, b)| a * b).sum(),
                    r.jt.iter().zip(qd).map(|(a, b)| a * b).sum(),
                ],
                Participant::Body(i) => {
                    let v = self.bodies[i].velocity_at(r.p);
                    [dot(v, r.n), dot(v, r.t)]
                }
                Participant::Obstacle(_) => [0.0, 0.0],
            }
        };
        let (a, b) = (vel(r.first), vel(r.second));
        [b[0] - a[0], b[1] - a[1]]
    }

    /// Applies the contact-frame impulse increment `d` of row `i` to both sides.
    pub(super) fn apply(&mut self, i: usize, d: [f64; 2], qd: &mut [f64]) {
        let r = &self.rows[i];
        let w = [d[0] * r.n[0] + d[1] * r.t[0], d[0] * r.n[1] + d[1] * r.t[1]];
        let p = r.p;
        match r.first {
            Participant::Link(_) => {
                for (c, v) in qd.iter_mut().enumerate() {
                    *v -= r.wn[c] * d[0] + r.wt[c] * d[1];
                }
            }
            Participant::Body(b) => self.bodies[b].apply([-w[0], -w[1]], p),
            Participant::Obstacle(_) => {}
        }
        match r.second {
            Participant::Body(b) => self.bodies[b].apply(w, p),
            Participant::Link(_) | Participant::Obstacle(_) => {}
        }
    }

    /// Projected block Gauss–Seidel over the rows with friction coefficient `mu`; exact in one
    /// sweep for a single contact.
    pub(super) fn solve(&mut self, qd: &mut [f64], mu: f64) {
        for r in self.rows.iter_mut() {
            r.imp = [0.0; 2];
        }
        let sweeps = if self.rows.len() == 1 { 1 } else { 100 };
        for _ in 0..sweeps {
            let mut change: f64 = 0.0;
            let mut scale: f64 = 0.0;
            for i in 0..self.rows.len() {
                let u = self.rel_velocity(&self.rows[i], qd);
                let r = &self.rows[i];
                let [knn, knt, ktt] = r.k;
                // Velocity without this row's own impulse.
                let u0 = [
                    u[0] - knn * r.imp[0] - knt * r.imp[1],
                    u[1] - knt * r.imp[0] - ktt * r.imp[1],
                ];
                let new = block_impulse(r.k, u0, r.target, mu);
                let d = [new[0] - r.imp[0], new[1] - r.imp[1]];
                change = change.max(d[0].abs().max(d[1].abs()));
                scale = scale.max(new[0].abs());
                self.rows[i].imp = new;
                self.apply(i, d, qd);
            }
            if change <= 1e-13 * scale.max(1e-300) {
                break;
            }
        }
    }
}

/// The impulse `(P_n, P_t)` of one contact with inverse inertia `k = [nn, nt, tt]`, velocity
/// `u0` without it, normal target `target`, friction `mu`: sticking if inside the cone, else
/// sliding on the cone's edge; zero if the contact separates by itself.
fn block_impulse(k: [f64; 3], u0: [f64; 2], target: f64, mu: f64) -> [f64; 2] {
    let [knn, knt, ktt] = k;
    if knn <= 1e-14 {
        return [0.0, 0.0]; // nothing can move along the normal (a point at the grip).
    }
    let dn = target - u0[0];
    let frictionless = [(dn / knn).max(0.0), 0.0];
    if dn <= 0.0 {
        // Separating fast enough without this contact: no impulse (it cannot pull).
        return [0.0, 0.0];
    }
    if mu == 0.0 {
        return frictionless;
    }
    let det = knn * ktt - knt * knt;
    if det > 1e-12 * knn * ktt {
        // Sticking: u_n⁺ = target, u_t⁺ = 0.
        let dt = -u0[1];
        let pn = (ktt * dn - knt * dt) / det;
        let pt = (knn * dt - knt * dn) / det;
        if pn >= 0.0 && pt.abs() <= mu * pn {
            return [pn, pt];
        }
        // Sliding: P_t = σ μ P_n with σ the sticking impulse's direction; the normal law fixes P_n.
        let sigma = if pt >= 0.0 { 1.0 } else { -1.0 };
        let denom = knn + knt * sigma * mu;
        if denom > 1e-14 {
            let pn = dn / denom;
            if pn >= 0.0 {
                return [pn, sigma * mu * pn];
            }
        }
        frictionless
    } else {
        // Degenerate tangential mobility (rank-one K): normal impulse, then the friction that
        // stops the slip as far as the cone allows.
        let pn = dn / knn;
        let ut = u0[1] + knt * pn;
        let pt = if ktt > 1e-14 {
            (-ut / ktt).clamp(-mu * pn, mu * pn)
        } else {
            0.0
        };
        [pn, pt]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_impulse_sticks_inside_and_slides_outside_the_cone() {
        // Point mass (K = I/m): a head-on hit with slip.
        let k = [1.0, 0.0, 1.0];
        let p = block_impulse(k, [-1.0, 0.1], 0.5, 0.5);
        assert!((p[0] - 1.5).abs() < 1e-15 && (p[1] + 0.1).abs() < 1e-15);
        let p = block_impulse(k, [-1.0, 2.0], 0.5, 0.5);
        assert!((p[0] - 1.5).abs() < 1e-15 && (p[1] + 0.75).abs() < 1e-15);
        // Already separating: nothing.
        assert_eq!(block_impulse(k, [0.7, 2.0], 0.5, 0.5), [0.0, 0.0]);
    }
}
