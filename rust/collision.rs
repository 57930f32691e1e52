//! Collision geometry of the chain: one capsule per link, discs for obstacles, queried with parry.
//!
//! Link `i` is the capsule around the segment joint `i` → joint `i+1` with radius
//! `robot.link_radius()`; an [`Obstacle`] is a disc (CONVENTIONS.md, "Collision primitives").
//! All distances are *signed surface-to-surface* distances in metres: positive when apart,
//! negative when the shapes overlap.
//!
//! - Link–disc pairs go through parry's capsule–ball contact query (what
//!   `parry2d_f64::query::contact` dispatches to) with an infinite prediction distance, which
//!   returns the exact signed distance (`query::distance` clamps overlaps to 0, and a planner
//!   needs the sign).
//! - Link–link pairs (self-collision) use parry's exact segment–segment `distance` between the
//!   capsules' axes minus `2·link_radius`: the same quantity the planner constrains
//!   (CONVENTIONS.md: non-adjacent capsules keep their axes ≥ 2·link_radius apart). When the
//!   capsules are apart it is their surface distance; when they overlap it is the overlap measured
//!   along the axes' closest approach (−2·link_radius when the axes cross).
//!
//! The queries work on borrowed joint positions, so a trajectory of `K` states is checked with
//! one buffer and no allocation per state.

use parry2d_f64::math::{Pose, Vector};
use parry2d_f64::query::{self, Contact};
use parry2d_f64::shape::{Ball, Capsule, Segment};

use crate::error::{check_finite, check_len, Error, Result};
use crate::kinematics::add_point_force;
use crate::model::Robot;
use crate::scene::Obstacle;

/// Signed contact between a capsule and a disc of `radius` centred at `center` (world frame):
/// `dist` < 0 on overlap, `normal1` points from the capsule toward the disc, `point1` lies on the
/// capsule's surface.
///
/// Calls the routine `query::contact` dispatches a convex shape–ball pair to, directly: the same
/// result at half the cost (no dynamic shape dispatch; 22 ns instead of 46 ns per pair).
pub(crate) fn capsule_disc(capsule: &Capsule, center: [f64; 2], radius: f64) -> Result<Contact> {
    let ball = Ball::new(radius);
    let pose = Pose::translation(center[0], center[1]);
    match query::details::contact_convex_polyhedron_ball(&pose, capsule, &ball, f64::INFINITY) {
        Some(mut c) if c.dist.is_finite() => {
            c.point2 += pose.translation;
            Ok(c)
        }
        _ => Err(Error::NonFinite {
            arg: "geometry (capsule–disc query)".to_string(),
        }),
    }
}

/// Signed contact between two discs (world frame); `normal1` points from disc 1 toward disc 2.
pub(crate) fn disc_disc(c1: [f64; 2], r1: f64, c2: [f64; 2], r2: f64) -> Result<Contact> {
    let p1 = Pose::translation(c1[0], c1[1]);
    let p2 = Pose::translation(c2[0], c2[1]);
    match query::contact(&p1, &Ball::new(r1), &p2, &Ball::new(r2), f64::INFINITY) {
        Ok(Some(c)) if c.dist.is_finite() => Ok(c),
        _ => Err(Error::NonFinite {
            arg: "geometry (disc–disc query)".to_string(),
        }),
    }
}

/// Rejects obstacles built by hand with a non-finite centre or a non-positive radius.
pub(crate) fn check_obstacles(obstacles: &[Obstacle]) -> Result<()> {
    for (k, o) in obstacles.iter().enumerate() {
        if !o.center.iter().all(|c| c.is_finite()) {
            return Err(Error::param(
                &format!("obstacles[{k}].center"),
                format!("must be finite, got {:?}", o.center),
            ));
        }
        if !(o.radius.is_finite() && o.radius > 0.0) {
            return Err(Error::param(
                &format!("obstacles[{k}].radius"),
                format!("must be finite and positive, got {}", o.radius),
            ));
        }
    }
    Ok(())
}

