//! Controllers (`MpcCore`, `OpenLoopCore`, `PdCore`, `TvlqrCore`), their settings
//! (`MPCSettings`, `TVLQRSettings`: field-for-field mirrors of the core `MpcConfig` and
//! `TvlqrConfig`, defaults read from the core) and the closed loop's typed result
//! (`RunResult`; the loop itself is bound in `closedloop.rs`). The public Python faces
//! (`br.MPC`, `br.track`, …) resample the plan and call these. Mechanical only: every rule
//! (defaults, parsing, validation, the blocks of a new horizon) is the core's.

use std::sync::Arc;

use nalgebra::DMatrix;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use super::convert::{mat2, mat_to_py, square, to_py1, to_py2, vec1, PyCoreError};
use super::robot::PyRobot;
use super::ParameterError;
use crate::control::{
    Controller, OpenLoop, PdFeedforward, Push, Reference, RunOptions, RunResult, Tvlqr, TvlqrConfig,
};
use crate::linear::Discretization;
use crate::model::Robot;
use crate::mpc::{LinearizeAbout, Mpc, MpcConfig, Prediction, QpSettings};
use crate::scene::Obstacle;

/// An optional square weight (`None` or Python `None`: the core's default for the robot).
fn weight(obj: Option<&Bound<'_, PyAny>>, name: &str) -> PyResult<Option<DMatrix<f64>>> {
    match obj {
        Some(o) if !o.is_none() => Ok(Some(square(o, name)?)),
        _ => Ok(None),
    }
}

fn weight_to_py<'py>(
    py: Python<'py>,
    w: &Option<DMatrix<f64>>,
) -> Option<Bound<'py, PyArray2<f64>>> {
    w.as_ref().map(|m| mat_to_py(py, m))
}

/// The weight getters of a settings class (`None`: the core's default for the robot).
macro_rules! weight_getters {
    ($class:ty: $($name:ident => $field:ident),*) => {
        #[pymethods]
        impl $class {
            $(
                #[getter]
                #[allow(non_snake_case)]
                fn $name<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray2<f64>>> {
                    weight_to_py(py, &self.$field)
                }
            )*
        }
    };
}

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

// --- MPC ---------------------------------------------------------------------------------------

/// Every field of the core `MpcConfig`; `blocks`, `Q`, `W`, `R`, `clearance_steps` left `None`
/// take the core's default for the robot (the blocks and clearance steps: their defaults for
/// `horizon`).
#[pyclass(name = "MPCSettings", module = "brachiation._core", frozen)]
#[derive(Clone)]
pub struct PyMpcSettings {
    horizon: usize,
    dt: f64,
    blocks: Option<Vec<usize>>,
    q: Option<DMatrix<f64>>,
    w: Option<DMatrix<f64>>,
    r: Option<DMatrix<f64>>,
    discretization: Discretization,
    prediction: Prediction,
    linearize_about: LinearizeAbout,
    qp: QpSettings,
    obstacles: Vec<Obstacle>,
    clearance_margin: f64,
    slack_weight: f64,
    clearance_steps: Option<Vec<usize>>,
    activation_distance: f64,
    max_clearance_rows: usize,
}

impl Default for PyMpcSettings {
    /// The core's defaults (`MpcConfig::HORIZON`, `DT`, the enums' and `QpSettings`'s).
    fn default() -> Self {
        PyMpcSettings {
            horizon: MpcConfig::HORIZON,
            dt: MpcConfig::DT,
            blocks: None,
            q: None,
            w: None,
            r: None,
            discretization: Discretization::default(),
            prediction: Prediction::default(),
            linearize_about: LinearizeAbout::default(),
            qp: QpSettings::default(),
            obstacles: Vec::new(),
            clearance_margin: MpcConfig::CLEARANCE_MARGIN,
            slack_weight: MpcConfig::SLACK_WEIGHT,
            clearance_steps: None,
            activation_distance: MpcConfig::ACTIVATION_DISTANCE,
            max_clearance_rows: MpcConfig::MAX_CLEARANCE_ROWS,
        }
    }
}

impl PyMpcSettings {
    fn config(&self, robot: &Robot) -> MpcConfig {
        let mut cfg = MpcConfig::paper_defaults(robot);
        cfg.set_horizon(self.horizon);
        if let Some(b) = &self.blocks {
            cfg.blocks = b.clone();
        }
        cfg.dt = self.dt;
        cfg.q = self.q.clone().unwrap_or(cfg.q);
        cfg.w = self.w.clone().unwrap_or(cfg.w);
        cfg.r = self.r.clone().unwrap_or(cfg.r);
        cfg.discretization = self.discretization;
        cfg.prediction = self.prediction;
        cfg.linearize_about = self.linearize_about;
        cfg.qp = self.qp;
        cfg.obstacles = self.obstacles.clone();
        cfg.clearance_margin = self.clearance_margin;
        cfg.slack_weight = self.slack_weight;
        if let Some(s) = &self.clearance_steps {
            cfg.clearance_steps = s.clone();
        }
        cfg.activation_distance = self.activation_distance;
        cfg.max_clearance_rows = self.max_clearance_rows;
        cfg
    }
}

