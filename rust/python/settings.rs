//! `MPCSettings` and `TVLQRSettings`: field-for-field mirrors of the core `MpcConfig` and
//! `TvlqrConfig`, defaults read from the core; and `QPSnapshot`, one MPC step's QP. Mechanical
//! only: every rule (defaults, parsing, validation, the blocks of a new horizon) is the core's.

use nalgebra::DMatrix;
use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use super::convert::{mat_to_py, square, to_py1, to_py2, PyCoreError};
use crate::control::TvlqrConfig;
use crate::linear::Discretization;
use crate::model::Robot;
use crate::mpc::{LinearizeAbout, MpcConfig, Prediction, QpSettings};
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

// --- MPC ---------------------------------------------------------------------------------------

/// Every field of the core `MpcConfig`; `blocks`, `Q`, `W`, `R`, `clearance_steps` left `None`
/// take the core's default for the robot (the blocks and clearance steps: their defaults for
/// `horizon`).
#[pyclass(name = "MPCSettings", module = "brachiation._core", frozen)]
#[derive(Clone)]
pub struct PyMpcSettings {
    pub(super) horizon: usize,
    pub(super) dt: f64,
    pub(super) blocks: Option<Vec<usize>>,
    pub(super) q: Option<DMatrix<f64>>,
    pub(super) w: Option<DMatrix<f64>>,
    pub(super) r: Option<DMatrix<f64>>,
    pub(super) discretization: Discretization,
    pub(super) prediction: Prediction,
    pub(super) linearize_about: LinearizeAbout,
    pub(super) qp: QpSettings,
    pub(super) obstacles: Vec<Obstacle>,
    pub(super) clearance_margin: f64,
    pub(super) slack_weight: f64,
    pub(super) clearance_steps: Option<Vec<usize>>,
    pub(super) activation_distance: f64,
    pub(super) max_clearance_rows: usize,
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
    pub(super) fn config(&self, robot: &Robot) -> MpcConfig {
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
    pub(super) inner: crate::mpc::QpSnapshot,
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

// --- TVLQR -------------------------------------------------------------------------------------

/// Every field of the core `TvlqrConfig`; weights left `None` take the core's default for
/// the robot (`Qf = None`: `terminal_scale` stage weights).
#[pyclass(name = "TVLQRSettings", module = "brachiation._core", frozen)]
#[derive(Clone)]
pub struct PyTvlqrSettings {
    pub(super) q: Option<DMatrix<f64>>,
    pub(super) r: Option<DMatrix<f64>>,
    pub(super) w: Option<DMatrix<f64>>,
    pub(super) qf: Option<DMatrix<f64>>,
    pub(super) terminal_scale: f64,
    pub(super) discretization: Discretization,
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
