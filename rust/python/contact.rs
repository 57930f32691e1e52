//! The contact model (`ContactModel`, `ContactEvent`, `BodyTrajectory`).

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use super::collision::{class_list, obstacle_list};
use super::convert::{mat2, positive, to_py1, to_py2, vec1, PyCoreError};
use super::robot::PyRobot;
use super::scene::{PyFreeBody, PyObstacle};
use super::ParameterError;
use crate::contact::{ContactEvent, ContactModel, ContactParams, Participant};
use crate::scene::FreeBody;

/// A sequence of `FreeBody`, else a `ParameterError` naming the bad entry.
pub(crate) fn body_list(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vec<FreeBody>> {
    class_list(obj, arg, "FreeBody", |b: &PyFreeBody| b.inner)
}

/// One resolved impact (impulse model: Newton restitution, Coulomb friction).
///
/// The first participant is the robot ``link`` if the robot is involved, else ``body``; the
/// second is ``body`` (hit by the robot), ``other_body`` or ``obstacle``. ``impulse`` is what
/// the first exerts on the second; the first receives its negative. Immutable, compared by
/// value.
///
/// The constructor takes every field, as the properties give them back (e.g. read from a
/// saved run). Exactly one pair is set: ``link``–``body``, ``link``–``obstacle``,
/// ``body``–``obstacle`` or ``body``–``other_body``; else ``ParameterError`` naming ``link``.
/// ``impulse``, ``point``, ``normal``: (2,) N·s, m, unit; ``t`` s and ``gap`` m finite.
#[pyclass(name = "ContactEvent", module = "brachiation._core", frozen)]
#[derive(Clone)]
pub struct PyContactEvent {
    pub inner: ContactEvent,
}

#[pymethods]
impl PyContactEvent {
    // The constructor is documented on the class: PyO3 drops the doc of `#[new]`.
    #[new]
    #[pyo3(signature = (t, link, body, obstacle, other_body, impulse, point, normal, gap))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        t: f64,
        link: Option<usize>,
        body: Option<usize>,
        obstacle: Option<usize>,
        other_body: Option<usize>,
        impulse: &Bound<'_, PyAny>,
        point: &Bound<'_, PyAny>,
        normal: &Bound<'_, PyAny>,
        gap: f64,
    ) -> PyResult<Self> {
        let (first, second) = ContactEvent::participants(link, body, obstacle, other_body)
            .map_err(PyCoreError::from)?;
        let pair = |o: &Bound<'_, PyAny>, arg: &str| -> PyResult<[f64; 2]> {
            let v = vec1(o, arg, Some(2))?;
            Ok([v[0], v[1]])
        };
        for (arg, x) in [("t", t), ("gap", gap)] {
            if !x.is_finite() {
                return Err(ParameterError::new_err(format!(
                    "`{arg}` must be finite, got {x}"
                )));
            }
        }
        Ok(PyContactEvent {
            inner: ContactEvent {
                t,
                first,
                second,
                impulse: pair(impulse, "impulse")?,
                point: pair(point, "point")?,
                normal: pair(normal, "normal")?,
                gap,
            },
        })
    }
    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }
    /// Time of the impact, s (a plant-step boundary, at most one step before touching).
    #[getter]
    fn t(&self) -> f64 {
        self.inner.t
    }
    /// Robot link (0-based: 0 hangs from the grip), or None for body–wall/body–body.
    #[getter]
    fn link(&self) -> Option<usize> {
        self.inner.link()
    }
    /// Free body index (the first one for body–body contacts), or None for robot–wall.
    #[getter]
    fn body(&self) -> Option<usize> {
        self.inner.body()
    }
    /// Wall index, or None.
    #[getter]
    fn obstacle(&self) -> Option<usize> {
        self.inner.obstacle()
    }
    /// Second free body of a body–body contact, or None.
    #[getter]
    fn other_body(&self) -> Option<usize> {
        self.inner.other_body()
    }
    /// (2,) impulse on the second participant, world frame, N·s.
    #[getter]
    fn impulse<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.impulse.to_vec())
    }
    /// (2,) point of application, m.
    #[getter]
    fn point<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.point.to_vec())
    }
    /// (2,) unit normal from the first participant toward the second.
    #[getter]
    fn normal<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.normal.to_vec())
    }
    /// Signed surface distance when resolved, m (≤ one step's travel; < 0 if overlapping).
    #[getter]
    fn gap(&self) -> f64 {
        self.inner.gap
    }
    fn __repr__(&self) -> String {
        let e = &self.inner;
        let side = |p: Participant| match p {
            Participant::Link(l) => format!("link {l}"),
            Participant::Body(b) => format!("body {b}"),
            Participant::Obstacle(k) => format!("obstacle {k}"),
        };
        format!(
            "ContactEvent(t={:.4}, {} → {}, impulse=({:.5}, {:.5}) N·s)",
            e.t,
            side(e.first),
            side(e.second),
            e.impulse[0],
            e.impulse[1]
        )
    }
}

