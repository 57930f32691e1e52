//! Rigid-body dynamics of the planar chain, closed form in O(n²) (positions, Jacobians and
//! point forces: [`crate::kinematics`]).
//!
//! The generalised coordinates are the paper's: `q1` absolute, `q2…qn` relative. Internally
//! everything is computed in absolute link angles `θ = S q` (`S` lower-triangular ones), where the
//! mass matrix has the compact form `M_θ[i][j] = h_ij cos(θ_i − θ_j)` and the velocity product
//! terms are `Σ_j h_ij sin(θ_i − θ_j) θ̇_j²`; the results are mapped back with `M = Sᵀ M_θ S`,
//! `b = Sᵀ b_θ`. Solving in θ avoids forming `Sᵀ M_θ S` on the hot path. The analytic
//! Jacobians of `ẋ = f(x, u)` are in `linearize.rs`.

use nalgebra::{Cholesky, DMatrix, DVector, Dyn, SMatrix, SVector};

use crate::error::{check_len, Error, Result};
use crate::model::Robot;

mod linearize;
mod regressor;

pub use regressor::{JOINT_PARAMETERS, LINK_PARAMETERS};

/// Longest chain with the fixed-size (stack-allocated, unrolled) forward-dynamics path.
pub(crate) const MAX_FIXED: usize = 8;

/// Scratch space for one robot (Pinocchio's "data"): reuse it and the hot paths never allocate.
#[derive(Debug, Clone)]
pub struct Workspace {
    n: usize,
    /// Bone angles' cosines and sines (ψ).
    cos: Vec<f64>,
    sin: Vec<f64>,
    /// First-moment angles' cosines and sines (χ; equal to the bone's for axial robots).
    cos_m: Vec<f64>,
    sin_m: Vec<f64>,
    thetad: Vec<f64>,
    /// Absolute-angle mass matrix, overwritten by each evaluation.
    m: DMatrix<f64>,
    rhs: DVector<f64>,
    d_theta: DMatrix<f64>,
    d_thetad: DMatrix<f64>,
    bmat: DMatrix<f64>,
}

impl Workspace {
    /// Scratch space sized for `robot`.
    pub fn new(robot: &Robot) -> Self {
        let n = robot.n();
        Workspace {
            n,
            cos: vec![0.0; n],
            sin: vec![0.0; n],
            cos_m: vec![0.0; n],
            sin_m: vec![0.0; n],
            thetad: vec![0.0; n],
            m: DMatrix::zeros(n, n),
            rhs: DVector::zeros(n),
            d_theta: DMatrix::zeros(n, n),
            d_thetad: DMatrix::zeros(n, n),
            bmat: DMatrix::zeros(n, robot.nu()),
        }
    }
}

impl Workspace {
    /// `(sin φ_ij, cos φ_ij)` of the phase between links `i ≠ j`: `ψ_i − χ_j` for `i < j`, and
    /// `χ_i − ψ_j` for `i > j`, so that `φ_ji = −φ_ij` (needs `angles` first).
    #[inline]
    fn pair(&self, i: usize, j: usize) -> (f64, f64) {
        if i < j {
            (
                self.sin[i] * self.cos_m[j] - self.cos[i] * self.sin_m[j],
                self.cos[i] * self.cos_m[j] + self.sin[i] * self.sin_m[j],
            )
        } else {
            (
                self.sin_m[i] * self.cos[j] - self.cos_m[i] * self.sin[j],
                self.cos_m[i] * self.cos[j] + self.sin_m[i] * self.sin[j],
            )
        }
    }
}

impl Robot {
    fn check_ws(&self, ws: &Workspace) -> Result<()> {
        if ws.n == self.n() {
            Ok(())
        } else {
            Err(Error::shape(
                "ws",
                format!("a Workspace for n = {}", self.n()),
                format!("one for n = {}", ws.n),
            ))
        }
    }

