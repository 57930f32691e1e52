//! Box-FDDP inner solver and the augmented-Lagrangian outer loop (see the module docs).
//!
//! Over 600 lines, one concern: the solver's state and its passes (linearise, backward,
//! forward, the augmented-Lagrangian terms and multiplier updates) share one `Work`; split,
//! every pass would take it all as arguments.

use nalgebra::{DMatrix, DVector};

use super::boxqp::BoxQp;
use super::problem::{Solution, SolverSettings, Status, SwingProblem, SwingTime};
use super::step::StepJacobian;
use crate::collision::{capsule_disc, link_disc_gradient};
use crate::error::{check_finite, Error, Result};
use crate::integrate::Rk4;
use crate::linear::small::{gemm_nn, gemv_t_acc};
use crate::model::Robot;

/// Weight of the dynamics gaps `Σ‖d_k‖₁` in the line-search merit while the trajectory is not
/// yet dynamically feasible (a warm start from another transcription).
const GAP_WEIGHT: f64 = 1e3;
/// Backward-pass regularisation of `Q_uu` (added on failures, shrunk on successes).
const REG_MIN: f64 = 1e-9;
const REG_MAX: f64 = 1e9;
/// Line-search step sizes tried: 1, ½, …, 2^-LS_STEPS.
const LS_STEPS: i32 = 10;
/// DDP iterations of one inner solve at most.
const MAX_INNER: usize = 100;

/// The optimal-control solver of the swing. Reuse one across solves: its buffers are sized
/// for the last problem's dimensions and reused when they match (no allocation per iteration).
#[derive(Debug, Clone, Default)]
pub struct Solver {
    work: Option<Work>,
}

/// A link–obstacle pair that can touch (the obstacle is within the link's reach).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pair {
    link: usize,
    obstacle: usize,
}

#[derive(Debug, Clone)]
struct Work {
    n: usize,
    nu: usize,
    big_n: usize,
    pairs: Vec<Pair>,
    /// Constraints per knot: 4n bounds + pairs + the approach speed (last slot).
    m: usize,
    xs: Vec<f64>,
    us: Vec<f64>,
    xs_try: Vec<f64>,
    us_try: Vec<f64>,
    /// `d_k = F(x_k, u_k) − x_{k+1}` (N × 2n).
    gaps: Vec<f64>,
    feasible: bool,
    /// The step Jacobians `fx`, `fu`, `fh` are those of the current `xs`, `us`, `h`: a
    /// multiplier update or the warm start's dual estimate changes only the cost terms, so the
    /// next linearisation skips the RK4 chain rule (a third of a warm solve's work).
    dynamics_fresh: bool,
    fx: Vec<DMatrix<f64>>,
    fu: Vec<DMatrix<f64>>,
    /// `∂x_{k+1}/∂h` (N × 2n).
    fh: Vec<f64>,
    /// The step `h = T/N` (s) and, for a free swing time, its bounds `[T_min, T_max]/N`.
    h: f64,
    h_bounds: Option<(f64, f64)>,
    /// Free time: the trial step, the step of the last backward pass and the gains `K_h`
    /// (N × nu) of the torques on it.
    h_try: f64,
    dh: f64,
    kh: Vec<f64>,
    vh: f64,
    vhh: f64,
    vxh: DVector<f64>,
    wxh: DVector<f64>,
    quh: DVector<f64>,
    qxh: DVector<f64>,
    lx: Vec<DVector<f64>>,
    lxx: Vec<DMatrix<f64>>,
    kff: Vec<f64>,
    kfb: Vec<DMatrix<f64>>,
    /// Multipliers of the path inequalities (knots 1…N, m each) and the terminal equalities.
    lam: Vec<f64>,
    lam_eq: [f64; 4],
    vx: DVector<f64>,
    vxx: DMatrix<f64>,
    vxp: DVector<f64>,
    qx: DVector<f64>,
    qu: DVector<f64>,
    qxx: DMatrix<f64>,
    quu: DMatrix<f64>,
    qux: DMatrix<f64>,
    va: DMatrix<f64>,
    vb: DMatrix<f64>,
    tmp_u: DVector<f64>,
    tmp_ux: DMatrix<f64>,
    h_row: Vec<f64>,
    g_row: Vec<f64>,
    lo: Vec<f64>,
    hi: Vec<f64>,
    du: Vec<f64>,
    rhs: Vec<f64>,
    qp: BoxQp,
    rk4: Rk4,
    jac: StepJacobian,
    x_next: Vec<f64>,
    joints: Vec<[f64; 2]>,
    grad: Vec<f64>,
    term_jac: Vec<f64>,
    /// Approach: the tip terms' Jacobian (4 × 2n) and `∂|v|²/∂x` (2n) at a knot.
    app_jac: Vec<f64>,
    app_grad: Vec<f64>,
}

