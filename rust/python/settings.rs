//! `MPCSettings`, `TVLQRSettings` and `MonitorSettings`: each wraps its core type
//! (`MpcConfig`, `TvlqrConfig`, `MonitorSettings`), which owns the fields, their defaults and
//! their validation, as Clarabel's `PyDefaultSettings` wraps `DefaultSettings`; and
//! `QPSnapshot`, one MPC step's QP. Mechanical only: this file turns Python values into the
//! core's and back. Each class lists its fields once, in `FIELDS` (name and kind), which the
//! config's tables and the command line's flags are generated from.
//!
//! Over 600 lines, one concern: the settings classes share the conversion helpers and the
//! `FIELDS` convention at the top; each class is a thin, field-by-field mirror of its core type.

use nalgebra::DMatrix;
use numpy::{PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyString, PyTuple};

use super::convert::{mat_to_py, to_py1, to_py2, CoreResult};
use super::{ParameterError, ShapeError};
use crate::control::{MonitorSettings, TvlqrConfig};
use crate::linear::Discretization;
use crate::mpc::{LinearizeAbout, MpcConfig, Prediction, QpSettings, Weight};
use crate::scene::Obstacle;

// --- conversions (Python value → core value, the error naming the field) ----------------------

fn describe(o: &Bound<'_, PyAny>) -> String {
    o.repr()
        .map(|r| r.to_string())
        .unwrap_or_else(|_| "an unprintable value".to_string())
}

/// A non-negative integer (a bool, a float or a string refused).
pub(super) fn count(o: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    let ok = !o.is_instance_of::<PyBool>();
    match o.extract::<usize>() {
        Ok(v) if ok => Ok(v),
        _ => Err(ParameterError::new_err(format!(
            "`{name}` must be a non-negative integer, got {}",
            describe(o)
        ))),
    }
}

/// A real number (a bool or a string refused).
pub(super) fn number(o: &Bound<'_, PyAny>, name: &str) -> PyResult<f64> {
    let ok = !o.is_instance_of::<PyBool>() && !o.is_instance_of::<PyString>();
    match o.extract::<f64>() {
        Ok(v) if ok => Ok(v),
        _ => Err(ParameterError::new_err(format!(
            "`{name}` must be a number, got {}",
            describe(o)
        ))),
    }
}

