//! Controllers (`MpcCore`, `OpenLoopCore`, `PdCore`, `TvlqrCore`); their settings are bound in
//! `settings.rs`, the closed loop's typed result in `run.rs` (the loop itself in
//! `closedloop.rs`). The public Python faces
//! (`br.MPC`, `br.track`, …) resample the plan and call these. Mechanical only: every rule
//! (defaults, parsing, validation, the blocks of a new horizon) is the core's.

use std::sync::Arc;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use super::convert::{mat2, to_py1, to_py2, vec1, PyCoreError};
use super::robot::PyRobot;
use super::run::PyRunResult;
use super::settings::{PyMpcSettings, PyQpSnapshot, PyTvlqrSettings};
use super::ParameterError;
use crate::control::{Controller, OpenLoop, PdFeedforward, Reference, Tvlqr, TvlqrConfig};
use crate::model::Robot;
use crate::mpc::Mpc;

/// Builds a reference for `robot` from plan arrays `t (M+1,)`, `q`, `qd (M+1, n)`,
/// `tau (M+1, n−1)`.
pub(super) fn reference(
    robot: &Robot,
    t: &Bound<'_, PyAny>,
    q: &Bound<'_, PyAny>,
    qd: &Bound<'_, PyAny>,
    tau: &Bound<'_, PyAny>,
) -> PyResult<Arc<Reference>> {
    let t = vec1(t, "plan.t", None)?;
    let rows = Some(t.len());
    let (_, q) = mat2(q, "plan.q", rows, robot.n())?;
    let (_, qd) = mat2(qd, "plan.qd", rows, robot.n())?;
    let (_, tau) = mat2(tau, "plan.tau", rows, robot.nu())?;
    Ok(Arc::new(
        Reference::new(robot, t, q, qd, tau).map_err(PyCoreError)?,
    ))
}

/// A 1-D float vector, NaN allowed (a sensor glitch must not raise); its length is checked by
/// the controller.
fn measurement(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vec<f64>> {
    match vec1(obj, arg, None) {
        Ok(v) => Ok(v),
        Err(e) if super::NonFiniteError::matches(obj.py(), &e) => {
            let np = obj.py().import("numpy")?;
            let arr = np.call_method1("asarray", (obj, "float64"))?;
            arr.call_method0("tolist")?.extract()
        }
        Err(e) => Err(e),
    }
}

/// `reset` and `step` of a controller class whose field `inner` is the core controller:
/// written once for all four.
macro_rules! controller_class {
    ($class:ty) => {
        #[pymethods]
        impl $class {
            /// Sets the reference from plan arrays at the control rate (`robot`: the chain
            /// they belong to), GIL released.
            fn reset(
                &mut self,
                py: Python<'_>,
                robot: &PyRobot,
                t: &Bound<'_, PyAny>,
                q: &Bound<'_, PyAny>,
                qd: &Bound<'_, PyAny>,
                tau: &Bound<'_, PyAny>,
            ) -> PyResult<()> {
                let r = reference(&robot.inner, t, q, qd, tau)?;
                let inner = &mut self.inner;
                Ok(py.detach(|| inner.reset(&r)).map_err(PyCoreError)?)
            }

            /// Torque (n−1,) N·m for the measured state `q`, `qd` (n,) at time `t` s.
            fn step<'py>(
                &mut self,
                py: Python<'py>,
                t: f64,
                q: &Bound<'py, PyAny>,
                qd: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                // Non-finite states are the controller's business (it falls back), and so
                // are the lengths (named in its error).
                let q = measurement(q, "q")?;
                let qd = measurement(qd, "qd")?;
                let mut tau = vec![0.0; q.len().saturating_sub(1)];
                self.inner.step(t, &q, &qd, &mut tau).map_err(PyCoreError)?;
                Ok(to_py1(py, tau))
            }

            /// `step`, and whether it fell back to the saturated reference torque.
            fn step_with_info<'py>(
                &mut self,
                py: Python<'py>,
                t: f64,
                q: &Bound<'py, PyAny>,
                qd: &Bound<'py, PyAny>,
            ) -> PyResult<(Bound<'py, PyArray1<f64>>, bool)> {
                let q = measurement(q, "q")?;
                let qd = measurement(qd, "qd")?;
                let mut tau = vec![0.0; q.len().saturating_sub(1)];
                let info = self.inner.step(t, &q, &qd, &mut tau).map_err(PyCoreError)?;
                Ok((to_py1(py, tau), info.fallback))
            }
        }
    };
}