/// Signed distance (m) between link `link`'s capsule and obstacle `o` at `q`, and its gradient
/// `∂d/∂q` (n) into `grad`, given the joint positions `joints` of `q` ([`Robot::joints_into`]).
///
/// With `p` the closest point of the link's axis to the disc's centre `c`, `d = ‖p − c‖ −
/// radius − link_radius`; by the envelope theorem (the closest point's own motion along the axis
/// does not change `d` to first order) `∂d/∂q = n̂ᵀ J_p(q)`, `n̂ = (p − c)/‖p − c‖` (minus parry's
/// `normal1`) and `J_p` the Jacobian of the point fixed on the link at `p`. Exact wherever `d` is
/// differentiable (the centre is off the axis).
pub(crate) fn link_disc_gradient(
    robot: &Robot,
    q: &[f64],
    joints: &[[f64; 2]],
    link: usize,
    o: &Obstacle,
    grad: &mut [f64],
) -> Result<f64> {
    let cap = robot.link_capsule(joints, link);
    let c = capsule_disc(&cap, o.center, o.radius)?;
    let nrm = vec2(c.normal1);
    let rl = robot.link_radius();
    // The axis point under the contact point, as an arc length from joint `link`.
    let p = [c.point1.x - rl * nrm[0], c.point1.y - rl * nrm[1]];
    let a = joints[link];
    let s = ((p[0] - a[0]).powi(2) + (p[1] - a[1]).powi(2))
        .sqrt()
        .min(robot.lengths()[link]);
    grad.fill(0.0);
    add_point_force(robot, q, link, s, [-nrm[0], -nrm[1]], grad);
    Ok(c.dist)
}

fn vec2(v: parry2d_f64::math::Vector) -> [f64; 2] {
    [v.x, v.y]
}

impl Robot {
    /// Joint positions `[grip, joint 2, …, tip]` into `out` (n+1 points), unchecked.
    pub(crate) fn joints_into(&self, q: &[f64], out: &mut Vec<[f64; 2]>) {
        out.clear();
        let (mut x, mut y, mut th) = (0.0, 0.0, 0.0);
        out.push([0.0, 0.0]);
        for (i, (qi, l)) in q.iter().zip(self.lengths()).enumerate() {
            th += qi;
            let (s, c) = self.bone_angle(i, th).sin_cos();
            x += l * c;
            y += l * s;
            out.push([x, y]);
        }
    }

    /// Capsule of link `i` given the joint positions.
    pub(crate) fn link_capsule(&self, joints: &[[f64; 2]], i: usize) -> Capsule {
        let a = joints[i];
        let b = joints[i + 1];
        Capsule::new(
            Vector::new(a[0], a[1]),
            Vector::new(b[0], b[1]),
            self.link_radius(),
        )
    }

    fn check_config(&self, arg: &str, q: &[f64]) -> Result<()> {
        check_len(arg, q, self.n())?;
        check_finite(arg, q)
    }

    /// The n link capsules at configuration `q` (n), in the world frame.
    pub fn link_capsules(&self, q: &[f64]) -> Result<Vec<Capsule>> {
        self.check_config("q", q)?;
        let mut joints = Vec::with_capacity(self.n() + 1);
        self.joints_into(q, &mut joints);
        Ok((0..self.n())
            .map(|i| self.link_capsule(&joints, i))
            .collect())
    }

    /// Signed link–obstacle distances (m) at `q` (n): row-major `n × m`, entry `i·m + k` for
    /// link `i` and obstacle `k`.
    pub fn distances(&self, q: &[f64], obstacles: &[Obstacle]) -> Result<Vec<f64>> {
        self.check_config("q", q)?;
        check_obstacles(obstacles)?;
        let mut joints = Vec::with_capacity(self.n() + 1);
        let mut out = Vec::with_capacity(self.n() * obstacles.len());
        self.distances_unchecked(q, obstacles, &mut joints, &mut out)?;
        Ok(out)
    }

