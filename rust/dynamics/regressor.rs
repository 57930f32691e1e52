//! The inverse-dynamics regressor: `τ = Y(q, q̇, q̈)·π`, linear in the dynamic parameters.
//!
//! The parameter vector `π` has `p = 7n` entries in this order (names as
//! [`Robot::parameter_names`] gives them, 1-based like the paper's joints):
//!
//! | block | entries | unit | meaning |
//! |---|---|---|---|
//! | link `i` (4 each, `4(i−1) … 4i−1`) | `m_i`, `mcx_i`, `mcy_i`, `I_i` | kg, kg·m, kg·m, kg·m² | mass, first moment `m·c` in link `i`'s frame, inertia about the joint origin `I_O = I_c + m·|c|²` |
//! | armature (`4n … 5n−1`) | `armature_i` | kg·m² | rotor inertia reflected to joint `i` (`M[i][i] += a_i`) |
//! | damping (`5n … 6n−1`) | `damping_i` | N·m·s/rad | viscous `b_i` |
//! | friction (`6n … 7n−1`) | `friction_i` | N·m | Coulomb `c_i` of the smooth law `c·tanh(q̇/ε)` ([`crate::model::FRICTION_SMOOTHING`]) |
//!
//! Why these parameters: the kinetic and potential energy of a planar rigid link are linear in
//! `(m, m·c, I_O)` when written about the link's own joint, and the core's armature, damping and
//! friction are linear in theirs, so `Y·π` reproduces [`Robot::inverse_dynamics`] exactly.
//!
//! The columns are built by Newton–Euler in absolute angles `θ_i = Σ_{k≤i} (α_k + q_k)`: each
//! link's wrench at its origin `O_i` for a unit parameter, mapped to `θ`-space (a rotation
//! `δθ_k` turns link `k` and shifts every origin beyond it by `J R(θ_k) d_{k+1}·δθ_k`) and then
//! to the paper's coordinates with `Sᵀ` (suffix sums).

use nalgebra::DMatrix;

use crate::error::{check_finite, check_len, Error, Result};
use crate::model::{Robot, FRICTION_SMOOTHING};

/// Parameters per link (`m`, `mcx`, `mcy`, `I`).
pub const LINK_PARAMETERS: usize = 4;
/// Parameters per joint (armature, damping, friction).
pub const JOINT_PARAMETERS: usize = 3;

/// `J v`: `v` turned by +90°.
#[inline]
fn perp(v: [f64; 2]) -> [f64; 2] {
    [-v[1], v[0]]
}

#[inline]
fn dot(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[0] + a[1] * b[1]
}

/// Planar cross product `a × b` (z component).
#[inline]
fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

impl Robot {
    /// Number of dynamic parameters, `7n`.
    pub fn n_parameters(&self) -> usize {
        (LINK_PARAMETERS + JOINT_PARAMETERS) * self.n()
    }

    /// The parameters' names in the order of [`Robot::parameters`] (see the module docs).
    pub fn parameter_names(&self) -> Vec<String> {
        let n = self.n();
        let mut names = Vec::with_capacity(self.n_parameters());
        for i in 1..=n {
            for p in ["m", "mcx", "mcy", "I"] {
                names.push(format!("{p}_{i}"));
            }
        }
        for p in ["armature", "damping", "friction"] {
            for i in 1..=n {
                names.push(format!("{p}_{i}"));
            }
        }
        names
    }

    /// The dynamic parameters `π` (`7n`, module docs' order and units).
    pub fn parameters(&self) -> Vec<f64> {
        let n = self.n();
        let mut pi = Vec::with_capacity(self.n_parameters());
        for i in 0..n {
            let m = self.masses()[i];
            let c = self.coms()[i];
            pi.extend([
                m,
                m * c[0],
                m * c[1],
                self.inertias()[i] + m * (c[0] * c[0] + c[1] * c[1]),
            ]);
        }
        pi.extend_from_slice(self.armature());
        pi.extend_from_slice(self.damping());
        pi.extend_from_slice(self.friction());
        pi
    }