impl Work {
    fn new(robot: &Robot, big_n: usize, pairs: Vec<Pair>) -> Self {
        let (n, nu) = (robot.n(), robot.nu());
        let nx = 2 * n;
        let m = 4 * n + pairs.len() + 1;
        Work {
            n,
            nu,
            big_n,
            m,
            pairs,
            xs: vec![0.0; (big_n + 1) * nx],
            us: vec![0.0; big_n * nu],
            xs_try: vec![0.0; (big_n + 1) * nx],
            us_try: vec![0.0; big_n * nu],
            gaps: vec![0.0; big_n * nx],
            feasible: true,
            dynamics_fresh: false,
            fx: vec![DMatrix::zeros(nx, nx); big_n],
            fu: vec![DMatrix::zeros(nx, nu); big_n],
            fh: vec![0.0; big_n * nx],
            h: 0.0,
            h_bounds: None,
            h_try: 0.0,
            dh: 0.0,
            kh: vec![0.0; big_n * nu],
            vh: 0.0,
            vhh: 0.0,
            vxh: DVector::zeros(nx),
            wxh: DVector::zeros(nx),
            quh: DVector::zeros(nu),
            qxh: DVector::zeros(nx),
            lx: vec![DVector::zeros(nx); big_n + 1],
            lxx: vec![DMatrix::zeros(nx, nx); big_n + 1],
            kff: vec![0.0; big_n * nu],
            kfb: vec![DMatrix::zeros(nu, nx); big_n],
            lam: vec![0.0; big_n * m],
            lam_eq: [0.0; 4],
            vx: DVector::zeros(nx),
            vxx: DMatrix::zeros(nx, nx),
            vxp: DVector::zeros(nx),
            qx: DVector::zeros(nx),
            qu: DVector::zeros(nu),
            qxx: DMatrix::zeros(nx, nx),
            quu: DMatrix::zeros(nu, nu),
            qux: DMatrix::zeros(nu, nx),
            va: DMatrix::zeros(nx, nx),
            vb: DMatrix::zeros(nx, nu),
            tmp_u: DVector::zeros(nu),
            tmp_ux: DMatrix::zeros(nu, nx),
            h_row: vec![0.0; nu * nu],
            g_row: vec![0.0; nu],
            lo: vec![0.0; nu],
            hi: vec![0.0; nu],
            du: vec![0.0; nu],
            rhs: vec![0.0; nu],
            qp: BoxQp::new(nu),
            rk4: Rk4::new(robot),
            jac: StepJacobian::new(robot),
            x_next: vec![0.0; nx],
            joints: Vec::with_capacity(n + 1),
            grad: vec![0.0; n],
            term_jac: vec![0.0; 4 * nx],
            app_jac: vec![0.0; 4 * nx],
            app_grad: vec![0.0; nx],
        }
    }

    fn fits(&self, robot: &Robot, big_n: usize, pairs: &[Pair]) -> bool {
        self.n == robot.n() && self.nu == robot.nu() && self.big_n == big_n && self.pairs == pairs
    }
}

/// Augmented-Lagrangian term of an inequality `g ≤ 0` with multiplier `λ ≥ 0` and penalty `μ`:
/// `(max(0, λ + μg)² − λ²)/(2μ)`; returns (value, gradient factor, Gauss-Newton curvature).
#[inline]
fn al_ineq(lam: f64, mu: f64, g: f64) -> (f64, f64, f64) {
    let t = lam + mu * g;
    if t > 0.0 {
        ((t * t - lam * lam) / (2.0 * mu), t, mu)
    } else {
        (-lam * lam / (2.0 * mu), 0.0, 0.0)
    }
}

/// Link `i` lies within `Σ_{j≤i} L_j` of the grip whatever `q`: only obstacles that close can
/// ever be touched by it.
fn reachable_pairs(p: &SwingProblem<'_>) -> Vec<Pair> {
    let r = p.robot;
    let mut pairs = Vec::new();
    let mut reach = 0.0;
    for link in 0..r.n() {
        reach += r.lengths()[link];
        for (k, o) in p.obstacles.iter().enumerate() {
            let gap = o.center[0].hypot(o.center[1]) - o.radius - r.link_radius() - p.margin;
            if gap <= reach {
                pairs.push(Pair { link, obstacle: k });
            }
        }
    }
    pairs
}

/// Tip position residual and tip velocity (4) at `x` (2n), with their Jacobian (4 × 2n,
/// row-major) into `jac`. With `θ = S q`, `tip = Σ L_j (cos ψ_j, sin ψ_j)`,
/// `v = Σ L_j (−sin ψ_j, cos ψ_j) θ̇_j`, and `∂v/∂θ_j = −L_j (cos ψ_j, sin ψ_j) θ̇_j`; the
/// q- and q̇-Jacobians are the θ-Jacobians' suffix sums.
fn terminal(robot: &Robot, x: &[f64], target: [f64; 2], jac: Option<&mut [f64]>) -> [f64; 4] {
    let n = robot.n();
    let nx = 2 * n;
    let (q, qd) = x.split_at(n);
    let (mut th, mut thd) = (0.0, 0.0);
    let mut c = [-target[0], -target[1], 0.0, 0.0];
    let mut jac = jac;
    if let Some(j) = jac.as_deref_mut() {
        j.fill(0.0);
    }
    for i in 0..n {
        th += q[i];
        thd += qd[i];
        let (s, co) = robot.bone_angle(i, th).sin_cos();
        let l = robot.lengths()[i];
        c[0] += l * co;
        c[1] += l * s;
        c[2] -= l * s * thd;
        c[3] += l * co * thd;
        if let Some(j) = jac.as_deref_mut() {
            // Rows: tip x, tip y, v x, v y; columns q (0..n), q̇ (n..2n), in θ first.
            j[i] = -l * s;
            j[nx + i] = l * co;
            j[2 * nx + i] = -l * co * thd;
            j[3 * nx + i] = -l * s * thd;
            j[2 * nx + n + i] = -l * s;
            j[3 * nx + n + i] = l * co;
        }
    }
    if let Some(j) = jac {
        for row in 0..4 {
            for half in 0..2 {
                let base = row * nx + half * n;
                for k in (0..n - 1).rev() {
                    j[base + k] += j[base + k + 1];
                }
            }
        }
    }
    c
}

impl Solver {
    /// A solver with no buffers yet.
    pub fn new() -> Self {
        Solver { work: None }
    }

