//! Exact continuous-time Jacobians of the forward dynamics, by differentiating the closed form.

use nalgebra::{Cholesky, DMatrix, Dyn};

use super::Workspace;
use crate::error::{Error, Result};
use crate::model::Robot;

impl Robot {
    /// Exact continuous-time Jacobians of `ẋ = f(x, u)`: `A = ∂f/∂x` (2n×2n), `B = ∂f/∂u`
    /// (2n×nu, one column per actuated joint), analytic (differentiating the closed form), written into `a` and `b`.
    pub fn linearize_into(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        ws: &mut Workspace,
        a: &mut DMatrix<f64>,
        b: &mut DMatrix<f64>,
    ) -> Result<()> {
        let n = self.n();
        self.check_ws(ws)?;
        if a.shape() != (2 * n, 2 * n) {
            return Err(Error::shape(
                "A",
                format!("({0}, {0})", 2 * n),
                format!("{:?}", a.shape()),
            ));
        }
        if b.shape() != (2 * n, self.nu()) {
            return Err(Error::shape(
                "B",
                format!("({}, {})", 2 * n, self.nu()),
                format!("{:?}", b.shape()),
            ));
        }
        // On the stack for every chain the control path sees; on the heap beyond 16 links.
        let (mut stack, mut heap) = ([0.0; 16], Vec::new());
        let qdd = if n <= 16 {
            &mut stack[..n]
        } else {
            heap.resize(n, 0.0);
            &mut heap[..]
        };
        self.linearize_with(q, qd, tau, ws, a, b, qdd)
    }

    /// [`Robot::linearize_into`] that also returns the accelerations `q̈ = f(x, u)` (n) it
    /// computes on the way (the optimal-control solver needs both at every RK4 stage).
    /// Unchecked lengths of `q`, `qd`, `tau`, `qdd`: the caller sized them.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn linearize_qdd_into(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        ws: &mut Workspace,
        a: &mut DMatrix<f64>,
        b: &mut DMatrix<f64>,
        qdd: &mut [f64],
    ) -> Result<()> {
        self.check_ws(ws)?;
        self.linearize_with(q, qd, tau, ws, a, b, qdd)
    }

    #[allow(clippy::too_many_arguments)]
    fn linearize_with(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        ws: &mut Workspace,
        a: &mut DMatrix<f64>,
        b: &mut DMatrix<f64>,
        qdd: &mut [f64],
    ) -> Result<()> {
        let n = self.n();
        self.forward_dynamics_into(q, qd, tau, None, ws, qdd)?;
        // The fixed-size forward dynamics leaves the workspace untouched: fill the angles here.
        self.angles(q, Some(qd), ws);
        // θ̈ from q̈.
        let mut thdd = [0.0; 16];
        let mut acc = 0.0;
        let mut thdd_v = Vec::new();
        let thdd: &mut [f64] = if n <= 16 {
            &mut thdd[..n]
        } else {
            thdd_v.resize(n, 0.0);
            &mut thdd_v
        };
        for (t, a) in thdd.iter_mut().zip(qdd.iter()) {
            acc += a;
            *t = acc;
        }
        // D_θ = ∂(M_θ θ̈ + b_θ)/∂θ with θ̈ held, D_θ̇ = ∂b_θ/∂θ̇.
        for i in 0..n {
            let mut diag = -self.g() * self.gc[i] * ws.sin_m[i];
            for (k, &thdd_k) in thdd.iter().enumerate() {
                if k == i {
                    ws.d_thetad[(i, k)] = 0.0;
                    continue;
                }
                let hik = self.h[i * n + k];
                let (s_ik, c_ik) = ws.pair(i, k);
                let w2 = ws.thetad[k] * ws.thetad[k];
                ws.d_theta[(i, k)] = hik * (s_ik * thdd_k - c_ik * w2);
                diag += hik * (-s_ik * thdd_k + c_ik * w2);
                ws.d_thetad[(i, k)] = 2.0 * hik * s_ik * ws.thetad[k];
            }
            ws.d_theta[(i, i)] = diag;
        }
        // Right-multiply by S (suffix sums over columns) so derivatives are w.r.t. q, q̇.
        for d in [&mut ws.d_theta, &mut ws.d_thetad] {
            for i in 0..n {
                for k in (0..n - 1).rev() {
                    d[(i, k)] += d[(i, k + 1)];
                }
            }
        }
        if self.has_friction {
            // ∂b/∂q̇ gains −S⁻ᵀ diag(∂f/∂q̇) (friction enters the right-hand side as +S⁻ᵀ f).
            let mut f = vec![0.0; n];
            let mut df = vec![0.0; n];
            self.joint_friction(qd, &mut f, Some(&mut df));
            for (j, dfj) in df.iter().enumerate() {
                ws.d_thetad[(j, j)] -= dfj;
                if j > 0 {
                    ws.d_thetad[(j - 1, j)] += dfj;
                }
            }
        }
        // B columns before factorising: S⁻ᵀ e_j = e_j − e_{j−1} for actuated joint j.
        ws.bmat.fill(0.0);
        for (m, &j) in self.actuated_joints().iter().enumerate() {
            ws.bmat[(j, m)] = 1.0;
            if j > 0 {
                ws.bmat[(j - 1, m)] = -1.0;
            }
        }
        self.fill_mass_theta(ws);
        let m = std::mem::replace(&mut ws.m, DMatrix::zeros(0, 0));
        let chol = match Cholesky::<f64, Dyn>::new(m) {
            Some(c) => c,
            None => {
                ws.m = DMatrix::zeros(n, n);
                return Err(Error::SingularMassMatrix);
            }
        };
        chol.solve_mut(&mut ws.d_theta);
        chol.solve_mut(&mut ws.d_thetad);
        chol.solve_mut(&mut ws.bmat);
        ws.m = chol.unpack_dirty();
        a.fill(0.0);
        b.fill(0.0);
        for i in 0..n {
            a[(i, n + i)] = 1.0;
        }
        // Left-multiply by S⁻¹ (first differences of rows), with the minus sign for A.
        for i in 0..n {
            for k in 0..n {
                let prev = |d: &DMatrix<f64>| if i == 0 { 0.0 } else { d[(i - 1, k)] };
                a[(n + i, k)] = -(ws.d_theta[(i, k)] - prev(&ws.d_theta));
                a[(n + i, n + k)] = -(ws.d_thetad[(i, k)] - prev(&ws.d_thetad));
            }
            for m in 0..self.nu() {
                let prev = if i == 0 { 0.0 } else { ws.bmat[(i - 1, m)] };
                b[(n + i, m)] = ws.bmat[(i, m)] - prev;
            }
        }
        Ok(())
    }

    /// Allocating convenience form of [`Robot::linearize_into`].
    pub fn linearize(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
    ) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
        let n = self.n();
        let mut ws = Workspace::new(self);
        let mut a = DMatrix::zeros(2 * n, 2 * n);
        let mut b = DMatrix::zeros(2 * n, self.nu());
        self.linearize_into(q, qd, tau, &mut ws, &mut a, &mut b)?;
        Ok((a, b))
    }
}