/// `None`, or a sequence of non-negative integers.
fn counts(o: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<Vec<usize>>> {
    if o.is_none() {
        return Ok(None);
    }
    let bad = || {
        ParameterError::new_err(format!(
            "`{name}` must be a sequence of integers, got {}",
            describe(o)
        ))
    };
    if o.is_instance_of::<PyString>() {
        return Err(bad());
    }
    let items = o.try_iter().map_err(|_| bad())?;
    items
        .map(|item| count(&item?, name))
        .collect::<PyResult<Vec<_>>>()
        .map(Some)
}

/// A name (one of the core's choices, parsed by the core).
fn choice(o: &Bound<'_, PyAny>, name: &str) -> PyResult<String> {
    o.extract::<String>().map_err(|_| {
        ParameterError::new_err(format!("`{name}` must be a string, got {}", describe(o)))
    })
}

/// `None`, or a weight: a scalar (`s·I`), a vector (its diagonal) or a square matrix.
fn weight(o: &Bound<'_, PyAny>, name: &str) -> PyResult<Option<Weight>> {
    if o.is_none() {
        return Ok(None);
    }
    let not_numeric = || {
        ShapeError::new_err(format!(
            "`{name}` must be a scalar, a vector or a matrix of numbers, got {}",
            describe(o)
        ))
    };
    if o.is_instance_of::<PyBool>() || o.is_instance_of::<PyString>() {
        return Err(not_numeric());
    }
    let np = o.py().import("numpy")?;
    let arr = np
        .call_method1("asarray", (o, "float64"))
        .map_err(|_| not_numeric())?;
    let arr = arr
        .cast_into::<PyArrayDyn<f64>>()
        .map_err(|_| not_numeric())?;
    let shape = arr.shape().to_vec();
    let v: Vec<f64> = arr.readonly().as_array().iter().copied().collect();
    match shape.as_slice() {
        [] => Ok(Some(Weight::Scalar(v[0]))),
        [_] => Ok(Some(Weight::Diagonal(v))),
        [r, c] => Ok(Some(Weight::Matrix(DMatrix::from_row_slice(*r, *c, &v)))),
        _ => Err(ShapeError::new_err(format!(
            "`{name}` must be a scalar, a vector or a matrix, got an array of shape {shape:?}"
        ))),
    }
}

/// `None` or a sequence of `Obstacle`.
fn obstacles(o: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<Obstacle>> {
    if o.is_none() {
        Ok(Vec::new())
    } else {
        super::collision::obstacle_list(o, name)
    }
}

fn weight_to_py(py: Python<'_>, w: &Option<Weight>) -> PyResult<Py<PyAny>> {
    Ok(match w {
        None => py.None(),
        Some(Weight::Scalar(s)) => s.into_pyobject(py)?.into_any().unbind(),
        Some(Weight::Diagonal(d)) => to_py1(py, d.clone()).into_any().unbind(),
        Some(Weight::Matrix(m)) => mat_to_py(py, m).into_any().unbind(),
    })
}

/// One extractor per field (PyO3's `from_py_with` passes the value only): every error names
/// the field as the user spelled it.
macro_rules! extractors {
    ($($f:ident -> $t:ty = $conv:ident($name:literal);)*) => {
        $(
            fn $f(o: &Bound<'_, PyAny>) -> PyResult<$t> {
                $conv(o, $name)
            }
        )*
    };
}

extractors! {
    x_horizon -> usize = count("horizon");
    x_dt -> f64 = number("dt");
    x_blocks -> Option<Vec<usize>> = counts("blocks");
    x_q -> Option<Weight> = weight("Q");
    x_w -> Option<Weight> = weight("W");
    x_r -> Option<Weight> = weight("R");
    x_qf -> Option<Weight> = weight("Qf");
    x_discretization -> String = choice("discretization");
    x_prediction -> String = choice("prediction");
    x_linearize_about -> String = choice("linearize_about");
    x_tol -> f64 = number("tol");
    x_max_iter -> usize = count("max_iter");
    x_obstacles -> Vec<Obstacle> = obstacles("obstacles");
    x_clearance_margin -> f64 = number("clearance_margin");
    x_slack_weight -> f64 = number("slack_weight");
    x_clearance_steps -> Option<Vec<usize>> = counts("clearance_steps");
    x_activation_distance -> f64 = number("activation_distance");
    x_max_clearance_rows -> usize = count("max_clearance_rows");
    x_terminal_scale -> f64 = number("terminal_scale");
    x_rate_jump -> f64 = number("rate_jump");
    x_tip_deviation -> f64 = number("tip_deviation");
    x_settle -> f64 = number("settle");
    x_min_interval -> f64 = number("min_interval");
}

/// `FIELDS` as a Python tuple of `(name, kind)` pairs.
fn fields_tuple<'py>(py: Python<'py>, fields: &[(&str, &str)]) -> PyResult<Bound<'py, PyTuple>> {
    PyTuple::new(py, fields.iter().map(|(n, k)| (*n, *k)))
}

/// `{name: value}` of every field, as the constructor takes them back.
fn fields_dict<'py>(
    slf: &Bound<'py, PyAny>,
    fields: &[(&str, &str)],
) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(slf.py());
    for (name, _) in fields {
        d.set_item(*name, slf.getattr(*name)?)?;
    }
    Ok(d)
}

/// `Class(name=value, …)` of every field.
fn fields_repr(slf: &Bound<'_, PyAny>, class: &str, fields: &[(&str, &str)]) -> PyResult<String> {
    let parts = fields
        .iter()
        .map(|(name, _)| Ok(format!("{name}={}", slf.getattr(*name)?.repr()?)))
        .collect::<PyResult<Vec<_>>>()?;
    Ok(format!("{class}({})", parts.join(", ")))
}

/// What every settings class has besides its fields: ``FIELDS``, ``to_dict``, pickling by
/// the constructor's keywords, and a repr that reads as a constructor call.
macro_rules! settings_protocol {
    ($class:ty, $name:literal, $fields:expr) => {
        #[pymethods]
        impl $class {
            // The stub alone documents `FIELDS` (a tuple carries no docstring of its own).
            #[classattr]
            #[allow(non_snake_case)]
            fn FIELDS(py: Python<'_>) -> PyResult<Bound<'_, PyTuple>> {
                fields_tuple(py, &$fields)
            }
            /// Every field as a dict, as the constructor takes it back
            /// (``Settings(**s.to_dict())``).
            fn to_dict<'py>(slf: &Bound<'py, Self>) -> PyResult<Bound<'py, PyDict>> {
                fields_dict(slf.as_any(), &$fields)
            }
            fn __getnewargs_ex__<'py>(
                slf: &Bound<'py, Self>,
            ) -> PyResult<(Bound<'py, PyTuple>, Bound<'py, PyDict>)> {
                Ok((
                    PyTuple::empty(slf.py()),
                    fields_dict(slf.as_any(), &$fields)?,
                ))
            }
            fn __repr__(slf: &Bound<'_, Self>) -> PyResult<String> {
                fields_repr(slf.as_any(), $name, &$fields)
            }
        }
    };
}