    /// Solves `problem`, warm-started from `warm = (xs, us)` (`(N+1) × 2n` and `N × nu`,
    /// row-major: e.g. the rest of the current plan resampled, or a shifted previous solution;
    /// the first state is replaced by `x0`, and the gaps of a trajectory that is not a rollout are
    /// closed by the feasibility-driven passes) or, without one, from the passive rollout
    /// (`τ = 0`). Bad input gives `Err`; a solve that does not converge gives `Ok` with its
    /// [`Status`].
    pub fn solve(
        &mut self,
        problem: &SwingProblem<'_>,
        warm: Option<(&[f64], &[f64])>,
        settings: &SolverSettings,
    ) -> Result<Solution> {
        problem.validate()?;
        settings.validate()?;
        let robot = problem.robot;
        let big_n = problem.knots;
        let (nx, nu) = (2 * robot.n(), robot.nu());
        if let Some((xs, us)) = warm {
            crate::error::check_len("warm xs", xs, (big_n + 1) * nx).map_err(|_| {
                Error::shape(
                    "warm xs",
                    format!("({}, {nx})", big_n + 1),
                    format!("{} values", xs.len()),
                )
            })?;
            crate::error::check_len("warm us", us, big_n * nu).map_err(|_| {
                Error::shape(
                    "warm us",
                    format!("({big_n}, {nu})"),
                    format!("{} values", us.len()),
                )
            })?;
            check_finite("warm xs", xs)?;
            check_finite("warm us", us)?;
        }
        let pairs = reachable_pairs(problem);
        if !self
            .work
            .as_ref()
            .is_some_and(|w| w.fits(robot, big_n, &pairs))
        {
            self.work = Some(Work::new(robot, big_n, pairs));
        }
        let w = self.work.as_mut().expect("just set");
        match problem.time {
            SwingTime::Fixed(t) => {
                w.solve_fixed(problem, t, None, warm, settings, settings.max_iterations)
            }
            SwingTime::Free { min, max, guess } => w.solve_fixed(
                problem,
                guess.clamp(min, max),
                Some((min, max)),
                warm,
                settings,
                settings.max_iterations,
            ),
        }
    }
}

impl Work {
    /// Solves for the swing time `t` (s), or, with `t_bounds`, for a free one starting from
    /// `t`.
    fn solve_fixed(
        &mut self,
        p: &SwingProblem<'_>,
        t: f64,
        t_bounds: Option<(f64, f64)>,
        warm: Option<(&[f64], &[f64])>,
        s: &SolverSettings,
        budget: usize,
    ) -> Result<Solution> {
        let robot = p.robot;
        let (n, nu, big_n) = (self.n, self.nu, self.big_n);
        let nx = 2 * n;
        let h = t / big_n as f64;
        self.h = h;
        self.h_try = h;
        self.dh = 0.0;
        self.h_bounds = t_bounds.map(|(a, b)| (a / big_n as f64, b / big_n as f64));
        for j in 0..nu {
            self.lo[j] = -p.torque_limits[j];
            self.hi[j] = p.torque_limits[j];
        }
        self.lam.fill(0.0);
        self.lam_eq = [0.0; 4];
        self.dynamics_fresh = false;
        match warm {
            Some((xs, us)) => {
                self.xs.copy_from_slice(xs);
                self.xs[..nx].copy_from_slice(&p.x0);
                for k in 0..big_n {
                    for j in 0..nu {
                        self.us[k * nu + j] = us[k * nu + j].clamp(self.lo[j], self.hi[j]);
                    }
                }
                self.compute_gaps(robot, h)?;
            }
            None => {
                self.us.fill(0.0);
                self.xs[..nx].copy_from_slice(&p.x0);
                for k in 0..big_n {
                    let (done, rest) = self.xs.split_at_mut((k + 1) * nx);
                    rest[..nx].copy_from_slice(&done[k * nx..]);
                    self.rk4.step(
                        robot,
                        &mut rest[..nx],
                        &self.us[k * nu..(k + 1) * nu],
                        None,
                        h,
                    )?;
                }
                self.gaps.fill(0.0);
                self.feasible = true;
            }
        }
        let mut mu = if warm.is_some() {
            s.penalty_init_warm
        } else {
            s.penalty_init
        };
        if warm.is_some() {
            self.estimate_duals(p, h, mu)?;
        }
        let mut iterations = 0;
        let mut outer = 0;
        let mut prev_violation = f64::INFINITY;
        let status = loop {
            outer += 1;
            self.inner(p, mu, s, budget, &mut iterations)?;
            let violation = self.violation(p)?;
            if violation <= s.tol_constraint {
                break Status::Converged;
            }
            if iterations >= budget || outer >= s.max_outer {
                break Status::IterationLimit;
            }
            self.update_duals(p, mu)?;
            if violation > 0.25 * prev_violation {
                mu *= s.penalty_growth;
                if mu > s.penalty_max {
                    break Status::Infeasible;
                }
            }
            prev_violation = violation;
        };
        Ok(Solution {
            xs: self.xs.clone(),
            us: self.us.clone(),
            t: self.h * big_n as f64,
            cost: self.true_cost(p),
            iterations,
            outer_iterations: outer,
            max_violation: self.violation(p)?,
            status,
        })
    }

    fn compute_gaps(&mut self, robot: &Robot, h: f64) -> Result<()> {
        let (nx, nu) = (2 * self.n, self.nu);
        self.feasible = true;
        for k in 0..self.big_n {
            self.x_next.copy_from_slice(&self.xs[k * nx..(k + 1) * nx]);
            self.rk4.step(
                robot,
                &mut self.x_next,
                &self.us[k * nu..(k + 1) * nu],
                None,
                h,
            )?;
            for j in 0..nx {
                let d = self.x_next[j] - self.xs[(k + 1) * nx + j];
                self.gaps[k * nx + j] = d;
                if d != 0.0 {
                    self.feasible = false;
                }
            }
        }
        Ok(())
    }

    /// The problem's own cost of the current trajectory.
    fn true_cost(&self, p: &SwingProblem<'_>) -> f64 {
        let (n, nu) = (self.n, self.nu);
        let nx = 2 * n;
        let mut c = 0.0;
        for k in 0..=self.big_n {
            let qd = &self.xs[k * nx + n..(k + 1) * nx];
            c += quad(&p.q1, qd);
            if k < self.big_n {
                c += quad(&p.r1, &self.us[k * nu..(k + 1) * nu]);
            }
        }
        c
    }

