//! Condensing the MPC over the horizon, and the Clarabel workspace that solves it.
//!
//! The decision variables are the torque deviations from the plan, blocked:
//! `u_j = u_d,j + v_{b(j)}` (blocking the deviation, not the torque itself, so that `v = 0`
//! reproduces the plan's varying torque exactly). Prediction `x_j = x̄_j + δx_j` around a
//! nominal `x̄_j` with `δx₀ = 0` and `δx_{j+1} = Φ δx_j + B_d v_{b(j)} + c'_j`:
//!
//! - linear (the paper): `x̄_j = x*`, `c'_j = Γ f₀ + B_d (u_d,j − u*)`, tip `ȳ_j = tip(q*)`;
//! - nonlinear nominal: `x̄_j` the model's own RK4 prediction under the reference torques
//!   `u_d,j`, `c'_j = 0`, `ȳ_j = tip(q̄_j)`.
//!
//! Then `δx_j = G_j v + e_j` with the recursions `G_{j+1} = Φ G_j + B_d E_{b(j)}`,
//! `e_{j+1} = Φ e_j + c'_j`, and the cost
//!
//! ```text
//! Σ_j ‖x̄_j + δx_j − x_d,j‖²_Q + ‖ȳ_j + C δx_j − y_d,j‖²_W + Σ_j ‖u_j − u_d,j‖²_R
//!   = vᵀ H v + 2 gᵀ v + const,   H = Σ G_jᵀ (Q + CᵀWC) G_j + Σ E_{b(j)}ᵀ R E_{b(j)},
//! ```
//!
//! `C = [J_tip(q*), 0]`. The torque limits hold at every step of a block:
//! `max_j(−τ_max − u_d,j) ≤ v_b ≤ min_j(τ_max − u_d,j)`. Clarabel minimises `½ vᵀ P v + pᵀ v`
//! with `P = 2H`, `p = 2g`, subject to `[I; −I] v + s = [ub; −lb]`, `s ≥ 0`. The sparsity pattern
//! (dense upper triangle of `P`, the two identities) never changes, so the solver is built once
//! and only `P`, `p` and `b` are overwritten each step: no re-allocation, and the symbolic
//! factorisation of the KKT matrix is reused.
//!
//! With obstacles the variables gain one clearance slack (`super::clearance`) and the
//! constraints a fixed number of clearance rows, dense in `v`; `A` then changes values each step, never its
//! pattern. Without obstacles the problem is exactly the box-constrained one above.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettings, DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{DMatrix, DVector};

use crate::error::{Error, Result};
use crate::linear::small::{gemm_nn, gemm_tn_upper_acc, gemv_n, gemv_t_acc};

/// Builds `H` and `g` of the condensed QP; buffers sized once.
#[derive(Debug, Clone)]
pub(crate) struct Condenser {
    nx: usize,
    nu: usize,
    block_of: Vec<usize>,
    g_cur: DMatrix<f64>,
    g_next: DMatrix<f64>,
    t: DMatrix<f64>,
    e: DVector<f64>,
    e_next: DVector<f64>,
    qc: DMatrix<f64>,
    cw: DMatrix<f64>,
    /// `Cᵀ W C`: the tip cost alone (prediction steps past the plan's end).
    ctc: DMatrix<f64>,
    cmat: DMatrix<f64>,
    lin: DVector<f64>,
    r0: DVector<f64>,
    /// Half the Hessian (`P = 2H`), full symmetric.
    pub h: DMatrix<f64>,
    /// Half the linear term.
    pub g: DVector<f64>,
    /// Slot of each prediction step whose position response is kept (clearance rows).
    capture: Vec<Option<usize>>,
    /// Position responses `G_k^q` of the kept steps (per slot, n × nv column-major).
    pub gq: Vec<f64>,
    /// Position offsets `e_k^q` of the kept steps (per slot, n).
    pub eq: Vec<f64>,
}