/// The kinds of `FIELDS`: how a config file or a flag spells a value.
/// `int`, `float`, `str`: one value; `ints`: a list of integers; `weight`: a number (`s·I`), a
/// list (the diagonal) or a list of rows; `obstacles`: a list of `[x, y, radius]` (m).
const MPC_FIELDS: [(&str, &str); 17] = [
    ("horizon", "int"),
    ("dt", "float"),
    ("blocks", "ints"),
    ("Q", "weight"),
    ("W", "weight"),
    ("R", "weight"),
    ("discretization", "str"),
    ("prediction", "str"),
    ("linearize_about", "str"),
    ("tol", "float"),
    ("max_iter", "int"),
    ("obstacles", "obstacles"),
    ("clearance_margin", "float"),
    ("slack_weight", "float"),
    ("clearance_steps", "ints"),
    ("activation_distance", "float"),
    ("max_clearance_rows", "int"),
];

// --- MPC ---------------------------------------------------------------------------------------

/// Every option of the MPC, frozen: a wrapper of the core's ``MpcConfig``, which owns the
/// defaults and checks every value when the settings are made (the weights' sizes when
/// the controller is built). ``blocks``, ``Q``, ``W``, ``R``, ``clearance_steps`` left
/// ``None`` take the core's default for the robot (the blocks and clearance steps: their
/// defaults for ``horizon``). A weight is a scalar (``s·I``), a vector (the diagonal) or
/// a square matrix.
///
/// Raises:
///     ParameterError: a value out of range or of the wrong type, naming its field (an
///         unknown ``discretization``, ``prediction`` or ``linearize_about`` string too).
///     ShapeError: a weight that is not a number, a vector or a matrix of numbers.
///     NonFiniteError: a weight holding NaN or inf.
#[pyclass(name = "MPCSettings", module = "brachiation._core", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyMpcSettings {
    pub(super) inner: MpcConfig,
}

