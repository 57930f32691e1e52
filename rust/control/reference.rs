//! The trajectory a controller tracks: the plan resampled to a uniform grid, plus what it
//! holds after the swing.

use crate::error::{check_finite, Error, Result};
use crate::kinematics::tip_and_jacobian;
use crate::model::Robot;
use nalgebra::{DMatrix, DVector};

/// A reference trajectory on the time grid `0 = t_0 < t_1 < … < t_M` (time-major, row-major
/// buffers: `q`, `qd` are `(M+1)×n`, `tau` is `(M+1)×(n_actuated)`), with the tip `(M+1)×2`.
///
/// Between grid points the reference is interpolated linearly (the grid is the plan already
/// evaluated by its cubic interpolant at the control times, so this only matters off-grid).
/// Before `t = 0` it is the first sample. After the swing (`t > t_M`) it holds the final pose
/// at rest: `q = q_M`, `q̇ = 0`, tip `tip(q_M)`, and the torque [`Reference::hold_torque`] —
/// the least-norm actuator torque that, together with a grasp force at the tip, holds the pose
/// still under gravity (the plan ends with the tip on the bar at zero tip velocity, so the
/// physical continuation is a grasp, not the plan's conventional final torque of zero).
#[derive(Debug, Clone, PartialEq)]
pub struct Reference {
    n: usize,
    nu: usize,
    /// The robot's actuated joints and their torque limits (for the hold).
    actuated: Vec<usize>,
    limits: Vec<f64>,
    t: Vec<f64>,
    mean_dt: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    tau: Vec<f64>,
    tip: Vec<f64>,
    hold_tau: Vec<f64>,
    hold_tip: [f64; 2],
    tip_rests: bool,
}

/// Tip speed at the end of a reference (m/s) up to which the tip counts as at rest there (a
/// verified plan ends at < 1e-6 m/s: the planner's zero final tip velocity).
pub const TIP_REST_SPEED: f64 = 1e-3;

/// Most samples of a reference built from knots (as Python's `validate.MAX_SAMPLES`).
const MAX_SAMPLES: f64 = 1e6;

/// Position of `t` on the grid: the lower index and the interpolation weight of the upper
/// one, or past the end.
#[derive(Debug, Clone, Copy)]
enum Where {
    At(usize, f64),
    Hold,
}

impl Reference {
    /// Builds the reference for `robot` from samples at the times `t` (s, starting at 0,
    /// strictly increasing). Rejects wrong shapes, non-finite values and fewer than two
    /// samples.
    pub fn new(
        robot: &Robot,
        t: Vec<f64>,
        q: Vec<f64>,
        qd: Vec<f64>,
        tau: Vec<f64>,
    ) -> Result<Self> {
        let n = robot.n();
        let nu = robot.nu();
        let rows = t.len();
        if rows < 2 {
            return Err(Error::shape(
                "plan.t",
                "(M+1,) with M ≥ 1",
                format!("({rows},)"),
            ));
        }
        check_finite("plan.t", &t)?;
        if t[0] != 0.0 {
            return Err(Error::param(
                "plan.t",
                format!("must start at 0 s, got {}", t[0]),
            ));
        }
        if t.windows(2).any(|w| w[1] <= w[0]) {
            return Err(Error::param("plan.t", "must be strictly increasing"));
        }
        for (name, v, w) in [
            ("plan.q", &q, n),
            ("plan.qd", &qd, n),
            ("plan.tau", &tau, nu),
        ] {
            if v.len() != rows * w {
                return Err(Error::shape(
                    name,
                    format!("({rows}, {w})"),
                    format!("{} values", v.len()),
                ));
            }
            check_finite(name, v)?;
        }
        let mut tip = vec![0.0; rows * 2];
        let mut jac = vec![0.0; 2 * n];
        let mut p = [0.0; 2];
        for i in 0..rows {
            tip_and_jacobian(robot, &q[i * n..(i + 1) * n], &mut p, &mut jac);
            tip[2 * i] = p[0];
            tip[2 * i + 1] = p[1];
        }
        let q_end = &q[(rows - 1) * n..];
        let qd_end = &qd[(rows - 1) * n..];
        // `jac` holds the last row's tip Jacobian here.
        let v_end: Vec<f64> = (0..2)
            .map(|a| (0..n).map(|c| jac[a * n + c] * qd_end[c]).sum())
            .collect();
        let tip_rests = v_end[0].hypot(v_end[1]) <= TIP_REST_SPEED;
        let hold_tau = grasp_hold_torque(robot, q_end)?;
        let hold_tip = [tip[2 * (rows - 1)], tip[2 * (rows - 1) + 1]];
        let mean_dt = t[rows - 1] / (rows - 1) as f64;
        Ok(Reference {
            n,
            nu,
            actuated: robot.actuated_joints().to_vec(),
            limits: robot.torque_limits().to_vec(),
            t,
            mean_dt,
            q,
            qd,
            tau,
            tip,
            hold_tau,
            hold_tip,
            tip_rests,
        })
    }