/// Everything the condenser needs at one control step (borrowed, row-major buffers).
pub(crate) struct StepData<'a> {
    pub phi: &'a DMatrix<f64>,
    pub bd: &'a DMatrix<f64>,
    /// Affine terms `c'_j` of the deviation recursion, `N×nx`.
    pub c_prime: &'a [f64],
    /// Nominal states `x̄_j` at steps 1…N, `N×nx`.
    pub x_bar: &'a [f64],
    /// Nominal tips `ȳ_j` at steps 1…N, `N×2`.
    pub tip_bar: &'a [f64],
    /// Tip Jacobian at `q*`, 2×n row-major.
    pub jac: &'a [f64],
    /// Reference states at prediction steps 1…N, `N×nx`.
    pub xd: &'a [f64],
    /// Reference tips at steps 1…N, `N×2`.
    pub yd: &'a [f64],
    /// Prediction steps (from the first) that carry state and tip costs.
    pub active: usize,
    /// Whether the steps after `active` still carry the tip cost (the reference's tip rests
    /// on the bar at its end, see [`crate::control::Reference::tip_rests_at_end`]).
    pub hold_tip: bool,
    pub q: &'a DMatrix<f64>,
    pub w: &'a DMatrix<f64>,
    pub r: &'a DMatrix<f64>,
}

impl Condenser {
    /// Buffers for `nx` states, `nu` inputs in `blocks`; the position responses of the
    /// prediction steps `keep` (1-based) are kept for the clearance rows.
    pub fn new(nx: usize, nu: usize, blocks: &[usize], keep: &[usize]) -> Self {
        let mut block_of = Vec::new();
        for (b, &len) in blocks.iter().enumerate() {
            block_of.extend(std::iter::repeat(b).take(len));
        }
        let nv = blocks.len() * nu;
        let mut capture = vec![None; block_of.len()];
        for (slot, &k) in keep.iter().enumerate() {
            capture[k - 1] = Some(slot);
        }
        let n = nx / 2;
        Condenser {
            capture,
            gq: vec![0.0; keep.len() * n * nv],
            eq: vec![0.0; keep.len() * n],
            nx,
            nu,
            block_of,
            g_cur: DMatrix::zeros(nx, nv),
            g_next: DMatrix::zeros(nx, nv),
            t: DMatrix::zeros(nx, nv),
            e: DVector::zeros(nx),
            e_next: DVector::zeros(nx),
            qc: DMatrix::zeros(nx, nx),
            cw: DMatrix::zeros(nx, 2),
            ctc: DMatrix::zeros(nx, nx),
            cmat: DMatrix::zeros(2, nx),
            lin: DVector::zeros(nx),
            r0: DVector::zeros(nx),
            h: DMatrix::zeros(nv, nv),
            g: DVector::zeros(nv),
        }
    }

    /// Fills `h` and `g` for one step.
    pub fn build(&mut self, d: &StepData<'_>) {
        let (nx, nu) = (self.nx, self.nu);
        let n = nx / 2;
        let nv = self.h.nrows();
        self.cmat.fill(0.0);
        for c in 0..n {
            self.cmat[(0, c)] = d.jac[c];
            self.cmat[(1, c)] = d.jac[n + c];
        }
        // Qc = Q + Cᵀ W C, and CᵀW for the linear term.
        self.cw.gemm_tr(1.0, &self.cmat, d.w, 0.0);
        self.ctc.gemm(1.0, &self.cw, &self.cmat, 0.0);
        self.qc.copy_from(d.q);
        self.qc += &self.ctc;
        self.h.fill(0.0);
        self.g.fill(0.0);
        // Both buffers: columns of blocks not started yet must read as zero after any swap.
        self.g_cur.fill(0.0);
        self.g_next.fill(0.0);
        self.e.fill(0.0);
        let phi = d.phi.as_slice();
        let bd = d.bd.as_slice();
        for j in 0..self.block_of.len() {
            let b = self.block_of[j];
            let w = (b + 1) * nu;
            // G_{j+1} = Φ G_j + B_d E_b on the columns of blocks started so far (the first w
            // columns of a column-major nx×nv buffer are contiguous).
            {
                let gc = &self.g_cur.as_slice()[..nx * w];
                let gn = &mut self.g_next.as_mut_slice()[..nx * w];
                gemm_nn(nx, nx, w, phi, gc, 0.0, gn, nx);
                for (x, y) in gn[b * nu * nx..(b + 1) * nu * nx].iter_mut().zip(bd) {
                    *x += y;
                }
            }
            gemv_n(nx, nx, phi, self.e.as_slice(), self.e_next.as_mut_slice());
            for (e, c) in self.e_next.iter_mut().zip(&d.c_prime[j * nx..(j + 1) * nx]) {
                *e += c;
            }
            if j < d.active {
                self.add_state_cost(j, w, d, true);
            } else if d.hold_tip {
                self.add_state_cost(j, w, d, false);
            }
            if let Some(slot) = self.capture[j] {
                self.keep_positions(slot, n, nv);
            }
            // Input cost ‖u_j − u_d,j‖²_R = ‖v_b‖²_R.
            for r in 0..nu {
                for c in 0..nu {
                    self.h[(b * nu + r, b * nu + c)] += d.r[(r, c)];
                }
            }
            std::mem::swap(&mut self.g_cur, &mut self.g_next);
            std::mem::swap(&mut self.e, &mut self.e_next);
        }
        for j in 0..nv {
            for i in 0..j {
                self.h[(j, i)] = self.h[(i, j)];
            }
        }
    }

