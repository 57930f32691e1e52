//! Controllers (`MpcCore`, `OpenLoopCore`, `PdCore`, `TvlqrCore`) and the closed-loop runner
//! (`run_closed_loop`). The public Python faces (`br.MPC`, `br.track`, …) live in
//! `brachiation/control.py` and `brachiation/simulate.py`, which resample the plan and call these.

use std::sync::Arc;

use nalgebra::DMatrix;
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::convert::{mat2, mat_to_py, to_py1, to_py2, vec1, PyCoreError};
use super::robot::PyRobot;
use super::ParameterError;
use crate::control::{
    run_closed_loop, Controller, OpenLoop, PdFeedforward, Push, Reference, RunOptions, RunResult,
    Tvlqr, TvlqrConfig,
};
use crate::linear::Discretization;
use crate::model::Robot;
use crate::mpc::{LinearizeAbout, Mpc, MpcConfig, Prediction, QpSettings};

/// A square weight from a 2-D array (`None`: keep the default).
fn weight(obj: Option<&Bound<'_, PyAny>>, name: &str, k: usize) -> PyResult<Option<DMatrix<f64>>> {
    match obj {
        None => Ok(None),
        Some(o) if o.is_none() => Ok(None),
        Some(o) => {
            let (_, v) = mat2(o, name, Some(k), k)?;
            Ok(Some(DMatrix::from_row_slice(k, k, &v)))
        }
    }
}

fn discretization(s: &str) -> PyResult<Discretization> {
    Discretization::parse(s).ok_or_else(|| {
        ParameterError::new_err(format!(
            "`discretization` must be \"exact\" or \"euler\", got {s:?}"
        ))
    })
}