    /// Augmented-Lagrangian terms of knot `k ≥ 1` at `x`; with `deriv`, their gradient and
    /// Gauss-Newton Hessian are added into `lx`, `lxx` of knot `k`.
    #[allow(clippy::too_many_arguments)]
    fn knot_al(
        &mut self,
        p: &SwingProblem<'_>,
        k: usize,
        x: &[f64],
        mu: f64,
        deriv: bool,
    ) -> Result<f64> {
        let r = p.robot;
        let n = self.n;
        let m = self.m;
        let (q, qd) = x.split_at(n);
        let lam = &self.lam[(k - 1) * m..k * m];
        let mut v = 0.0;
        for i in 0..n {
            for (c, g, idx, sign) in [
                (i, q[i] - r.q_max()[i], i, 1.0),
                (n + i, r.q_min()[i] - q[i], i, -1.0),
                (2 * n + i, qd[i] - r.qd_max()[i], n + i, 1.0),
                (3 * n + i, -r.qd_max()[i] - qd[i], n + i, -1.0),
            ] {
                let (val, t, curv) = al_ineq(lam[c], mu, g);
                v += val;
                if deriv && t != 0.0 {
                    self.lx[k][idx] += sign * t;
                    self.lxx[k][(idx, idx)] += curv;
                }
            }
        }
        if !self.pairs.is_empty() {
            r.joints_into(q, &mut self.joints);
            for (pi, pair) in self.pairs.iter().enumerate() {
                let o = &p.obstacles[pair.obstacle];
                let c = 4 * n + pi;
                let dist = if deriv {
                    link_disc_gradient(r, q, &self.joints, pair.link, o, &mut self.grad)?
                } else {
                    let cap = r.link_capsule(&self.joints, pair.link);
                    capsule_disc(&cap, o.center, o.radius)?.dist
                };
                let (val, t, curv) = al_ineq(lam[c], mu, p.margin - dist);
                v += val;
                if deriv && t != 0.0 {
                    for a in 0..n {
                        self.lx[k][a] -= t * self.grad[a];
                        for b in 0..n {
                            self.lxx[k][(a, b)] += curv * self.grad[a] * self.grad[b];
                        }
                    }
                }
            }
        }
        if let Some(g) = self.approach_g(p, k, x, deriv) {
            let (val, t, curv) = al_ineq(self.lam[k * m - 1], mu, g);
            v += val;
            if deriv && t != 0.0 {
                for a in 0..2 * n {
                    self.lx[k][a] += t * self.app_grad[a];
                    for b in 0..2 * n {
                        self.lxx[k][(a, b)] += curv * self.app_grad[a] * self.app_grad[b];
                    }
                }
            }
        }
        Ok(v)
    }

    /// The approach inequality `|v_tip| − speed ≤ 0` at knot `k` (if it binds there), with its
    /// gradient into `app_grad` when `deriv`. (In m/s, not (m/s)²: the squared form's gradient
    /// vanishes with the speed, and the paper swing's solve took 318 DDP iterations with it.)
    fn approach_g(
        &mut self,
        p: &SwingProblem<'_>,
        k: usize,
        x: &[f64],
        deriv: bool,
    ) -> Option<f64> {
        let a = p.approach?;
        if k + a.knots < self.big_n || k >= self.big_n {
            return None;
        }
        let nx = 2 * self.n;
        let c = terminal(p.robot, x, p.target, deriv.then_some(&mut self.app_jac[..]));
        let speed = c[2].hypot(c[3]);
        if deriv {
            // The unit direction of the tip velocity (none at rest, where g < 0 anyway).
            let (ux, uy) = if speed > 1e-12 {
                (c[2] / speed, c[3] / speed)
            } else {
                (0.0, 0.0)
            };
            for i in 0..nx {
                self.app_grad[i] = ux * self.app_jac[2 * nx + i] + uy * self.app_jac[3 * nx + i];
            }
        }
        Some(speed - a.speed)
    }

    /// Terminal equality terms `λᵀc + μ/2‖c‖²` at `x`, with their derivatives into knot N.
    fn terminal_al(&mut self, p: &SwingProblem<'_>, x: &[f64], mu: f64, deriv: bool) -> f64 {
        let nx = 2 * self.n;
        let big_n = self.big_n;
        let c = terminal(
            p.robot,
            x,
            p.target,
            deriv.then_some(&mut self.term_jac[..]),
        );
        let mut v = 0.0;
        for (i, &ci) in c.iter().enumerate() {
            v += self.lam_eq[i] * ci + 0.5 * mu * ci * ci;
            if deriv {
                let t = self.lam_eq[i] + mu * ci;
                let row = &self.term_jac[i * nx..(i + 1) * nx];
                for a in 0..nx {
                    self.lx[big_n][a] += t * row[a];
                    for b in 0..nx {
                        self.lxx[big_n][(a, b)] += mu * row[a] * row[b];
                    }
                }
            }
        }
        v
    }

    /// Augmented-Lagrangian cost of the trajectory in `xs_try`/`us_try` (`trial`) or in
    /// `xs`/`us`.
    fn al_cost(&mut self, p: &SwingProblem<'_>, mu: f64, trial: bool) -> Result<f64> {
        let (n, nu) = (self.n, self.nu);
        let nx = 2 * n;
        let xs = std::mem::take(if trial {
            &mut self.xs_try
        } else {
            &mut self.xs
        });
        let us = if trial { &self.us_try } else { &self.us };
        let mut c = 0.0;
        for k in 0..=self.big_n {
            c += quad(&p.q1, &xs[k * nx + n..(k + 1) * nx]);
            if k < self.big_n {
                c += quad(&p.r1, &us[k * nu..(k + 1) * nu]);
            }
        }
        let mut result = Ok(());
        for k in 1..=self.big_n {
            match self.knot_al(p, k, &xs[k * nx..(k + 1) * nx], mu, false) {
                Ok(v) => c += v,
                Err(e) => {
                    result = Err(e);
                    break;
                }
            }
        }
        c += self.terminal_al(p, &xs[self.big_n * nx..], mu, false);
        if trial {
            self.xs_try = xs;
        } else {
            self.xs = xs;
        }
        result.map(|_| c)
    }