    /// Bone and first-moment angles' sines/cosines and absolute rates into the workspace.
    #[inline]
    fn angles(&self, q: &[f64], qd: Option<&[f64]>, ws: &mut Workspace) {
        let mut th = 0.0;
        let mut thd = 0.0;
        for i in 0..self.n() {
            th += q[i];
            let (s, c) = (th + self.bone_offset[i]).sin_cos();
            ws.sin[i] = s;
            ws.cos[i] = c;
            if self.axial {
                ws.sin_m[i] = s;
                ws.cos_m[i] = c;
            } else {
                (ws.sin_m[i], ws.cos_m[i]) = (th + self.moment_offset[i]).sin_cos();
            }
            if let Some(qd) = qd {
                thd += qd[i];
                ws.thetad[i] = thd;
            }
        }
    }

    /// Fills `ws.m` with `M_θ` (needs `angles` first).
    #[inline]
    fn fill_mass_theta(&self, ws: &mut Workspace) {
        let n = self.n();
        for i in 0..n {
            ws.m[(i, i)] = self.h[i * n + i];
            for j in i + 1..n {
                let (_, c) = ws.pair(i, j);
                let mut v = self.h[i * n + j] * c;
                if j == i + 1 && self.has_armature {
                    v += self.arm_off[i];
                }
                ws.m[(i, j)] = v;
                ws.m[(j, i)] = v;
            }
        }
    }

    /// `b_θ` (velocity products plus gravity) into `ws.rhs` (needs `angles` with rates).
    #[inline]
    fn bias_theta(&self, ws: &mut Workspace, with_velocity: bool) {
        let n = self.n();
        for i in 0..n {
            let mut b = self.g() * self.gc[i] * ws.cos_m[i];
            if with_velocity {
                for j in 0..n {
                    if j != i {
                        let (s_ij, _) = ws.pair(i, j);
                        b += self.h[i * n + j] * s_ij * ws.thetad[j] * ws.thetad[j];
                    }
                }
            }
            ws.rhs[i] = b;
        }
    }

    pub(crate) fn check_q(&self, q: &[f64]) -> Result<()> {
        check_len("q", q, self.n())
    }
    pub(crate) fn check_qd(&self, qd: &[f64]) -> Result<()> {
        check_len("qd", qd, self.n())
    }
    fn check_tau(&self, tau: &[f64]) -> Result<()> {
        check_len("tau", tau, self.nu())
    }

    /// Mass matrix `M(q)` in the paper's coordinates (n×n, symmetric positive definite), kg·m².
    pub fn mass_matrix(&self, q: &[f64]) -> Result<DMatrix<f64>> {
        self.check_q(q)?;
        let mut ws = Workspace::new(self);
        self.angles(q, None, &mut ws);
        self.fill_mass_theta(&mut ws);
        // M = Sᵀ M_θ S: suffix sums over rows and columns.
        let n = self.n();
        let mut m = ws.m.clone();
        for j in 0..n {
            for i in (0..n - 1).rev() {
                m[(i, j)] += m[(i + 1, j)];
            }
        }
        for i in 0..n {
            for j in (0..n - 1).rev() {
                m[(i, j)] += m[(i, j + 1)];
            }
        }
        // The two passes round differently above and below the diagonal: mirror the lower
        // triangle so that M is exactly symmetric.
        for j in 0..n {
            for i in j + 1..n {
                m[(j, i)] = m[(i, j)];
            }
        }
        Ok(m)
    }

    /// `C(q, qd)·qd + G(q)` (n), N·m.
    pub fn bias(&self, q: &[f64], qd: &[f64]) -> Result<DVector<f64>> {
        self.check_q(q)?;
        self.check_qd(qd)?;
        let mut ws = Workspace::new(self);
        self.angles(q, Some(qd), &mut ws);
        self.bias_theta(&mut ws, true);
        Ok(suffix_sum(&ws.rhs))
    }

    /// Gravity generalised force `G(q) = ∂V/∂q` (n), N·m.
    pub fn gravity(&self, q: &[f64]) -> Result<DVector<f64>> {
        self.check_q(q)?;
        let mut ws = Workspace::new(self);
        self.angles(q, None, &mut ws);
        self.bias_theta(&mut ws, false);
        Ok(suffix_sum(&ws.rhs))
    }

