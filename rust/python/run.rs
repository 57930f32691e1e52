//! `RunResult`, the closed loop's typed histories, and the run options shared by the loop's
//! entry points (`closedloop.rs`).

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use super::convert::{to_py1, to_py2, PyCoreError};
use crate::control::{Push, RunOptions, RunResult};

/// Histories of one closed-loop run (the core `RunResult`): `K` steps, `n` links.
#[pyclass(name = "RunResult", module = "brachiation._core", frozen)]
pub struct PyRunResult {
    pub(super) inner: RunResult,
}

/// The `(rows, cols)` array getters of `RunResult`, one per history field.
macro_rules! history_getters {
    ($($name:ident: $cols:expr, $doc:literal;)*) => {
        #[pymethods]
        impl PyRunResult {
            $(
                #[doc = $doc]
                #[getter]
                fn $name<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
                    let cols: usize = ($cols)(&self.inner);
                    let v = self.inner.$name.clone();
                    to_py2(py, v.len() / cols.max(1), cols, v)
                }
            )*
        }
    };
}

history_getters! {
    q: |r: &RunResult| r.n, "(K+1, n) joint angles, rad.";
    qd: |r: &RunResult| r.n, "(K+1, n) joint rates, rad/s.";
    tau: |r: &RunResult| r.n - 1, "(K, n−1) applied torques, N·m.";
    tip: |_: &RunResult| 2, "(K+1, 2) tip positions, m.";
    tip_ref: |_: &RunResult| 2, "(K+1, 2) reference tip, m.";
    q_ref: |r: &RunResult| r.n, "(K+1, n) reference angles, rad.";
    qd_ref: |r: &RunResult| r.n, "(K+1, n) reference rates, rad/s.";
    tau_ref: |r: &RunResult| r.n - 1, "(K, n−1) reference torques, N·m.";
}

#[pymethods]
impl PyRunResult {
    /// (K+1,) times, s.
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.t.clone())
    }
    #[getter]
    fn solve_times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.solve_times.clone())
    }
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps()
    }
    #[getter]
    fn energy(&self) -> f64 {
        self.inner.energy()
    }
    #[getter]
    fn energy_abs(&self) -> f64 {
        self.inner.energy_abs()
    }
    #[getter]
    fn status(&self) -> String {
        self.inner.status()
    }
    #[getter]
    fn fallbacks(&self) -> usize {
        self.inner.fallbacks
    }
    #[getter]
    fn failure(&self) -> Option<String> {
        self.inner.failure.clone()
    }
    fn __repr__(&self) -> String {
        format!(
            "RunResult({} steps, dt={}, status={:?})",
            self.inner.steps(),
            self.inner.dt,
            self.inner.status()
        )
    }
}

/// A push as the Python layer passes it: `(t, link, fx, fy, duration, s)`.
pub(super) type PushTuple = (f64, usize, f64, f64, f64, Option<f64>);

/// The core run options from the binding arguments (pushes validated against `robot`).
pub(super) fn run_options(
    robot: &crate::model::Robot,
    dt: f64,
    steps: usize,
    (noise_q, noise_qd): (f64, f64),
    delay: usize,
    pushes: Vec<PushTuple>,
    seed: u64,
) -> PyResult<RunOptions> {
    let pushes = pushes
        .into_iter()
        .map(|(t, link, fx, fy, dur, s)| Push::new(robot, t, link, [fx, fy], dur, s))
        .collect::<crate::error::Result<Vec<_>>>()
        .map_err(PyCoreError::from)?;
    Ok(RunOptions {
        dt,
        steps,
        noise_q,
        noise_qd,
        delay,
        pushes,
        seed,
    })
}