#[pymethods]
impl PyMpcSettings {
    #[new]
    #[pyo3(signature = (horizon=MpcConfig::HORIZON, dt=MpcConfig::DT, blocks=None, Q=None,
                        W=None, R=None,
                        discretization=Discretization::default().as_str().to_string(),
                        prediction=Prediction::default().as_str().to_string(),
                        linearize_about=LinearizeAbout::default().as_str().to_string(),
                        tol=QpSettings::default().tol,
                        max_iter=QpSettings::default().max_iter as usize,
                        obstacles=Vec::new(), clearance_margin=MpcConfig::CLEARANCE_MARGIN,
                        slack_weight=MpcConfig::SLACK_WEIGHT, clearance_steps=None,
                        activation_distance=MpcConfig::ACTIVATION_DISTANCE,
                        max_clearance_rows=MpcConfig::MAX_CLEARANCE_ROWS))]
    #[allow(non_snake_case, clippy::too_many_arguments)]
    fn new(
        #[pyo3(from_py_with = x_horizon)] horizon: usize,
        #[pyo3(from_py_with = x_dt)] dt: f64,
        #[pyo3(from_py_with = x_blocks)] blocks: Option<Vec<usize>>,
        #[pyo3(from_py_with = x_q)] Q: Option<Weight>,
        #[pyo3(from_py_with = x_w)] W: Option<Weight>,
        #[pyo3(from_py_with = x_r)] R: Option<Weight>,
        #[pyo3(from_py_with = x_discretization)] discretization: String,
        #[pyo3(from_py_with = x_prediction)] prediction: String,
        #[pyo3(from_py_with = x_linearize_about)] linearize_about: String,
        #[pyo3(from_py_with = x_tol)] tol: f64,
        #[pyo3(from_py_with = x_max_iter)] max_iter: usize,
        #[pyo3(from_py_with = x_obstacles)] obstacles: Vec<Obstacle>,
        #[pyo3(from_py_with = x_clearance_margin)] clearance_margin: f64,
        #[pyo3(from_py_with = x_slack_weight)] slack_weight: f64,
        #[pyo3(from_py_with = x_clearance_steps)] clearance_steps: Option<Vec<usize>>,
        #[pyo3(from_py_with = x_activation_distance)] activation_distance: f64,
        #[pyo3(from_py_with = x_max_clearance_rows)] max_clearance_rows: usize,
    ) -> CoreResult<Self> {
        let max_iter = u32::try_from(max_iter).map_err(|_| {
            ParameterError::new_err(format!("`max_iter` = {max_iter} is too large"))
        })?;
        let inner = MpcConfig {
            horizon,
            dt,
            blocks,
            q: Q,
            w: W,
            r: R,
            discretization: Discretization::parse(&discretization)?,
            prediction: Prediction::parse(&prediction)?,
            linearize_about: LinearizeAbout::parse(&linearize_about)?,
            qp: QpSettings { tol, max_iter },
            obstacles,
            clearance_margin,
            slack_weight,
            clearance_steps,
            activation_distance,
            max_clearance_rows,
        };
        inner.validate_settings()?;
        Ok(PyMpcSettings { inner })
    }
    /// Prediction steps ``N``.
    #[getter]
    fn horizon(&self) -> usize {
        self.inner.horizon
    }
    /// Prediction step, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }
    /// Input block lengths in prediction steps, summing to ``horizon`` (``None``: the core's
    /// blocking of the horizon).
    #[getter]
    fn blocks(&self) -> Option<Vec<usize>> {
        self.inner.blocks.clone()
    }
    /// State weight on ``[q − q_d, q̇ − q̇_d]`` (2n, 2n) as given
    /// (``None``: ``diag(10·I_n, 1·I_n)``).
    #[getter]
    #[allow(non_snake_case)]
    fn Q(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        weight_to_py(py, &self.inner.q)
    }
    /// Tip weight (2, 2), 1/m², as given (``None``: ``1e6·I₂``).
    #[getter]
    #[allow(non_snake_case)]
    fn W(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        weight_to_py(py, &self.inner.w)
    }
    /// Input weight (n_actuated, n_actuated) on ``τ − τ_plan``, 1/(N·m)², as given
    /// (``None``: ``1e-2·I``).
    #[getter]
    #[allow(non_snake_case)]
    fn R(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        weight_to_py(py, &self.inner.r)
    }
    /// Discretisation of the prediction model: ``"exact"`` (zero-order hold) or ``"euler"``.
    #[getter]
    fn discretization(&self) -> &'static str {
        self.inner.discretization.as_str()
    }
    /// Nominal trajectory of the prediction: ``"nonlinear"`` (RK4) or ``"linear"`` (the
    /// paper's).
    #[getter]
    fn prediction(&self) -> &'static str {
        self.inner.prediction.as_str()
    }
    /// Linearisation torque: ``"applied"`` (the last applied one) or ``"reference"``.
    #[getter]
    fn linearize_about(&self) -> &'static str {
        self.inner.linearize_about.as_str()
    }
    /// Clarabel's gap and feasibility tolerance, in (0, 1).
    #[getter]
    fn tol(&self) -> f64 {
        self.inner.qp.tol
    }
    /// Clarabel's iteration cap; beyond it the step falls back.
    #[getter]
    fn max_iter(&self) -> u32 {
        self.inner.qp.max_iter
    }
    /// Obstacle discs the QP's clearance rows keep clear (empty: the plain QP).
    #[getter]
    fn obstacles(&self) -> Vec<super::scene::PyObstacle> {
        self.inner
            .obstacles
            .iter()
            .map(|o| super::scene::PyObstacle { inner: *o })
            .collect()
    }
    /// Clearance kept beyond touching, m.
    #[getter]
    fn clearance_margin(&self) -> f64 {
        self.inner.clearance_margin
    }
    /// Cost per metre of clearance violation.
    #[getter]
    fn slack_weight(&self) -> f64 {
        self.inner.slack_weight
    }
    /// Prediction steps (1-based) carrying clearance rows (``None``: the ends of the
    /// horizon's quarters).
    #[getter]
    fn clearance_steps(&self) -> Option<Vec<usize>> {
        self.inner.clearance_steps.clone()
    }
    /// A link–disc pair gets a row only if its nominal clearance is below this, m.
    #[getter]
    fn activation_distance(&self) -> f64 {
        self.inner.activation_distance
    }
    /// Clearance rows in the QP (fixed, so its dimensions never change).
    #[getter]
    fn max_clearance_rows(&self) -> usize {
        self.inner.max_clearance_rows
    }
}