    /// Forward dynamics `q̈ = M⁻¹(Bτ + f_ext + f_friction(q̇) − C q̇ − G)` written into `qdd`,
    /// allocation-free (`f_friction`: [`Robot::with_joint_friction`], zero by default).
    ///
    /// `tau` holds the `nu` actuated torques in chain order (N·m); `f_ext`, if given, is an extra generalised
    /// force on all `n` coordinates (from pushes and contacts).
    pub fn forward_dynamics_into(
        &self,
        q: &[f64],
        qd: &[f64],
        tau: &[f64],
        f_ext: Option<&[f64]>,
        ws: &mut Workspace,
        qdd: &mut [f64],
    ) -> Result<()> {
        self.check_q(q)?;
        self.check_qd(qd)?;
        self.check_tau(tau)?;
        check_len("qdd", qdd, self.n())?;
        if let Some(f) = f_ext {
            check_len("f_ext", f, self.n())?;
        }
        self.check_ws(ws)?;
        let n = self.n();
        // Generalised input u = Bτ + f_ext mapped to θ-space: (S⁻ᵀ u)_i = u_i − u_{i+1}.
        macro_rules! fixed {
            ($($k:literal)*) => {
                match n {
                    $($k => {
                        let d = self.theta_input::<$k>(tau, f_ext);
                        return self.fd_fixed::<$k>(arr(q)?, arr(qd)?, &d, arr_mut(qdd)?);
                    })*
                    _ => {}
                }
            };
        }
        fixed!(2 3 4 5 6 7 8);
        debug_assert!(n > MAX_FIXED);
        self.angles(q, Some(qd), ws);
        self.fill_mass_theta(ws);
        self.bias_theta(ws, true);
        let mut fr = vec![0.0; if self.has_friction { n } else { 0 }];
        if self.has_friction {
            self.joint_friction(qd, &mut fr, None);
        }
        let mut u = vec![0.0; n];
        self.add_actuation(tau, &mut u);
        for i in 0..n {
            u[i] += f_ext.map_or(0.0, |f| f[i]) + if self.has_friction { fr[i] } else { 0.0 };
        }
        for i in 0..n {
            let u_next = if i + 1 < n { u[i + 1] } else { 0.0 };
            ws.rhs[i] = u[i] - u_next - ws.rhs[i];
        }
        self.solve_theta(ws)?;
        // q̈ = S⁻¹ θ̈: first differences.
        qdd[0] = ws.rhs[0];
        for (i, out) in qdd.iter_mut().enumerate().skip(1) {
            *out = ws.rhs[i] - ws.rhs[i - 1];
        }
        Ok(())
    }

    /// The hot path for chains of `N ≤ MAX_FIXED` links: everything on the stack in fixed-size nalgebra
    /// types, so the loops unroll, bounds checks vanish and the Cholesky factor is static.
    /// `d = S⁻ᵀ(Bτ + f_ext)` is the input in θ-space (constant over an RK4 step).
    #[inline]
    pub(crate) fn fd_fixed<const N: usize>(
        &self,
        q: &[f64; N],
        qd: &[f64; N],
        d: &[f64; N],
        qdd: &mut [f64; N],
    ) -> Result<()> {
        let h = &self.h[..N * N];
        let gc = &self.gc[..N];
        let g = self.g();
        let (mut s, mut c, mut w2) = ([0.0; N], [0.0; N], [0.0; N]);
        let (mut sm, mut cm) = ([0.0; N], [0.0; N]);
        let (mut th, mut thd) = (0.0, 0.0);
        for i in 0..N {
            th += q[i];
            thd += qd[i];
            (s[i], c[i]) = (th + self.bone_offset[i]).sin_cos();
            w2[i] = thd * thd;
        }
        if self.axial {
            (sm, cm) = (s, c);
        } else {
            let mut th = 0.0;
            for i in 0..N {
                th += q[i];
                (sm[i], cm[i]) = (th + self.moment_offset[i]).sin_cos();
            }
        }
        // Only the lower triangle: that is all the factorisation reads.
        let mut m = SMatrix::<f64, N, N>::zeros();
        let mut rhs = SVector::<f64, N>::zeros();
        for i in 0..N {
            m[(i, i)] = h[i * N + i];
            rhs[i] = d[i] - g * gc[i] * cm[i];
        }
        if self.has_armature {
            for i in 0..N - 1 {
                m[(i + 1, i)] = self.arm_off[i];
            }
        }
        if self.has_friction {
            // Joint friction, a generalised force in q, mapped to θ-space: S⁻ᵀ f.
            let mut f = [0.0; N];
            self.joint_friction(qd, &mut f, None);
            for i in 0..N {
                rhs[i] += f[i] - if i + 1 < N { f[i + 1] } else { 0.0 };
            }
        }
        // Each pair once, phase φ_ij = ψ_i − χ_j (i < j), and sin φ_ji = −sin φ_ij.
        for i in 0..N {
            for j in i + 1..N {
                let hij = h[i * N + j];
                m[(j, i)] += hij * (c[i] * cm[j] + s[i] * sm[j]);
                let hs = hij * (s[i] * cm[j] - c[i] * sm[j]);
                rhs[i] -= hs * w2[j];
                rhs[j] += hs * w2[i];
            }
        }
        ldlt_solve(&mut m, &mut rhs).ok_or(Error::SingularMassMatrix)?;
        qdd[0] = rhs[0];
        for i in 1..N {
            qdd[i] = rhs[i] - rhs[i - 1];
        }
        Ok(())
    }

