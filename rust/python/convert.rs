//! Array conversion and the error boundary (one `From<Error> for PyErr`, as polars does).

use numpy::ndarray::{Array1, Array2};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArrayDyn, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::sync::PyOnceLock;
use pyo3::types::{PyDict, PyType};

use crate::error::Error;

/// The exception hierarchy, defined in Python because every bad-input error must be both a
/// `BrachiationError` and a `ValueError` (solver failures: and a `RuntimeError`), which needs
/// multiple inheritance; PyO3's `create_exception!` allows one base only.
const EXCEPTIONS: &std::ffi::CStr = c"
class BrachiationError(Exception):
    'Base class of every error raised by brachiation.'

class ShapeError(BrachiationError, ValueError):
    'An array argument has the wrong shape or length (or is not numeric).'

class NonFiniteError(BrachiationError, ValueError):
    'An array argument contains NaN or inf (or the state made the mass matrix singular).'

class ParameterError(BrachiationError, ValueError):
    '''A model or controller parameter is non-physical (non-positive, non-finite, out of
    range) or of the wrong type.'''

class SolverError(BrachiationError, RuntimeError):
    'A numerical solver failed; the message carries its status.'

class StateError(BrachiationError, RuntimeError):
    '''An object was called in a state that does not allow the call (e.g. a finished
    ``ClosedLoop``).'''

class ModelFileError(ParameterError):
    '''A URDF or MJCF file that cannot be read as a planar chain: malformed XML, an
    unsupported joint or element, a missing or non-physical inertial, non-parallel axes.
    The message names the element (joint, link, body) and, where there is one, the fix.'''

class UnreachableTargetError(ParameterError):
    '''The target cannot be reached by the robot (too far, or inside an obstacle).'''

class NotResetError(StateError):
    '''A controller or a ``Replanner`` was used before ``reset(plan)``: stepped, or asked
    for its reference, its monitor or a re-plan.'''
";

/// The classes above, in the order of the handles below.
pub const NAMES: [&str; 9] = [
    "BrachiationError",
    "ShapeError",
    "NonFiniteError",
    "ParameterError",
    "SolverError",
    "StateError",
    "NotResetError",
    "ModelFileError",
    "UnreachableTargetError",
];

static TYPES: PyOnceLock<Vec<Py<PyType>>> = PyOnceLock::new();

fn exception_types(py: Python<'_>) -> &Vec<Py<PyType>> {
    TYPES.get_or_init(py, || {
        let ns = PyDict::new(py);
        ns.set_item("__name__", "brachiation._core")
            .and_then(|_| py.run(EXCEPTIONS, Some(&ns), None))
            .expect("the exception classes are valid Python");
        NAMES
            .iter()
            .map(|name| {
                ns.get_item(name)
                    .ok()
                    .flatten()
                    .and_then(|t| t.cast_into::<PyType>().ok())
                    .expect("defined above")
                    .unbind()
            })
            .collect()
    })
}

macro_rules! exception {
    ($name:ident, $index:expr) => {
        #[doc = concat!("Handle of the Python exception `", stringify!($name), "`.")]
        pub struct $name;

        impl $name {
            /// A lazily raised instance with message `msg`.
            pub fn new_err(msg: impl Into<String>) -> PyErr {
                let msg: String = msg.into();
                Python::attach(|py| PyErr::from_type(Self::type_object(py), msg))
            }

            /// The Python class.
            pub fn type_object(py: Python<'_>) -> Bound<'_, PyType> {
                exception_types(py)[$index].bind(py).clone()
            }

            /// Whether `err` is an instance of this class.
            pub fn matches(py: Python<'_>, err: &PyErr) -> bool {
                err.is_instance(py, Self::type_object(py).as_any())
            }
        }
    };
}

exception!(BrachiationError, 0);
exception!(ShapeError, 1);
exception!(NonFiniteError, 2);
exception!(ParameterError, 3);
exception!(SolverError, 4);
exception!(StateError, 5);
exception!(NotResetError, 6);
exception!(ModelFileError, 7);
exception!(UnreachableTargetError, 8);

/// The binding's error, as polars' `PyPolarsErr`: a core error, or an error Python already
/// raised (a conversion, a callback), so that binding code converts both with one `?` and
/// every core error reaches Python as its `BrachiationError` subclass, never a bare builtin.
pub enum PyCoreError {
    /// An error of the Rust core.
    Core(Error),
    /// An exception already set by Python or by the binding (kept as it is).
    Python(PyErr),
}

impl From<Error> for PyCoreError {
    fn from(e: Error) -> Self {
        PyCoreError::Core(e)
    }
}

impl From<PyErr> for PyCoreError {
    fn from(e: PyErr) -> Self {
        PyCoreError::Python(e)
    }
}

impl From<PyCoreError> for PyErr {
    fn from(e: PyCoreError) -> PyErr {
        let e = match e {
            PyCoreError::Python(e) => return e,
            PyCoreError::Core(e) => e,
        };
        let msg = e.to_string();
        match e {
            Error::Shape { .. } => ShapeError::new_err(msg),
            Error::NonFinite { .. } => NonFiniteError::new_err(msg),
            Error::InvalidParameter { .. } => ParameterError::new_err(msg),
            Error::SingularMassMatrix => NonFiniteError::new_err(msg),
            Error::Solver { .. } => SolverError::new_err(msg),
            Error::ModelFile { .. } => ModelFileError::new_err(msg),
            Error::Unreachable { .. } => UnreachableTargetError::new_err(msg),
        }
    }
}

/// Result type of binding functions that call the core.
pub type CoreResult<T> = Result<T, PyCoreError>;

/// Any array-like → float64 ndarray, or a `ShapeError` naming `arg`.
fn as_f64_array<'py>(obj: &Bound<'py, PyAny>, arg: &str) -> PyResult<Bound<'py, PyArrayDyn<f64>>> {
    // Fast path: already a float64 ndarray (the common case on the hot path), no conversion.
    if let Ok(arr) = obj.cast::<PyArrayDyn<f64>>() {
        return Ok(arr.clone());
    }
    let py = obj.py();
    let np = py.import("numpy")?;
    let arr = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|e| ShapeError::new_err(format!("`{arg}` is not a numeric array: {e}")))?;
    arr.cast_into::<PyArrayDyn<f64>>()
        .map_err(|_| ShapeError::new_err(format!("`{arg}` is not a numeric array")))
}