weight_getters!(PyMpcSettings: Q => q, W => w, R => r);

#[pymethods]
impl PyMpcSettings {
    #[new]
    #[pyo3(signature = (horizon=MpcConfig::HORIZON, dt=MpcConfig::DT, blocks=None, Q=None,
                        W=None, R=None, discretization=Discretization::default().as_str(),
                        prediction=Prediction::default().as_str(),
                        linearize_about=LinearizeAbout::default().as_str(),
                        tol=QpSettings::default().tol, max_iter=QpSettings::default().max_iter,
                        obstacles=None, clearance_margin=MpcConfig::CLEARANCE_MARGIN,
                        slack_weight=MpcConfig::SLACK_WEIGHT, clearance_steps=None,
                        activation_distance=MpcConfig::ACTIVATION_DISTANCE,
                        max_clearance_rows=MpcConfig::MAX_CLEARANCE_ROWS))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn new(
        horizon: usize,
        dt: f64,
        blocks: Option<Vec<usize>>,
        Q: Option<&Bound<'_, PyAny>>,
        W: Option<&Bound<'_, PyAny>>,
        R: Option<&Bound<'_, PyAny>>,
        discretization: &str,
        prediction: &str,
        linearize_about: &str,
        tol: f64,
        max_iter: u32,
        obstacles: Option<&Bound<'_, PyAny>>,
        clearance_margin: f64,
        slack_weight: f64,
        clearance_steps: Option<Vec<usize>>,
        activation_distance: f64,
        max_clearance_rows: usize,
    ) -> PyResult<Self> {
        let obstacles = match obstacles {
            Some(o) if !o.is_none() => super::collision::obstacle_list(o, "obstacles")?,
            _ => Vec::new(),
        };
        Ok(PyMpcSettings {
            obstacles,
            clearance_margin,
            slack_weight,
            clearance_steps,
            activation_distance,
            max_clearance_rows,
            horizon,
            dt,
            blocks,
            q: weight(Q, "Q")?,
            w: weight(W, "W")?,
            r: weight(R, "R")?,
            discretization: Discretization::parse(discretization).map_err(PyCoreError)?,
            prediction: Prediction::parse(prediction).map_err(PyCoreError)?,
            linearize_about: LinearizeAbout::parse(linearize_about).map_err(PyCoreError)?,
            qp: QpSettings { tol, max_iter },
        })
    }
    #[getter]
    fn horizon(&self) -> usize {
        self.horizon
    }
    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }
    #[getter]
    fn blocks(&self) -> Option<Vec<usize>> {
        self.blocks.clone()
    }
    #[getter]
    fn discretization(&self) -> &'static str {
        self.discretization.as_str()
    }
    #[getter]
    fn prediction(&self) -> &'static str {
        self.prediction.as_str()
    }
    #[getter]
    fn linearize_about(&self) -> &'static str {
        self.linearize_about.as_str()
    }
    #[getter]
    fn tol(&self) -> f64 {
        self.qp.tol
    }
    #[getter]
    fn max_iter(&self) -> u32 {
        self.qp.max_iter
    }
    #[getter]
    fn obstacles(&self) -> Vec<super::scene::PyObstacle> {
        self.obstacles
            .iter()
            .map(|o| super::scene::PyObstacle { inner: *o })
            .collect()
    }
    #[getter]
    fn clearance_margin(&self) -> f64 {
        self.clearance_margin
    }
    #[getter]
    fn slack_weight(&self) -> f64 {
        self.slack_weight
    }
    #[getter]
    fn clearance_steps(&self) -> Option<Vec<usize>> {
        self.clearance_steps.clone()
    }
    #[getter]
    fn activation_distance(&self) -> f64 {
        self.activation_distance
    }
    #[getter]
    fn max_clearance_rows(&self) -> usize {
        self.max_clearance_rows
    }
    fn __repr__(&self) -> String {
        format!(
            "MPCSettings(horizon={}, dt={}, blocks={:?}, discretization={:?}, prediction={:?}, \
             linearize_about={:?}, tol={}, max_iter={}, obstacles={}, clearance_margin={}, \
             slack_weight={}, clearance_steps={:?}, activation_distance={}, \
             max_clearance_rows={})",
            self.horizon,
            self.dt,
            self.blocks,
            self.discretization.as_str(),
            self.prediction.as_str(),
            self.linearize_about.as_str(),
            self.qp.tol,
            self.qp.max_iter,
            self.obstacles.len(),
            self.clearance_margin,
            self.slack_weight,
            self.clearance_steps,
            self.activation_distance,
            self.max_clearance_rows
        )
    }
}