    /// Step Jacobians and cost derivatives along the current trajectory.
    fn linearize(&mut self, p: &SwingProblem<'_>, h: f64, mu: f64) -> Result<()> {
        let (n, nu, big_n) = (self.n, self.nu, self.big_n);
        let nx = 2 * n;
        let xs = std::mem::take(&mut self.xs);
        let mut result = Ok(());
        let dynamics = !(self.dynamics_fresh && h == self.h);
        for k in 0..=big_n {
            let x = &xs[k * nx..(k + 1) * nx];
            if dynamics && k < big_n {
                if let Err(e) = self.jac.run(
                    p.robot,
                    x,
                    &self.us[k * nu..(k + 1) * nu],
                    h,
                    &mut self.x_next,
                    &mut self.fx[k],
                    &mut self.fu[k],
                    &mut self.fh[k * nx..(k + 1) * nx],
                ) {
                    result = Err(e);
                    break;
                }
            }
            // ℓ = q̇ᵀQ1q̇ (+ τᵀR1τ, handled in the backward pass): ℓ_x = (0, 2Q1q̇).
            self.lx[k].fill(0.0);
            self.lxx[k].fill(0.0);
            for a in 0..n {
                let mut g = 0.0;
                for b in 0..n {
                    g += 2.0 * p.q1[a * n + b] * x[n + b];
                    self.lxx[k][(n + a, n + b)] = 2.0 * p.q1[a * n + b];
                }
                self.lx[k][n + a] = g;
            }
            if k >= 1 {
                if let Err(e) = self.knot_al(p, k, x, mu, true) {
                    result = Err(e);
                    break;
                }
            }
        }
        if result.is_ok() {
            self.terminal_al(p, &xs[big_n * nx..], mu, true);
            self.dynamics_fresh = h == self.h;
        }
        self.xs = xs;
        result
    }

    /// Box-constrained backward pass with regularisation `reg`; returns the expected-decrease
    /// coefficients `(Σ kᵀQ_u, ½Σ kᵀQ_uu k)`, or `None` if a stage's `Q_uu` is not positive
    /// definite.
    fn backward(&mut self, p: &SwingProblem<'_>, reg: f64) -> Option<(f64, f64)> {
        let (n, nu, big_n) = (self.n, self.nu, self.big_n);
        let nx = 2 * n;
        self.vx.copy_from(&self.lx[big_n]);
        self.vxx.copy_from(&self.lxx[big_n]);
        let free = self.h_bounds.is_some();
        self.vh = 0.0;
        self.vhh = 0.0;
        self.vxh.fill(0.0);
        let (mut qh, mut qhh) = (0.0, 0.0);
        let (mut d1, mut d2) = (0.0, 0.0);
        for k in (0..big_n).rev() {
            // V'_x + V'_xx d_k: the value gradient at the end of a gap (FDDP).
            self.vxp.copy_from(&self.vx);
            if !self.feasible {
                let gap = &self.gaps[k * nx..(k + 1) * nx];
                gemv_acc(nx, nx, self.vxx.as_slice(), gap, self.vxp.as_mut_slice());
            }
            let u = &self.us[k * nu..(k + 1) * nu];
            for a in 0..nu {
                self.qu[a] = (0..nu).map(|b| 2.0 * p.r1[a * nu + b] * u[b]).sum();
                for b in 0..nu {
                    self.quu[(a, b)] = 2.0 * p.r1[a * nu + b];
                }
            }
            // Column-major slice kernels: nalgebra's generic gemm on these 8×8 blocks cost
            // three times as much.
            let (fx, fu) = (self.fx[k].as_slice(), self.fu[k].as_slice());
            let vxx = self.vxx.as_slice();
            self.qx.copy_from(&self.lx[k]);
            gemv_t_acc(nx, nx, fx, self.vxp.as_slice(), self.qx.as_mut_slice());
            gemv_t_acc(nx, nu, fu, self.vxp.as_slice(), self.qu.as_mut_slice());
            gemm_nn(nx, nx, nx, vxx, fx, 0.0, self.va.as_mut_slice(), nx);
            gemm_nn(nx, nx, nu, vxx, fu, 0.0, self.vb.as_mut_slice(), nx);
            self.qxx.copy_from(&self.lxx[k]);
            gemm_tn(
                nx,
                nx,
                nx,
                fx,
                self.va.as_slice(),
                1.0,
                self.qxx.as_mut_slice(),
            );
            gemm_tn(
                nx,
                nu,
                nu,
                fu,
                self.vb.as_slice(),
                1.0,
                self.quu.as_mut_slice(),
            );
            gemm_tn(
                nx,
                nu,
                nx,
                fu,
                self.va.as_slice(),
                0.0,
                self.qux.as_mut_slice(),
            );
            if free {
                // The step h as a parameter of the whole trajectory: V(δx, δh) carries V_h,
                // V_hh and V_xh, and Q gains Q_h, Q_hh, Q_uh, Q_xh through F_h.
                let fh = &self.fh[k * nx..(k + 1) * nx];
                let mut vhp = self.vh;
                if !self.feasible {
                    let gap = &self.gaps[k * nx..(k + 1) * nx];
                    vhp += dot(self.vxh.as_slice(), gap);
                }
                self.wxh.copy_from(&self.vxh);
                gemv_acc(nx, nx, vxx, fh, self.wxh.as_mut_slice());
                qh = vhp + dot(fh, self.vxp.as_slice());
                qhh = self.vhh + dot(fh, self.wxh.as_slice()) + dot(fh, self.vxh.as_slice());
                self.quh.fill(0.0);
                gemv_t_acc(nx, nu, fu, self.wxh.as_slice(), self.quh.as_mut_slice());
                self.qxh.fill(0.0);
                gemv_t_acc(nx, nx, fx, self.wxh.as_slice(), self.qxh.as_mut_slice());
            }
            for (a, &ua) in u.iter().enumerate() {
                for b in 0..nu {
                    self.h_row[a * nu + b] = 0.5 * (self.quu[(a, b)] + self.quu[(b, a)])
                        + if a == b { reg } else { 0.0 };
                }
                self.g_row[a] = self.qu[a];
                self.lo[a] = -p.torque_limits[a] - ua;
                self.hi[a] = p.torque_limits[a] - ua;
                self.du[a] = self.kff[k * nu + a];
            }
            if self
                .qp
                .solve(&self.h_row, &self.g_row, &self.lo, &self.hi, &mut self.du)
                .is_err()
            {
                return None;
            }
            self.kff[k * nu..(k + 1) * nu].copy_from_slice(&self.du);
            let kfb = &mut self.kfb[k];
            kfb.fill(0.0);
            let f = self.qp.idx.len();
            for j in 0..nx {
                for (a, &i) in self.qp.idx.iter().enumerate() {
                    self.rhs[a] = self.qux[(i, j)];
                }
                self.qp.solve_free(&mut self.rhs[..f]);
                for (a, &i) in self.qp.idx.iter().enumerate() {
                    kfb[(i, j)] = -self.rhs[a];
                }
            }
            if free {
                let kh = &mut self.kh[k * nu..(k + 1) * nu];
                kh.fill(0.0);
                for (a, &i) in self.qp.idx.iter().enumerate() {
                    self.rhs[a] = self.quh[i];
                }
                self.qp.solve_free(&mut self.rhs[..f]);
                for (a, &i) in self.qp.idx.iter().enumerate() {
                    kh[i] = -self.rhs[a];
                }
            }
            // V_x = Q_x + Kᵀ(Q_uu k + Q_u) + Q_uxᵀ k;  V_xx = Q_xx + Kᵀ(Q_uu K + Q_ux) + Q_uxᵀ K.
            let kvec = &self.kff[k * nu..(k + 1) * nu];
            let (quu, qux, kfb) = (self.quu.as_slice(), self.qux.as_slice(), kfb.as_slice());
            self.tmp_u.copy_from(&self.qu);
            gemv_acc(nu, nu, quu, kvec, self.tmp_u.as_mut_slice());
            let k_qu: f64 = kvec.iter().zip(self.qu.iter()).map(|(a, b)| a * b).sum();
            let k_tmp: f64 = kvec.iter().zip(self.tmp_u.iter()).map(|(a, b)| a * b).sum();
            d1 += k_qu;
            d2 += 0.5 * (k_tmp - k_qu);
            self.vx.copy_from(&self.qx);
            gemv_t_acc(nu, nx, kfb, self.tmp_u.as_slice(), self.vx.as_mut_slice());
            gemv_t_acc(nu, nx, qux, kvec, self.vx.as_mut_slice());
            self.tmp_ux.copy_from(&self.qux);
            gemm_nn(nu, nu, nx, quu, kfb, 1.0, self.tmp_ux.as_mut_slice(), nu);
            self.vxx.copy_from(&self.qxx);
            gemm_tn(
                nu,
                nx,
                nx,
                kfb,
                self.tmp_ux.as_slice(),
                1.0,
                self.vxx.as_mut_slice(),
            );
            gemm_tn(nu, nx, nx, qux, kfb, 1.0, self.vxx.as_mut_slice());
            if free {
                // V_h = Q_h + K_hᵀ(Q_u + Q_uu k) + Q_uhᵀ k, V_hh = Q_hh + K_hᵀ Q_uu K_h +
                // 2 K_hᵀ Q_uh, V_xh = Q_xh + K_xᵀ(Q_uu K_h + Q_uh) + Q_uxᵀ K_h.
                let kh = &self.kh[k * nu..(k + 1) * nu];
                let quh = self.quh.as_slice();
                self.vh = qh + dot(kh, self.tmp_u.as_slice()) + dot(quh, kvec);
                self.rhs[..nu].fill(0.0);
                gemv_acc(nu, nu, quu, kh, &mut self.rhs[..nu]);
                self.vhh = qhh + dot(kh, &self.rhs[..nu]) + 2.0 * dot(kh, quh);
                for (r, q) in self.rhs[..nu].iter_mut().zip(quh) {
                    *r += q;
                }
                self.vxh.copy_from(&self.qxh);
                gemv_t_acc(nu, nx, kfb, &self.rhs[..nu], self.vxh.as_mut_slice());
                gemv_t_acc(nu, nx, qux, kh, self.vxh.as_mut_slice());
            }
            for a in 0..nx {
                for b in 0..a {
                    let s = 0.5 * (self.vxx[(a, b)] + self.vxx[(b, a)]);
                    self.vxx[(a, b)] = s;
                    self.vxx[(b, a)] = s;
                }
            }
        }
        self.dh = 0.0;
        if let Some((lo, hi)) = self.h_bounds {
            // δx_0 = 0: the step minimises V_h δh + ½ V_hh δh² within its bounds.
            if self.vhh > 0.0 && self.vh.is_finite() {
                self.dh = (-self.vh / (self.vhh + reg)).clamp(lo - self.h, hi - self.h);
            }
            d1 += self.vh * self.dh;
            d2 += 0.5 * self.vhh * self.dh * self.dh;
        }
        Some((d1, d2))
    }