/// History of one free disc, one row per recorded instant (initial state, then each step).
///
/// ``len()`` is the number of samples S. The constructor takes every field, as the
/// properties give them back (e.g. read from a saved run): ``position``, ``velocity``
/// (S, 2) m, m/s; ``spin`` (S,) rad/s; ``radius`` m and ``mass`` kg > 0. Raises
/// ``ShapeError`` or ``ParameterError`` naming the argument.
#[pyclass(name = "BodyTrajectory", module = "brachiation._core", frozen)]
pub struct PyBodyTrajectory {
    position: Py<PyArray2<f64>>,
    velocity: Py<PyArray2<f64>>,
    spin: Py<PyArray1<f64>>,
    samples: usize,
    radius: f64,
    mass: f64,
}

impl PyBodyTrajectory {
    /// From row-major `(S, 2)` position and velocity and `(S,)` spin.
    fn from_rows(
        py: Python<'_>,
        samples: usize,
        position: Vec<f64>,
        velocity: Vec<f64>,
        spin: Vec<f64>,
        radius: f64,
        mass: f64,
    ) -> Self {
        PyBodyTrajectory {
            position: to_py2(py, samples, 2, position).unbind(),
            velocity: to_py2(py, samples, 2, velocity).unbind(),
            spin: to_py1(py, spin).unbind(),
            samples,
            radius,
            mass,
        }
    }
}

#[pymethods]
impl PyBodyTrajectory {
    // The constructor is documented on the class: PyO3 drops the doc of `#[new]`.
    #[new]
    fn new(
        py: Python<'_>,
        position: &Bound<'_, PyAny>,
        velocity: &Bound<'_, PyAny>,
        spin: &Bound<'_, PyAny>,
        radius: f64,
        mass: f64,
    ) -> PyResult<Self> {
        let (s, p) = mat2(position, "position", None, 2)?;
        let (_, v) = mat2(velocity, "velocity", Some(s), 2)?;
        let w = vec1(spin, "spin", Some(s))?;
        let radius = positive("radius", radius)?;
        let mass = positive("mass", mass)?;
        Ok(Self::from_rows(py, s, p, v, w, radius, mass))
    }
    /// (S, 2) centre, m.
    #[getter]
    fn position(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.position.clone_ref(py)
    }
    /// (S, 2) velocity of the centre, m/s.
    #[getter]
    fn velocity(&self, py: Python<'_>) -> Py<PyArray2<f64>> {
        self.velocity.clone_ref(py)
    }
    /// (S,) angular velocity, rad/s (counter-clockwise; only friction changes it).
    #[getter]
    fn spin(&self, py: Python<'_>) -> Py<PyArray1<f64>> {
        self.spin.clone_ref(py)
    }
    /// Radius, m.
    #[getter]
    fn radius(&self) -> f64 {
        self.radius
    }
    /// Mass, kg.
    #[getter]
    fn mass(&self) -> f64 {
        self.mass
    }
    fn __len__(&self) -> usize {
        self.samples
    }
    fn __repr__(&self) -> String {
        format!(
            "BodyTrajectory({} samples, radius={}, mass={})",
            self.samples, self.radius, self.mass
        )
    }
}

