//! The transcription's step `x_{k+1} = F(x_k, u_k)`: one classical RK4 step of `h` with the
//! torque held (the plant's [`crate::Rk4`]), and its exact Jacobians by the chain rule through
//! the four stages, each stage linearised analytically ([`Robot::linearize_into`]).
//!
//! With `k_i = f(X_i, u)`, `X_1 = x`, `X_2 = x + h/2·k_1`, `X_3 = x + h/2·k_2`, `X_4 = x + h·k_3`
//! and `A_i, B_i` the continuous Jacobians at `(X_i, u)`:
//!
//! ```text
//! ∂k_i/∂x = A_i (I + c_i ∂k_{i−1}/∂x),   ∂k_i/∂u = A_i c_i ∂k_{i−1}/∂u + B_i,   c = (0, h/2, h/2, h)
//! F_x = I + h/6 (∂k_1/∂x + 2 ∂k_2/∂x + 2 ∂k_3/∂x + ∂k_4/∂x),   F_u likewise.
//! ```
//!
//! `A_i = [[0, I], [A_q, A_v]]`, so `A_i M` copies `M`'s lower half into its upper half and
//! multiplies only the lower `n` rows.

use nalgebra::DMatrix;

use crate::dynamics::Workspace;
use crate::error::Result;
use crate::model::Robot;

/// Buffers of one step's derivatives, sized once for a robot.
#[derive(Debug, Clone)]
pub(crate) struct StepJacobian {
    n: usize,
    ws: Workspace,
    a: DMatrix<f64>,
    b: DMatrix<f64>,
    /// `∂X_i/∂x`, `∂X_i/∂u` of the current stage point.
    px: DMatrix<f64>,
    pu: DMatrix<f64>,
    /// `∂k_i/∂x`, `∂k_i/∂u`.
    kx: DMatrix<f64>,
    ku: DMatrix<f64>,
    xt: Vec<f64>,
    k: Vec<f64>,
}

const C: [f64; 4] = [0.0, 0.5, 0.5, 1.0];
const W: [f64; 4] = [1.0, 2.0, 2.0, 1.0];

impl StepJacobian {
    pub(crate) fn new(robot: &Robot) -> Self {
        let n = robot.n();
        let nu = robot.nu();
        let nx = 2 * n;
        StepJacobian {
            n,
            ws: Workspace::new(robot),
            a: DMatrix::zeros(nx, nx),
            b: DMatrix::zeros(nx, nu),
            px: DMatrix::zeros(nx, nx),
            pu: DMatrix::zeros(nx, nu),
            kx: DMatrix::zeros(nx, nx),
            ku: DMatrix::zeros(nx, nu),
            xt: vec![0.0; nx],
            k: vec![0.0; nx],
        }
    }

    /// `F_x` (2n×2n) and `F_u` (2n×nu) of the RK4 step of `h` from `x` (2n) under `u` (nu),
    /// and the end state into `x_next` (2n). Lengths are the caller's to check.
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn run(
        &mut self,
        robot: &Robot,
        x: &[f64],
        u: &[f64],
        h: f64,
        x_next: &mut [f64],
        fx: &mut DMatrix<f64>,
        fu: &mut DMatrix<f64>,
    ) -> Result<()> {
        let n = self.n;
        let nx = 2 * n;
        fx.fill_with_identity();
        fu.fill(0.0);
        self.px.fill_with_identity();
        self.pu.fill(0.0);
        self.k.fill(0.0);
        x_next.copy_from_slice(x);
        for i in 0..4 {
            let c = C[i] * h;
            for j in 0..nx {
                self.xt[j] = x[j] + c * self.k[j];
            }
            let (q, qd) = self.xt.split_at(n);
            let (kq, kv) = self.k.split_at_mut(n);
            robot.linearize_qdd_into(q, qd, u, &mut self.ws, &mut self.a, &mut self.b, kv)?;
            kq.copy_from_slice(qd);
            for j in 0..nx {
                x_next[j] += h / 6.0 * W[i] * self.k[j];
            }
            // k_x = A p_x, k_u = A p_u + B, using A's [[0, I], [·, ·]] rows.
            lower_times(n, &self.a, &self.px, &mut self.kx);
            lower_times(n, &self.a, &self.pu, &mut self.ku);
            self.ku += &self.b;
            let wt = h / 6.0 * W[i];
            add_scaled(fx, wt, &self.kx);
            add_scaled(fu, wt, &self.ku);
            if i < 3 {
                let c_next = C[i + 1] * h;
                self.px.fill_with_identity();
                add_scaled(&mut self.px, c_next, &self.kx);
                self.pu.copy_from(&self.ku);
                self.pu *= c_next;
            }
        }
        Ok(())
    }
}

/// `out = A m` for `A = [[0, I], [A_q, A_v]]` (2n×2n) and `m` (2n×c).
fn lower_times(n: usize, a: &DMatrix<f64>, m: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    let c = m.ncols();
    for j in 0..c {
        for i in 0..n {
            out[(i, j)] = m[(n + i, j)];
        }
        for i in 0..n {
            let mut s = 0.0;
            for l in 0..2 * n {
                s += a[(n + i, l)] * m[(l, j)];
            }
            out[(n + i, j)] = s;
        }
    }
}

/// `dst += a·src` (same shapes).
fn add_scaled(dst: &mut DMatrix<f64>, a: f64, src: &DMatrix<f64>) {
    for (d, s) in dst.as_mut_slice().iter_mut().zip(src.as_slice()) {
        *d += a * s;
    }
}