    /// As [`Reference::new`] on the uniform grid `t_i = i·dt`.
    pub fn uniform(
        robot: &Robot,
        dt: f64,
        q: Vec<f64>,
        qd: Vec<f64>,
        tau: Vec<f64>,
    ) -> Result<Self> {
        if !(dt.is_finite() && dt > 0.0) {
            return Err(Error::param(
                "dt",
                format!("must be finite and positive, got {dt}"),
            ));
        }
        let rows = q.len() / robot.n().max(1);
        let t = (0..rows).map(|i| i as f64 * dt).collect();
        Self::new(robot, t, q, qd, tau)
    }

    /// The reference of RK4 knots `xs` (`(N+1)×2n`, `[q, q̇]`) with torques `us` (`N×nu`) held
    /// over steps of `h` s, sampled every `dt` s (plus the end): `q` the cubic Hermite spline
    /// through `(q_k, q̇_k)`, `q̇` its derivative, each sample's torque the one held over its
    /// step, the last sample's the one before (nothing acts after the end; as the Python
    /// `reference_samples`).
    pub fn from_knots(robot: &Robot, xs: &[f64], us: &[f64], h: f64, dt: f64) -> Result<Self> {
        let (n, nu) = (robot.n(), robot.nu());
        let big_n = us.len() / nu.max(1);
        if big_n == 0 || us.len() != big_n * nu || xs.len() != (big_n + 1) * 2 * n {
            return Err(Error::shape(
                "xs, us",
                "((N+1)×2n, N×nu) with N ≥ 1",
                format!("{} and {} values", xs.len(), us.len()),
            ));
        }
        if !(h.is_finite() && h > 0.0 && dt.is_finite() && dt > 0.0) {
            return Err(Error::param(
                "h, dt",
                format!("must be finite and positive, got {h} and {dt}"),
            ));
        }
        let duration = h * big_n as f64;
        if duration / dt > MAX_SAMPLES {
            return Err(Error::param(
                "dt",
                format!("{dt} s over {duration} s needs more than {MAX_SAMPLES} samples"),
            ));
        }
        let m = ((duration / dt) * (1.0 + 1e-12)).floor() as usize;
        let mut t: Vec<f64> = (0..=m).map(|j| j as f64 * dt).collect();
        if duration - t[m] > 1e-9 * dt {
            t.push(duration);
        } else {
            t[m] = duration;
        }
        let rows = t.len();
        let mut q = Vec::with_capacity(rows * n);
        let mut qd = Vec::with_capacity(rows * n);
        let mut tau = Vec::with_capacity(rows * nu);
        let mut x = vec![0.0; 2 * n];
        for (i, &s) in t.iter().enumerate() {
            hermite(xs, n, h, big_n, s, &mut x);
            q.extend_from_slice(&x[..n]);
            qd.extend_from_slice(&x[n..]);
            let s_held = if i + 1 == rows { t[rows - 2] } else { s };
            let k = ((s_held / h) as usize).min(big_n - 1);
            tau.extend_from_slice(&us[k * nu..(k + 1) * nu]);
        }
        Self::new(robot, t, q, qd, tau)
    }