    /// Forward pass with step `alpha` into `xs_try`/`us_try`: `û_k = clamp(u_k + α k_k +
    /// K_k (x̂_k − x_k))`, `x̂_{k+1} = F(x̂_k, û_k) − (1 − α) d_k`.
    fn forward(&mut self, p: &SwingProblem<'_>, alpha: f64) -> Result<()> {
        let (n, nu, big_n) = (self.n, self.nu, self.big_n);
        let nx = 2 * n;
        // Free time: ĥ = h + α δh*, and the torques follow through their gains K_h.
        let dh = alpha * self.dh;
        let h = self.h + dh;
        self.h_try = h;
        self.xs_try[..nx].copy_from_slice(&self.xs[..nx]);
        for k in 0..big_n {
            for a in 0..nu {
                let mut v = self.us[k * nu + a] + alpha * self.kff[k * nu + a];
                if dh != 0.0 {
                    v += self.kh[k * nu + a] * dh;
                }
                for j in 0..nx {
                    v += self.kfb[k][(a, j)] * (self.xs_try[k * nx + j] - self.xs[k * nx + j]);
                }
                self.us_try[k * nu + a] = v.clamp(-p.torque_limits[a], p.torque_limits[a]);
            }
            let (done, rest) = self.xs_try.split_at_mut((k + 1) * nx);
            let next = &mut rest[..nx];
            next.copy_from_slice(&done[k * nx..]);
            self.rk4
                .step(p.robot, next, &self.us_try[k * nu..(k + 1) * nu], None, h)?;
            if !self.feasible {
                for (xj, dj) in next.iter_mut().zip(&self.gaps[k * nx..(k + 1) * nx]) {
                    *xj -= (1.0 - alpha) * dj;
                }
            }
            check_finite("trajectory", next)?;
        }
        Ok(())
    }

