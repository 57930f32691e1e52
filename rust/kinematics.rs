//! Kinematics of the planar chain: joint and tip positions, point and tip Jacobians, tip
//! velocity and the generalised force of a point force. With absolute link angles `θ = S q`
//! a point at `s` along link `k` is `Σ_{j<k} L_j (cos θ_j, sin θ_j) + s (cos θ_k, sin θ_k)`;
//! Jacobians in `q` are the θ-Jacobians' suffix sums (`J_q = J_θ S`).

use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};
use crate::model::Robot;

impl Robot {
    /// Joint positions `[grip, joint 2, …, tip]` (n+1 points), m.
    pub fn joint_positions(&self, q: &[f64]) -> Result<Vec<[f64; 2]>> {
        self.check_q(q)?;
        let mut pts = Vec::with_capacity(self.n() + 1);
        let (mut x, mut y, mut th) = (0.0, 0.0, 0.0);
        pts.push([0.0, 0.0]);
        for (i, (qi, l)) in q.iter().zip(self.lengths()).enumerate() {
            th += qi;
            let a = self.bone_angle(i, th);
            x += l * a.cos();
            y += l * a.sin();
            pts.push([x, y]);
        }
        Ok(pts)
    }

    /// Tip (swinging gripper) position, m.
    pub fn tip(&self, q: &[f64]) -> Result<[f64; 2]> {
        Ok(*self.joint_positions(q)?.last().expect("n ≥ 2"))
    }

    /// Jacobian (2×n) of a point on link `link` (0-based) at distance `s` from its proximal joint.
    pub fn point_jacobian(&self, q: &[f64], link: usize, s: f64) -> Result<DMatrix<f64>> {
        self.check_q(q)?;
        if link >= self.n() {
            return Err(Error::param("link", format!("{link} ≥ n = {}", self.n())));
        }
        let n = self.n();
        let mut jt = DMatrix::zeros(2, n); // w.r.t. θ
        let mut th = 0.0;
        for j in 0..=link {
            th += q[j];
            let a = if j == link { s } else { self.lengths()[j] };
            let psi = self.bone_angle(j, th);
            jt[(0, j)] = -a * psi.sin();
            jt[(1, j)] = a * psi.cos();
        }
        // J_q = J_θ S: suffix sums along columns.
        for j in (0..n - 1).rev() {
            for r in 0..2 {
                jt[(r, j)] += jt[(r, j + 1)];
            }
        }
        Ok(jt)
    }

    /// Tip Jacobian `∂tip/∂q` (2×n), m/rad.
    pub fn tip_jacobian(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        self.point_jacobian(q, self.n() - 1, self.lengths()[self.n() - 1])
    }

    /// Tip velocity `J(q)·qd`, m/s.
    pub fn tip_velocity(&self, q: &[f64], qd: &[f64]) -> Result<[f64; 2]> {
        self.check_qd(qd)?;
        let j = self.tip_jacobian(q)?;
        let v = j * DVector::from_column_slice(qd);
        Ok([v[0], v[1]])
    }

    /// Generalised force (n) of a planar force `f` (N) applied at distance `s` (m) along `link`.
    pub fn generalized_force(
        &self,
        q: &[f64],
        link: usize,
        s: f64,
        f: [f64; 2],
    ) -> Result<DVector<f64>> {
        let j = self.point_jacobian(q, link, s)?;
        Ok(j.transpose() * DVector::from_column_slice(&f))
    }
}

/// Allocation-free kinematics used on the control path: tip position and the 2×n tip Jacobian
/// (row-major: `jac[0..n]` is ∂x/∂q, `jac[n..2n]` is ∂y/∂q).
pub(crate) fn tip_and_jacobian(robot: &Robot, q: &[f64], tip: &mut [f64; 2], jac: &mut [f64]) {
    let n = robot.n();
    let (mut th, mut x, mut y) = (0.0, 0.0, 0.0);
    for i in 0..n {
        th += q[i];
        let (s, c) = robot.bone_angle(i, th).sin_cos();
        let l = robot.lengths()[i];
        x += l * c;
        y += l * s;
        jac[i] = -l * s;
        jac[n + i] = l * c;
    }
    // ∂/∂q_k = Σ_{j ≥ k} ∂/∂θ_j (θ = S q).
    for k in (0..n - 1).rev() {
        jac[k] += jac[k + 1];
        jac[n + k] += jac[n + k + 1];
    }
    *tip = [x, y];
}

/// Allocation-free generalised force (n) of a planar force `f` (N) at `s` m along `link`:
/// `out = J_pointᵀ f`, accumulated (`out +=`) so that several forces can be summed.
pub(crate) fn add_point_force(
    robot: &Robot,
    q: &[f64],
    link: usize,
    s: f64,
    f: [f64; 2],
    out: &mut [f64],
) {
    // ∂p/∂θ_j = a_j (−sin θ_j, cos θ_j) for j ≤ link; the generalised force in θ is its dot
    // product with f, mapped to q by suffix sums (Sᵀ).
    let mut th = 0.0;
    let mut acc = 0.0;
    let mut f_theta = [0.0; 32];
    let n = robot.n();
    let mut spill = Vec::new();
    let ft: &mut [f64] = if n <= 32 {
        &mut f_theta[..n]
    } else {
        spill.resize(n, 0.0);
        &mut spill
    };
    for j in 0..=link {
        th += q[j];
        let a = if j == link { s } else { robot.lengths()[j] };
        let (sn, cs) = robot.bone_angle(j, th).sin_cos();
        ft[j] = a * (-sn * f[0] + cs * f[1]);
    }
    for k in (0..=link).rev() {
        acc += ft[k];
        out[k] += acc;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tip_jacobian_matches_core() {
        let r = Robot::paper();
        let q = [-2.35, 0.3, -1.55, 0.7];
        let mut tip = [0.0; 2];
        let mut jac = vec![0.0; 8];
        tip_and_jacobian(&r, &q, &mut tip, &mut jac);
        let t = r.tip(&q).unwrap();
        let j = r.tip_jacobian(&q).unwrap();
        assert!((tip[0] - t[0]).abs() < 1e-15 && (tip[1] - t[1]).abs() < 1e-15);
        for i in 0..4 {
            assert!((jac[i] - j[(0, i)]).abs() < 1e-15);
            assert!((jac[4 + i] - j[(1, i)]).abs() < 1e-15);
        }
    }

    #[test]
    fn point_force_matches_core() {
        let r = Robot::paper();
        let q = [-2.0, 0.4, -1.0, 0.2];
        for link in 0..4 {
            let mut out = vec![0.0; 4];
            add_point_force(&r, &q, link, 0.1, [1.5, -2.0], &mut out);
            let g = r.generalized_force(&q, link, 0.1, [1.5, -2.0]).unwrap();
            for i in 0..4 {
                assert!((out[i] - g[i]).abs() < 1e-14, "link {link}");
            }
        }
    }
}