    /// Copies the position rows of `G_{j+1}` and `e_{j+1}` (in `g_next`, `e_next`) to `slot`.
    fn keep_positions(&mut self, slot: usize, n: usize, nv: usize) {
        let nx = self.nx;
        let g = self.g_next.as_slice();
        let out = &mut self.gq[slot * n * nv..(slot + 1) * n * nv];
        for c in 0..nv {
            out[c * n..(c + 1) * n].copy_from_slice(&g[c * nx..c * nx + n]);
        }
        self.eq[slot * n..(slot + 1) * n].copy_from_slice(&self.e_next.as_slice()[..n]);
    }

    /// Adds `‖x_j − x_d,j‖²_Q + ‖y_j − y_d,j‖²_W` of prediction step `j` (0-based, the state
    /// after `j + 1` steps, in `g_next`, `e_next`) on the first `w` columns; only the tip
    /// term without `joints`.
    fn add_state_cost(&mut self, j: usize, w: usize, d: &StepData<'_>, joints: bool) {
        let nx = self.nx;
        let n = nx / 2;
        let nv = self.h.nrows();
        let q = d.q.as_slice();
        // Residual offsets r0 = x̄ + e − x_d and s0 = ȳ + C e − y_d.
        let xd = &d.xd[j * nx..(j + 1) * nx];
        let xb = &d.x_bar[j * nx..(j + 1) * nx];
        for i in 0..nx {
            self.r0[i] = xb[i] + self.e_next[i] - xd[i];
        }
        let mut s0 = [0.0; 2];
        for (r, s) in s0.iter_mut().enumerate() {
            let mut acc = d.tip_bar[2 * j + r] - d.yd[2 * j + r];
            for c in 0..n {
                acc += self.cmat[(r, c)] * self.e_next[c];
            }
            *s = acc;
        }
        // lin = Q r0 + Cᵀ W s0.
        if joints {
            gemv_n(nx, nx, q, self.r0.as_slice(), self.lin.as_mut_slice());
        } else {
            self.lin.fill(0.0);
        }
        for i in 0..nx {
            self.lin[i] += self.cw[(i, 0)] * s0[0] + self.cw[(i, 1)] * s0[1];
        }
        {
            let gn = &self.g_next.as_slice()[..nx * w];
            let t = &mut self.t.as_mut_slice()[..nx * w];
            let hess = if joints { &self.qc } else { &self.ctc };
            gemm_nn(nx, nx, w, hess.as_slice(), gn, 0.0, t, nx);
            gemm_tn_upper_acc(nx, w, gn, t, self.h.as_mut_slice(), nv);
            gemv_t_acc(nx, w, gn, self.lin.as_slice(), self.g.as_mut_slice());
        }
    }
}

/// Solver options exposed to users.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpSettings {
    /// Clarabel's gap and feasibility tolerances (absolute and relative).
    pub tol: f64,
    /// Interior-point iteration cap; beyond it the step falls back.
    pub max_iter: u32,
}

impl Default for QpSettings {
    fn default() -> Self {
        QpSettings {
            tol: 1e-7,
            max_iter: 50,
        }
    }
}

fn clarabel_settings(s: &QpSettings) -> Result<DefaultSettings<f64>> {
    DefaultSettingsBuilder::default()
        .verbose(false)
        // Data updates require presolve off; equilibration computed once on placeholder data
        // would be meaningless, and the condensed problem is well scaled without it.
        .presolve_enable(false)
        .equilibrate_enable(false)
        .direct_solve_method("qdldl".to_string())
        .tol_gap_abs(s.tol)
        .tol_gap_rel(s.tol)
        .tol_feas(s.tol)
        .tol_ktratio(s.tol.sqrt().min(1e-4))
        .max_iter(s.max_iter)
        // Termination is decided on the true residuals anyway; refinement of each KKT solve
        // cost a third of the QP time here without changing iteration counts.
        .iterative_refinement_enable(false)
        .build()
        .map_err(|e| Error::param("solver settings", e.to_string()))
}