    fn gap_norm(&self) -> f64 {
        if self.feasible {
            0.0
        } else {
            self.gaps.iter().map(|d| d.abs()).sum()
        }
    }

    /// One inner DDP solve of the augmented Lagrangian at penalty `mu`.
    fn inner(
        &mut self,
        p: &SwingProblem<'_>,
        mu: f64,
        s: &SolverSettings,
        budget: usize,
        iterations: &mut usize,
    ) -> Result<()> {
        let mut reg = REG_MIN;
        let mut cost = self.al_cost(p, mu, false)?;
        self.kff.fill(0.0);
        for it in 0..MAX_INNER {
            if *iterations >= budget {
                return Ok(());
            }
            *iterations += 1;
            self.linearize(p, self.h, mu)?;
            let (d1, d2) = loop {
                match self.backward(p, reg) {
                    Some(d) => break d,
                    None => {
                        reg *= 10.0;
                        if reg > REG_MAX {
                            return Ok(());
                        }
                    }
                }
            };
            // Always one step after a multiplier update: a stationary point of the last
            // Lagrangian is not one of this one.
            if it > 0 && self.feasible && -d1 <= s.tol_stationarity * (1.0 + cost.abs()) {
                return Ok(());
            }
            let merit = cost + GAP_WEIGHT * self.gap_norm();
            let mut accepted = false;
            for i in 0..=LS_STEPS {
                let alpha = 0.5f64.powi(i);
                if self.forward(p, alpha).is_err() {
                    continue;
                }
                let Ok(c_try) = self.al_cost(p, mu, true) else {
                    continue;
                };
                let gaps_try = (1.0 - alpha) * self.gap_norm();
                let expected = -(alpha * d1 + alpha * alpha * d2);
                let ok = if self.feasible {
                    cost - c_try >= 1e-4 * expected.max(0.0) && c_try < cost
                } else {
                    c_try + GAP_WEIGHT * gaps_try < merit
                };
                if ok {
                    self.dynamics_fresh = false;
                    std::mem::swap(&mut self.xs, &mut self.xs_try);
                    std::mem::swap(&mut self.us, &mut self.us_try);
                    self.h = self.h_try;
                    if !self.feasible {
                        if alpha == 1.0 {
                            self.feasible = true;
                            self.gaps.fill(0.0);
                        } else {
                            self.gaps.iter_mut().for_each(|d| *d *= 1.0 - alpha);
                        }
                    }
                    cost = c_try;
                    accepted = true;
                    break;
                }
            }
            if accepted {
                reg = (reg / 10.0).max(REG_MIN);
            } else {
                reg *= 10.0;
                if reg > REG_MAX || self.feasible && -d1 <= 1e-12 * (1.0 + cost.abs()) {
                    return Ok(());
                }
            }
        }
        Ok(())
    }

    /// Largest violation over the terminal equalities, path inequalities and gaps.
    fn violation(&mut self, p: &SwingProblem<'_>) -> Result<f64> {
        let nx = 2 * self.n;
        let mut v = self.gaps.iter().fold(0.0f64, |a, d| a.max(d.abs()));
        if self.feasible {
            v = 0.0;
        }
        // The trajectory is moved out while `each_ineq` borrows the solver (no copy per knot).
        let xs = std::mem::take(&mut self.xs);
        let mut result = Ok(());
        for k in 1..=self.big_n {
            result = self.each_ineq(p, k, &xs[k * nx..(k + 1) * nx], |_, g| v = v.max(g));
            if result.is_err() {
                break;
            }
        }
        self.xs = xs;
        result?;
        let c = terminal(p.robot, &self.xs[self.big_n * nx..], p.target, None);
        Ok(c.iter().fold(v, |a, ci| a.max(ci.abs())))
    }

    /// Calls `f(index, g)` for every inequality `g ≤ 0` of knot `k` at `x`.
    fn each_ineq(
        &mut self,
        p: &SwingProblem<'_>,
        k: usize,
        x: &[f64],
        mut f: impl FnMut(usize, f64),
    ) -> Result<()> {
        let r = p.robot;
        let n = self.n;
        let (q, qd) = x.split_at(n);
        for i in 0..n {
            f(i, q[i] - r.q_max()[i]);
            f(n + i, r.q_min()[i] - q[i]);
            f(2 * n + i, qd[i] - r.qd_max()[i]);
            f(3 * n + i, -r.qd_max()[i] - qd[i]);
        }
        if !self.pairs.is_empty() {
            r.joints_into(q, &mut self.joints);
            for (pi, pair) in self.pairs.iter().enumerate() {
                let o = &p.obstacles[pair.obstacle];
                let cap = r.link_capsule(&self.joints, pair.link);
                f(
                    4 * n + pi,
                    p.margin - capsule_disc(&cap, o.center, o.radius)?.dist,
                );
            }
        }
        if let Some(g) = self.approach_g(p, k, x, false) {
            f(self.m - 1, g);
        }
        Ok(())
    }