    /// Gradients `∂d/∂q` (rad⁻¹·m) of the signed link–obstacle distances of
    /// [`Robot::distances`] at `q` (n): row-major `(n·m) × n`, row `i·m + k` for link `i` and
    /// obstacle `k` (see [`link_disc_gradient`] for the formula).
    pub fn distances_jacobian(&self, q: &[f64], obstacles: &[Obstacle]) -> Result<Vec<f64>> {
        self.check_config("q", q)?;
        check_obstacles(obstacles)?;
        let n = self.n();
        let mut joints = Vec::with_capacity(n + 1);
        self.joints_into(q, &mut joints);
        let mut out = vec![0.0; n * obstacles.len() * n];
        for i in 0..n {
            for (k, o) in obstacles.iter().enumerate() {
                let row = (i * obstacles.len() + k) * n;
                link_disc_gradient(self, q, &joints, i, o, &mut out[row..row + n])?;
            }
        }
        Ok(out)
    }

    /// Smallest signed distance (m) between any link capsule and any obstacle disc at `q`;
    /// `+inf` without obstacles.
    pub fn clearance(&self, q: &[f64], obstacles: &[Obstacle]) -> Result<f64> {
        self.check_config("q", q)?;
        check_obstacles(obstacles)?;
        let mut joints = Vec::with_capacity(self.n() + 1);
        self.clearance_unchecked(q, obstacles, &mut joints)
    }

    /// Smallest signed distance (m) between non-adjacent link capsules at `q` (see the module
    /// docs for the overlap convention). A two-link robot has no non-adjacent pair: `+inf`.
    pub fn self_clearance(&self, q: &[f64]) -> Result<f64> {
        self.check_config("q", q)?;
        let mut joints = Vec::with_capacity(self.n() + 1);
        self.self_clearance_unchecked(q, &mut joints)
    }

    /// [`Robot::clearance`] for every row of the time-major trajectory `qs` (`K × n`,
    /// row-major): `K` values.
    pub fn clearance_batch(&self, qs: &[f64], obstacles: &[Obstacle]) -> Result<Vec<f64>> {
        let n = self.n();
        self.check_batch(qs)?;
        check_obstacles(obstacles)?;
        let mut joints = Vec::with_capacity(n + 1);
        qs.chunks_exact(n)
            .map(|q| self.clearance_unchecked(q, obstacles, &mut joints))
            .collect()
    }

    /// [`Robot::distances`] for every row of `qs` (`K × n`): `K × n × m`, row-major.
    pub fn distances_batch(&self, qs: &[f64], obstacles: &[Obstacle]) -> Result<Vec<f64>> {
        let n = self.n();
        self.check_batch(qs)?;
        check_obstacles(obstacles)?;
        let mut joints = Vec::with_capacity(n + 1);
        let mut out = Vec::with_capacity(qs.len() * obstacles.len());
        for q in qs.chunks_exact(n) {
            self.distances_unchecked(q, obstacles, &mut joints, &mut out)?;
        }
        Ok(out)
    }

    /// [`Robot::self_clearance`] for every row of `qs` (`K × n`): `K` values.
    pub fn self_clearance_batch(&self, qs: &[f64]) -> Result<Vec<f64>> {
        let n = self.n();
        self.check_batch(qs)?;
        let mut joints = Vec::with_capacity(n + 1);
        qs.chunks_exact(n)
            .map(|q| self.self_clearance_unchecked(q, &mut joints))
            .collect()
    }

    fn check_batch(&self, qs: &[f64]) -> Result<()> {
        let n = self.n();
        if qs.len() % n != 0 {
            return Err(Error::shape(
                "q",
                format!("(K, {n})"),
                format!("{} values", qs.len()),
            ));
        }
        check_finite("q", qs)
    }

    fn distances_unchecked(
        &self,
        q: &[f64],
        obstacles: &[Obstacle],
        joints: &mut Vec<[f64; 2]>,
        out: &mut Vec<f64>,
    ) -> Result<()> {
        self.joints_into(q, joints);
        for i in 0..self.n() {
            let cap = self.link_capsule(joints, i);
            for o in obstacles {
                out.push(capsule_disc(&cap, o.center, o.radius)?.dist);
            }
        }
        Ok(())
    }