/// Outcome of one QP solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpInfo {
    /// Clarabel's status.
    pub status: SolverStatus,
    /// Interior-point iterations.
    pub iterations: u32,
}

impl QpInfo {
    /// `Solved` or `AlmostSolved` with a finite solution.
    pub fn ok(&self) -> bool {
        matches!(
            self.status,
            SolverStatus::Solved | SolverStatus::AlmostSolved
        )
    }
}

/// Scale of the clearance slack variable: Clarabel sees `s = SLACK_COST / slack_weight · s̃`
/// and the cost `SLACK_COST · s̃`, so that the linear cost stays of the order of the Hessian's
/// entries whatever `slack_weight` is (with the cost `1e7·s` in metres Clarabel declared
/// problems with active rows dual infeasible after one iteration).
const SLACK_COST: f64 = 10.0;

/// The QP `min ½xᵀPx + pᵀx` over `x = [v; s̃]` (nv torque deviations and, with clearance rows,
/// one slack shared by all rows) subject to `lb ≤ v ≤ ub`, `−a_r·v − σ s̃ ≤ b_r` for each row
/// and `s̃ ≥ 0`, in a persistent Clarabel solver. Without rows it is the box-constrained QP in
/// `v` alone.
pub(crate) struct ClarabelQp {
    nv: usize,
    rows: usize,
    sigma: f64,
    solver: DefaultSolver<f64>,
    p_nz: Vec<f64>,
    p_lin: Vec<f64>,
    a_nz: Vec<f64>,
    b: Vec<f64>,
}

impl std::fmt::Debug for ClarabelQp {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ClarabelQp")
            .field("nv", &self.nv)
            .field("rows", &self.rows)
            .finish()
    }
}

impl ClarabelQp {
    /// `nv` variables in a box, plus `rows` clearance rows sharing one slack that costs
    /// `slack_weight` per metre.
    pub fn new(
        nv: usize,
        rows: usize,
        slack_weight: f64,
        limits: &[f64],
        settings: &QpSettings,
    ) -> Result<Self> {
        // Dense upper triangle of the v block, column by column; the slack column is empty.
        let ns = usize::from(rows > 0);
        let nx = nv + ns;
        let mut colptr = Vec::with_capacity(nx + 1);
        let mut rowval = Vec::with_capacity(nv * (nv + 1) / 2);
        colptr.push(0);
        for j in 0..nv {
            rowval.extend(0..=j);
            colptr.push(rowval.len());
        }
        if ns == 1 {
            colptr.push(rowval.len());
        }
        let nz: Vec<f64> = (0..nv)
            .flat_map(|j| (0..=j).map(move |i| if i == j { 1.0 } else { 0.0 }))
            .collect();
        let p = CscMatrix::new(nx, nx, colptr, rowval, nz.clone());
        // Rows: [I; −I] on v; then −a (dense, rows × nv) and −σ on s̃; then −s̃ ≤ 0.
        let sigma = SLACK_COST / slack_weight;
        let mut acol = Vec::with_capacity(nx + 1);
        let mut arow = Vec::with_capacity((2 + rows) * nv + rows + 1);
        let mut aval = Vec::with_capacity((2 + rows) * nv + rows + 1);
        acol.push(0);
        for j in 0..nv {
            arow.push(j);
            aval.push(1.0);
            arow.push(nv + j);
            aval.push(-1.0);
            for r in 0..rows {
                arow.push(2 * nv + r);
                aval.push(0.0);
            }
            acol.push(arow.len());
        }
        if ns == 1 {
            for r in 0..rows {
                arow.push(2 * nv + r);
                aval.push(-sigma);
            }
            arow.push(2 * nv + rows);
            aval.push(-1.0);
            acol.push(arow.len());
        }
        let m = 2 * nv + rows + ns;
        let a = CscMatrix::new(m, nx, acol, arow, aval.clone());
        // Variable j is input j mod nu of its block.
        let mut b: Vec<f64> = (0..2 * nv)
            .map(|j| limits[(j % nv) % limits.len()])
            .collect();
        b.extend(std::iter::repeat(1.0).take(rows));
        b.extend(std::iter::repeat(0.0).take(ns));
        let cones = [SupportedConeT::NonnegativeConeT(m)];
        let mut q = vec![0.0; nv];
        q.extend(std::iter::repeat(SLACK_COST).take(ns));
        let solver = DefaultSolver::new(&p, &q, &a, &b, &cones, clarabel_settings(settings)?)
            .map_err(|e| Error::Solver {
                status: format!("Clarabel setup: {e}"),
            })?;
        Ok(ClarabelQp {
            nv,
            rows,
            sigma,
            solver,
            p_nz: nz,
            p_lin: q,
            a_nz: aval,
            b,
        })
    }