/// Builds a reference for `robot` from plan arrays `t (M+1,)`, `q`, `qd (M+1, n)`,
/// `tau (M+1, n−1)`.
fn reference(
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

fn step_py<'py>(
    py: Python<'py>,
    c: &mut dyn Controller,
    n: usize,
    t: f64,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyArray1<f64>>> {
    // Non-finite states are the controller's business (it falls back), so only shapes here.
    let q = finite_or_not(q, "q", n)?;
    let qd = finite_or_not(qd, "qd", n)?;
    let mut tau = vec![0.0; n - 1];
    c.step(t, &q, &qd, &mut tau).map_err(PyCoreError)?;
    Ok(to_py1(py, tau))
}

/// A 1-D float vector of length `n`, NaN allowed (a sensor glitch must not raise).
fn finite_or_not(obj: &Bound<'_, PyAny>, arg: &str, n: usize) -> PyResult<Vec<f64>> {
    match vec1(obj, arg, Some(n)) {
        Ok(v) => Ok(v),
        Err(e) if super::NonFiniteError::matches(obj.py(), &e) => {
            let np = obj.py().import("numpy")?;
            let arr = np.call_method1("asarray", (obj, "float64"))?;
            arr.call_method0("tolist")?.extract()
        }
        Err(e) => Err(e),
    }
}

/// The linear MPC (Rust core). Use `brachiation.MPC`, which documents the defaults.
#[pyclass(name = "MpcCore", module = "brachiation._core")]
pub struct PyMpc {
    inner: Mpc,
}

#[pymethods]
impl PyMpc {
    #[new]
    #[pyo3(signature = (robot, horizon=None, dt=None, blocks=None, Q=None, W=None, R=None,
                        discretization="exact", prediction="nonlinear", linearize_about="applied",
                        tol=None, max_iter=None))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn new(
        robot: &PyRobot,
        horizon: Option<usize>,
        dt: Option<f64>,
        blocks: Option<Vec<usize>>,
        Q: Option<&Bound<'_, PyAny>>,
        W: Option<&Bound<'_, PyAny>>,
        R: Option<&Bound<'_, PyAny>>,
        discretization: &str,
        prediction: &str,
        linearize_about: &str,
        tol: Option<f64>,
        max_iter: Option<u32>,
    ) -> PyResult<Self> {
        let r = &robot.inner;
        let mut cfg = MpcConfig::paper_defaults(r);
        if let Some(h) = horizon {
            cfg.horizon = h;
            cfg.blocks = crate::mpc::default_blocks(h);
        }
        if let Some(b) = blocks {
            cfg.blocks = b;
        }
        if let Some(d) = dt {
            cfg.dt = d;
        }
        let n = r.n();
        if let Some(m) = weight(Q, "Q", 2 * n)? {
            cfg.q = m;
        }
        if let Some(m) = weight(W, "W", 2)? {
            cfg.w = m;
        }
        if let Some(m) = weight(R, "R", n - 1)? {
            cfg.r = m;
        }
        cfg.discretization = self::discretization(discretization)?;
        cfg.prediction = Prediction::parse(prediction).ok_or_else(|| {
            ParameterError::new_err(format!(
                "`prediction` must be \"nonlinear\" or \"linear\", got {prediction:?}"
            ))
        })?;
        cfg.linearize_about = match linearize_about {
            "applied" => LinearizeAbout::LastApplied,
            "reference" => LinearizeAbout::Reference,
            other => {
                return Err(ParameterError::new_err(format!(
                    "`linearize_about` must be \"applied\" or \"reference\", got {other:?}"
                )))
            }
        };
        let mut qp = QpSettings::default();
        if let Some(t) = tol {
            qp.tol = t;
        }
        if let Some(m) = max_iter {
            qp.max_iter = m;
        }
        cfg.qp = qp;
        Ok(PyMpc {
            inner: Mpc::new(r, cfg).map_err(PyCoreError)?,
        })
    }

    /// Sets the reference from plan arrays (already at the control rate).
    fn reset(
        &mut self,
        t: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let r = reference(self.inner.robot(), t, q, qd, tau)?;
        Ok(self.inner.reset(&r).map_err(PyCoreError)?)
    }

    /// Torque (n−1,) for the measured state at time t.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.inner.robot().n();
        step_py(py, &mut self.inner, n, t, q, qd)
    }

    /// The condensed QP at (t, q, qd) and Clarabel's solution, without applying it.
    fn qp<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let n = self.inner.robot().n();
        let q = vec1(q, "q", Some(n))?;
        let qd = vec1(qd, "qd", Some(n))?;
        let s = self.inner.qp_snapshot(t, &q, &qd).map_err(PyCoreError)?;
        let d = PyDict::new(py);
        d.set_item("P", mat_to_py(py, &s.p))?;
        d.set_item("q", to_py1(py, s.q))?;
        d.set_item("lb", to_py1(py, s.lb))?;
        d.set_item("ub", to_py1(py, s.ub))?;
        d.set_item("x", to_py1(py, s.x))?;
        d.set_item("z_upper", to_py1(py, s.z_upper))?;
        d.set_item("z_lower", to_py1(py, s.z_lower))?;
        d.set_item("status", format!("{:?}", s.info.status))?;
        d.set_item("iterations", s.info.iterations)?;
        Ok(d)
    }

    #[getter]
    fn horizon(&self) -> usize {
        self.inner.config().horizon
    }
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.config().dt
    }
    #[getter]
    fn blocks(&self) -> Vec<usize> {
        self.inner.config().blocks.clone()
    }
    #[getter]
    #[allow(non_snake_case)]
    fn Q<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        mat_to_py(py, &self.inner.config().q)
    }
    #[getter]
    #[allow(non_snake_case)]
    fn W<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        mat_to_py(py, &self.inner.config().w)
    }
    #[getter]
    #[allow(non_snake_case)]
    fn R<'py>(&self, py: Python<'py>) -> Bound<'py, numpy::PyArray2<f64>> {
        mat_to_py(py, &self.inner.config().r)
    }
    #[getter]
    fn discretization(&self) -> &'static str {
        self.inner.config().discretization.as_str()
    }
    #[getter]
    fn prediction(&self) -> &'static str {
        self.inner.config().prediction.as_str()
    }
    #[getter]
    fn tol(&self) -> f64 {
        self.inner.config().qp.tol
    }
    #[getter]
    fn max_iter(&self) -> u32 {
        self.inner.config().qp.max_iter
    }
    #[getter]
    fn n_variables(&self) -> usize {
        self.inner.n_variables()
    }
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot {
            inner: self.inner.robot().clone(),
        }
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
}

