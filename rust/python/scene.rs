//! `Obstacle` and `FreeBody`.

use pyo3::prelude::*;

use super::convert::{vec1, PyCoreError};
use crate::scene::{FreeBody, Obstacle};

fn point(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<[f64; 2]> {
    let v = vec1(obj, arg, Some(2))?;
    Ok([v[0], v[1]])
}

/// A fixed disc in the swing plane: ``center`` (x, y) m in the grip frame, ``radius`` m > 0.
///
/// Immutable, compared by value, picklable. Raises ``ParameterError`` naming a non-positive
/// ``radius``, ``NonFiniteError`` or ``ShapeError`` naming ``center``.
#[pyclass(name = "Obstacle", module = "brachiation._core", frozen)]
#[derive(Clone)]
pub struct PyObstacle {
    pub inner: Obstacle,
}

#[pymethods]
impl PyObstacle {
    #[new]
    #[pyo3(signature = (center, radius))]
    fn new(center: &Bound<'_, PyAny>, radius: f64) -> PyResult<Self> {
        let c = point(center, "center")?;
        Ok(PyObstacle {
            inner: Obstacle::new(c, radius).map_err(PyCoreError::from)?,
        })
    }
    /// Centre (x, y), m.
    #[getter]
    fn center(&self) -> (f64, f64) {
        (self.inner.center[0], self.inner.center[1])
    }
    /// Radius, m.
    #[getter]
    fn radius(&self) -> f64 {
        self.inner.radius
    }
    fn __repr__(&self) -> String {
        format!(
            "Obstacle(center=({}, {}), radius={})",
            self.inner.center[0], self.inner.center[1], self.inner.radius
        )
    }
    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let cls = py.get_type::<PyObstacle>().into_any();
        let args = (self.center(), self.inner.radius)
            .into_pyobject(py)?
            .into_any();
        Ok((cls, args))
    }
}

/// A free rigid disc the robot can knock away (the paper's robustness experiment).
///
/// ``center`` (x, y) m, ``radius`` m > 0, ``mass`` kg > 0, ``velocity`` (vx, vy) m/s;
/// ``gravity=False`` keeps it floating. Immutable, picklable; a ``ContactModel`` moves a
/// copy.
#[pyclass(name = "FreeBody", module = "brachiation._core", frozen)]
#[derive(Clone)]
pub struct PyFreeBody {
    pub inner: FreeBody,
}

#[pymethods]
impl PyFreeBody {
    #[new]
    #[pyo3(signature = (center, radius=0.05, mass=0.4, velocity=(0.0, 0.0), gravity=false))]
    fn new(
        center: &Bound<'_, PyAny>,
        radius: f64,
        mass: f64,
        velocity: (f64, f64),
        gravity: bool,
    ) -> PyResult<Self> {
        let c = point(center, "center")?;
        Ok(PyFreeBody {
            inner: FreeBody::new(c, radius, mass, [velocity.0, velocity.1], gravity)
                .map_err(PyCoreError::from)?,
        })
    }
    /// Centre (x, y), m.
    #[getter]
    fn center(&self) -> (f64, f64) {
        (self.inner.center[0], self.inner.center[1])
    }
    /// Linear velocity (vx, vy), m/s.
    #[getter]
    fn velocity(&self) -> (f64, f64) {
        (self.inner.velocity[0], self.inner.velocity[1])
    }
    /// Radius, m.
    #[getter]
    fn radius(&self) -> f64 {
        self.inner.radius
    }
    /// Mass, kg.
    #[getter]
    fn mass(&self) -> f64 {
        self.inner.mass
    }
    /// Whether gravity acts on it.
    #[getter]
    fn gravity(&self) -> bool {
        self.inner.gravity
    }
    fn __repr__(&self) -> String {
        format!(
            "FreeBody(center=({}, {}), radius={}, mass={}, velocity=({}, {}), gravity={})",
            self.inner.center[0],
            self.inner.center[1],
            self.inner.radius,
            self.inner.mass,
            self.inner.velocity[0],
            self.inner.velocity[1],
            if self.inner.gravity { "True" } else { "False" }
        )
    }
    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let cls = py.get_type::<PyFreeBody>().into_any();
        let args = (
            self.center(),
            self.inner.radius,
            self.inner.mass,
            self.velocity(),
            self.inner.gravity,
        )
            .into_pyobject(py)?
            .into_any();
        Ok((cls, args))
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyObstacle>()?;
    m.add_class::<PyFreeBody>()?;
    Ok(())
}
