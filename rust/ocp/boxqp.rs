//! The box-constrained QP of each stage of the backward pass,
//! `min ½ δuᵀ H δu + gᵀ δu  s.t.  lo ≤ δu ≤ hi`, by Tassa, Mansard & Todorov's projected Newton
//! method ("Control-limited differential dynamic programming", ICRA 2014; Crocoddyl's
//! `SolverBoxDDP`): Newton steps on the free set, an Armijo search along the projected path,
//! and the clamped set re-read each iteration. The factor of `H` on the final free set gives the
//! feedback gains (clamped rows get none).

/// Buffers and the result of one box-QP solve, for `m` variables.
#[derive(Debug, Clone)]
pub(crate) struct BoxQp {
    m: usize,
    /// Whether each variable is free at the solution.
    pub free: Vec<bool>,
    /// Indices of the free variables.
    pub idx: Vec<usize>,
    /// Cholesky factor (row-major, lower, `idx.len()` square) of `H` on the free set.
    pub chol: Vec<f64>,
    grad: Vec<f64>,
    search: Vec<f64>,
    trial: Vec<f64>,
    rhs: Vec<f64>,
}

/// The QP's Hessian is not positive definite on the free set.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NotPositiveDefinite;

impl BoxQp {
    pub(crate) fn new(m: usize) -> Self {
        BoxQp {
            m,
            free: vec![true; m],
            idx: Vec::with_capacity(m),
            chol: vec![0.0; m * m],
            grad: vec![0.0; m],
            search: vec![0.0; m],
            trial: vec![0.0; m],
            rhs: vec![0.0; m],
        }
    }

    fn value(&self, h: &[f64], g: &[f64], x: &[f64]) -> f64 {
        let m = self.m;
        let mut v = 0.0;
        for i in 0..m {
            let mut hx = 0.0;
            for j in 0..m {
                hx += h[i * m + j] * x[j];
            }
            v += x[i] * (g[i] + 0.5 * hx);
        }
        v
    }

    /// Cholesky of `H` restricted to `idx` into `chol`.
    fn factor(&mut self, h: &[f64]) -> Result<(), NotPositiveDefinite> {
        let m = self.m;
        let f = self.idx.len();
        for a in 0..f {
            for b in 0..=a {
                let mut s = h[self.idx[a] * m + self.idx[b]];
                for k in 0..b {
                    s -= self.chol[a * f + k] * self.chol[b * f + k];
                }
                if a == b {
                    if !(s > 0.0 && s.is_finite()) {
                        return Err(NotPositiveDefinite);
                    }
                    self.chol[a * f + a] = s.sqrt();
                } else {
                    self.chol[a * f + b] = s / self.chol[b * f + b];
                }
            }
        }
        Ok(())
    }

    /// Solves `H_ff y = r` in place (`r` has `idx.len()` entries) with the stored factor.
    pub(crate) fn solve_free(&self, r: &mut [f64]) {
        let f = self.idx.len();
        for a in 0..f {
            let row = &self.chol[a * f..a * f + a];
            let s: f64 = r[a] - row.iter().zip(&r[..a]).map(|(l, x)| l * x).sum::<f64>();
            r[a] = s / self.chol[a * f + a];
        }
        for a in (0..f).rev() {
            let mut s = r[a];
            for (k, rk) in r.iter().enumerate().take(f).skip(a + 1) {
                s -= self.chol[k * f + a] * rk;
            }
            r[a] = s / self.chol[a * f + a];
        }
    }

    /// Solves the QP for `x` (m), warm-started from its value; `h` row-major m×m.
    pub(crate) fn solve(
        &mut self,
        h: &[f64],
        g: &[f64],
        lo: &[f64],
        hi: &[f64],
        x: &mut [f64],
    ) -> Result<(), NotPositiveDefinite> {
        let m = self.m;
        for i in 0..m {
            x[i] = x[i].clamp(lo[i], hi[i]);
        }
        let mut factored_for: Option<Vec<bool>> = None;
        let mut value = self.value(h, g, x);
        for _ in 0..100 {
            for i in 0..m {
                let mut s = g[i];
                for j in 0..m {
                    s += h[i * m + j] * x[j];
                }
                self.grad[i] = s;
                let clamped = (x[i] <= lo[i] && s > 0.0) || (x[i] >= hi[i] && s < 0.0);
                self.free[i] = !clamped;
            }
            self.idx.clear();
            self.idx.extend((0..m).filter(|&i| self.free[i]));
            if self.idx.is_empty() {
                return Ok(());
            }
            if factored_for.as_deref() != Some(&self.free[..]) {
                self.factor(h)?;
                factored_for = Some(self.free.clone());
            }
            let gnorm: f64 = self.idx.iter().map(|&i| self.grad[i].abs()).sum();
            if gnorm < 1e-12 * (1.0 + value.abs()) {
                return Ok(());
            }
            let f = self.idx.len();
            for (a, &i) in self.idx.iter().enumerate() {
                self.rhs[a] = -self.grad[i];
            }
            let mut r = std::mem::take(&mut self.rhs);
            self.solve_free(&mut r[..f]);
            self.search.fill(0.0);
            for (a, &i) in self.idx.iter().enumerate() {
                self.search[i] = r[a];
            }
            self.rhs = r;
            let sdotg: f64 = (0..m).map(|i| self.search[i] * self.grad[i]).sum();
            if sdotg >= -1e-14 * (1.0 + value.abs()) {
                return Ok(());
            }
            let mut step = 1.0;
            let mut accepted = false;
            while step > 1e-10 {
                for i in 0..m {
                    self.trial[i] = (x[i] + step * self.search[i]).clamp(lo[i], hi[i]);
                }
                let v = self.value(h, g, &self.trial);
                if (v - value) / (step * sdotg) > 0.1 {
                    x.copy_from_slice(&self.trial);
                    value = v;
                    accepted = true;
                    break;
                }
                step *= 0.6;
            }
            if !accepted {
                return Ok(());
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_qp_clamps_and_solves_the_free_part() {
        // min ½ xᵀ H x + gᵀ x, H = [[2, 0.5], [0.5, 1]], g = (−4, 1): unconstrained optimum
        // H⁻¹(4, −1) = (4.5, −4)/1.75; with x₀ ≤ 1 the first clamps and x₁ = −(1 + 0.5)/1.
        let h = [2.0, 0.5, 0.5, 1.0];
        let g = [-4.0, 1.0];
        let mut qp = BoxQp::new(2);
        let mut x = [0.0, 0.0];
        qp.solve(&h, &g, &[-10.0, -10.0], &[1.0, 10.0], &mut x)
            .unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-12 && (x[1] + 1.5).abs() < 1e-10,
            "{x:?}"
        );
        assert_eq!(qp.free, vec![false, true]);
        let mut x = [0.0, 0.0];
        qp.solve(&h, &g, &[-10.0, -10.0], &[10.0, 10.0], &mut x)
            .unwrap();
        assert!((x[0] - 4.5 / 1.75).abs() < 1e-10 && (x[1] + 4.0 / 1.75).abs() < 1e-10);
        assert_eq!(qp.free, vec![true, true]);
    }
}