/// A plan's reference at the control rate, evaluated at any time: the samples interpolated
/// linearly, then the final pose at rest with the grasp-holding torque (the core's
/// `Reference`, as every controller and the runner see it).
#[pyclass(name = "ReferenceCore", module = "brachiation._core", frozen)]
pub struct PyReference {
    inner: Arc<Reference>,
}

#[pymethods]
impl PyReference {
    #[new]
    fn new(
        robot: &PyRobot,
        t: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        Ok(PyReference {
            inner: reference(&robot.inner, t, q, qd, tau)?,
        })
    }
    /// Time of the last sample (the swing time T), s.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }
    /// `(q (n,), qd (n,), tau (n−1,), tip (2,))` at `t` s.
    #[allow(clippy::type_complexity)]
    fn at<'py>(
        &self,
        py: Python<'py>,
        t: f64,
    ) -> (
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
    ) {
        let r = &self.inner;
        let (mut q, mut qd, mut tau) = (vec![0.0; r.n()], vec![0.0; r.n()], vec![0.0; r.n() - 1]);
        r.state_at(t, &mut q, &mut qd);
        r.tau_at(t, &mut tau);
        let tip = r.tip_at(t).to_vec();
        (
            to_py1(py, q),
            to_py1(py, qd),
            to_py1(py, tau),
            to_py1(py, tip),
        )
    }
}

/// The `robot` getter of a controller class with a `robot` field.
macro_rules! robot_getter {
    ($class:ty) => {
        #[pymethods]
        impl $class {
            #[getter]
            fn robot(&self) -> PyRobot {
                PyRobot {
                    inner: self.robot.clone(),
                }
            }
        }
    };
}

/// The linear MPC (Rust core). Use `brachiation.MPC`, which documents the defaults.
#[pyclass(name = "MpcCore", module = "brachiation._core")]
pub struct PyMpc {
    inner: Mpc,
    robot: Robot,
}

controller_class!(PyMpc);
robot_getter!(PyMpc);

#[pymethods]
impl PyMpc {
    #[new]
    #[pyo3(signature = (robot, settings=None))]
    fn new(robot: &PyRobot, settings: Option<PyRef<'_, PyMpcSettings>>) -> PyResult<Self> {
        let r = &robot.inner;
        let settings = settings.map(|s| s.clone()).unwrap_or_default();
        Ok(PyMpc {
            inner: Mpc::new(r, settings.config(r)).map_err(PyCoreError)?,
            robot: r.clone(),
        })
    }

    /// The condensed QP at (t, q, qd) and Clarabel's solution, without applying it.
    fn qp(
        &mut self,
        t: f64,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
    ) -> PyResult<PyQpSnapshot> {
        let n = self.robot.n();
        let q = vec1(q, "q", Some(n))?;
        let qd = vec1(qd, "qd", Some(n))?;
        let inner = self.inner.qp_snapshot(t, &q, &qd).map_err(PyCoreError)?;
        Ok(PyQpSnapshot { inner })
    }

    /// The settings in effect, every field resolved (blocks and weights included).
    #[getter]
    fn settings(&self) -> PyMpcSettings {
        let c = self.inner.config();
        PyMpcSettings {
            horizon: c.horizon,
            dt: c.dt,
            blocks: Some(c.blocks.clone()),
            q: Some(c.q.clone()),
            w: Some(c.w.clone()),
            r: Some(c.r.clone()),
            discretization: c.discretization,
            prediction: c.prediction,
            linearize_about: c.linearize_about,
            qp: c.qp,
            obstacles: c.obstacles.clone(),
            clearance_margin: c.clearance_margin,
            slack_weight: c.slack_weight,
            clearance_steps: Some(c.clearance_steps.clone()),
            activation_distance: c.activation_distance,
            max_clearance_rows: c.max_clearance_rows,
        }
    }
    #[getter]
    fn n_variables(&self) -> usize {
        self.inner.n_variables()
    }
    /// Clarabel's status of the last step (`None` if it fell back before solving).
    #[getter]
    fn last_status(&self) -> Option<String> {
        self.inner.stats().status.map(|s| format!("{s:?}"))
    }
    #[getter]
    fn last_iterations(&self) -> u32 {
        self.inner.stats().iterations
    }
    /// Wall times (s) of the last step: (linearise + discretise + condense, QP solve).
    #[getter]
    fn last_times(&self) -> (f64, f64) {
        let s = self.inner.stats();
        (s.build_time, s.qp_time)
    }
    /// The torque (n−1,) N·m the actuators really applied over the last step: the next
    /// linearisation is about it.
    fn set_applied(&mut self, tau: &Bound<'_, PyAny>) -> PyResult<()> {
        let tau = vec1(tau, "applied", None)?;
        Ok(self.inner.set_applied(&tau).map_err(PyCoreError)?)
    }
}