    /// Number of links of the robot it was built for.
    pub fn n(&self) -> usize {
        self.n
    }
    /// Torque columns (the robot's actuated joints).
    pub fn nu(&self) -> usize {
        self.nu
    }
    /// The hold after a catch ([`crate::grasp::hold_law`]) about the reference at `t` (s; past
    /// the end its final pose with the holding torque), saturated: what `br.track(grasp=)`
    /// applies once the gripper has closed, for a controller driven from another simulator.
    /// Checked lengths.
    pub fn hold(&self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> Result<()> {
        crate::error::check_len("q", q, self.n)?;
        crate::error::check_len("qd", qd, self.n)?;
        crate::error::check_len("tau", tau, self.nu)?;
        check_finite("q", q)?;
        check_finite("qd", qd)?;
        let (mut q_ref, mut qd_ref) = (vec![0.0; self.n], vec![0.0; self.n]);
        let mut tau_ref = vec![0.0; self.nu];
        self.state_at(t, &mut q_ref, &mut qd_ref);
        self.tau_at(t, &mut tau_ref);
        crate::grasp::hold_law(&self.actuated, q, qd, &q_ref, &tau_ref, tau);
        crate::control::saturate(tau, &self.limits);
        Ok(())
    }
    /// Sample times `(M+1)`, s.
    pub fn times(&self) -> &[f64] {
        &self.t
    }
    /// Number of grid points, `M + 1`.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// Always false (a reference has at least two samples); for clippy's `len` convention.
    pub fn is_empty(&self) -> bool {
        false
    }
    /// End of the swing, `t_M`, s.
    pub fn duration(&self) -> f64 {
        self.t[self.t.len() - 1]
    }
    /// Whether the tip is at rest at the end of the swing (speed ≤ [`TIP_REST_SPEED`]): the
    /// plan ends with the gripper on the bar, so past its end the tip is held there.
    pub fn tip_rests_at_end(&self) -> bool {
        self.tip_rests
    }
    /// Torque held after the swing (n − 1), N·m: see the type's documentation.
    pub fn hold_torque(&self) -> &[f64] {
        &self.hold_tau
    }
    /// Samples `q` `(M+1)×n`, row-major.
    pub fn q(&self) -> &[f64] {
        &self.q
    }
    /// Samples `q̇` `(M+1)×n`, row-major.
    pub fn qd(&self) -> &[f64] {
        &self.qd
    }
    /// Samples `τ` `(M+1)×(n_actuated)`, row-major.
    pub fn tau(&self) -> &[f64] {
        &self.tau
    }

    /// Index `i` of the grid interval `[t_i, t_{i+1})` holding `t`, clamped to `0…M−1`.
    pub fn interval(&self, t: f64) -> usize {
        let m = self.t.len() - 1;
        match self.locate(t) {
            Where::At(i, _) => i.min(m - 1),
            Where::Hold => m - 1,
        }
    }

    fn locate(&self, t: f64) -> Where {
        let m = self.t.len() - 1;
        if t.is_nan() || t <= 0.0 {
            return Where::At(0, 0.0);
        }
        let end = self.t[m];
        let snap = 1e-9 * self.mean_dt;
        if t > end + snap {
            return Where::Hold;
        }
        if t >= end - snap {
            return Where::At(m, 0.0);
        }
        let mut i = ((t / self.mean_dt) as usize).min(m - 1);
        while i > 0 && self.t[i] > t {
            i -= 1;
        }
        while i + 1 < m && self.t[i + 1] <= t {
            i += 1;
        }
        // Snap to the grid so that grid times (accumulated in floating point) hit samples.
        let (a, b) = (self.t[i], self.t[i + 1]);
        if t - a <= snap {
            Where::At(i, 0.0)
        } else if b - t <= snap {
            Where::At(i + 1, 0.0)
        } else {
            Where::At(i, (t - a) / (b - a))
        }
    }

    fn lerp(buf: &[f64], width: usize, i: usize, w: f64, out: &mut [f64]) {
        let a = &buf[i * width..(i + 1) * width];
        if w == 0.0 {
            out.copy_from_slice(a);
        } else {
            let b = &buf[(i + 1) * width..(i + 2) * width];
            for k in 0..width {
                out[k] = a[k] + w * (b[k] - a[k]);
            }
        }
    }

    /// Reference state at time `t` into `q`, `qd` (n each).
    pub fn state_at(&self, t: f64, q: &mut [f64], qd: &mut [f64]) {
        match self.locate(t) {
            Where::At(i, w) => {
                Self::lerp(&self.q, self.n, i, w, q);
                Self::lerp(&self.qd, self.n, i, w, qd);
            }
            Where::Hold => {
                q.copy_from_slice(&self.q[(self.t.len() - 1) * self.n..]);
                qd.fill(0.0);
            }
        }
    }

    /// Reference torque at time `t` into `tau` (n − 1).
    pub fn tau_at(&self, t: f64, tau: &mut [f64]) {
        match self.locate(t) {
            Where::At(i, w) => Self::lerp(&self.tau, self.nu, i, w, tau),
            Where::Hold => tau.copy_from_slice(&self.hold_tau),
        }
    }

    /// Reference tip position at time `t`, m.
    pub fn tip_at(&self, t: f64) -> [f64; 2] {
        match self.locate(t) {
            Where::At(i, w) => {
                let mut out = [0.0; 2];
                Self::lerp(&self.tip, 2, i, w, &mut out);
                out
            }
            Where::Hold => self.hold_tip,
        }
    }
}

/// Least-norm torque holding `q` at rest with the tip grasping a bar: the static balance
/// `G(q) = B τ + Jᵀ λ` (λ the grasp force, N) has a one-parameter family of solutions for
/// n = 4; the one with the smallest ‖τ‖ solves the KKT system
/// `[[B Bᵀ, Jᵀ], [J, 0]] [μ; λ] = [G; 0]`, `τ = Bᵀ μ` (least squares if degenerate; `B Bᵀ` is
/// the diagonal of ones on the actuated joints).
fn grasp_hold_torque(robot: &Robot, q: &[f64]) -> Result<Vec<f64>> {
    let n = robot.n();
    let g = robot.gravity(q)?;
    let j = robot.tip_jacobian(q)?;
    let mut k = DMatrix::zeros(n + 2, n + 2);
    for &i in robot.actuated_joints() {
        k[(i, i)] = 1.0;
    }
    for r in 0..2 {
        for c in 0..n {
            k[(c, n + r)] = j[(r, c)];
            k[(n + r, c)] = j[(r, c)];
        }
    }
    let mut rhs = DVector::zeros(n + 2);
    rhs.rows_mut(0, n).copy_from(&g);
    let sol = k
        .svd(true, true)
        .solve(&rhs, 1e-12)
        .map_err(|e| Error::Solver {
            status: format!("hold torque: {e}"),
        })?;
    Ok(robot.actuated_joints().iter().map(|&i| sol[i]).collect())
}

/// Cubic Hermite interpolation of RK4 knots `xs` (`(N+1)×2n`, `[q, q̇]`, step `h`) at `s` s from
/// the first, clamped to `[0, N h]`: `q` from `(q_k, q̇_k)`, `q̇` its derivative.
pub(crate) fn hermite(xs: &[f64], n: usize, h: f64, big_n: usize, s: f64, out: &mut [f64]) {
    let nx = 2 * n;
    let s = s.clamp(0.0, h * big_n as f64);
    let k = ((s / h) as usize).min(big_n - 1);
    let u = (s / h - k as f64).clamp(0.0, 1.0);
    let (a, b) = (&xs[k * nx..(k + 1) * nx], &xs[(k + 1) * nx..(k + 2) * nx]);
    let (u2, u3) = (u * u, u * u * u);
    let (h00, h10, h01, h11) = (
        2.0 * u3 - 3.0 * u2 + 1.0,
        u3 - 2.0 * u2 + u,
        -2.0 * u3 + 3.0 * u2,
        u3 - u2,
    );
    let (d00, d10, d01, d11) = (
        6.0 * u2 - 6.0 * u,
        3.0 * u2 - 4.0 * u + 1.0,
        -6.0 * u2 + 6.0 * u,
        3.0 * u2 - 2.0 * u,
    );
    for i in 0..n {
        let (q0, v0, q1, v1) = (a[i], a[n + i], b[i], b[n + i]);
        out[i] = h00 * q0 + h10 * h * v0 + h01 * q1 + h11 * h * v1;
        out[n + i] = (d00 * q0 + d01 * q1) / h + d10 * v0 + d11 * v1;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two_sample_ref() -> (Robot, Reference) {
        let r = Robot::paper();
        let q = vec![-2.35, 0.0, -1.55, 0.0, -2.3, 0.1, -1.5, 0.0];
        let qd = vec![0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0];
        let tau = vec![1.0, 2.0, 3.0, 0.0, 0.0, 0.0];
        let rf = Reference::uniform(&r, 0.01, q, qd, tau).unwrap();
        (r, rf)
    }

    #[test]
    fn interpolates_and_holds() {
        let (_r, rf) = two_sample_ref();
        let (mut q, mut qd, mut tau) = ([0.0; 4], [0.0; 4], [0.0; 3]);
        rf.state_at(0.005, &mut q, &mut qd);
        assert!((q[0] + 2.325).abs() < 1e-12 && (qd[3] - 2.0).abs() < 1e-12);
        rf.state_at(0.01, &mut q, &mut qd);
        assert_eq!(qd, [1.0, 2.0, 3.0, 4.0]);
        rf.state_at(0.02, &mut q, &mut qd);
        assert_eq!(qd, [0.0; 4]);
        assert_eq!(q, [-2.3, 0.1, -1.5, 0.0]);
        rf.tau_at(0.02, &mut tau);
        assert_eq!(&tau[..], rf.hold_torque());
        rf.tau_at(-1.0, &mut tau);
        assert_eq!(tau, [1.0, 2.0, 3.0]);
    }

    #[test]
    fn hold_torque_balances_gravity_with_a_grasp_force() {
        let (r, rf) = two_sample_ref();
        let q = [-2.3, 0.1, -1.5, 0.0];
        let g = r.gravity(&q).unwrap();
        let j = r.tip_jacobian(&q).unwrap();
        let tau = rf.hold_torque();
        // The residual G − Bτ must lie in the range of Jᵀ: solve for λ by least squares.
        let mut resid = g.clone();
        for i in 1..4 {
            resid[i] -= tau[i - 1];
        }
        let jt = j.transpose();
        let lam = jt.clone().svd(true, true).solve(&resid, 1e-14).unwrap();
        let err = (&jt * lam - resid).amax();
        assert!(err < 1e-10, "gravity not balanced: {err}");
        // Least norm: τ is orthogonal to the torque part of the balance's null direction
        // (the kernel of [B, Jᵀ], one-dimensional for n = 4).
        let mut bal = DMatrix::zeros(4, 5);
        for i in 1..4 {
            bal[(i, i - 1)] = 1.0;
        }
        for r in 0..2 {
            for c in 0..4 {
                bal[(c, 3 + r)] = j[(r, c)];
            }
        }
        let svd = (bal.transpose() * &bal).symmetric_eigen();
        let k = svd.eigenvalues.imin();
        let null = svd.eigenvectors.column(k);
        assert!(svd.eigenvalues[k].abs() < 1e-12);
        let dot: f64 = (0..3).map(|i| tau[i] * null[i]).sum();
        assert!(dot.abs() < 1e-10, "not least-norm: τ·δτ = {dot}");
    }

    #[test]
    fn rejects_bad_shapes() {
        let r = Robot::paper();
        let e = Reference::uniform(&r, 0.01, vec![0.0; 8], vec![0.0; 8], vec![0.0; 5]).unwrap_err();
        assert!(e.to_string().contains("plan.tau"), "{e}");
        let e = Reference::uniform(&r, 0.01, vec![0.0; 4], vec![0.0; 4], vec![0.0; 3]).unwrap_err();
        assert!(e.to_string().contains("plan.t"), "{e}");
        let e = Reference::new(
            &r,
            vec![0.0, 0.01],
            vec![0.0; 7],
            vec![0.0; 8],
            vec![0.0; 6],
        )
        .unwrap_err();
        assert!(e.to_string().contains("plan.q"), "{e}");
        let e = Reference::new(&r, vec![0.0, 0.0], vec![0.0; 8], vec![0.0; 8], vec![0.0; 6])
            .unwrap_err();
        assert!(e.to_string().contains("increasing"), "{e}");
        let e = Reference::new(&r, vec![0.1, 0.2], vec![0.0; 8], vec![0.0; 8], vec![0.0; 6])
            .unwrap_err();
        assert!(e.to_string().contains("start at 0"), "{e}");
        let e =
            Reference::uniform(&r, -0.01, vec![0.0; 8], vec![0.0; 8], vec![0.0; 6]).unwrap_err();
        assert!(e.to_string().contains("dt"), "{e}");
        let mut q = vec![0.0; 8];
        q[3] = f64::NAN;
        let e = Reference::uniform(&r, 0.01, q, vec![0.0; 8], vec![0.0; 6]).unwrap_err();
        assert!(matches!(e, Error::NonFinite { .. }), "{e}");
    }

    #[test]
    fn hermite_reproduces_a_cubic() {
        // q(s) = s³ − s, q̇ = 3s² − 1 on knots h = 0.5: Hermite is exact for cubics.
        let h = 0.5;
        let xs: Vec<f64> = (0..=2)
            .flat_map(|k| {
                let s = k as f64 * h;
                [s * s * s - s, 3.0 * s * s - 1.0]
            })
            .collect();
        let mut out = [0.0; 2];
        for s in [0.0, 0.1, 0.37, 0.5, 0.81, 1.0] {
            hermite(&xs, 1, h, 2, s, &mut out);
            assert!((out[0] - (s * s * s - s)).abs() < 1e-12, "{s}");
            assert!((out[1] - (3.0 * s * s - 1.0)).abs() < 1e-12, "{s}");
        }
    }
}