fn shape_str(shape: &[usize]) -> String {
    match shape {
        [a] => format!("({a},)"),
        _ => format!(
            "({})",
            shape
                .iter()
                .map(|s| s.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    }
}

fn check_finite(arg: &str, v: &[f64]) -> PyResult<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(NonFiniteError::new_err(format!(
            "`{arg}` contains a non-finite value (NaN or inf)"
        )))
    }
}

/// A finite 1-D vector of exactly `n` entries (`n = None`: any length).
pub fn vec1(obj: &Bound<'_, PyAny>, arg: &str, n: Option<usize>) -> PyResult<Vec<f64>> {
    let arr = as_f64_array(obj, arg)?;
    let shape = arr.shape().to_vec();
    let ok = shape.len() == 1 && n.map_or(true, |n| shape[0] == n);
    if !ok {
        let want = n.map_or("(k,)".to_string(), |n| format!("({n},)"));
        return Err(ShapeError::new_err(format!(
            "`{arg}` has the wrong shape: expected {want}, got {}",
            shape_str(&shape)
        )));
    }
    let v: Vec<f64> = arr.readonly().as_array().iter().copied().collect();
    check_finite(arg, &v)?;
    Ok(v)
}

/// A finite 2-D array with `cols` columns (and `rows` rows if given), row-major.
pub fn mat2(
    obj: &Bound<'_, PyAny>,
    arg: &str,
    rows: Option<usize>,
    cols: usize,
) -> PyResult<(usize, Vec<f64>)> {
    let arr = as_f64_array(obj, arg)?;
    let shape = arr.shape().to_vec();
    let ok = shape.len() == 2 && shape[1] == cols && rows.map_or(true, |r| shape[0] == r);
    if !ok {
        let want = match rows {
            Some(r) => format!("({r}, {cols})"),
            None => format!("(K, {cols})"),
        };
        return Err(ShapeError::new_err(format!(
            "`{arg}` has the wrong shape: expected {want}, got {}",
            shape_str(&shape)
        )));
    }
    let v: Vec<f64> = arr.readonly().as_array().iter().copied().collect();
    check_finite(arg, &v)?;
    Ok((shape[0], v))
}

/// A finite positive scalar, or a `ParameterError` naming it.
pub fn positive(arg: &str, x: f64) -> PyResult<f64> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(ParameterError::new_err(format!(
            "`{arg}` must be finite and positive, got {x}"
        )))
    }
}

/// Fresh C-order 1-D array.
pub fn to_py1<'py>(py: Python<'py>, v: Vec<f64>) -> Bound<'py, PyArray1<f64>> {
    Array1::from_vec(v).into_pyarray(py)
}

/// Fresh C-order 2-D array from row-major data.
pub fn to_py2<'py>(
    py: Python<'py>,
    rows: usize,
    cols: usize,
    v: Vec<f64>,
) -> Bound<'py, PyArray2<f64>> {
    Array2::from_shape_vec((rows, cols), v)
        .expect("row-major buffer of rows×cols")
        .into_pyarray(py)
}

/// Fresh C-order 2-D array from a (column-major) nalgebra matrix.
pub fn mat_to_py<'py>(py: Python<'py>, m: &nalgebra::DMatrix<f64>) -> Bound<'py, PyArray2<f64>> {
    let (r, c) = m.shape();
    let mut v = Vec::with_capacity(r * c);
    for i in 0..r {
        for j in 0..c {
            v.push(m[(i, j)]);
        }
    }
    to_py2(py, r, c, v)
}
