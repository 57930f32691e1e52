//! `SwingSolver` and `SwingSolution`: the swing optimal-control solver of `crate::ocp`.

use numpy::PyArray2;
use pyo3::prelude::*;

use super::collision::obstacle_list;
use super::convert::{mat2, to_py2, vec1, CoreResult, ParameterError, PyCoreError};
use super::robot::PyRobot;
use crate::ocp::{Approach, Solution, Solver, SolverSettings, SwingProblem, SwingTime};
use crate::scene::DEFAULT_MARGIN;

/// The remaining swing as a constrained optimal-control problem, solved in Rust by box-FDDP
/// inside an augmented Lagrangian (the Rust core's ``ocp`` module documents the method).
///
/// Cost ``Σ_{k=0}^{N} qd_kᵀ Q1 qd_k + Σ_{k=0}^{N−1} tau_kᵀ R1 tau_k`` (``tau_N = 0``) on the
/// knots of ``x_{k+1} = RK4(x_k, tau_k, h)`` (the plant's integrator), ``h = T/N``, with the
/// torque box, the robot's joint position and speed bounds and the clearance
/// ``≥ margin`` to every obstacle at every knot, and the tip on ``target`` at zero tip speed.
/// Derivatives are analytic (chain rule through the RK4 stages), never finite differences.
///
/// Keep one instance per control loop: its buffers are reused when the problem's size
/// repeats. ``solve`` releases the GIL while it runs.
#[pyclass(name = "SwingSolver", module = "brachiation._core")]
#[derive(Default)]
pub struct PySwingSolver {
    inner: Solver,
}

/// The result of :meth:`SwingSolver.solve`.
#[pyclass(name = "SwingSolution", module = "brachiation._core", frozen)]
pub struct PySwingSolution {
    inner: Solution,
    nx: usize,
    nu: usize,
}

fn square(obj: Option<&Bound<'_, PyAny>>, arg: &str, n: usize, diag: f64) -> PyResult<Vec<f64>> {
    match obj {
        Some(o) => Ok(mat2(o, arg, Some(n), n)?.1),
        None => {
            let mut m = vec![0.0; n * n];
            (0..n).for_each(|i| m[i * n + i] = diag);
            Ok(m)
        }
    }
}

#[pymethods]
impl PySwingSolver {
    #[new]
    fn new() -> Self {
        PySwingSolver::default()
    }

