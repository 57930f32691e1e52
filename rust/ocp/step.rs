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
    /// `∂X_i/∂h`, `∂k_i/∂h` (the step as a decision variable of a free swing time).
    ph: DMatrix<f64>,
    kh: DMatrix<f64>,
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
            ph: DMatrix::zeros(nx, 1),
            kh: DMatrix::zeros(nx, 1),
            xt: vec![0.0; nx],
            k: vec![0.0; nx],
        }
    }

    /// `F_x` (2n×2n), `F_u` (2n×nu) and `F_h = ∂x_{k+1}/∂h` (2n) of the RK4 step of `h` from
    /// `x` (2n) under `u` (nu), and the end state into `x_next` (2n). Lengths are the
    /// caller's to check. `∂X_i/∂h = c_i (k_{i−1} + h ∂k_{i−1}/∂h)`, `∂k_i/∂h = A_i ∂X_i/∂h`,
    /// `F_h = Σ w_i (k_i + h ∂k_i/∂h)/6`.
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
        fh: &mut [f64],
    ) -> Result<()> {
        let n = self.n;
        fx.fill_with_identity();
        fu.fill(0.0);
        fh.fill(0.0);
        self.ph.fill(0.0);
        self.px.fill_with_identity();
        self.pu.fill(0.0);
        self.k.fill(0.0);
        x_next.copy_from_slice(x);
        for i in 0..4 {
            let c = C[i] * h;
            for ((xt, xj), kj) in self.xt.iter_mut().zip(x).zip(&self.k) {
                *xt = xj + c * kj;
            }
            let (q, qd) = self.xt.split_at(n);
            let (kq, kv) = self.k.split_at_mut(n);
            robot.linearize_qdd_into(q, qd, u, &mut self.ws, &mut self.a, &mut self.b, kv)?;
            kq.copy_from_slice(qd);
            for (xn, kj) in x_next.iter_mut().zip(&self.k) {
                *xn += h / 6.0 * W[i] * kj;
            }
            // k_x = A p_x, k_u = A p_u + B, using A's [[0, I], [·, ·]] rows.
            lower_times(n, &self.a, &self.px, &mut self.kx);
            lower_times(n, &self.a, &self.pu, &mut self.ku);
            lower_times(n, &self.a, &self.ph, &mut self.kh);
            self.ku += &self.b;
            for ((f, kj), khj) in fh.iter_mut().zip(&self.k).zip(self.kh.iter()) {
                *f += W[i] / 6.0 * (kj + h * khj);
            }
            let wt = h / 6.0 * W[i];
            add_scaled(fx, wt, &self.kx);
            add_scaled(fu, wt, &self.ku);
            if i < 3 {
                let c_next = C[i + 1] * h;
                self.px.fill_with_identity();
                add_scaled(&mut self.px, c_next, &self.kx);
                self.pu.copy_from(&self.ku);
                self.pu *= c_next;
                for ((ph, kj), khj) in self.ph.iter_mut().zip(&self.k).zip(self.kh.iter()) {
                    *ph = C[i + 1] * (kj + h * khj);
                }
            }
        }
        Ok(())
    }
}

/// `out = A m` for `A = [[0, I], [A_q, A_v]]` (2n×2n) and `m` (2n×c), on the column-major
/// buffers.
fn lower_times(n: usize, a: &DMatrix<f64>, m: &DMatrix<f64>, out: &mut DMatrix<f64>) {
    macro_rules! fixed {
        ($($k:literal)*) => {
            match n {
                $($k => return lower_times_fixed::<$k>(a.as_slice(), m.as_slice(), out.as_mut_slice()),)*
                _ => {}
            }
        };
    }
    fixed!(2 3 4 5 6 7 8);
    let nx = 2 * n;
    let c = m.ncols();
    let (a, m, out) = (a.as_slice(), m.as_slice(), out.as_mut_slice());
    for j in 0..c {
        let mj = &m[j * nx..(j + 1) * nx];
        let oj = &mut out[j * nx..(j + 1) * nx];
        oj[..n].copy_from_slice(&mj[n..]);
        let (_, low) = oj.split_at_mut(n);
        low.fill(0.0);
        for (l, &ml) in mj.iter().enumerate() {
            if ml != 0.0 {
                let al = &a[l * nx + n..(l + 1) * nx];
                for (o, av) in low.iter_mut().zip(al) {
                    *o += av * ml;
                }
            }
        }
    }
}

/// `dst += a·src` (same shapes).
fn add_scaled(dst: &mut DMatrix<f64>, a: f64, src: &DMatrix<f64>) {
    for (d, s) in dst.as_mut_slice().iter_mut().zip(src.as_slice()) {
        *d += a * s;
    }
}

/// [`lower_times`] for `n = N` known at compile time; the lower block of `A` is gathered once
/// into a row-major array so the inner products run on the stack.
#[inline]
fn lower_times_fixed<const N: usize>(a: &[f64], m: &[f64], out: &mut [f64]) {
    // a is 2N×2N column-major: A[N + i, l] = a[l·2N + N + i].
    for (mj, oj) in m.chunks_exact(2 * N).zip(out.chunks_exact_mut(2 * N)) {
        let (top, bottom) = oj.split_at_mut(N);
        top.copy_from_slice(&mj[N..2 * N]);
        let mut acc = [0.0; N];
        for (l, &ml) in mj.iter().enumerate() {
            let al = &a[l * 2 * N + N..l * 2 * N + 2 * N];
            for i in 0..N {
                acc[i] += al[i] * ml;
            }
        }
        bottom.copy_from_slice(&acc);
    }
}