/// Free discs and fixed walls around a robot, advanced and resolved once per plant step.
///
/// Impacts are velocity-level impulses (not a spring–damper): Newton restitution ``e`` on the
/// normal velocity, Coulomb friction ``μ`` bounding the tangential impulse, effective mass
/// from the contact Jacobian and the mass matrix (``1/(nᵀJM⁻¹Jᵀn + 1/m)`` for a frictionless
/// hit); equal and opposite impulses, so momentum is exchanged exactly; friction is reduced
/// on an impact where it would create energy. Detection (parry) is speculative: a pair
/// closing its gap within the next step is resolved now, so nothing tunnels at 1 kHz. Walls
/// have infinite mass; free discs are uniform (inertia m r²/2) and collide with the robot,
/// walls and each other; the chain's self-contact is not modelled.
///
/// Args:
///     robot: the (plant) robot.
///     bodies: free discs (``FreeBody``), copied.
///     obstacles: fixed walls (``Obstacle``).
///     restitution: e ∈ [0, 1] (default 0.5).
///     friction: μ ≥ 0 (default 0.3).
///     restitution_threshold: approach speed, m/s, below which impacts are plastic
///         (default 0.01).
///     slop: tolerated overlap, m (default 1e-4).
///     recovery: fraction ∈ [0, 1] of a deeper overlap removed per step, by moving
///         positions, never velocities (default 0.2).
///     t0: time of the initial state, s.
///
/// The defaults are the core's ``ContactParams::default()``.
///
/// Raises:
///     ParameterError: a bad entry of ``bodies``/``obstacles`` or parameter, named.
#[pyclass(name = "ContactModel", module = "brachiation._core")]
pub struct PyContactModel {
    pub inner: ContactModel,
}