    /// Solves `M_θ x = ws.rhs` in place, reusing the matrix storage (no allocation).
    fn solve_theta(&self, ws: &mut Workspace) -> Result<()> {
        let m = std::mem::replace(&mut ws.m, DMatrix::zeros(0, 0));
        match Cholesky::<f64, Dyn>::new(m) {
            Some(chol) => {
                chol.solve_mut(&mut ws.rhs);
                ws.m = chol.unpack_dirty();
                Ok(())
            }
            None => {
                ws.m = DMatrix::zeros(self.n(), self.n());
                Err(Error::SingularMassMatrix)
            }
        }
    }

    /// Allocating convenience form of [`Robot::forward_dynamics_into`], rad/s².
    pub fn forward_dynamics(&self, q: &[f64], qd: &[f64], tau: &[f64]) -> Result<DVector<f64>> {
        let mut ws = Workspace::new(self);
        let mut qdd = vec![0.0; self.n()];
        self.forward_dynamics_into(q, qd, tau, None, &mut ws, &mut qdd)?;
        Ok(DVector::from_vec(qdd))
    }

    /// Inverse dynamics `M q̈ + C q̇ + G − f_friction(q̇)` (n), N·m (the joint friction of
    /// [`Robot::with_joint_friction`] is overcome too). Entry 0 is the force the passive joint would
    /// need: it is zero exactly when `qdd` is reachable with the actuators alone.
    pub fn inverse_dynamics(&self, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<DVector<f64>> {
        self.check_q(q)?;
        self.check_qd(qd)?;
        check_len("qdd", qdd, self.n())?;
        let n = self.n();
        let mut ws = Workspace::new(self);
        self.angles(q, Some(qd), &mut ws);
        self.fill_mass_theta(&mut ws);
        self.bias_theta(&mut ws, true);
        let mut thdd = DVector::zeros(n);
        let mut acc = 0.0;
        for i in 0..n {
            acc += qdd[i];
            thdd[i] = acc;
        }
        let f_theta = &ws.m * thdd + &ws.rhs;
        let mut f = suffix_sum(&f_theta);
        if self.has_friction {
            let mut fr = vec![0.0; n];
            self.joint_friction(qd, &mut fr, None);
            for i in 0..n {
                f[i] -= fr[i];
            }
        }
        Ok(f)
    }

    /// Kinetic and potential energy (J); potential is zero at the grip height.
    pub fn energy(&self, q: &[f64], qd: &[f64]) -> Result<(f64, f64)> {
        self.check_q(q)?;
        self.check_qd(qd)?;
        let mut ws = Workspace::new(self);
        Ok(self.energy_ws(q, qd, &mut ws))
    }

    /// Allocation-free energy for loops, J. It cannot report errors: inputs of the wrong length
    /// or a workspace of another robot give `(NaN, NaN)` instead of a panic (use
    /// [`Robot::energy`] for a checked result).
    pub fn energy_ws(&self, q: &[f64], qd: &[f64], ws: &mut Workspace) -> (f64, f64) {
        let n = self.n();
        if q.len() != n || qd.len() != n || ws.n != n {
            return (f64::NAN, f64::NAN);
        }
        self.angles(q, Some(qd), ws);
        self.fill_mass_theta(ws);
        let mut kin = 0.0;
        let mut pot = 0.0;
        for i in 0..n {
            for j in 0..n {
                kin += 0.5 * ws.thetad[i] * ws.m[(i, j)] * ws.thetad[j];
            }
            pot += self.g() * self.gc[i] * ws.sin_m[i];
        }
        (kin, pot)
    }
}

/// `Sᵀ v`: suffix sums (maps θ-space forces to the paper's coordinates).
fn suffix_sum(v: &DVector<f64>) -> DVector<f64> {
    let mut out = v.clone();
    for i in (0..v.len() - 1).rev() {
        out[i] += out[i + 1];
    }
    out
}

/// Solves `M x = b` in place (`b ← x`) for a symmetric positive definite `M` of fixed size by an
/// LDLᵀ factorisation written into `M`'s strictly lower triangle (only the lower triangle is
/// read). `None` if a pivot is not positive (only with a non-finite state).
///
/// Why not nalgebra's `Cholesky`: for these tiny matrices its generic, view-based loops and the
/// per-row divisions of its triangular solves dominate the whole forward dynamics (4×4 factor +
/// solve: ≈ 73 ns vs ≈ 16 ns here, one division per pivot, no square roots). Chains with more
/// than [`MAX_FIXED`] links and the linearisation keep nalgebra's `Cholesky`.
#[inline]
pub(crate) fn ldlt_solve<const N: usize>(
    m: &mut SMatrix<f64, N, N>,
    b: &mut SVector<f64, N>,
) -> Option<()> {
    let mut dg = [0.0; N];
    let mut inv_d = [0.0; N];
    for j in 0..N {
        // v_k = L_jk d_k, then d_j = M_jj − Σ_k L_jk v_k and L_ij = (M_ij − Σ_k L_ik v_k) / d_j.
        let mut v = [0.0; N];
        let mut dj = m[(j, j)];
        for k in 0..j {
            v[k] = m[(j, k)] * dg[k];
            dj -= m[(j, k)] * v[k];
        }
        if !dj.is_finite() || dj <= 0.0 {
            return None;
        }
        dg[j] = dj;
        inv_d[j] = 1.0 / dj;
        for i in j + 1..N {
            let mut x = m[(i, j)];
            for k in 0..j {
                x -= m[(i, k)] * v[k];
            }
            m[(i, j)] = x * inv_d[j];
        }
    }
    for i in 0..N {
        for k in 0..i {
            b[i] -= m[(i, k)] * b[k];
        }
    }
    for i in 0..N {
        b[i] *= inv_d[i];
    }
    for i in (0..N).rev() {
        for k in i + 1..N {
            b[i] -= m[(k, i)] * b[k];
        }
    }
    Some(())
}

impl Robot {
    /// `S⁻ᵀ(Bτ + f_ext)` for the fixed-size path; lengths were checked by the caller.
    #[inline]
    pub(crate) fn theta_input<const N: usize>(
        &self,
        tau: &[f64],
        f_ext: Option<&[f64]>,
    ) -> [f64; N] {
        let mut u = [0.0; N];
        self.add_actuation(tau, &mut u);
        theta_of(u, f_ext)
    }
}

/// `S⁻ᵀ(u + f_ext)`.
#[inline]
fn theta_of<const N: usize>(mut u: [f64; N], f_ext: Option<&[f64]>) -> [f64; N] {
    if let Some(f) = f_ext {
        for (ui, fi) in u.iter_mut().zip(f) {
            *ui += fi;
        }
    }
    let mut d = [0.0; N];
    for i in 0..N {
        d[i] = u[i] - if i + 1 < N { u[i + 1] } else { 0.0 };
    }
    d
}

/// A checked slice → array view (the callers have validated the length already).
#[inline]
pub(crate) fn arr<const N: usize>(v: &[f64]) -> Result<&[f64; N]> {
    v.try_into()
        .map_err(|_| Error::shape("array", format!("({N},)"), format!("({},)", v.len())))
}

#[inline]
fn arr_mut<const N: usize>(v: &mut [f64]) -> Result<&mut [f64; N]> {
    let len = v.len();
    v.try_into()
        .map_err(|_| Error::shape("array", format!("({N},)"), format!("({len},)")))
}