/// Open-loop replay of the planned torques (Rust core).
#[pyclass(name = "OpenLoopCore", module = "brachiation._core")]
pub struct PyOpenLoop {
    inner: OpenLoop,
}

#[pymethods]
impl PyOpenLoop {
    #[new]
    fn new() -> Self {
        PyOpenLoop {
            inner: OpenLoop::new(),
        }
    }
    /// Sets the reference; `robot` gives the chain the arrays belong to.
    fn reset(
        &mut self,
        robot: &PyRobot,
        t: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let r = reference(&robot.inner, t, q, qd, tau)?;
        Ok(self.inner.reset(&r).map_err(PyCoreError)?)
    }
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self
            .inner
            .n()
            .ok_or_else(|| PyCoreError(crate::control::no_reference()))?;
        step_py(py, &mut self.inner, n, t, q, qd)
    }
}

/// PD on the actuated joints plus the planned torque (Rust core).
#[pyclass(name = "PdCore", module = "brachiation._core")]
pub struct PyPd {
    inner: PdFeedforward,
    robot: Robot,
}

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
    fn reset(
        &mut self,
        t: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let r = reference(&self.robot, t, q, qd, tau)?;
        Ok(self.inner.reset(&r).map_err(PyCoreError)?)
    }
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.robot.n();
        step_py(py, &mut self.inner, n, t, q, qd)
    }
    #[getter]
    fn kp<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.kp().to_vec())
    }
    #[getter]
    fn kd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.kd().to_vec())
    }
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot {
            inner: self.robot.clone(),
        }
    }
}

/// Time-varying LQR along the plan (Rust core).
#[pyclass(name = "TvlqrCore", module = "brachiation._core")]
pub struct PyTvlqr {
    inner: Tvlqr,
    robot: Robot,
}

#[pymethods]
impl PyTvlqr {
    #[new]
    #[pyo3(signature = (robot, Q=None, R=None, W=None, Qf=None, terminal_scale=None,
                        discretization="exact"))]
    #[allow(non_snake_case)]
    fn new(
        robot: &PyRobot,
        Q: Option<&Bound<'_, PyAny>>,
        R: Option<&Bound<'_, PyAny>>,
        W: Option<&Bound<'_, PyAny>>,
        Qf: Option<&Bound<'_, PyAny>>,
        terminal_scale: Option<f64>,
        discretization: &str,
    ) -> PyResult<Self> {
        let r = &robot.inner;
        let n = r.n();
        let mut cfg = TvlqrConfig::defaults(r);
        if let Some(m) = weight(Q, "Q", 2 * n)? {
            cfg.q = m;
        }
        if let Some(m) = weight(R, "R", n - 1)? {
            cfg.r = m;
        }
        if let Some(m) = weight(W, "W", 2)? {
            cfg.w = m;
        }
        cfg.qf = weight(Qf, "Qf", 2 * n)?;
        if let Some(s) = terminal_scale {
            cfg.terminal_scale = s;
        }
        cfg.discretization = self::discretization(discretization)?;
        Ok(PyTvlqr {
            inner: Tvlqr::new(r, cfg).map_err(PyCoreError)?,
            robot: r.clone(),
        })
    }
    /// Sets the reference and runs the backward Riccati pass along it.
    fn reset(
        &mut self,
        py: Python<'_>,
        t: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
    ) -> PyResult<()> {
        let r = reference(&self.robot, t, q, qd, tau)?;
        let inner = &mut self.inner;
        Ok(py.detach(|| inner.reset(&r)).map_err(PyCoreError)?)
    }
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.robot.n();
        step_py(py, &mut self.inner, n, t, q, qd)
    }
    /// Gain K_k ((n−1), 2n) of grid interval k.
    fn gain<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
        let (n, nu) = (self.robot.n(), self.robot.nu());
        let g = self.inner.gain(k).ok_or_else(|| {
            ParameterError::new_err(format!(
                "`k` = {k} is not a grid interval of the reference (or reset was not called)"
            ))
        })?;
        Ok(to_py2(py, nu, 2 * n, g.to_vec()))
    }
    #[getter]
    fn robot(&self) -> PyRobot {
        PyRobot {
            inner: self.robot.clone(),
        }
    }
}