    /// The shared clearance slack of the last solution, m (0 without rows).
    pub fn slack(&self) -> f64 {
        if self.rows == 0 {
            0.0
        } else {
            self.sigma * self.solver.solution.x[self.nv]
        }
    }

    /// Solves with `P = 2h`, `p = 2g` (upper triangle of `h` used), `lb ≤ v ≤ ub` and the
    /// clearance rows `b_r + a_r·v ≥ −s` (`a`: rows × nv row-major, `b`: rows; empty without
    /// rows). The solution `[v; s̃]` is in [`ClarabelQp::x`] (the slack in metres:
    /// [`ClarabelQp::slack`]), the duals of `[I; −I] v ≤ [ub; −lb]` (then of the rows, then of
    /// `s̃ ≥ 0`) in [`ClarabelQp::z`].
    pub fn solve(
        &mut self,
        h: &DMatrix<f64>,
        g: &DVector<f64>,
        lb: &[f64],
        ub: &[f64],
        a: &[f64],
        b: &[f64],
    ) -> QpInfo {
        let (nv, rows) = (self.nv, self.rows);
        for j in 0..nv {
            self.b[j] = ub[j];
            self.b[nv + j] = -lb[j];
        }
        let mut k = 0;
        for j in 0..nv {
            for i in 0..=j {
                self.p_nz[k] = 2.0 * h[(i, j)];
                k += 1;
            }
            self.p_lin[j] = 2.0 * g[j];
        }
        if rows > 0 {
            // Each row scaled to unit norm in v (an equivalent constraint): the raw coefficients
            // are ~1e-5 m per N·m and made Clarabel stall (InsufficientProgress, 30–50
            // iterations) once a row was nearly tight.
            let slack_col = nv * (2 + rows);
            for r in 0..rows {
                let ar = &a[r * nv..(r + 1) * nv];
                let norm = ar.iter().map(|x| x * x).sum::<f64>().sqrt();
                let scale = if norm > 0.0 { 1.0 / norm } else { 1.0 };
                self.b[2 * nv + r] = scale * b[r];
                for (j, x) in ar.iter().enumerate() {
                    self.a_nz[j * (2 + rows) + 2 + r] = -scale * x;
                }
                self.a_nz[slack_col + r] = -scale * self.sigma;
            }
        }
        let fail = |s| QpInfo {
            status: s,
            iterations: 0,
        };
        if !self
            .p_nz
            .iter()
            .chain(&self.p_lin)
            .chain(&self.b)
            .chain(&self.a_nz)
            .all(|x| x.is_finite())
        {
            return fail(SolverStatus::NumericalError);
        }
        if self.solver.update_P(&self.p_nz).is_err()
            || self.solver.update_q(&self.p_lin).is_err()
            || self.solver.update_b(&self.b).is_err()
            || (rows > 0 && self.solver.update_A(&self.a_nz).is_err())
        {
            return fail(SolverStatus::NumericalError);
        }
        self.solver.solve();
        let sol = &self.solver.solution;
        let mut status = sol.status;
        if !sol.x.iter().all(|x| x.is_finite()) {
            status = SolverStatus::NumericalError;
        }
        QpInfo {
            status,
            iterations: sol.iterations,
        }
    }

    /// Primal solution of the last solve.
    pub fn x(&self) -> &[f64] {
        &self.solver.solution.x
    }
    /// Dual solution (one per constraint row, ≥ 0) of the last solve.
    pub fn z(&self) -> &[f64] {
        &self.solver.solution.z
    }
}