/// The condensed QP of one MPC step, not applied, and Clarabel's solution:
/// ``min ½ vᵀ P v + qᵀ v``, ``lb ≤ v ≤ ub`` (``v``: per block, the torque deviations from
/// the plan, N·m).
#[pyclass(name = "QPSnapshot", module = "brachiation._core", frozen)]
pub struct PyQpSnapshot {
    pub(super) inner: crate::mpc::QpSnapshot,
}

#[pymethods]
impl PyQpSnapshot {
    /// (nv, nv) Hessian.
    #[getter]
    #[allow(non_snake_case)]
    fn P<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        mat_to_py(py, &self.inner.p)
    }
    /// Clarabel's status, e.g. ``"Solved"``.
    #[getter]
    fn status(&self) -> String {
        format!("{:?}", self.inner.info.status)
    }
    /// Clarabel's interior-point iterations.
    #[getter]
    fn iterations(&self) -> u32 {
        self.inner.info.iterations
    }
    /// ``(step, link, obstacle)`` of each clearance row in use, R tuples (step 1-based).
    #[getter]
    fn clearance_pairs(&self) -> Vec<(usize, usize, usize)> {
        let c = &self.inner.clearance;
        c.iter().map(|r| (r.step, r.link, r.obstacle)).collect()
    }
    /// (R, nv) coefficients of the clearance rows: the predicted clearance is
    /// ``clearance_b + clearance_A @ v``, m.
    #[getter]
    #[allow(non_snake_case)]
    fn clearance_A<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let c = &self.inner.clearance;
        let nv = self.inner.x.len();
        let flat: Vec<f64> = c.iter().flat_map(|r| r.a.iter().copied()).collect();
        to_py2(py, c.len(), nv, flat)
    }
    /// (R,) predicted clearances at ``v = 0``, margin included, m.
    #[getter]
    fn clearance_b<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.clearance.iter().map(|r| r.b).collect())
    }
    /// (R,) clearances ``c(q̄_k)`` of the rows at their nominal configurations, margin
    /// included, m.
    #[getter]
    fn clearance_nominal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.clearance.iter().map(|r| r.nominal).collect())
    }
    /// The clearance slack ≥ 0 shared by the rows in Clarabel's solution, m
    /// (``clearance_b + clearance_A @ v ≥ −slack``).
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
    z_upper: "(nv,) duals ≥ 0 of ``v ≤ ub``.";
    z_lower: "(nv,) duals ≥ 0 of ``v ≥ lb``.";
}

// --- TVLQR -------------------------------------------------------------------------------------

const TVLQR_FIELDS: [(&str, &str); 6] = [
    ("Q", "weight"),
    ("R", "weight"),
    ("W", "weight"),
    ("Qf", "weight"),
    ("terminal_scale", "float"),
    ("discretization", "str"),
];

/// Every option of the TVLQR, frozen: a wrapper of the core's ``TvlqrConfig``, which owns
/// the defaults and the validation. Weights left ``None`` take the core's default for the
/// robot (``Qf = None``: ``terminal_scale`` stage weights); a weight is a scalar, a
/// vector (the diagonal) or a square matrix.
///
/// Raises:
///     ParameterError: a negative ``terminal_scale``, an unknown ``discretization``, or a
///         value of the wrong type, naming its field.
///     ShapeError: a weight that is not a number, a vector or a matrix of numbers.
///     NonFiniteError: a weight holding NaN or inf.
#[pyclass(name = "TVLQRSettings", module = "brachiation._core", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyTvlqrSettings {
    pub(super) inner: TvlqrConfig,
}

