//! Exact continuous-time Jacobians of the forward dynamics, by differentiating the closed form.

use nalgebra::DMatrix;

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
        // One LDLᵀ of M_θ, then the 2n + nu right-hand sides: plain loops on the column-major
        // buffers (nalgebra's generic triangular solves took a third of an RK4-step Jacobian).
        if ldlt_in_place(ws.m.as_mut_slice(), n).is_none() {
            return Err(Error::SingularMassMatrix);
        }
        let nu = self.nu();
        let factor = ws.m.as_slice();
        ldlt_solve_cols(factor, n, ws.d_theta.as_mut_slice(), n);
        ldlt_solve_cols(factor, n, ws.d_thetad.as_mut_slice(), n);
        ldlt_solve_cols(factor, n, ws.bmat.as_mut_slice(), nu);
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

/// LDLᵀ of the symmetric positive definite `n×n` column-major `m` in place: the unit lower
/// factor below the diagonal, `D` on it (only the lower triangle is read). `None` if a pivot
/// is not positive (only with a non-finite state).
fn ldlt_in_place(m: &mut [f64], n: usize) -> Option<()> {
    for j in 0..n {
        let mut d = m[j * n + j];
        for k in 0..j {
            let l = m[k * n + j];
            d -= l * l * m[k * n + k];
        }
        if !(d.is_finite() && d > 0.0) {
            return None;
        }
        m[j * n + j] = d;
        for i in j + 1..n {
            let mut x = m[j * n + i];
            for k in 0..j {
                x -= m[k * n + i] * m[k * n + j] * m[k * n + k];
            }
            m[j * n + i] = x / d;
        }
    }
    Some(())
}

/// Solves `L D Lᵀ X = B` in place for the `cols` columns of the column-major `B` (n rows).
fn ldlt_solve_cols(f: &[f64], n: usize, b: &mut [f64], cols: usize) {
    macro_rules! fixed {
        ($($k:literal)*) => {
            match n {
                $($k => return ldlt_solve_cols_fixed::<$k>(f, b, cols),)*
                _ => {}
            }
        };
    }
    fixed!(2 3 4 5 6 7 8);
    for c in 0..cols {
        let x = &mut b[c * n..(c + 1) * n];
        for i in 0..n {
            let mut s = x[i];
            for k in 0..i {
                s -= f[k * n + i] * x[k];
            }
            x[i] = s;
        }
        for i in 0..n {
            x[i] /= f[i * n + i];
        }
        for i in (0..n).rev() {
            let mut s = x[i];
            for k in i + 1..n {
                s -= f[i * n + k] * x[k];
            }
            x[i] = s;
        }
    }
}

/// [`ldlt_solve_cols`] with the size known at compile time (unrolled, no bounds checks).
#[inline]
fn ldlt_solve_cols_fixed<const N: usize>(f: &[f64], b: &mut [f64], cols: usize) {
    let f = &f[..N * N];
    for x in b.chunks_exact_mut(N).take(cols) {
        let mut y = [0.0; N];
        y.copy_from_slice(x);
        for i in 0..N {
            for k in 0..i {
                y[i] -= f[k * N + i] * y[k];
            }
        }
        for i in 0..N {
            y[i] /= f[i * N + i];
        }
        for i in (0..N).rev() {
            for k in i + 1..N {
                y[i] -= f[i * N + k] * y[k];
            }
        }
        x.copy_from_slice(&y);
    }
}