/// Runs `f` on the Rust controller inside any of the core controller classes, GIL released.
fn with_controller<F>(py: Python<'_>, ctrl: &Bound<'_, PyAny>, f: F) -> PyResult<CoreResultRun>
where
    F: FnOnce(&mut dyn Controller) -> crate::error::Result<RunResult> + Send,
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

type CoreResultRun = crate::error::Result<RunResult>;

/// The closed loop (see `rust/control/runner.rs`): returns a dict of histories.
#[pyfunction]
#[pyo3(signature = (plant, controller, t, q, qd, tau, dt, steps, noise_q=0.0, noise_qd=0.0,
                    delay=0, pushes=Vec::new(), seed=0, contact=None))]
#[allow(clippy::too_many_arguments)]
fn run_closed_loop_py<'py>(
    py: Python<'py>,
    plant: &PyRobot,
    controller: &Bound<'py, PyAny>,
    t: &Bound<'py, PyAny>,
    q: &Bound<'py, PyAny>,
    qd: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
    dt: f64,
    steps: usize,
    noise_q: f64,
    noise_qd: f64,
    delay: usize,
    pushes: Vec<(f64, usize, f64, f64, f64, Option<f64>)>,
    seed: u64,
    contact: Option<&Bound<'py, super::collision::PyContactModel>>,
) -> PyResult<Bound<'py, PyDict>> {
    let robot = plant.inner.clone();
    let reference = reference(&robot, t, q, qd, tau)?;
    let pushes = pushes
        .into_iter()
        .map(|(t, link, fx, fy, dur, s)| Push::new(&robot, t, link, [fx, fy], dur, s))
        .collect::<crate::error::Result<Vec<_>>>()
        .map_err(PyCoreError)?;
    let opts = RunOptions {
        dt,
        steps,
        noise_q,
        noise_qd,
        delay,
        pushes,
        seed,
    };
    // Free bodies and walls: the contact model is the runner's plant hook.
    let mut contact = contact.map(|c| c.try_borrow_mut()).transpose()?;
    let hook = contact.as_deref_mut().map(|m| &mut m.inner);
    let res = with_controller(py, controller, |c| {
        let hook = hook.map(|m| m as &mut dyn crate::control::PlantHook);
        run_closed_loop(&robot, &reference, c, &opts, hook)
    })?
    .map_err(PyCoreError)?;
    run_to_dict(py, res)
}

fn run_to_dict(py: Python<'_>, r: RunResult) -> PyResult<Bound<'_, PyDict>> {
    let (n, nu) = (r.n, r.n - 1);
    let k = r.steps();
    let d = PyDict::new(py);
    d.set_item("energy", r.energy())?;
    d.set_item("energy_abs", r.energy_abs())?;
    d.set_item("status", r.status())?;
    d.set_item("fallbacks", r.fallbacks)?;
    d.set_item("failure", r.failure.clone())?;
    d.set_item("t", to_py1(py, r.t))?;
    d.set_item("q", to_py2(py, k + 1, n, r.q))?;
    d.set_item("qd", to_py2(py, k + 1, n, r.qd))?;
    d.set_item("tau", to_py2(py, k, nu, r.tau))?;
    d.set_item("tip", to_py2(py, k + 1, 2, r.tip))?;
    d.set_item("tip_ref", to_py2(py, k + 1, 2, r.tip_ref))?;
    d.set_item("q_ref", to_py2(py, k + 1, n, r.q_ref))?;
    d.set_item("qd_ref", to_py2(py, k + 1, n, r.qd_ref))?;
    d.set_item("tau_ref", to_py2(py, k, nu, r.tau_ref))?;
    d.set_item("solve_times", to_py1(py, r.solve_times))?;
    Ok(d)
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMpc>()?;
    m.add_class::<PyOpenLoop>()?;
    m.add_class::<PyPd>()?;
    m.add_class::<PyTvlqr>()?;
    let f = wrap_pyfunction!(run_closed_loop_py, m)?;
    m.add("run_closed_loop", f)?;
    Ok(())
}
