//! `Robot` and `simulate`.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use super::convert::{mat2, mat_to_py, positive, to_py1, to_py2, vec1, CoreResult};
use crate::model::Robot;

/// Two matrices returned together, e.g. `(A, B)`.
type Pair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// A planar chain of n ≥ 2 links hanging from a passive grip joint (SI units).
#[pyclass(name = "Robot", module = "brachiation._core", frozen)]
#[derive(Clone)]
pub struct PyRobot {
    pub inner: Robot,
}

impl PyRobot {
    fn q(&self, q: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vec1(q, "q", Some(self.inner.n()))
    }
    fn qd(&self, qd: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vec1(qd, "qd", Some(self.inner.n()))
    }
    fn tau(&self, tau: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
        vec1(tau, "tau", Some(self.inner.nu()))
    }
}

#[pymethods]
impl PyRobot {
    #[new]
    #[pyo3(signature = (lengths, masses, coms, inertias, link_radius=0.02, torque_limit=5.0))]
    fn new(
        lengths: &Bound<'_, PyAny>,
        masses: &Bound<'_, PyAny>,
        coms: &Bound<'_, PyAny>,
        inertias: &Bound<'_, PyAny>,
        link_radius: f64,
        torque_limit: f64,
    ) -> PyResult<Self> {
        let get = |o: &Bound<'_, PyAny>, name: &str| -> PyResult<Vec<f64>> {
            // Non-finite parameters are reported by the model's own validation, naming the field.
            let v = vec1(o, name, None);
            match v {
                Err(e) if super::NonFiniteError::matches(o.py(), &e) => {
                    Err(super::ParameterError::new_err(format!(
                        "invalid parameter `{name}`: contains a non-finite value"
                    )))
                }
                other => other,
            }
        };
        let inner = Robot::with_torque_limit(
            get(lengths, "lengths")?,
            get(masses, "masses")?,
            get(coms, "coms")?,
            get(inertias, "inertias")?,
            link_radius,
            torque_limit,
        )
        .map_err(super::convert::PyCoreError)?;
        Ok(PyRobot { inner })
    }

    /// The paper's robot (Table I, inertia about the COM).
    #[staticmethod]
    fn paper() -> Self {
        PyRobot {
            inner: Robot::paper(),
        }
    }

    /// The paper's arm-length study robot for `r2 = L1/(L1+L2)` (each arm 0.71 m).
    #[staticmethod]
    fn paper_with_ratio(r2: f64) -> CoreResult<Self> {
        Ok(PyRobot {
            inner: Robot::paper_with_ratio(r2)?,
        })
    }

    /// The same chain re-rooted at the other end (link order reversed).
    fn reversed(&self) -> Self {
        PyRobot {
            inner: self.inner.reversed(),
        }
    }

    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.lengths().to_vec())
    }
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.masses().to_vec())
    }
    #[getter]
    fn coms<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.coms().to_vec())
    }
    #[getter]
    fn inertias<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.inertias().to_vec())
    }
    #[getter]
    fn link_radius(&self) -> f64 {
        self.inner.link_radius()
    }
    #[getter]
    fn torque_limit(&self) -> f64 {
        self.inner.torque_limit()
    }
    #[getter]
    fn reach(&self) -> f64 {
        self.inner.reach()
    }

    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = self
            .inner
            .mass_matrix(&self.q(q)?)
            .map_err(super::convert::PyCoreError)?;
        Ok(mat_to_py(py, &m))
    }

    fn bias<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let b = self
            .inner
            .bias(&self.q(q)?, &self.qd(qd)?)
            .map_err(super::convert::PyCoreError)?;
        Ok(to_py1(py, b.as_slice().to_vec()))
    }

    fn gravity<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let g = self
            .inner
            .gravity(&self.q(q)?)
            .map_err(super::convert::PyCoreError)?;
        Ok(to_py1(py, g.as_slice().to_vec()))
    }

    fn forward_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let a = self
            .inner
            .forward_dynamics(&self.q(q)?, &self.qd(qd)?, &self.tau(tau)?)
            .map_err(super::convert::PyCoreError)?;
        Ok(to_py1(py, a.as_slice().to_vec()))
    }

    fn inverse_dynamics<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let qdd = vec1(qdd, "qdd", Some(self.inner.n()))?;
        let f = self
            .inner
            .inverse_dynamics(&self.q(q)?, &self.qd(qd)?, &qdd)
            .map_err(super::convert::PyCoreError)?;
        Ok(to_py1(py, f.as_slice().to_vec()))
    }

    fn joint_positions<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pts = self
            .inner
            .joint_positions(&self.q(q)?)
            .map_err(super::convert::PyCoreError)?;
        let rows = pts.len();
        Ok(to_py2(py, rows, 2, pts.into_iter().flatten().collect()))
    }

    fn tip<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let t = self
            .inner
            .tip(&self.q(q)?)
            .map_err(super::convert::PyCoreError)?;
        Ok(to_py1(py, t.to_vec()))
    }

    fn tip_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let j = self
            .inner
            .tip_jacobian(&self.q(q)?)
            .map_err(super::convert::PyCoreError)?;
        Ok(mat_to_py(py, &j))
    }

    fn tip_velocity<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = self
            .inner
            .tip_velocity(&self.q(q)?, &self.qd(qd)?)
            .map_err(super::convert::PyCoreError)?;
        Ok(to_py1(py, v.to_vec()))
    }

    fn energy(&self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        Ok(self
            .inner
            .energy(&self.q(q)?, &self.qd(qd)?)
            .map_err(super::convert::PyCoreError)?)
    }

    fn linearize<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
    ) -> PyResult<Pair<'py>> {
        let (a, b) = self
            .inner
            .linearize(&self.q(q)?, &self.qd(qd)?, &self.tau(tau)?)
            .map_err(super::convert::PyCoreError)?;
        Ok((mat_to_py(py, &a), mat_to_py(py, &b)))
    }

    /// Generalised force (n,) of a planar force `force` (N) at `s` metres along `link` (0-based).
    fn generalized_force<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        link: usize,
        s: f64,
        force: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let f = vec1(force, "force", Some(2))?;
        let g = self
            .inner
            .generalized_force(&self.q(q)?, link, s, [f[0], f[1]])
            .map_err(super::convert::PyCoreError)?;
        Ok(to_py1(py, g.as_slice().to_vec()))
    }

    fn __repr__(&self) -> String {
        format!(
            "Robot(n={}, lengths={:?}, masses={:?}, coms={:?}, inertias={:?}, link_radius={}, torque_limit={})",
            self.inner.n(),
            self.inner.lengths(),
            self.inner.masses(),
            self.inner.coms(),
            self.inner.inertias(),
            self.inner.link_radius(),
            self.inner.torque_limit()
        )
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let cls = py.get_type::<PyRobot>().into_any();
        let args = (
            self.inner.lengths().to_vec(),
            self.inner.masses().to_vec(),
            self.inner.coms().to_vec(),
            self.inner.inertias().to_vec(),
            self.inner.link_radius(),
            self.inner.torque_limit(),
        )
            .into_pyobject(py)?
            .into_any();
        Ok((cls, args))
    }
}

/// RK4 rollout with zero-order-hold torques: states `(K+1, 2n)` for `tau` `(K, n−1)`.
#[pyfunction]
#[pyo3(signature = (robot, x0, tau, dt))]
fn simulate<'py>(
    py: Python<'py>,
    robot: &PyRobot,
    x0: &Bound<'py, PyAny>,
    tau: &Bound<'py, PyAny>,
    dt: f64,
) -> PyResult<Bound<'py, PyArray2<f64>>> {
    let n = robot.inner.n();
    let x0 = vec1(x0, "x0", Some(2 * n))?;
    let (_k, tau) = mat2(tau, "tau", None, robot.inner.nu())?;
    let dt = positive("dt", dt)?;
    let r = robot.inner.clone();
    let states = py
        .detach(move || crate::integrate::rollout(&r, &x0, &tau, dt))
        .map_err(super::convert::PyCoreError)?;
    let rows = states.len() / (2 * n);
    Ok(to_py2(py, rows, 2 * n, states))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyRobot>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
