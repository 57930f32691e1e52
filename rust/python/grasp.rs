//! The grasp: `Bar` (a bar the gripper can close on) and `Grasp` (the runner's grasp hook,
//! read back after the run).

use pyo3::prelude::*;

use super::convert::PyCoreError;
use crate::grasp::{Bar, Grasp};

/// A bar in the frame of the current grip (m) with the gripper's capture criterion: the tip
/// within ``capture_radius`` (m) and slower than ``capture_speed`` (m/s).
///
/// Defaults: 0.02 m (the paper's 2 cm final-position tolerance) and 0.2 m/s, the core's
/// ``Bar::CAPTURE_RADIUS`` and ``Bar::CAPTURE_SPEED``. Immutable, compared by value,
/// hashable. Raises ``NonFiniteError`` naming ``position`` or ``ParameterError`` naming a
/// non-positive radius or speed.
#[pyclass(name = "Bar", module = "brachiation._core", frozen)]
#[derive(Clone)]
pub struct PyBar {
    pub inner: Bar,
}

#[pymethods]
impl PyBar {
    #[new]
    // Defaults: the core's `Bar::CAPTURE_RADIUS` and `Bar::CAPTURE_SPEED`, read, not retyped.
    #[pyo3(signature = (position, capture_radius=Bar::CAPTURE_RADIUS,
                        capture_speed=Bar::CAPTURE_SPEED))]
    fn new(position: &Bound<'_, PyAny>, capture_radius: f64, capture_speed: f64) -> PyResult<Self> {
        // One conversion for every point argument: a typed ShapeError/NonFiniteError naming
        // `position` for (0.8, 0, 0), "ab" or NaN, not pyo3's bare TypeError.
        let p = super::convert::vec1(position, "position", Some(2))?;
        let inner = Bar::new([p[0], p[1]], Some(capture_radius), Some(capture_speed))
            .map_err(PyCoreError::from)?;
        Ok(PyBar { inner })
    }
    /// Bar position (x, y), m.
    #[getter]
    fn position(&self) -> (f64, f64) {
        (self.inner.position[0], self.inner.position[1])
    }
    /// Largest tip–bar distance at which the gripper closes, m.
    #[getter]
    fn capture_radius(&self) -> f64 {
        self.inner.capture_radius
    }
    /// Largest tip speed at which the gripper keeps the bar, m/s.
    #[getter]
    fn capture_speed(&self) -> f64 {
        self.inner.capture_speed
    }
    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }
    fn __hash__(&self) -> u64 {
        let b = &self.inner;
        let bits = [
            b.position[0],
            b.position[1],
            b.capture_radius,
            b.capture_speed,
        ];
        bits.iter()
            .fold(17u64, |h, v| h.wrapping_mul(31).wrapping_add(v.to_bits()))
    }
    fn __repr__(&self) -> String {
        let b = &self.inner;
        format!(
            "Bar(position=({}, {}), capture_radius={}, capture_speed={})",
            b.position[0], b.position[1], b.capture_radius, b.capture_speed
        )
    }
}

/// The grasp hook of one run: closes on ``bar`` at the first plant step at or after
/// ``armed_from`` s where the criterion holds, then keeps the tip on it.
///
/// Pass it to ``ClosedLoop.advance``; read the outcome back after the run. Raises
/// ``NonFiniteError`` naming ``armed_from``.
#[pyclass(name = "Grasp", module = "brachiation._core")]
pub struct PyGrasp {
    pub inner: Grasp,
}

#[pymethods]
impl PyGrasp {
    #[new]
    #[pyo3(signature = (bar, armed_from=0.0))]
    fn new(bar: &PyBar, armed_from: f64) -> PyResult<Self> {
        let inner = Grasp::new(bar.inner, armed_from).map_err(PyCoreError::from)?;
        Ok(PyGrasp { inner })
    }
    /// Whether the gripper closed on the bar.
    #[getter]
    fn caught(&self) -> bool {
        self.inner.capture().is_some()
    }
    /// ``(t s, distance m, speed m/s, energy_lost J)`` of the catch, or None.
    #[getter]
    fn capture(&self) -> Option<(f64, f64, f64, f64)> {
        self.inner
            .capture()
            .map(|c| (c.t, c.distance, c.speed, c.energy_lost))
    }
    /// Closest approach before the catch (the whole run on a miss): ``(distance m, t s,
    /// speed m/s)``; the distance is inf if the gripper was never armed.
    #[getter]
    fn closest(&self) -> (f64, f64, f64) {
        self.inner.closest()
    }
    /// Largest tip–bar distance after the catch (a plant step's, before the projection), m.
    #[getter]
    fn max_drift(&self) -> f64 {
        self.inner.max_drift()
    }
    /// Why the gripper did not close, or None after a catch.
    #[getter]
    fn reason(&self) -> Option<String> {
        self.inner.miss_reason()
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyBar>()?;
    m.add_class::<PyGrasp>()?;
    Ok(())
}