#[pymethods]
impl PyTvlqrSettings {
    #[new]
    #[pyo3(signature = (Q=None, R=None, W=None, Qf=None,
                        terminal_scale=TvlqrConfig::TERMINAL_SCALE,
                        discretization=Discretization::default().as_str().to_string()))]
    #[allow(non_snake_case)]
    fn new(
        #[pyo3(from_py_with = x_q)] Q: Option<Weight>,
        #[pyo3(from_py_with = x_r)] R: Option<Weight>,
        #[pyo3(from_py_with = x_w)] W: Option<Weight>,
        #[pyo3(from_py_with = x_qf)] Qf: Option<Weight>,
        #[pyo3(from_py_with = x_terminal_scale)] terminal_scale: f64,
        #[pyo3(from_py_with = x_discretization)] discretization: String,
    ) -> CoreResult<Self> {
        let inner = TvlqrConfig {
            q: Q,
            r: R,
            w: W,
            qf: Qf,
            terminal_scale,
            discretization: Discretization::parse(&discretization)?,
        };
        inner.validate_settings()?;
        Ok(PyTvlqrSettings { inner })
    }
    /// State weight per grid step (2n, 2n) as given (``None``: ``diag(10·I, I)``).
    #[getter]
    #[allow(non_snake_case)]
    fn Q(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        weight_to_py(py, &self.inner.q)
    }
    /// Input weight per grid step (n_actuated, n_actuated), positive definite
    /// (``None``: ``1e-2·I``).
    #[getter]
    #[allow(non_snake_case)]
    fn R(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        weight_to_py(py, &self.inner.r)
    }
    /// Tip weight (2, 2), 1/m² (``None``: ``1e5·I₂``).
    #[getter]
    #[allow(non_snake_case)]
    fn W(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        weight_to_py(py, &self.inner.w)
    }
    /// Terminal weight (2n, 2n) (``None``: ``terminal_scale`` stage weights at the plan's
    /// end).
    #[getter]
    #[allow(non_snake_case)]
    fn Qf(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        weight_to_py(py, &self.inner.qf)
    }
    /// Multiplier of the default terminal weight.
    #[getter]
    fn terminal_scale(&self) -> f64 {
        self.inner.terminal_scale
    }
    /// Discretisation of each grid step: ``"exact"`` or ``"euler"``.
    #[getter]
    fn discretization(&self) -> &'static str {
        self.inner.discretization.as_str()
    }
}

// --- monitor -----------------------------------------------------------------------------------

const MONITOR_FIELDS: [(&str, &str); 4] = [
    ("rate_jump", "float"),
    ("tip_deviation", "float"),
    ("settle", "float"),
    ("min_interval", "float"),
];

/// Thresholds of the measurement-only event monitor (see ``rust/control/monitor.rs``),
/// frozen: a wrapper of the core's ``MonitorSettings``, which owns the defaults and the
/// validation.
///
/// Raises:
///     ParameterError: a threshold or time that is negative, not finite or not a number.
#[pyclass(name = "MonitorSettings", module = "brachiation._core", frozen, eq)]
#[derive(Clone, PartialEq)]
pub struct PyMonitorSettings {
    pub(super) inner: MonitorSettings,
}

#[pymethods]
impl PyMonitorSettings {
    #[new]
    #[pyo3(signature = (rate_jump=MonitorSettings::RATE_JUMP,
                        tip_deviation=MonitorSettings::TIP_DEVIATION,
                        settle=MonitorSettings::SETTLE,
                        min_interval=MonitorSettings::MIN_INTERVAL))]
    fn new(
        #[pyo3(from_py_with = x_rate_jump)] rate_jump: f64,
        #[pyo3(from_py_with = x_tip_deviation)] tip_deviation: f64,
        #[pyo3(from_py_with = x_settle)] settle: f64,
        #[pyo3(from_py_with = x_min_interval)] min_interval: f64,
    ) -> CoreResult<Self> {
        let inner = MonitorSettings {
            rate_jump,
            tip_deviation,
            settle,
            min_interval,
        };
        inner.validate()?;
        Ok(PyMonitorSettings { inner })
    }
    /// Largest joint-rate prediction error tolerated, rad/s.
    #[getter]
    fn rate_jump(&self) -> f64 {
        self.inner.rate_jump
    }
    /// Largest tip deviation from the reference tolerated, m.
    #[getter]
    fn tip_deviation(&self) -> f64 {
        self.inner.tip_deviation
    }
    /// Delay between the first threshold crossing and firing, s.
    #[getter]
    fn settle(&self) -> f64 {
        self.inner.settle
    }
    /// Quiet time after firing, s.
    #[getter]
    fn min_interval(&self) -> f64 {
        self.inner.min_interval
    }
}

settings_protocol!(PyMpcSettings, "MPCSettings", MPC_FIELDS);

settings_protocol!(PyTvlqrSettings, "TVLQRSettings", TVLQR_FIELDS);

settings_protocol!(PyMonitorSettings, "MonitorSettings", MONITOR_FIELDS);
