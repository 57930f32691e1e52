//! Discretisation of the affine model `δẋ = A δx + B δu + f₀` over one step `h` with the
//! input held (zero-order hold): `δx⁺ = Φ δx + Γ (B δu + f₀)`.

use nalgebra::DMatrix;

use super::small::gemm_nn;
use crate::error::{Error, Result};

/// How the continuous linearisation becomes a discrete prediction model (default: exact).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Discretization {
    /// The paper's forward Euler: `Φ = I + hA`, `Γ = hI`. First order; the prediction error
    /// grows with `h·‖A‖`.
    Euler,
    /// Exact zero-order hold of the linear model: `Φ = e^{Ah}`, `Γ = ∫₀ʰ e^{As} ds`, by a
    /// Taylor series with scaling and squaring (‖A‖h ≤ ½ per scaled step, terms down to
    /// 1e-18). Costs a handful of `2n×2n` products and allows longer prediction steps.
    #[default]
    Exact,
}

impl Discretization {
    /// Parses `"euler"` or `"exact"` (also `"zoh"`), ignoring case; else an error naming
    /// `discretization`.
    pub fn parse(s: &str) -> Result<Self> {
        match s.to_ascii_lowercase().as_str() {
            "euler" => Ok(Discretization::Euler),
            "exact" | "zoh" => Ok(Discretization::Exact),
            _ => Err(Error::param(
                "discretization",
                format!("must be \"exact\" or \"euler\", got {s:?}"),
            )),
        }
    }
    /// Name as parsed by [`Discretization::parse`].
    pub fn as_str(&self) -> &'static str {
        match self {
            Discretization::Euler => "euler",
            Discretization::Exact => "exact",
        }
    }
}

/// Reusable buffers for [`Discretizer::run`] (allocation-free after construction).
#[derive(Debug, Clone)]
pub struct Discretizer {
    /// `Φ` after `run`.
    pub phi: DMatrix<f64>,
    /// `Γ` after `run`.
    pub gamma: DMatrix<f64>,
    ah: DMatrix<f64>,
    term: DMatrix<f64>,
    tmp: DMatrix<f64>,
}

impl Discretizer {
    /// Buffers for an `nx`-dimensional state.
    pub fn new(nx: usize) -> Self {
        let z = || DMatrix::zeros(nx, nx);
        Discretizer {
            phi: z(),
            gamma: z(),
            ah: z(),
            term: z(),
            tmp: z(),
        }
    }

    /// Fills `phi` and `gamma` for the step `h` (s).
    pub fn run(&mut self, a: &DMatrix<f64>, h: f64, method: Discretization) {
        let nx = a.nrows();
        match method {
            Discretization::Euler => {
                self.phi.copy_from(a);
                self.phi *= h;
                self.gamma.fill(0.0);
                for i in 0..nx {
                    self.phi[(i, i)] += 1.0;
                    self.gamma[(i, i)] = h;
                }
            }
            Discretization::Exact => {
                // ‖A‖₁·h, halved until ≤ ½ (then 0.5^k/k! < 1e-18 by k ≈ 16).
                let norm = (0..nx)
                    .map(|j| a.column(j).iter().map(|x| x.abs()).sum::<f64>())
                    .fold(0.0, f64::max)
                    * h;
                let mut squarings = 0;
                let mut tau = h;
                if norm.is_finite() && norm > 0.5 {
                    squarings = (norm / 0.5).log2().ceil() as usize;
                    tau = h / (1u64 << squarings.min(60)) as f64;
                }
                self.ah.copy_from(a);
                self.ah *= tau;
                self.term.fill_with_identity();
                self.phi.fill_with_identity();
                self.gamma.fill_with_identity();
                for k in 1..40 {
                    gemm_nn(
                        nx,
                        nx,
                        nx,
                        self.term.as_slice(),
                        self.ah.as_slice(),
                        0.0,
                        self.tmp.as_mut_slice(),
                        nx,
                    );
                    self.tmp *= 1.0 / k as f64;
                    std::mem::swap(&mut self.term, &mut self.tmp);
                    self.phi += &self.term;
                    let c = 1.0 / (k + 1) as f64;
                    self.gamma.zip_apply(&self.term, |g, t| *g += c * t);
                    if self.term.amax() < 1e-18 {
                        break;
                    }
                }
                self.gamma *= tau;
                for _ in 0..squarings {
                    // Γ(2τ) = (I + Φ(τ)) Γ(τ), Φ(2τ) = Φ(τ)².
                    self.tmp.copy_from(&self.gamma);
                    let (p, g) = (self.phi.as_slice(), self.gamma.as_slice());
                    gemm_nn(nx, nx, nx, p, g, 1.0, self.tmp.as_mut_slice(), nx);
                    std::mem::swap(&mut self.gamma, &mut self.tmp);
                    let p = self.phi.as_slice();
                    gemm_nn(nx, nx, nx, p, p, 0.0, self.tmp.as_mut_slice(), nx);
                    std::mem::swap(&mut self.phi, &mut self.tmp);
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A harmonic oscillator with damping: Φ and Γ in closed form via a fine Euler sum.
    #[test]
    fn exact_matches_a_fine_reference_and_euler_is_first_order() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -400.0, -3.0]);
        let h = 0.02; // ‖A‖h = 8: exercises the squaring
        let mut d = Discretizer::new(2);
        d.run(&a, h, Discretization::Exact);
        // Reference: 2^16 Euler-midpoint sub-steps of the augmented system.
        let m = 1 << 16;
        let dt = h / m as f64;
        let mut phi = DMatrix::<f64>::identity(2, 2);
        let mut gam = DMatrix::<f64>::zeros(2, 2);
        let step = DMatrix::<f64>::identity(2, 2) + &a * dt + &a * &a * (dt * dt / 2.0);
        let gstep = DMatrix::<f64>::identity(2, 2) * dt + &a * (dt * dt / 2.0);
        for _ in 0..m {
            gam += &phi * &gstep;
            phi = &step * &phi;
        }
        assert!((&d.phi - &phi).amax() < 1e-6, "{} vs {}", d.phi, phi);
        assert!((&d.gamma - &gam).amax() < 1e-9, "{} vs {}", d.gamma, gam);
        // Γ satisfies A Γ = Φ − I exactly for the exact hold.
        let res = &a * &d.gamma - (&d.phi - DMatrix::identity(2, 2));
        assert!(res.amax() < 1e-10);
        let mut e = Discretizer::new(2);
        e.run(&a, 1e-4, Discretization::Euler);
        d.run(&a, 1e-4, Discretization::Exact);
        // Euler drops the h²A²/2 term: first order, and only that.
        let second = (&a * &a).amax() * 1e-8 / 2.0;
        let gap = (&e.phi - &d.phi).amax();
        assert!(
            gap > 0.9 * second && gap < 1.1 * second,
            "{gap} vs {second}"
        );
        assert_eq!(Discretization::parse("ZOH").unwrap(), Discretization::Exact);
        let e = Discretization::parse("rk4").unwrap_err();
        assert!(e.to_string().contains("discretization"), "{e}");
    }
}