    /// First-order estimate of the terminal multipliers of a warm start: with the costates
    /// `p_N = ℓ_x,N + C_xᵀλ`, `p_k = ℓ_x,k + F_xᵀ p_{k+1}` (affine in λ), the λ that minimises
    /// `Σ_k ‖ℓ_u,k + F_uᵀ p_{k+1}‖²` over the torques inside their box (stationarity of the
    /// Lagrangian). At a KKT point it is the exact multiplier; from the rest of a plan it saves
    /// the outer iterations that `λ ← λ + μc` needs to build it up from zero.
    fn estimate_duals(&mut self, p: &SwingProblem<'_>, h: f64, mu: f64) -> Result<()> {
        let (n, nu, big_n) = (self.n, self.nu, self.big_n);
        let nx = 2 * n;
        self.linearize(p, h, mu)?;
        // ℓ_x,N without the terminal penalty term μ C_xᵀ c that `linearize` added (λ = 0).
        let c = terminal(
            p.robot,
            &self.xs[big_n * nx..],
            p.target,
            Some(&mut self.term_jac[..]),
        );
        for (i, ci) in c.iter().enumerate() {
            for a in 0..nx {
                self.lx[big_n][a] -= mu * ci * self.term_jac[i * nx + a];
            }
        }
        let mut a_vec = self.lx[big_n].clone();
        let mut g = DMatrix::from_fn(nx, 4, |r, i| self.term_jac[i * nx + r]);
        let mut a_prev = DVector::zeros(nx);
        let mut g_prev = DMatrix::zeros(nx, 4);
        let mut m_k = DMatrix::zeros(nu, 4);
        let mut r_k = DVector::zeros(nu);
        let mut normal = nalgebra::Matrix4::<f64>::zeros();
        let mut rhs = nalgebra::Vector4::<f64>::zeros();
        for k in (0..big_n).rev() {
            let u = &self.us[k * nu..(k + 1) * nu];
            m_k.gemm_tr(1.0, &self.fu[k], &g, 0.0);
            for a in 0..nu {
                r_k[a] = (0..nu).map(|b| 2.0 * p.r1[a * nu + b] * u[b]).sum();
            }
            r_k.gemv_tr(1.0, &self.fu[k], &a_vec, 1.0);
            for a in 0..nu {
                if u[a].abs() >= p.torque_limits[a] * (1.0 - 1e-9) {
                    continue;
                }
                for i in 0..4 {
                    rhs[i] -= m_k[(a, i)] * r_k[a];
                    for j in 0..4 {
                        normal[(i, j)] += m_k[(a, i)] * m_k[(a, j)];
                    }
                }
            }
            a_prev.copy_from(&self.lx[k]);
            a_prev.gemv_tr(1.0, &self.fx[k], &a_vec, 1.0);
            g_prev.gemm_tr(1.0, &self.fx[k], &g, 0.0);
            std::mem::swap(&mut a_vec, &mut a_prev);
            std::mem::swap(&mut g, &mut g_prev);
        }
        let ridge = 1e-12 * (normal.trace() + 1e-300);
        for i in 0..4 {
            normal[(i, i)] += ridge;
        }
        if let Some(chol) = normal.cholesky() {
            let lam = chol.solve(&rhs);
            if lam.iter().all(|v| v.is_finite()) {
                self.lam_eq = [lam[0], lam[1], lam[2], lam[3]];
            }
        }
        Ok(())
    }

    /// `λ ← max(0, λ + μ g)` for the inequalities, `λ ← λ + μ c` for the terminal equalities.
    fn update_duals(&mut self, p: &SwingProblem<'_>, mu: f64) -> Result<()> {
        let nx = 2 * self.n;
        let m = self.m;
        let xs = std::mem::take(&mut self.xs);
        let mut lam = std::mem::take(&mut self.lam);
        let mut result = Ok(());
        for k in 1..=self.big_n {
            result = self.each_ineq(p, k, &xs[k * nx..(k + 1) * nx], |i, g| {
                let l = &mut lam[(k - 1) * m + i];
                *l = (*l + mu * g).max(0.0);
            });
            if result.is_err() {
                break;
            }
        }
        self.xs = xs;
        self.lam = lam;
        result?;
        let c = terminal(p.robot, &self.xs[self.big_n * nx..], p.target, None);
        for (l, ci) in self.lam_eq.iter_mut().zip(c) {
            *l += mu * ci;
        }
        Ok(())
    }
}

#[inline]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// `vᵀ M v` for a row-major square `M`.
fn quad(m: &[f64], v: &[f64]) -> f64 {
    let n = v.len();
    let mut s = 0.0;
    for a in 0..n {
        let mut r = 0.0;
        for b in 0..n {
            r += m[a * n + b] * v[b];
        }
        s += v[a] * r;
    }
    s
}

/// `c = β·c + aᵀ·b` (column-major): `a` is k×m, `b` is k×p, `c` is m×p.
#[inline]
fn gemm_tn(k: usize, m: usize, p: usize, a: &[f64], b: &[f64], beta: f64, c: &mut [f64]) {
    for j in 0..p {
        let bj = &b[j * k..(j + 1) * k];
        for i in 0..m {
            let ai = &a[i * k..(i + 1) * k];
            let s: f64 = ai.iter().zip(bj).map(|(x, y)| x * y).sum();
            let cij = &mut c[i + j * m];
            *cij = if beta == 0.0 { s } else { beta * *cij + s };
        }
    }
}

/// `y += a·x` (column-major `a`, m×k).
#[inline]
fn gemv_acc(m: usize, k: usize, a: &[f64], x: &[f64], y: &mut [f64]) {
    for (l, &xl) in x.iter().enumerate().take(k) {
        let al = &a[l * m..(l + 1) * m];
        for (yi, ai) in y.iter_mut().zip(al) {
            *yi += ai * xl;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terminal_jacobian_matches_finite_differences() {
        let r = Robot::paper();
        let x = [-2.0, 0.3, -1.2, 0.5, 0.7, -0.4, 1.1, 0.2];
        let mut jac = vec![0.0; 32];
        let c = terminal(&r, &x, [0.8, 0.0], Some(&mut jac));
        let tip = r.tip(&x[..4]).unwrap();
        let v = r.tip_velocity(&x[..4], &x[4..]).unwrap();
        assert!((c[0] - tip[0] + 0.8).abs() < 1e-14 && (c[1] - tip[1]).abs() < 1e-14);
        assert!((c[2] - v[0]).abs() < 1e-14 && (c[3] - v[1]).abs() < 1e-14);
        for j in 0..8 {
            let (mut xp, mut xm) = (x, x);
            xp[j] += 1e-6;
            xm[j] -= 1e-6;
            let (cp, cm) = (
                terminal(&r, &xp, [0.8, 0.0], None),
                terminal(&r, &xm, [0.8, 0.0], None),
            );
            for i in 0..4 {
                let fd = (cp[i] - cm[i]) / 2e-6;
                assert!(
                    (fd - jac[i * 8 + j]).abs() < 1e-8,
                    "row {i} col {j}: {fd} vs {}",
                    jac[i * 8 + j]
                );
            }
        }
    }
}