    /// Solves the swing from ``x0`` to ``target``.
    ///
    /// Args:
    ///     robot: the model.
    ///     x0: (2n,) start state [q, qd], rad and rad/s (within the robot's bounds).
    ///     target: (2,) the bar, m.
    ///     knots: number of steps N ≥ 2.
    ///     T: swing time, s (> 0); with ``T_bounds`` the initial guess of a free one
    ///         (default: the bounds' midpoint).
    ///     T_bounds: ``(T_min, T_max)`` s for a free swing time (the step ``T/N`` is a
    ///         decision variable of the DDP).
    ///     obstacles: sequence of ``Obstacle``.
    ///     margin: clearance kept from every obstacle, m (≥ 0).
    ///     Q1: (n, n) joint-speed weight (default ``I``).
    ///     R1: (n_actuated, n_actuated) torque weight (default ``10·I``).
    ///     torque_limits: (n_actuated,) N·m, each within the robot's limit (default: those).
    ///     warm_xs: (N + 1, 2n) warm-start states (e.g. the rest of the current plan); its
    ///         first row is replaced by ``x0``. Needs ``warm_us``.
    ///     warm_us: (N, n_actuated) warm-start torques, N·m.
    ///     approach: ``None``, or ``(duration, speed)`` (s, m/s): at the knots of the last
    ///         ``duration`` before the final one the tip moves at most at ``speed``; the knots
    ///         are counted on the initial step ``T/N`` (the ``Planner``'s ``approach``).
    ///     tol_constraint: largest constraint violation of a converged solution.
    ///     max_iterations: DDP iterations at most.
    ///
    /// Returns:
    ///     a ``SwingSolution``; its ``status`` is ``"converged"``, ``"iteration_limit"`` or
    ///     ``"infeasible"`` (a solve that does not converge is returned, not raised).
    ///
    /// Raises ``ShapeError``, ``NonFiniteError`` or ``ParameterError`` (all ``ValueError``)
    /// naming the bad argument: wrong shapes, NaN, ``T_min > T_max``, no torque at all, a
    /// start outside the bounds; ``UnreachableTargetError`` (a ``ParameterError``) for a target
    /// beyond the chain's reach or inside an obstacle.
    #[pyo3(signature = (robot, x0, target, knots, T=None, *, T_bounds=None, obstacles=None,
                        margin=DEFAULT_MARGIN, Q1=None, R1=None, torque_limits=None,
                        warm_xs=None, warm_us=None, approach=None, tol_constraint=1e-6,
                        max_iterations=500))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn solve(
        &mut self,
        py: Python<'_>,
        robot: &PyRobot,
        x0: &Bound<'_, PyAny>,
        target: &Bound<'_, PyAny>,
        knots: usize,
        T: Option<f64>,
        T_bounds: Option<(f64, f64)>,
        obstacles: Option<&Bound<'_, PyAny>>,
        margin: f64,
        Q1: Option<&Bound<'_, PyAny>>,
        R1: Option<&Bound<'_, PyAny>>,
        torque_limits: Option<&Bound<'_, PyAny>>,
        warm_xs: Option<&Bound<'_, PyAny>>,
        warm_us: Option<&Bound<'_, PyAny>>,
        approach: Option<(f64, f64)>,
        tol_constraint: f64,
        max_iterations: usize,
    ) -> CoreResult<PySwingSolution> {
        let r = &robot.inner;
        let (n, nu) = (r.n(), r.nu());
        let x0 = vec1(x0, "x0", Some(2 * n))?;
        let target = vec1(target, "target", Some(2))?;
        let time = match (T, T_bounds) {
            (Some(t), None) => SwingTime::Fixed(t),
            (guess, Some((lo, hi))) => SwingTime::Free {
                min: lo,
                max: hi,
                guess: guess.unwrap_or(0.5 * (lo + hi)),
            },
            _ => {
                return Err(ParameterError::new_err(
                    "give `T` (a fixed swing time, s) or `T_bounds` ((T_min, T_max) s, a free \
                     one, with `T` as its initial guess)",
                )
                .into())
            }
        };
        let mut p = SwingProblem::new(r, &x0, [target[0], target[1]], knots, 1.0);
        p.time = time;
        p.q1 = square(Q1, "Q1", n, 1.0)?;
        p.r1 = square(R1, "R1", nu, 10.0)?;
        p.margin = margin;
        if let Some(o) = obstacles {
            p.obstacles = obstacle_list(o, "obstacles")?;
        }
        if let Some(t) = torque_limits {
            p.torque_limits = vec1(t, "torque_limits", Some(nu))?;
        }
        let warm = match (warm_xs, warm_us) {
            (Some(xs), Some(us)) => Some((
                mat2(xs, "warm_xs", Some(knots + 1), 2 * n)?.1,
                mat2(us, "warm_us", Some(knots), nu)?.1,
            )),
            (None, None) => None,
            _ => {
                return Err(ParameterError::new_err(
                    "`warm_xs` and `warm_us` go together: give both or neither",
                )
                .into())
            }
        };
        if let Some((duration, speed)) = approach {
            let t0 = match time {
                SwingTime::Fixed(t) => t,
                SwingTime::Free { guess, .. } => guess,
            };
            if !(duration.is_finite() && duration >= 0.0 && t0 > 0.0) {
                return Err(ParameterError::new_err(format!(
                    "`approach` = ({duration}, {speed}) needs a finite duration ≥ 0 s"
                ))
                .into());
            }
            let knots_in = (duration / (t0 / knots as f64) - 1e-9).ceil().max(0.0) as usize;
            p.approach = Some(Approach {
                knots: knots_in.min(knots),
                speed,
            });
        }
        let settings = SolverSettings {
            tol_constraint,
            max_iterations,
            ..SolverSettings::default()
        };
        let solver = &mut self.inner;
        let sol = py
            .detach(|| {
                let w = warm.as_ref().map(|(a, b)| (&a[..], &b[..]));
                solver.solve(&p, w, &settings)
            })
            .map_err(PyCoreError::from)?;
        Ok(PySwingSolution {
            inner: sol,
            nx: 2 * n,
            nu,
        })
    }
}

#[pymethods]
impl PySwingSolution {
    /// (N + 1, 2n) states [q, qd] at the knots, rad and rad/s.
    #[getter]
    fn xs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows = self.inner.xs.len() / self.nx;
        to_py2(py, rows, self.nx, self.inner.xs.clone())
    }

    /// (N, n_actuated) torques, N·m; row k is held over step k.
    #[getter]
    fn us<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let rows = self.inner.us.len() / self.nu;
        to_py2(py, rows, self.nu, self.inner.us.clone())
    }

    /// Swing time, s (the one found, for a free time).
    #[getter]
    #[allow(non_snake_case)]
    fn T(&self) -> f64 {
        self.inner.t
    }

    /// The problem's cost (no penalty terms).
    #[getter]
    fn cost(&self) -> f64 {
        self.inner.cost
    }

    /// DDP iterations (backward and forward passes), over all outer iterations.
    #[getter]
    fn iterations(&self) -> usize {
        self.inner.iterations
    }

    /// Augmented-Lagrangian outer iterations.
    #[getter]
    fn outer_iterations(&self) -> usize {
        self.inner.outer_iterations
    }

    /// Largest constraint violation (m, m/s, rad, rad/s alike).
    #[getter]
    fn max_violation(&self) -> f64 {
        self.inner.max_violation
    }

    /// ``"converged"``, ``"iteration_limit"`` or ``"infeasible"``.
    #[getter]
    fn status(&self) -> &'static str {
        self.inner.status.as_str()
    }

    fn __repr__(&self) -> String {
        format!(
            "SwingSolution(status='{}', T={:.4}, cost={:.6}, iterations={}, max_violation={:.2e})",
            self.inner.status.as_str(),
            self.inner.t,
            self.inner.cost,
            self.inner.iterations,
            self.inner.max_violation
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PySwingSolver>()?;
    m.add_class::<PySwingSolution>()?;
    Ok(())
}