// --- baselines ---------------------------------------------------------------------------------

/// Open-loop replay of the planned torques (Rust core).
#[pyclass(name = "OpenLoopCore", module = "brachiation._core")]
pub struct PyOpenLoop {
    inner: OpenLoop,
}

controller_class!(PyOpenLoop);

#[pymethods]
impl PyOpenLoop {
    #[new]
    fn new() -> Self {
        PyOpenLoop {
            inner: OpenLoop::new(),
        }
    }
}

/// PD on the actuated joints plus the planned torque (Rust core).
#[pyclass(name = "PdCore", module = "brachiation._core")]
pub struct PyPd {
    inner: PdFeedforward,
    robot: Robot,
}

controller_class!(PyPd);
robot_getter!(PyPd);

#[pymethods]
impl PyPd {
    #[new]
    fn new(robot: &PyRobot, kp: &Bound<'_, PyAny>, kd: &Bound<'_, PyAny>) -> PyResult<Self> {
        let kp = vec1(kp, "kp", None)?;
        let kd = vec1(kd, "kd", None)?;
        Ok(PyPd {
            inner: PdFeedforward::new(&robot.inner, &kp, &kd).map_err(PyCoreError)?,
            robot: robot.inner.clone(),
        })
    }
    #[getter]
    fn kp<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.kp().to_vec())
    }
    #[getter]
    fn kd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.kd().to_vec())
    }
}

/// Time-varying LQR along the plan (Rust core).
#[pyclass(name = "TvlqrCore", module = "brachiation._core")]
pub struct PyTvlqr {
    inner: Tvlqr,
    robot: Robot,
}

controller_class!(PyTvlqr);
robot_getter!(PyTvlqr);

#[pymethods]
impl PyTvlqr {
    #[new]
    #[pyo3(signature = (robot, settings=None))]
    fn new(robot: &PyRobot, settings: Option<PyRef<'_, PyTvlqrSettings>>) -> PyResult<Self> {
        let r = &robot.inner;
        let mut cfg = TvlqrConfig::defaults(r);
        if let Some(s) = settings.map(|s| s.clone()) {
            cfg.q = s.q.unwrap_or(cfg.q);
            cfg.r = s.r.unwrap_or(cfg.r);
            cfg.w = s.w.unwrap_or(cfg.w);
            cfg.qf = s.qf;
            cfg.terminal_scale = s.terminal_scale;
            cfg.discretization = s.discretization;
        }
        Ok(PyTvlqr {
            inner: Tvlqr::new(r, cfg).map_err(PyCoreError)?,
            robot: r.clone(),
        })
    }
    /// Gain K_k ((n−1), 2n) of grid interval k.
    fn gain<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (n, nu) = (self.robot.n(), self.robot.nu());
        let g = self.inner.gain(k).ok_or_else(|| {
            ParameterError::new_err(format!(
                "`k` = {k} is not a grid interval of the reference (or reset was not called)"
            ))
        })?;
        Ok(to_py2(py, nu, 2 * n, g.to_vec()))
    }
}

// --- closed loop -------------------------------------------------------------------------------

/// Runs `f` on the Rust controller inside any of the core controller classes, GIL released.
pub(super) fn with_controller<F, T>(py: Python<'_>, ctrl: &Bound<'_, PyAny>, f: F) -> PyResult<T>
where
    F: FnOnce(&mut dyn Controller) -> T + Send,
    T: Send,
{
    macro_rules! try_class {
        ($t:ty) => {
            if let Ok(c) = ctrl.cast::<$t>() {
                let mut c = c.try_borrow_mut()?;
                let inner: &mut dyn Controller = &mut c.inner;
                return Ok(py.detach(move || f(inner)));
            }
        };
    }
    try_class!(PyMpc);
    try_class!(PyTvlqr);
    try_class!(PyPd);
    try_class!(PyOpenLoop);
    Err(ParameterError::new_err(
        "`controller` must be a brachiation controller (MPC, TVLQR, PDFeedforward, OpenLoop)",
    ))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMpcSettings>()?;
    m.add_class::<PyTvlqrSettings>()?;
    m.add_class::<PyQpSnapshot>()?;
    m.add_class::<PyMpc>()?;
    m.add_class::<PyOpenLoop>()?;
    m.add_class::<PyPd>()?;
    m.add_class::<PyTvlqr>()?;
    m.add_class::<PyRunResult>()?;
    m.add_class::<PyReference>()?;
    Ok(())
}