    /// The same robot (placements, tip, limits, actuation, plane kept) with the dynamic
    /// parameters `pi` (`7n`, module docs' order): `c = (mcx, mcy)/m`, `I_c = I − m·|c|²`.
    ///
    /// Errors (`InvalidParameter` naming the entry): a mass ≤ 0, an inertia about the COM
    /// ≤ 0 (the joint inertia does not exceed `|m·c|²/m`), negative armature, damping or
    /// friction, or a non-finite entry; `Shape` if `pi` has not `7n` entries.
    pub fn with_parameters(&self, pi: &[f64]) -> Result<Robot> {
        let n = self.n();
        check_len("parameters", pi, self.n_parameters())?;
        let names = self.parameter_names();
        if let Some(k) = pi.iter().position(|x| !x.is_finite()) {
            return Err(Error::param(
                "parameters",
                format!("{} = {} is not finite", names[k], pi[k]),
            ));
        }
        let mut links = self.links();
        for (i, link) in links.iter_mut().enumerate() {
            let b = LINK_PARAMETERS * i;
            let m = pi[b];
            if m <= 0.0 {
                return Err(Error::param(
                    "parameters",
                    format!("{} = {m} kg: a mass must be positive", names[b]),
                ));
            }
            let c = [pi[b + 1] / m, pi[b + 2] / m];
            let ic = pi[b + 3] - m * (c[0] * c[0] + c[1] * c[1]);
            if ic.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) {
                return Err(Error::param(
                    "parameters",
                    format!(
                        "{} = {} kg·m² is not above m·|c|² = {} kg·m²: the inertia about link \
                         {}'s COM would be {ic} (must be positive)",
                        names[b + 3],
                        pi[b + 3],
                        pi[b + 3] - ic,
                        i + 1
                    ),
                ));
            }
            link.mass = m;
            link.com = c;
            link.inertia = ic;
        }
        for (block, what) in ["armature", "damping", "friction"].iter().enumerate() {
            let b = LINK_PARAMETERS * n + block * n;
            for (i, link) in links.iter_mut().enumerate() {
                let v = pi[b + i];
                if v < 0.0 {
                    return Err(Error::param(
                        "parameters",
                        format!("{} = {v}: {what} must be ≥ 0", names[b + i]),
                    ));
                }
                match block {
                    0 => link.armature = v,
                    1 => link.damping = v,
                    _ => link.friction = v,
                }
            }
        }
        let [o, ex, ey] = self.plane();
        Robot::from_links(links, self.tip_offset(), self.link_radius(), self.g())?
            .with_plane(o, ex, ey)
    }

    /// The regressor `Y(q, q̇, q̈)` (n × 7n, row-major in an nalgebra matrix): `Y·π` equals
    /// [`Robot::inverse_dynamics`] (N·m, all `n` joints, row 0 the passive grip) for
    /// `π = parameters()`. `q` rad, `qd` rad/s, `qdd` rad/s², `n` each, finite.
    pub fn regressor(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<DMatrix<f64>> {
        self.check_q(q)?;
        self.check_qd(qd)?;
        check_len("qdd", qdd, self.n())?;
        check_finite("q", q)?;
        check_finite("qd", qd)?;
        check_finite("qdd", qdd)?;
        let mut y = DMatrix::zeros(self.n(), self.n_parameters());
        self.regressor_into(q, qd, qdd, &mut y);
        Ok(y)
    }

    /// The regressor at `K` samples: `q`, `qd`, `qdd` row-major `(K, n)` each; returns the
    /// `(K, n, 7n)` stack row-major (sample, joint, parameter).
    pub fn regressor_batch(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<Vec<f64>> {
        let n = self.n();
        let p = self.n_parameters();
        if q.len() % n != 0 {
            return Err(Error::shape(
                "q",
                format!("(K, {n})"),
                format!("{} values", q.len()),
            ));
        }
        check_len("qd", qd, q.len())?;
        check_len("qdd", qdd, q.len())?;
        check_finite("q", q)?;
        check_finite("qd", qd)?;
        check_finite("qdd", qdd)?;
        let k = q.len() / n;
        let mut out = vec![0.0; k * n * p];
        let mut y = DMatrix::zeros(n, p);
        for s in 0..k {
            let r = s * n..(s + 1) * n;
            self.regressor_into(&q[r.clone()], &qd[r.clone()], &qdd[r], &mut y);
            let block = &mut out[s * n * p..(s + 1) * n * p];
            for j in 0..n {
                for c in 0..p {
                    block[j * p + c] = y[(j, c)];
                }
            }
        }
        Ok(out)
    }

    /// [`Robot::regressor`] into `y` (n × 7n, zeroed here); lengths were checked by the caller.
    pub(crate) fn regressor_into(&self, q: &[f64], qd: &[f64], qdd: &[f64], y: &mut DMatrix<f64>) {
        let n = self.n();
        y.fill(0.0);
        let placements = self.placements();
        // Absolute angles, rates, accelerations; unit bone axes u_i = R(θ_i) e_x.
        let mut u = vec![[0.0; 2]; n];
        let mut w = vec![0.0; n];
        let mut al = vec![0.0; n];
        let (mut th, mut thd, mut thdd) = (0.0, 0.0, 0.0);
        for i in 0..n {
            th += placements[i][2] + q[i];
            thd += qd[i];
            thdd += qdd[i];
            let (s, c) = th.sin_cos();
            u[i] = [c, s];
            w[i] = thd;
            al[i] = thdd;
        }
        // Lever of θ_k on the origins beyond link k: J R(θ_k) d_{k+1} (d: next joint in frame k).
        let rot = |k: usize, d: [f64; 2]| -> [f64; 2] {
            [
                u[k][0] * d[0] - u[k][1] * d[1],
                u[k][1] * d[0] + u[k][0] * d[1],
            ]
        };
        let mut lever = vec![[0.0; 2]; n];
        // Origin accelerations minus gravity: a_i − g_vec, g_vec = (0, −g).
        let mut acc = vec![[0.0, self.g()]; n];
        for i in 1..n {
            let d = rot(i - 1, [placements[i][0], placements[i][1]]);
            lever[i - 1] = perp(d);
            let k = i - 1;
            acc[i] = [
                acc[k][0] + al[k] * lever[k][0] - w[k] * w[k] * d[0],
                acc[k][1] + al[k] * lever[k][1] - w[k] * w[k] * d[1],
            ];
        }
        // One column from link i's wrench (F, N) at O_i: θ-space forces, then suffix sums.
        let mut put = |col: usize, i: usize, f: [f64; 2], nz: f64| {
            let mut tau_theta = vec![0.0; n];
            tau_theta[i] = nz;
            for k in 0..i {
                tau_theta[k] = dot(lever[k], f);
            }
            let mut s = 0.0;
            for k in (0..n).rev() {
                s += tau_theta[k];
                y[(k, col)] = s;
            }
        };
        for i in 0..n {
            let b = LINK_PARAMETERS * i;
            let a = acc[i];
            let (wi2, ali) = (w[i] * w[i], al[i]);
            // m: F = m (a − g), no moment about O_i.
            put(b, i, a, 0.0);
            // m·c along x: first moment h = u_i; F = α J h − ω² h, N = h × (a − g).
            let hx = u[i];
            let jx = perp(hx);
            put(
                b + 1,
                i,
                [ali * jx[0] - wi2 * hx[0], ali * jx[1] - wi2 * hx[1]],
                cross(hx, a),
            );
            // m·c along y: h = J u_i, J h = −u_i.
            let hy = jx;
            put(
                b + 2,
                i,
                [-ali * hx[0] - wi2 * hy[0], -ali * hx[1] - wi2 * hy[1]],
                cross(hy, a),
            );
            // I about the joint: N = α.
            put(b + 3, i, [0.0, 0.0], ali);
        }
        let b = LINK_PARAMETERS * n;
        for j in 0..n {
            y[(j, b + j)] = qdd[j];
            y[(j, b + n + j)] = qd[j];
            y[(j, b + 2 * n + j)] = (qd[j] / FRICTION_SMOOTHING).tanh();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Link;

    /// A small deterministic generator (the tests need no statistics, only variety).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64) / ((1u64 << 53) as f64)
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }

    /// A general chain: rotated placements, off-axis COMs, armature, damping, friction, some
    /// joints passive.
    fn random_robot(rng: &mut Lcg, n: usize) -> Robot {
        let links = (0..n)
            .map(|i| {
                let mut l = Link::rod(
                    i,
                    0.0,
                    rng.range(0.1, 2.0),
                    0.0,
                    rng.range(0.001, 0.05),
                    5.0,
                );
                if i > 0 {
                    l.joint_xy = [rng.range(-0.4, 0.5), rng.range(-0.2, 0.2)];
                }
                l.joint_angle = rng.range(-1.5, 1.5);
                l.com = [rng.range(-0.1, 0.3), rng.range(-0.1, 0.1)];
                l.armature = if rng.next() < 0.7 {
                    rng.range(0.0, 0.02)
                } else {
                    0.0
                };
                l.damping = rng.range(0.0, 0.1);
                l.friction = if rng.next() < 0.5 {
                    rng.range(0.0, 0.2)
                } else {
                    0.0
                };
                l.actuated = i > 0 && rng.next() < 0.8 || i == n - 1;
                l
            })
            .collect();
        Robot::from_links(
            links,
            [rng.range(0.1, 0.4), rng.range(-0.1, 0.1)],
            0.02,
            9.81,
        )
        .unwrap()
    }

    #[test]
    fn regressor_times_parameters_is_inverse_dynamics() {
        let mut rng = Lcg(7);
        let mut worst: f64 = 0.0;
        for trial in 0..300 {
            let n = 2 + trial % 9;
            let r = if trial == 0 {
                Robot::paper()
            } else {
                random_robot(&mut rng, n)
            };
            let n = r.n();
            let q: Vec<f64> = (0..n).map(|_| rng.range(-3.0, 3.0)).collect();
            let qd: Vec<f64> = (0..n).map(|_| rng.range(-8.0, 8.0)).collect();
            let qdd: Vec<f64> = (0..n).map(|_| rng.range(-50.0, 50.0)).collect();
            let y = r.regressor(&q, &qd, &qdd).unwrap();
            let pi = nalgebra::DVector::from_vec(r.parameters());
            let tau = &y * &pi;
            let want = r.inverse_dynamics(&q, &qd, &qdd).unwrap();
            let scale = want.amax().max(1.0);
            let err = (&tau - &want).amax() / scale;
            worst = worst.max(err);
            assert!(
                err < 1e-12,
                "trial {trial}, n = {n}: {err:e}\n{tau}\n{want}"
            );
        }
        assert!(worst > 0.0, "the comparison compared something");
    }

    #[test]
    fn parameters_robot_parameters_round_trip() {
        let mut rng = Lcg(11);
        for trial in 0..100 {
            let r = random_robot(&mut rng, 2 + trial % 7);
            let pi = r.parameters();
            let back = r.with_parameters(&pi).unwrap();
            for (a, b) in back.parameters().iter().zip(&pi) {
                assert!((a - b).abs() <= 1e-14 * b.abs().max(1.0), "{a} vs {b}");
            }
            assert_eq!(back.placements(), r.placements());
            assert_eq!(back.actuated(), r.actuated());
            assert_eq!(back.q_min(), r.q_min());
            // A changed parameter vector gives a robot whose dynamics are Y·π for the new π.
            let mut pi2 = pi.clone();
            for (k, v) in pi2.iter_mut().enumerate() {
                if k % 4 == 3 || k >= 4 * r.n() {
                    *v *= 1.3;
                }
            }
            let r2 = r.with_parameters(&pi2).unwrap();
            let n = r.n();
            let (q, qd, qdd) = (vec![0.3; n], vec![-1.0; n], vec![2.0; n]);
            let tau = r.regressor(&q, &qd, &qdd).unwrap() * nalgebra::DVector::from_vec(pi2);
            let want = r2.inverse_dynamics(&q, &qd, &qdd).unwrap();
            assert!((tau - want).amax() < 1e-12);
        }
    }

    #[test]
    fn non_physical_parameters_are_refused_by_name() {
        let r = Robot::paper();
        let pi = r.parameters();
        let n = r.n();
        let mut bad = pi.clone();
        bad[4] = -0.1; // m_2
        let e = r.with_parameters(&bad).unwrap_err().to_string();
        assert!(e.contains("m_2") && e.contains("positive"), "{e}");
        let mut bad = pi.clone();
        bad[3] = 0.5 * pi[1] * pi[1] / pi[0]; // I_1 below m·c²
        let e = r.with_parameters(&bad).unwrap_err().to_string();
        assert!(e.contains("I_1") && e.contains("COM"), "{e}");
        let mut bad = pi.clone();
        bad[5 * n + 2] = -1e-3; // damping_3
        let e = r.with_parameters(&bad).unwrap_err().to_string();
        assert!(e.contains("damping_3"), "{e}");
        let mut bad = pi.clone();
        bad[6 * n] = f64::NAN;
        let e = r.with_parameters(&bad).unwrap_err().to_string();
        assert!(e.contains("friction_1") && e.contains("finite"), "{e}");
        let e = r.with_parameters(&pi[1..]).unwrap_err();
        assert!(matches!(e, Error::Shape { .. }), "{e}");
        assert!(r.regressor(&[0.0; 3], &[0.0; 4], &[0.0; 4]).is_err());
        assert!(r.regressor(&[f64::NAN; 4], &[0.0; 4], &[0.0; 4]).is_err());
    }

    #[test]
    fn names_follow_the_documented_order() {
        let r = Robot::paper();
        let names = r.parameter_names();
        assert_eq!(names.len(), 28);
        assert_eq!(&names[..5], ["m_1", "mcx_1", "mcy_1", "I_1", "m_2"]);
        assert_eq!(names[16], "armature_1");
        assert_eq!(names[20], "damping_1");
        assert_eq!(names[27], "friction_4");
    }
}
