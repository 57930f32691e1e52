//! `Robot` and `simulate`.

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use pyo3::types::PyDict;

use super::convert::{mat2, mat_to_py, positive, to_py1, to_py2, vec1, CoreResult, PyCoreError};
use crate::model::{Robot, DEFAULT_LINK_RADIUS, DEFAULT_TORQUE_LIMIT};

/// The keys of `Robot.to_dict()`.
const ROBOT_KEYS: [&str; 11] = [
    "lengths",
    "masses",
    "coms",
    "inertias",
    "link_radius",
    "torque_limit",
    "q_min",
    "q_max",
    "qd_max",
    "damping",
    "friction",
];

/// A 1-D parameter array; non-finite entries are reported by the model's own validation,
/// naming the field, as a `ParameterError`.
fn param(o: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    match vec1(o, name, None) {
        Err(e) if super::NonFiniteError::matches(o.py(), &e) => {
            Err(super::ParameterError::new_err(format!(
                "invalid parameter `{name}`: contains a non-finite value"
            )))
        }
        other => other,
    }
}

/// Two matrices returned together, e.g. `(A, B)`.
type Pair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// A planar chain of n ≥ 2 rigid links hanging from a passive grip joint (SI units).
///
/// Link ``i`` runs from joint ``i`` to joint ``i+1``; its centre of mass lies on that segment
/// at ``coms[i]`` (m) from joint ``i``; ``inertias[i]`` is the planar moment of inertia about
/// that centre of mass (kg·m²). Immutable, compared by value (``==``), unhashable, picklable.
///
/// Args:
///     lengths: (n,) link lengths, m, > 0.
///     masses: (n,) link masses, kg, > 0.
///     coms: (n,) COM distances from the proximal joint, m, within ``[0, lengths[i]]``.
///     inertias: (n,) planar inertias about the COM, kg·m², > 0.
///     link_radius: capsule radius of every link, m, ≥ 0 (default 0.02, the core's
///         ``DEFAULT_LINK_RADIUS``).
///     torque_limit: symmetric actuator limit ``|tau_i| ≤ torque_limit``, N·m, > 0
///         (default 5, the core's ``DEFAULT_TORQUE_LIMIT``).
///     q_min: (n,) lower joint bounds, rad, finite (default, CONVENTIONS.md: q1 ≥ −3π/2,
///         q2…qn ≥ −2.8).
///     q_max: (n,) upper joint bounds, rad, each > ``q_min[i]`` (default q1 ≤ π/2,
///         q2…qn ≤ 2.8).
///     qd_max: (n,) joint speed bounds ``|qd_i| ≤ qd_max[i]``, rad/s, > 0 (default 15).
///     damping: (n,) viscous joint damping ``b_i ≥ 0``, N·m·s/rad (default 0): joint i
///         feels the generalised force ``−b_i·q̇_i``; entry 0 is the grip's bearing.
///     friction: (n,) Coulomb joint friction ``c_i ≥ 0``, N·m (default 0): joint i feels
///         ``−c_i·tanh(q̇_i/ε)``, ε = ``FRICTION_SMOOTHING`` rad/s; entry 0 is the grip's.
///
/// Raises:
///     ParameterError: a non-positive or non-finite entry, a COM outside its link, fewer
///         than two links, arrays of different lengths, or ``q_max ≤ q_min`` (the message
///         names the field).
///     ShapeError: an argument that is not a 1-D numeric array.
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
    #[pyo3(signature = (
        lengths, masses, coms, inertias, link_radius=DEFAULT_LINK_RADIUS,
        torque_limit=DEFAULT_TORQUE_LIMIT, q_min=None, q_max=None, qd_max=None,
        damping=None, friction=None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        lengths: &Bound<'_, PyAny>,
        masses: &Bound<'_, PyAny>,
        coms: &Bound<'_, PyAny>,
        inertias: &Bound<'_, PyAny>,
        link_radius: f64,
        torque_limit: f64,
        q_min: Option<&Bound<'_, PyAny>>,
        q_max: Option<&Bound<'_, PyAny>>,
        qd_max: Option<&Bound<'_, PyAny>>,
        damping: Option<&Bound<'_, PyAny>>,
        friction: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let inner = Robot::with_torque_limit(
            param(lengths, "lengths")?,
            param(masses, "masses")?,
            param(coms, "coms")?,
            param(inertias, "inertias")?,
            link_radius,
            torque_limit,
        )
        .map_err(PyCoreError::from)?;
        // Unset bounds keep the robot's defaults (CONVENTIONS.md, `brachiation::model`).
        let bound = |o: Option<&Bound<'_, PyAny>>, name: &str, default: &[f64]| match o {
            Some(o) => param(o, name),
            None => Ok(default.to_vec()),
        };
        let q_min = bound(q_min, "q_min", inner.q_min())?;
        let q_max = bound(q_max, "q_max", inner.q_max())?;
        let qd_max = bound(qd_max, "qd_max", inner.qd_max())?;
        let damping = bound(damping, "damping", inner.damping())?;
        let friction = bound(friction, "friction", inner.friction())?;
        let inner = inner
            .with_joint_limits(q_min, q_max, qd_max)
            .and_then(|r| r.with_joint_friction(damping, friction))
            .map_err(PyCoreError::from)?;
        Ok(PyRobot { inner })
    }

    /// Every parameter as floats and lists of floats (JSON-ready); inverse of ``from_dict``.
    ///
    /// Keys: ``lengths``, ``masses``, ``coms``, ``inertias``, ``link_radius``,
    /// ``torque_limit``, ``q_min``, ``q_max``, ``qd_max``, ``damping``, ``friction``.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.inner;
        let d = PyDict::new(py);
        d.set_item("lengths", r.lengths().to_vec())?;
        d.set_item("masses", r.masses().to_vec())?;
        d.set_item("coms", r.coms().to_vec())?;
        d.set_item("inertias", r.inertias().to_vec())?;
        d.set_item("link_radius", r.link_radius())?;
        d.set_item("torque_limit", r.torque_limit())?;
        d.set_item("q_min", r.q_min().to_vec())?;
        d.set_item("q_max", r.q_max().to_vec())?;
        d.set_item("qd_max", r.qd_max().to_vec())?;
        d.set_item("damping", r.damping().to_vec())?;
        d.set_item("friction", r.friction().to_vec())?;
        Ok(d)
    }

    /// The robot a ``to_dict`` dict describes; keys as the constructor's arguments.
    ///
    /// ``lengths``, ``masses``, ``coms``, ``inertias`` are required, the others default as in
    /// the constructor. Raises ``ParameterError`` naming a missing or unknown key, a non-dict
    /// ``d``, a non-string key, or an invalid value.
    #[staticmethod]
    fn from_dict(d: &Bound<'_, PyAny>) -> PyResult<Self> {
        let d = d
            .cast::<PyDict>()
            .map_err(|_| super::ParameterError::new_err("robot `d` must be a dict"))?;
        for key in d.keys() {
            let key: String = key.extract().map_err(|_| {
                super::ParameterError::new_err("robot dict `d` has a non-string key")
            })?;
            if !ROBOT_KEYS.contains(&key.as_str()) {
                return Err(super::ParameterError::new_err(format!(
                    "robot dict `d` has unknown key `{key}`; known: {}",
                    ROBOT_KEYS.join(", ")
                )));
            }
        }
        let required = |k: &str| -> PyResult<Bound<'_, PyAny>> {
            d.get_item(k)?.ok_or_else(|| {
                super::ParameterError::new_err(format!("robot dict `d` lacks the key `{k}`"))
            })
        };
        let scalar = |k: &str, default: f64| -> PyResult<f64> {
            match d.get_item(k)? {
                Some(v) => v.extract().map_err(|_| {
                    super::ParameterError::new_err(format!(
                        "robot dict entry `{k}` is not a number"
                    ))
                }),
                None => Ok(default),
            }
        };
        let (q_min, q_max, qd_max) = (
            d.get_item("q_min")?,
            d.get_item("q_max")?,
            d.get_item("qd_max")?,
        );
        let (damping, friction) = (d.get_item("damping")?, d.get_item("friction")?);
        Self::new(
            &required("lengths")?,
            &required("masses")?,
            &required("coms")?,
            &required("inertias")?,
            scalar("link_radius", DEFAULT_LINK_RADIUS)?,
            scalar("torque_limit", DEFAULT_TORQUE_LIMIT)?,
            q_min.as_ref(),
            q_max.as_ref(),
            qd_max.as_ref(),
            damping.as_ref(),
            friction.as_ref(),
        )
    }

    /// The paper's four-link robot (Table I; inertia I_yy about the COM), radius 2 cm.
    #[staticmethod]
    fn paper() -> Self {
        PyRobot {
            inner: Robot::paper(),
        }
    }

    /// The arm-length study robot for ``r2 = L1/(L1+L2)`` in (0, 1), each arm 0.71 m.
    ///
    /// ``L4 = L1``, ``L3 = L2``; mass ∝ length, COM fraction constant, inertia ∝ m·L²;
    /// ``r2 = 0.5`` is Table I. Raises ``ParameterError`` naming ``r2`` outside (0, 1).
    #[staticmethod]
    fn paper_with_ratio(r2: f64) -> CoreResult<Self> {
        Ok(PyRobot {
            inner: Robot::paper_with_ratio(r2)?,
        })
    }

    /// The same chain re-rooted at its other end (link order reversed, COMs re-measured).
    fn reversed(&self) -> Self {
        PyRobot {
            inner: self.inner.reversed(),
        }
    }

    /// Number of links (= joints); the state has 2n entries, ``tau`` n − 1.
    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }
    /// (n,) link lengths, m.
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.lengths().to_vec())
    }
    /// (n,) link masses, kg.
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.masses().to_vec())
    }
    /// (n,) COM distances from the proximal joint, m.
    #[getter]
    fn coms<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.coms().to_vec())
    }
    /// (n,) planar inertias about the COM, kg·m².
    #[getter]
    fn inertias<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.inertias().to_vec())
    }
    /// Capsule radius of every link, m.
    #[getter]
    fn link_radius(&self) -> f64 {
        self.inner.link_radius()
    }
    /// Symmetric actuator limit ``|tau_i| ≤ torque_limit``, N·m.
    #[getter]
    fn torque_limit(&self) -> f64 {
        self.inner.torque_limit()
    }
    /// (n,) lower joint bounds, rad.
    #[getter]
    fn q_min<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.q_min().to_vec())
    }
    /// (n,) viscous joint damping b, N·m·s/rad (default 0).
    ///
    /// Joint i feels the generalised force ``−b_i·q̇_i``; entry 0 is the grip's bearing.
    #[getter]
    fn damping<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.damping().to_vec())
    }
    /// (n,) Coulomb joint friction c, N·m (default 0).
    ///
    /// Joint i feels ``−c_i·tanh(q̇_i/ε)``, ε = ``FRICTION_SMOOTHING`` rad/s; entry 0 is the
    /// grip's bearing.
    #[getter]
    fn friction<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.friction().to_vec())
    }
    /// (n,) upper joint bounds, rad.
    #[getter]
    fn q_max<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.q_max().to_vec())
    }
    /// (n,) joint speed bounds, rad/s: ``|qd_i| ≤ qd_max[i]``.
    #[getter]
    fn qd_max<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.qd_max().to_vec())
    }
    /// Length of the stretched chain Σ lengths, m: no farther target is reachable.
    #[getter]
    fn reach(&self) -> f64 {
        self.inner.reach()
    }

    /// Mass matrix M(q), (n, n), kg·m², symmetric positive definite. ``q``: (n,) rad.
    fn mass_matrix<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let m = self
            .inner
            .mass_matrix(&self.q(q)?)
            .map_err(PyCoreError::from)?;
        Ok(mat_to_py(py, &m))
    }

    /// C(q, qd)·qd + G(q), (n,), N·m (joint friction not included).
    ///
    /// ``q``: (n,) rad, ``qd``: (n,) rad/s.
    fn bias<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let b = self
            .inner
            .bias(&self.q(q)?, &self.qd(qd)?)
            .map_err(PyCoreError::from)?;
        Ok(to_py1(py, b.as_slice().to_vec()))
    }

    /// Gravity generalised force G(q) = ∂V/∂q, (n,), N·m. ``q``: (n,) rad.
    fn gravity<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let g = self.inner.gravity(&self.q(q)?).map_err(PyCoreError::from)?;
        Ok(to_py1(py, g.as_slice().to_vec()))
    }

    /// Joint accelerations qdd = M⁻¹([0, tau] + f_friction(qd) − C·qd − G), (n,), rad/s².
    ///
    /// ``q``: (n,) rad, ``qd``: (n,) rad/s, ``tau``: (n − 1,) N·m on joints 2…n;
    /// ``f_friction`` is the joint friction of ``damping`` and ``friction`` (zero by default).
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
            .map_err(PyCoreError::from)?;
        Ok(to_py1(py, a.as_slice().to_vec()))
    }

    /// Generalised forces M·qdd + C·qd + G − f_friction(qd), (n,), N·m.
    ///
    /// Entry 0 is the torque the passive grip joint would need: zero exactly when ``qdd``
    /// (n,) rad/s² is reachable with the actuators alone; entries 1… are the joint torques
    /// (the joint friction is overcome too).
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
            .map_err(PyCoreError::from)?;
        Ok(to_py1(py, f.as_slice().to_vec()))
    }

    /// Positions of grip, joints 2…n and tip, (n + 1, 2), m. ``q``: (n,) rad.
    fn joint_positions<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let pts = self
            .inner
            .joint_positions(&self.q(q)?)
            .map_err(PyCoreError::from)?;
        let rows = pts.len();
        Ok(to_py2(py, rows, 2, pts.into_iter().flatten().collect()))
    }

    /// Tip (swinging gripper) position (x, y), (2,), m. ``q``: (n,) rad.
    fn tip<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let t = self.inner.tip(&self.q(q)?).map_err(PyCoreError::from)?;
        Ok(to_py1(py, t.to_vec()))
    }

    /// Tip Jacobian ∂tip/∂q, (2, n), m/rad. ``q``: (n,) rad.
    fn tip_jacobian<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let j = self
            .inner
            .tip_jacobian(&self.q(q)?)
            .map_err(PyCoreError::from)?;
        Ok(mat_to_py(py, &j))
    }

    /// Tip velocity J(q)·qd, (2,), m/s. ``q``: (n,) rad, ``qd``: (n,) rad/s.
    fn tip_velocity<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = self
            .inner
            .tip_velocity(&self.q(q)?, &self.qd(qd)?)
            .map_err(PyCoreError::from)?;
        Ok(to_py1(py, v.to_vec()))
    }

    /// (kinetic, potential) energy, J; the potential is zero at the grip height.
    fn energy(&self, q: &Bound<'_, PyAny>, qd: &Bound<'_, PyAny>) -> PyResult<(f64, f64)> {
        Ok(self
            .inner
            .energy(&self.q(q)?, &self.qd(qd)?)
            .map_err(PyCoreError::from)?)
    }

    /// Exact continuous-time Jacobians of xdot = f(x, u) at (q, qd, tau).
    ///
    /// Returns ``(A, B)``: ``A = ∂f/∂x`` (2n, 2n) and ``B = ∂f/∂u`` (2n, n − 1), with
    /// ``x = [q, qd]`` and ``u = tau``; analytic (joint friction included), not finite
    /// differences.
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
            .map_err(PyCoreError::from)?;
        Ok((mat_to_py(py, &a), mat_to_py(py, &b)))
    }

    /// Generalised force (n,), N·m, of a planar force ``force`` (2,) N at ``s`` m along a link.
    ///
    /// ``link`` is 0-based, ``s`` is measured from its proximal joint: ``J_pointᵀ·force``.
    /// Raises ``ParameterError`` naming ``link`` if ``link ≥ n``.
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
            .map_err(PyCoreError::from)?;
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
            self.inner.q_min().to_vec(),
            self.inner.q_max().to_vec(),
            self.inner.qd_max().to_vec(),
            self.inner.damping().to_vec(),
            self.inner.friction().to_vec(),
        )
            .into_pyobject(py)?
            .into_any();
        Ok((cls, args))
    }
}

/// RK4 rollout with zero-order-hold torques (the GIL is released while it runs).
///
/// Args:
///     robot: the model.
///     x0: (2n,) initial state [q, qd], rad and rad/s.
///     tau: (K, n − 1) torques, N·m; row k is held constant over step k.
///     dt: step, s, > 0.
///
/// Returns:
///     (K + 1, 2n) states, row 0 is ``x0``.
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
        .detach(move || crate::integrate::rollout(&r, &x0, &tau, dt, None))
        .map_err(PyCoreError::from)?;
    let rows = states.len() / (2 * n);
    Ok(to_py2(py, rows, 2 * n, states))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("FRICTION_SMOOTHING", crate::model::FRICTION_SMOOTHING)?;
    m.add_class::<PyRobot>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