/// The condensed QP of one MPC step and Clarabel's solution: `min ½ vᵀ P v + qᵀ v`,
/// `lb ≤ v ≤ ub`.
#[pyclass(name = "QPSnapshot", module = "brachiation._core", frozen)]
pub struct PyQpSnapshot {
    inner: crate::mpc::QpSnapshot,
}

#[pymethods]
impl PyQpSnapshot {
    #[getter]
    #[allow(non_snake_case)]
    fn P<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mat_to_py(py, &self.inner.p)
    }
    #[getter]
    fn status(&self) -> String {
        format!("{:?}", self.inner.info.status)
    }
    #[getter]
    fn iterations(&self) -> u32 {
        self.inner.info.iterations
    }
    /// (R, 3) int: `(step, link, obstacle)` of each clearance row in use (step 1-based).
    #[getter]
    fn clearance_pairs(&self) -> Vec<(usize, usize, usize)> {
        let c = &self.inner.clearance;
        c.iter().map(|r| (r.step, r.link, r.obstacle)).collect()
    }
    /// (R, nv) coefficients of the clearance rows: predicted clearance = `clearance_b + A v`, m.
    #[getter]
    #[allow(non_snake_case)]
    fn clearance_A<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let c = &self.inner.clearance;
        let nv = self.inner.x.len();
        let flat: Vec<f64> = c.iter().flat_map(|r| r.a.iter().copied()).collect();
        to_py2(py, c.len(), nv, flat)
    }
    /// (R,) predicted clearances at `v = 0`, margin included, m.
    #[getter]
    fn clearance_b<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.clearance.iter().map(|r| r.b).collect())
    }
    /// (R,) nominal clearances `c(q̄_k)` of the rows, margin included, m.
    #[getter]
    fn clearance_nominal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.clearance.iter().map(|r| r.nominal).collect())
    }
    /// The clearance slack ≥ 0 shared by the rows in Clarabel's solution, m.
    #[getter]
    fn slack(&self) -> f64 {
        self.inner.slack
    }
}

/// The `(nv,)` vector getters of `QPSnapshot`.
macro_rules! snapshot_getters {
    ($($name:ident: $doc:literal;)*) => {
        #[pymethods]
        impl PyQpSnapshot {
            $(
                #[doc = $doc]
                #[getter]
                fn $name<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
                    to_py1(py, self.inner.$name.clone())
                }
            )*
        }
    };
}

snapshot_getters! {
    q: "(nv,) linear term.";
    lb: "(nv,) lower bounds.";
    ub: "(nv,) upper bounds.";
    x: "(nv,) Clarabel's solution.";
    z_upper: "(nv,) duals ≥ 0 of `v ≤ ub`.";
    z_lower: "(nv,) duals ≥ 0 of `v ≥ lb`.";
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

// --- TVLQR -------------------------------------------------------------------------------------

/// Every field of the core `TvlqrConfig`; weights left `None` take the core's default for
/// the robot (`Qf = None`: `terminal_scale` stage weights).
#[pyclass(name = "TVLQRSettings", module = "brachiation._core", frozen)]
#[derive(Clone)]
pub struct PyTvlqrSettings {
    q: Option<DMatrix<f64>>,
    r: Option<DMatrix<f64>>,
    w: Option<DMatrix<f64>>,
    qf: Option<DMatrix<f64>>,
    terminal_scale: f64,
    discretization: Discretization,
}

weight_getters!(PyTvlqrSettings: Q => q, R => r, W => w, Qf => qf);

#[pymethods]
impl PyTvlqrSettings {
    #[new]
    #[pyo3(signature = (Q=None, R=None, W=None, Qf=None,
                        terminal_scale=TvlqrConfig::TERMINAL_SCALE,
                        discretization=Discretization::default().as_str()))]
    #[allow(non_snake_case)]
    fn new(
        Q: Option<&Bound<'_, PyAny>>,
        R: Option<&Bound<'_, PyAny>>,
        W: Option<&Bound<'_, PyAny>>,
        Qf: Option<&Bound<'_, PyAny>>,
        terminal_scale: f64,
        discretization: &str,
    ) -> PyResult<Self> {
        Ok(PyTvlqrSettings {
            q: weight(Q, "Q")?,
            r: weight(R, "R")?,
            w: weight(W, "W")?,
            qf: weight(Qf, "Qf")?,
            terminal_scale,
            discretization: Discretization::parse(discretization).map_err(PyCoreError)?,
        })
    }
    #[getter]
    fn terminal_scale(&self) -> f64 {
        self.terminal_scale
    }
    #[getter]
    fn discretization(&self) -> &'static str {
        self.discretization.as_str()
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
        .map_err(PyCoreError)?;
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