    fn clearance_unchecked(
        &self,
        q: &[f64],
        obstacles: &[Obstacle],
        joints: &mut Vec<[f64; 2]>,
    ) -> Result<f64> {
        self.joints_into(q, joints);
        let mut best = f64::INFINITY;
        for i in 0..self.n() {
            let cap = self.link_capsule(joints, i);
            for o in obstacles {
                best = best.min(capsule_disc(&cap, o.center, o.radius)?.dist);
            }
        }
        Ok(best)
    }

    fn self_clearance_unchecked(&self, q: &[f64], joints: &mut Vec<[f64; 2]>) -> Result<f64> {
        self.joints_into(q, joints);
        let seg = |i: usize| {
            let (a, b) = (joints[i], joints[i + 1]);
            Segment::new(Vector::new(a[0], a[1]), Vector::new(b[0], b[1]))
        };
        let n = self.n();
        let mut best = f64::INFINITY;
        for i in 0..n {
            let si = seg(i);
            for j in i + 2..n {
                // What `query::distance` dispatches a segment pair to, called directly.
                let d = query::details::distance_segment_segment(&Pose::IDENTITY, &si, &seg(j));
                best = best.min(d - 2.0 * self.link_radius());
            }
        }
        Ok(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_down_chain_against_a_disc_below_the_tip() {
        let r = Robot::paper();
        // Hanging straight down: tip at (0, −1.42).
        let q = [-std::f64::consts::FRAC_PI_2, 0.0, 0.0, 0.0];
        let obs = [Obstacle::new([0.0, -1.62], 0.1).unwrap()];
        let c = r.clearance(&q, &obs).unwrap();
        assert!((c - (0.2 - 0.1 - 0.02)).abs() < 1e-12, "{c}");
        // Disc centred on link 2's axis: overlap of disc radius + link radius.
        let obs = [Obstacle::new([0.0, -0.5], 0.1).unwrap()];
        let d = r.distances(&q, &obs).unwrap();
        assert!((d[1] + 0.12).abs() < 1e-12, "{d:?}");
    }

    #[test]
    fn distance_gradient_matches_finite_differences() {
        let r = Robot::paper();
        let obs = [
            Obstacle::new([0.55, -0.2], 0.1).unwrap(),
            Obstacle::new([-0.3, -0.9], 0.05).unwrap(),
        ];
        let n = r.n();
        for q in [
            [-2.35, 0.0, -1.55, 0.0],
            [-1.2, 0.4, -0.9, 0.6],
            [-0.6, -0.3, 1.1, -0.8],
        ] {
            let jac = r.distances_jacobian(&q, &obs).unwrap();
            let h = 1e-7;
            for c in 0..n {
                let (mut qp, mut qm) = (q, q);
                qp[c] += h;
                qm[c] -= h;
                let (dp, dm) = (
                    r.distances(&qp, &obs).unwrap(),
                    r.distances(&qm, &obs).unwrap(),
                );
                for row in 0..n * obs.len() {
                    let fd = (dp[row] - dm[row]) / (2.0 * h);
                    let g = jac[row * n + c];
                    assert!(
                        (fd - g).abs() < 1e-6,
                        "q {q:?} row {row} col {c}: {g} vs {fd}"
                    );
                }
            }
        }
    }

    #[test]
    fn folded_chain_self_clearance() {
        let r = Robot::paper();
        // Square-ish U: link 1 along +x, link 2 up, links 3 and 4 back along −x at y = 0.355;
        // every non-adjacent pair has its axes 0.355 m apart.
        let q = [
            0.0,
            std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2,
            0.0,
        ];
        let s = r.self_clearance(&q).unwrap();
        assert!((s - (0.355 - 0.04)).abs() < 1e-12, "{s}");
        let two = Robot::new(
            vec![0.3; 2],
            vec![1.0; 2],
            vec![0.1; 2],
            vec![0.01; 2],
            0.02,
        )
        .unwrap();
        assert_eq!(two.self_clearance(&[0.1, 3.0]).unwrap(), f64::INFINITY);
    }
}
