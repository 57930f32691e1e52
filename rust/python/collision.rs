//! Collision queries on `Robot` (`clearance`, `distances`, `self_clearance`); the contact
//! model's classes are bound in `contact.rs`.
//!
//! Each accepts one configuration `q: (n,)` or a time-major trajectory `q: (K, n)`; the batched
//! form runs in one call with the GIL released, so validating a 1 ms resampled plan costs one
//! Python call.

use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3};
use pyo3::prelude::*;
use pyo3::IntoPyObjectExt;

use super::convert::{mat2, to_py1, to_py2, vec1, PyCoreError, ShapeError};
use super::robot::PyRobot;
use super::scene::PyObstacle;
use super::ParameterError;
use crate::scene::Obstacle;

/// One configuration or a batch of `K` of them (row-major `K × n`).
pub(crate) enum Configs {
    One(Vec<f64>),
    Many(usize, Vec<f64>),
}

/// `q: (n,)` or `(K, n)`, finite, else a `ShapeError`/`NonFiniteError` naming `arg`.
pub(crate) fn configs(obj: &Bound<'_, PyAny>, arg: &str, n: usize) -> PyResult<Configs> {
    let np = obj.py().import("numpy")?;
    let ndim: usize = np
        .call_method1("ndim", (obj,))
        .and_then(|d| d.extract())
        .map_err(|e| ShapeError::new_err(format!("`{arg}` is not a numeric array: {e}")))?;
    match ndim {
        1 => Ok(Configs::One(vec1(obj, arg, Some(n))?)),
        2 => {
            let (k, v) = mat2(obj, arg, None, n)?;
            Ok(Configs::Many(k, v))
        }
        d => Err(ShapeError::new_err(format!(
            "`{arg}` has the wrong shape: expected ({n},) or (K, {n}), got an array with {d} dimensions"
        ))),
    }
}

/// A sequence of the frozen pyclass `T` (named `what` in messages), mapped through `inner`;
/// else a `ParameterError` naming the bad entry. A lone `T` is refused with a hint.
pub(super) fn class_list<T, U>(
    obj: &Bound<'_, PyAny>,
    arg: &str,
    what: &str,
    inner: impl Fn(&T) -> U,
) -> PyResult<Vec<U>>
where
    T: pyo3::PyClass<Frozen = pyo3::pyclass::boolean_struct::True> + Sync,
{
    if obj.cast::<T>().is_ok() {
        return Err(ParameterError::new_err(format!(
            "`{arg}` must be a sequence of {what}, got a single {what} (wrap it in a list)"
        )));
    }
    let iter = obj.try_iter().map_err(|_| {
        ParameterError::new_err(format!(
            "`{arg}` must be a sequence of {what}, got {}",
            type_name(obj)
        ))
    })?;
    let mut out = Vec::new();
    for (k, item) in iter.enumerate() {
        let item = item?;
        let o = item.cast::<T>().map_err(|_| {
            ParameterError::new_err(format!(
                "`{arg}[{k}]` must be a{} {what}, got {}",
                if what.starts_with(['A', 'E', 'I', 'O', 'U']) {
                    "n"
                } else {
                    ""
                },
                type_name(&item)
            ))
        })?;
        out.push(inner(o.get()));
    }
    Ok(out)
}

/// A sequence of `Obstacle`, else a `ParameterError` naming the bad entry.
pub(crate) fn obstacle_list(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vec<Obstacle>> {
    class_list(obj, arg, "Obstacle", |o: &PyObstacle| o.inner)
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|s| s.to_string())
        .unwrap_or_else(|_| "an unknown type".to_string())
}

#[pymethods]
impl PyRobot {
    /// Smallest signed distance between any link capsule and any obstacle disc, m.
    ///
    /// ``q`` (n,) → float; ``q`` (K, n) → (K,) array (one call, GIL released). Negative when a
    /// link overlaps a disc; ``+inf`` for no obstacles. Computed with parry's signed
    /// capsule–ball contact query.
    fn clearance<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        obstacles: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let obs = obstacle_list(obstacles, "obstacles")?;
        let r = &self.inner;
        match configs(q, "q", r.n())? {
            Configs::One(q) => r
                .clearance(&q, &obs)
                .map_err(PyCoreError::from)?
                .into_bound_py_any(py),
            Configs::Many(_, qs) => {
                let c = py
                    .detach(|| r.clearance_batch(&qs, &obs))
                    .map_err(PyCoreError::from)?;
                Ok(to_py1(py, c).into_any())
            }
        }
    }

    /// Gradients of :meth:`distances` in ``q`` at one ``q`` (n,): (n, m, n), m/rad.
    ///
    /// Entry ``[i, k, j] = ∂d(link i, obstacle k)/∂q_j`` (the unit vector from the disc's
    /// centre to the closest axis point, times that point's Jacobian).
    fn distances_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        obstacles: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray3<f64>>> {
        let obs = obstacle_list(obstacles, "obstacles")?;
        let r = &self.inner;
        let (n, m) = (r.n(), obs.len());
        let q = vec1(q, "q", Some(n))?;
        let d = r.distances_jacobian(&q, &obs).map_err(PyCoreError::from)?;
        Ok(Array3::from_shape_vec((n, m, n), d)
            .expect("n·m·n gradients")
            .into_pyarray(py))
    }

    /// Signed link–obstacle distances, m: ``q`` (n,) → (n, m); ``q`` (K, n) → (K, n, m).
    fn distances<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        obstacles: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let obs = obstacle_list(obstacles, "obstacles")?;
        let r = &self.inner;
        let (n, m) = (r.n(), obs.len());
        match configs(q, "q", n)? {
            Configs::One(q) => {
                let d = r.distances(&q, &obs).map_err(PyCoreError::from)?;
                let a: Bound<'py, PyArray2<f64>> = to_py2(py, n, m, d);
                Ok(a.into_any())
            }
            Configs::Many(k, qs) => {
                let d = py
                    .detach(|| r.distances_batch(&qs, &obs))
                    .map_err(PyCoreError::from)?;
                let a: Bound<'py, PyArray3<f64>> = Array3::from_shape_vec((k, n, m), d)
                    .expect("K·n·m distances")
                    .into_pyarray(py);
                Ok(a.into_any())
            }
        }
    }

    /// Smallest signed distance between non-adjacent link capsules, m.
    ///
    /// The axes' segment–segment distance minus ``2·link_radius`` (CONVENTIONS.md): the
    /// capsules' surface distance when apart, ``−2·link_radius`` when the axes cross. ``q``
    /// (n,) → float; (K, n) → (K,). A two-link robot has no non-adjacent pair: ``+inf``.
    fn self_clearance<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let r = &self.inner;
        match configs(q, "q", r.n())? {
            Configs::One(q) => r
                .self_clearance(&q)
                .map_err(PyCoreError::from)?
                .into_bound_py_any(py),
            Configs::Many(_, qs) => {
                let c = py
                    .detach(|| r.self_clearance_batch(&qs))
                    .map_err(PyCoreError::from)?;
                let a: Bound<'py, PyArray1<f64>> = to_py1(py, c);
                Ok(a.into_any())
            }
        }
    }
}