impl PyContactModel {
    fn state(&self, obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vec<f64>> {
        vec1(obj, arg, Some(2 * self.inner.robot().n()))
    }
}

#[pymethods]
impl PyContactModel {
    #[new]
    // Defaults: the core's `ContactParams::default()`, read, not retyped.
    #[pyo3(signature = (robot, bodies=None, obstacles=None,
                        restitution=ContactParams::default().restitution,
                        friction=ContactParams::default().friction,
                        restitution_threshold=ContactParams::default().restitution_threshold,
                        slop=ContactParams::default().slop,
                        recovery=ContactParams::default().recovery, t0=0.0))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        robot: &PyRobot,
        bodies: Option<&Bound<'_, PyAny>>,
        obstacles: Option<&Bound<'_, PyAny>>,
        restitution: f64,
        friction: f64,
        restitution_threshold: f64,
        slop: f64,
        recovery: f64,
        t0: f64,
    ) -> PyResult<Self> {
        let bodies = match bodies {
            Some(b) => body_list(b, "bodies")?,
            None => Vec::new(),
        };
        let obstacles = match obstacles {
            Some(o) => obstacle_list(o, "obstacles")?,
            None => Vec::new(),
        };
        let params = ContactParams {
            restitution,
            friction,
            restitution_threshold,
            slop,
            recovery,
        };
        let inner = ContactModel::new(&robot.inner, &bodies, &obstacles, params, t0)
            .map_err(PyCoreError::from)?;
        Ok(PyContactModel { inner })
    }

    /// One plant step: the robot was integrated to ``t`` (s) with state ``x`` (2n,).
    ///
    /// The bodies follow to ``t`` (later than the previous step, else ``ParameterError``
    /// naming ``t``), impacts are resolved. Returns the new state (2n,).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        t: f64,
        x: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut x = self.state(x, "x")?;
        let robot = self.inner.robot().clone();
        self.inner
            .step(&robot, t, &mut x)
            .map_err(PyCoreError::from)?;
        Ok(to_py1(py, x))
    }

    /// Resolves the impacts now (bodies not moved), looking ``h`` s ahead; new state (2n,).
    fn resolve<'py>(
        &mut self,
        py: Python<'py>,
        x: &Bound<'py, PyAny>,
        h: f64,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let mut x = self.state(x, "x")?;
        let h = positive("h", h)?;
        self.inner.resolve(&mut x, h).map_err(PyCoreError::from)?;
        Ok(to_py1(py, x))
    }

    /// Open-loop RK4 with contacts: ``x0`` (2n,), ``tau`` (K, n_actuated) N·m held per step.
    ///
    /// Steps of ``dt`` s → states (K + 1, 2n). GIL released.
    fn rollout<'py>(
        &mut self,
        py: Python<'py>,
        x0: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        dt: f64,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.inner.robot().n();
        let x0 = self.state(x0, "x0")?;
        let (_k, tau) = mat2(tau, "tau", None, self.inner.robot().nu())?;
        let dt = positive("dt", dt)?;
        let robot = self.inner.robot().clone();
        let model = &mut self.inner;
        let states = py
            .detach(|| crate::integrate::rollout(&robot, &x0, &tau, dt, Some(model)))
            .map_err(PyCoreError::from)?;
        let rows = states.len() / (2 * n);
        Ok(to_py2(py, rows, 2 * n, states))
    }

    /// Kinetic energy of the robot at ``x`` (2n,) plus the free bodies (spin included), J.
    fn kinetic_energy(&self, x: &Bound<'_, PyAny>) -> PyResult<f64> {
        let x = self.state(x, "x")?;
        Ok(self.inner.kinetic_energy(&x).map_err(PyCoreError::from)?)
    }

    /// Time of the bodies' current state, s.
    #[getter]
    fn time(&self) -> f64 {
        self.inner.time()
    }

    /// Every impact so far, in time order (``ContactEvent``).
    #[getter]
    fn contacts(&self) -> Vec<PyContactEvent> {
        self.inner
            .events()
            .iter()
            .map(|e| PyContactEvent { inner: *e })
            .collect()
    }

    /// Histories of the free bodies (``BodyTrajectory``), one per body.
    #[getter]
    fn bodies(&self, py: Python<'_>) -> PyResult<Vec<PyBodyTrajectory>> {
        self.trajectories(py, None)
    }

    /// Histories truncated to their first ``length`` samples (``None``: all).
    #[pyo3(signature = (length=None))]
    fn trajectories(
        &self,
        py: Python<'_>,
        length: Option<usize>,
    ) -> PyResult<Vec<PyBodyTrajectory>> {
        let s = self.inner.history_len();
        let s = length.map_or(s, |l| l.min(s));
        let mut out = Vec::new();
        for (i, b) in self.inner.bodies().iter().enumerate() {
            let (mut p, mut v, mut w) = self.inner.history(i).expect("body index in range");
            p.truncate(2 * s);
            v.truncate(2 * s);
            w.truncate(s);
            out.push(PyBodyTrajectory::from_rows(
                py, s, p, v, w, b.radius, b.mass,
            ));
        }
        Ok(out)
    }

    /// Current angular velocity of each free body, rad/s (counter-clockwise).
    #[getter]
    fn spins(&self) -> Vec<f64> {
        self.inner.bodies().iter().map(|b| b.omega).collect()
    }

    /// The walls (``Obstacle``).
    #[getter]
    fn obstacles(&self) -> Vec<PyObstacle> {
        self.inner
            .obstacles()
            .iter()
            .map(|o| PyObstacle { inner: *o })
            .collect()
    }

    /// Current state of each free body as a ``FreeBody`` (spin not included).
    fn body_states(&self) -> PyResult<Vec<PyFreeBody>> {
        self.inner
            .bodies()
            .iter()
            .map(|b| {
                FreeBody::new(b.center, b.radius, b.mass, b.velocity, b.gravity)
                    .map(|inner| PyFreeBody { inner })
                    .map_err(|e| PyCoreError::from(e).into())
            })
            .collect()
    }

    fn __repr__(&self) -> String {
        let p = self.inner.params();
        format!(
            "ContactModel({} bodies, {} obstacles, restitution={}, friction={}, t={}, {} contacts)",
            self.inner.bodies().len(),
            self.inner.obstacles().len(),
            p.restitution,
            p.friction,
            self.inner.time(),
            self.inner.events().len()
        )
    }
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyContactEvent>()?;
    m.add_class::<PyBodyTrajectory>()?;
    m.add_class::<PyContactModel>()?;
    Ok(())
}
