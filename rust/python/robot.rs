//! `Robot` and `simulate`.
//!
//! Over 600 lines, one concern: the `Robot` class's binding (constructor keywords, getters and
//! the dynamics, kinematics, regressor and export methods, each converting arrays and errors).

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use pyo3::types::PyDict;

use super::convert::{mat2, mat_to_py, positive, to_py1, to_py2, vec1, CoreResult, PyCoreError};
use crate::model::{Link, Robot, DEFAULT_LINK_RADIUS, DEFAULT_TORQUE_LIMIT, GRAVITY};

/// The keys `Robot.from_dict` accepts (`to_dict` writes all but `lengths`).
const ROBOT_KEYS: [&str; 18] = [
    "plane",
    "lengths",
    "placements",
    "tip_offset",
    "masses",
    "coms",
    "inertias",
    "armature",
    "actuated",
    "link_radius",
    "torque_limit",
    "q_min",
    "q_max",
    "qd_max",
    "damping",
    "friction",
    "g",
    "n",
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

/// A `(rows, cols)` parameter array, row-major, non-finite entries as in [`param`].
fn param2(o: &Bound<'_, PyAny>, name: &str, rows: usize, cols: usize) -> PyResult<Vec<f64>> {
    match mat2(o, name, Some(rows), cols) {
        Err(e) if super::NonFiniteError::matches(o.py(), &e) => {
            Err(super::ParameterError::new_err(format!(
                "invalid parameter `{name}`: contains a non-finite value"
            )))
        }
        other => other.map(|(_, v)| v),
    }
}

/// `(n,)` of a 1-D parameter, or a `ParameterError` naming both fields.
fn same_n(name: &str, v: &[f64], n: usize) -> PyResult<()> {
    if v.len() == n {
        Ok(())
    } else {
        Err(super::ParameterError::new_err(format!(
            "invalid parameter `{name}`: has {} entries but the robot has {n} links",
            v.len()
        )))
    }
}

/// Two matrices returned together, e.g. `(A, B)`.
type Pair<'py> = (Bound<'py, PyArray2<f64>>, Bound<'py, PyArray2<f64>>);

/// A planar chain of n ≥ 2 rigid links hanging from a grip joint (SI units).
///
/// Two ways to describe it. **Rods** (the paper's): ``lengths`` and COM distances — link ``i``
/// runs from joint ``i`` to joint ``i+1`` along its frame's +x, its COM at ``coms[i]`` (m) from
/// joint ``i``. **General chain**: ``placements`` and ``tip_offset`` — joint ``i`` sits at
/// ``placements[i] = (x, y, α)`` in link ``i−1``'s frame (m, m, rad; row 0 in the plane, with
/// x = y = 0: the grip is the origin), link ``i``'s frame is that placement turned by ``q_i``, and
/// the tip (the swinging gripper) is ``tip_offset`` in the last link's frame. Either way the
/// absolute angle of link ``i``'s frame is ``Σ_{k≤i} (α_k + q_k)``, gravity acts along −y, and
/// ``inertias[i]`` is the planar moment about the COM (kg·m²). Immutable, compared by value
/// (``==``), unhashable, picklable.
///
/// Args:
///     lengths: (n,) link lengths, m, > 0 (rods; not with ``placements``).
///     masses: (n,) link masses, kg, > 0.
///     coms: (n,) COM distances along each link frame's x, m, within ``[0, lengths[i]]``
///         for rods; or (n, 2) COMs ``(x, y)`` in the link frames, m.
///     inertias: (n,) planar inertias about the COM, kg·m², > 0.
///     link_radius: capsule radius of every link, m, ≥ 0 (default 0.02, the core's
///         ``DEFAULT_LINK_RADIUS``). Capsules run from joint to joint, the last to the tip.
///     torque_limit: symmetric actuator limit, N·m, > 0: one value for every motor, or
///         (n_actuated,) in chain order (default 5, the core's ``DEFAULT_TORQUE_LIMIT``).
///     q_min: (n,) lower joint bounds, rad, finite (default, CONVENTIONS.md: q1 ≥ −3π/2,
///         q2…qn ≥ −2.8).
///     q_max: (n,) upper joint bounds, rad, each > ``q_min[i]`` (default q1 ≤ π/2,
///         q2…qn ≤ 2.8).
///     qd_max: (n,) joint speed bounds ``|qd_i| ≤ qd_max[i]``, rad/s, > 0 (default 15).
///     damping: (n,) viscous joint damping ``b_i ≥ 0``, N·m·s/rad (default 0): joint i
///         feels the generalised force ``−b_i·q̇_i``; entry 0 is the grip's bearing.
///     friction: (n,) Coulomb joint friction ``c_i ≥ 0``, N·m (default 0): joint i feels
///         ``−c_i·tanh(q̇_i/ε)``, ε = ``FRICTION_SMOOTHING`` rad/s; entry 0 is the grip's.
///     placements: (n, 3) joint placements ``(x, y, α)`` in the parent frames (general chain).
///     tip_offset: (2,) the tip in the last link's frame, m (general chain; rods: the end of
///         the last link).
///     armature: (n,) rotor inertia reflected to each joint, kg·m², ≥ 0 (default 0); adds to
///         the mass matrix's diagonal.
///     actuated: (n,) bools, which joints have a motor (default: all but joint 1, the grip).
///         Torque arrays hold the actuated joints in chain order, (n_actuated,).
///     g: gravity along −y of the plane, m/s², ≥ 0 (default 9.81).
///     plane: (3, 3) where the plane sits in a 3-D world (a model file's): rows origin (the
///         grip), x axis, y axis, m (default: the world's x–y plane). Only ``plane_point`` and
///         ``world_point`` use it.
///
/// Raises:
///     ParameterError: a non-positive or non-finite entry, a COM outside its rod, fewer than
///         two links, arrays of different lengths, ``q_max ≤ q_min``, both or neither of
///         ``lengths`` and ``placements``, a grip placed off the origin, or no actuated joint
///         (the message names the field).
///     ShapeError: an argument that is not a numeric array of the documented shape.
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
        lengths=None, masses=None, coms=None, inertias=None, link_radius=DEFAULT_LINK_RADIUS,
        torque_limit=None, q_min=None, q_max=None, qd_max=None, damping=None, friction=None,
        *, placements=None, tip_offset=None, armature=None, actuated=None, g=GRAVITY,
        plane=None
    ))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        lengths: Option<&Bound<'_, PyAny>>,
        masses: Option<&Bound<'_, PyAny>>,
        coms: Option<&Bound<'_, PyAny>>,
        inertias: Option<&Bound<'_, PyAny>>,
        link_radius: f64,
        torque_limit: Option<&Bound<'_, PyAny>>,
        q_min: Option<&Bound<'_, PyAny>>,
        q_max: Option<&Bound<'_, PyAny>>,
        qd_max: Option<&Bound<'_, PyAny>>,
        damping: Option<&Bound<'_, PyAny>>,
        friction: Option<&Bound<'_, PyAny>>,
        placements: Option<&Bound<'_, PyAny>>,
        tip_offset: Option<&Bound<'_, PyAny>>,
        armature: Option<&Bound<'_, PyAny>>,
        actuated: Option<&Bound<'_, PyAny>>,
        g: f64,
        plane: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        fn need<'py>(o: Option<&Bound<'py, PyAny>>, name: &str) -> PyResult<Bound<'py, PyAny>> {
            o.cloned().ok_or_else(|| {
                super::ParameterError::new_err(format!("invalid parameter `{name}`: required"))
            })
        }
        let masses = param(&need(masses, "masses")?, "masses")?;
        let inertias = param(&need(inertias, "inertias")?, "inertias")?;
        let coms_obj = need(coms, "coms")?;
        let n = masses.len();
        let coms_2d = coms_obj
            .getattr("ndim")
            .ok()
            .and_then(|d| d.extract::<usize>().ok())
            .map_or_else(
                || {
                    // Lists: nested means (n, 2).
                    coms_obj
                        .get_item(0)
                        .ok()
                        .is_some_and(|x| x.len().is_ok() || x.cast::<pyo3::types::PyList>().is_ok())
                },
                |d| d == 2,
            );
        // One limit for every motor, or one per actuated joint.
        let limits: Option<Vec<f64>> = match torque_limit {
            None => None,
            Some(t) => Some(match t.extract::<f64>() {
                Ok(x) => vec![x],
                Err(_) => param(t, "torque_limit")?,
            }),
        };
        let rods = placements.is_none() && tip_offset.is_none() && !coms_2d;
        let rods = rods
            && armature.is_none()
            && actuated.is_none()
            && g == GRAVITY
            && limits.as_ref().map_or(true, |l| l.len() == 1);
        let inner = if rods {
            let lengths = param(&need(lengths, "lengths")?, "lengths")?;
            Robot::with_torque_limit(
                lengths,
                masses,
                param(&coms_obj, "coms")?,
                inertias,
                link_radius,
                limits.map_or(DEFAULT_TORQUE_LIMIT, |l| l[0]),
            )
            .map_err(PyCoreError::from)?
        } else {
            if n < 2 {
                return Err(super::ParameterError::new_err(format!(
                    "invalid parameter `masses`: a brachiation robot needs at least 2 links, got {n}"
                )));
            }
            same_n("inertias", &inertias, n)?;
            let coms: Vec<[f64; 2]> = if coms_2d {
                param2(&coms_obj, "coms", n, 2)?
                    .chunks(2)
                    .map(|c| [c[0], c[1]])
                    .collect()
            } else {
                let c = param(&coms_obj, "coms")?;
                same_n("coms", &c, n)?;
                c.iter().map(|&x| [x, 0.0]).collect()
            };
            let (pl, tip): (Vec<[f64; 3]>, [f64; 2]) =
                match (lengths, placements) {
                    (Some(_), Some(_)) => return Err(super::ParameterError::new_err(
                        "invalid parameter `placements`: give `lengths` (rods) or `placements` \
                         (a general chain), not both",
                    )),
                    (None, None) => return Err(super::ParameterError::new_err(
                        "invalid parameter `placements`: give `lengths` (rods) or `placements` \
                         and `tip_offset` (a general chain)",
                    )),
                    (Some(l), None) => {
                        let l = param(l, "lengths")?;
                        same_n("lengths", &l, n)?;
                        if let Some((i, x)) = l.iter().enumerate().find(|(_, x)| **x <= 0.0) {
                            return Err(super::ParameterError::new_err(format!(
                                "invalid parameter `lengths`: entry {i} must be positive, got {x}"
                            )));
                        }
                        if tip_offset.is_some() {
                            return Err(super::ParameterError::new_err(
                            "invalid parameter `tip_offset`: rods end at their last joint; use \
                             `placements` for a tip elsewhere",
                        ));
                        }
                        let pl = (0..n)
                            .map(|i| [if i == 0 { 0.0 } else { l[i - 1] }, 0.0, 0.0])
                            .collect();
                        (pl, [l[n - 1], 0.0])
                    }
                    (None, Some(p)) => {
                        let pl = param2(p, "placements", n, 3)?
                            .chunks(3)
                            .map(|c| [c[0], c[1], c[2]])
                            .collect();
                        let t =
                            match tip_offset {
                                Some(t) => vec1(t, "tip_offset", Some(2))?,
                                None => return Err(super::ParameterError::new_err(
                                    "invalid parameter `tip_offset`: required with `placements` \
                                 (the gripper point in the last link's frame, m)",
                                )),
                            };
                        (pl, [t[0], t[1]])
                    }
                };
            let act: Vec<bool> = match actuated {
                None => (0..n).map(|i| i > 0).collect(),
                Some(a) => {
                    let v: Vec<bool> = a.extract().map_err(|_| {
                        super::ShapeError::new_err(format!(
                            "`actuated` must be a sequence of {n} bools"
                        ))
                    })?;
                    if v.len() != n {
                        return Err(super::ShapeError::new_err(format!(
                            "`actuated` has the wrong shape: expected ({n},), got ({},)",
                            v.len()
                        )));
                    }
                    v
                }
            };
            let nu = act.iter().filter(|a| **a).count();
            let lim = match limits {
                None => vec![DEFAULT_TORQUE_LIMIT; nu],
                Some(l) if l.len() == 1 => vec![l[0]; nu],
                Some(l) if l.len() == nu => l,
                Some(l) => {
                    return Err(super::ShapeError::new_err(format!(
                        "`torque_limit` has the wrong shape: expected one value or \
                         ({nu},) (one per actuated joint), got ({},)",
                        l.len()
                    )))
                }
            };
            let arm = match armature {
                None => vec![0.0; n],
                Some(a) => {
                    let a = param(a, "armature")?;
                    same_n("armature", &a, n)?;
                    a
                }
            };
            let mut k = 0;
            let links = (0..n)
                .map(|i| {
                    let mut link =
                        Link::rod(i, 0.0, masses[i], 0.0, inertias[i], DEFAULT_TORQUE_LIMIT);
                    link.joint_xy = [pl[i][0], pl[i][1]];
                    link.joint_angle = pl[i][2];
                    link.com = coms[i];
                    link.armature = arm[i];
                    link.actuated = act[i];
                    if act[i] {
                        link.torque_limit = lim[k];
                        k += 1;
                    }
                    link
                })
                .collect();
            Robot::from_links(links, tip, link_radius, g).map_err(PyCoreError::from)?
        };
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
        let mut inner = inner
            .with_joint_limits(q_min, q_max, qd_max)
            .and_then(|r| r.with_joint_friction(damping, friction))
            .map_err(PyCoreError::from)?;
        if let Some(p) = plane {
            let v = param2(p, "plane", 3, 3)?;
            let row = |k: usize| [v[3 * k], v[3 * k + 1], v[3 * k + 2]];
            inner = inner
                .with_plane(row(0), row(1), row(2))
                .map_err(PyCoreError::from)?;
        }
        Ok(PyRobot { inner })
    }

    /// Every parameter as floats and lists of floats (JSON-ready); inverse of ``from_dict``.
    ///
    /// Keys (the general chain's, always): ``n``, ``placements``, ``tip_offset``,
    /// ``masses``, ``coms`` ((n, 2) lists), ``inertias``, ``armature``, ``actuated``,
    /// ``link_radius``, ``torque_limit`` ((n_actuated,) list), ``q_min``, ``q_max``,
    /// ``qd_max``, ``damping``, ``friction``, ``g``.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let r = &self.inner;
        let d = PyDict::new(py);
        d.set_item("n", r.n())?;
        d.set_item(
            "placements",
            r.placements()
                .iter()
                .map(|p| p.to_vec())
                .collect::<Vec<_>>(),
        )?;
        d.set_item("tip_offset", r.tip_offset().to_vec())?;
        d.set_item("masses", r.masses().to_vec())?;
        d.set_item(
            "coms",
            r.coms().iter().map(|c| c.to_vec()).collect::<Vec<_>>(),
        )?;
        d.set_item("inertias", r.inertias().to_vec())?;
        d.set_item("armature", r.armature().to_vec())?;
        d.set_item("actuated", r.actuated().to_vec())?;
        d.set_item("link_radius", r.link_radius())?;
        d.set_item("torque_limit", r.torque_limits().to_vec())?;
        d.set_item("q_min", r.q_min().to_vec())?;
        d.set_item("q_max", r.q_max().to_vec())?;
        d.set_item("qd_max", r.qd_max().to_vec())?;
        d.set_item("damping", r.damping().to_vec())?;
        d.set_item("friction", r.friction().to_vec())?;
        d.set_item("g", r.g())?;
        d.set_item(
            "plane",
            r.plane().iter().map(|p| p.to_vec()).collect::<Vec<_>>(),
        )?;
        Ok(d)
    }

    /// The robot a ``to_dict`` dict describes; keys as the constructor's arguments.
    ///
    /// ``masses``, ``coms``, ``inertias`` and either ``lengths`` (rods) or ``placements`` and
    /// ``tip_offset`` are required, the others default as in the constructor (``n``, if
    /// present, must match). Raises ``ParameterError`` naming a missing or unknown key, a
    /// non-dict ``d``, a non-string key, or an invalid value.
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
        if d.get_item("lengths")?.is_none() && d.get_item("placements")?.is_none() {
            return Err(super::ParameterError::new_err(
                "robot dict `d` lacks the key `lengths` (rods) or `placements` (a general chain)",
            ));
        }
        let get = |k: &str| d.get_item(k);
        let robot = Self::new(
            get("lengths")?.as_ref(),
            Some(&required("masses")?),
            Some(&required("coms")?),
            Some(&required("inertias")?),
            scalar("link_radius", DEFAULT_LINK_RADIUS)?,
            get("torque_limit")?.as_ref(),
            get("q_min")?.as_ref(),
            get("q_max")?.as_ref(),
            get("qd_max")?.as_ref(),
            get("damping")?.as_ref(),
            get("friction")?.as_ref(),
            get("placements")?.as_ref(),
            get("tip_offset")?.as_ref(),
            get("armature")?.as_ref(),
            get("actuated")?.as_ref(),
            scalar("g", GRAVITY)?,
            get("plane")?.as_ref(),
        )?;
        if let Some(nv) = get("n")? {
            let n: usize = nv.extract().map_err(|_| {
                super::ParameterError::new_err("robot dict entry `n` is not an integer")
            })?;
            if n != robot.inner.n() {
                return Err(super::ParameterError::new_err(format!(
                    "robot dict entry `n` = {n} does not match its {} links",
                    robot.inner.n()
                )));
            }
        }
        Ok(robot)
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

    /// Number of links (= joints); the state has 2n entries, ``tau`` n_actuated.
    #[getter]
    fn n(&self) -> usize {
        self.inner.n()
    }
    /// Number of actuated joints: the length of every torque array.
    #[getter]
    fn n_actuated(&self) -> usize {
        self.inner.nu()
    }
    /// (n,) bools: which joints have a motor (torque arrays hold these, in chain order).
    #[getter]
    fn actuated(&self) -> Vec<bool> {
        self.inner.actuated().to_vec()
    }
    /// (n,) bone lengths, m: joint i to joint i+1, the last link's to the tip (the capsules).
    #[getter]
    fn lengths<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.lengths().to_vec())
    }
    /// (n, 3) joint placements ``(x, y, α)`` in the parent frames, m, m, rad.
    #[getter]
    fn placements<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v: Vec<f64> = self.inner.placements().iter().flatten().copied().collect();
        to_py2(py, self.inner.n(), 3, v)
    }
    /// (2,) the tip (the swinging gripper) in the last link's frame, m.
    #[getter]
    fn tip_offset<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.tip_offset().to_vec())
    }
    /// (n,) link masses, kg.
    #[getter]
    fn masses<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.masses().to_vec())
    }
    /// (n, 2) COMs in the link frames, m (a rod's: ``(distance from joint i, 0)``).
    #[getter]
    fn coms<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v: Vec<f64> = self.inner.coms().iter().flatten().copied().collect();
        to_py2(py, self.inner.n(), 2, v)
    }
    /// (n,) planar inertias about the COM, kg·m².
    #[getter]
    fn inertias<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.inertias().to_vec())
    }
    /// (n,) rotor armature per joint, kg·m².
    #[getter]
    fn armature<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.armature().to_vec())
    }
    /// Capsule radius of every link, m.
    #[getter]
    fn link_radius(&self) -> f64 {
        self.inner.link_radius()
    }
    /// (n_actuated,) symmetric actuator limits ``|tau_k| ≤ torque_limit[k]``, N·m.
    #[getter]
    fn torque_limit<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.torque_limits().to_vec())
    }
    /// Gravity along −y of the plane, m/s².
    #[getter]
    fn g(&self) -> f64 {
        self.inner.g()
    }
    /// (3, 3) the plane in the 3-D world: rows origin (the grip), x axis, y axis, m.
    #[getter]
    fn plane<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let v: Vec<f64> = self.inner.plane().iter().flatten().copied().collect();
        to_py2(py, 3, 3, v)
    }
    /// A point ``p`` (3,) of the 3-D world (a model file's frame), m, in the robot's plane:
    /// its orthogonal projection (2,), m. Use it to place a bar given in the file's world.
    fn plane_point<'py>(
        &self,
        py: Python<'py>,
        p: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let p = vec1(p, "p", Some(3))?;
        Ok(to_py1(
            py,
            self.inner.plane_point([p[0], p[1], p[2]]).to_vec(),
        ))
    }
    /// A point ``xy`` (2,) of the robot's plane, m, in the 3-D world (3,), m.
    fn world_point<'py>(
        &self,
        py: Python<'py>,
        xy: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let v = vec1(xy, "xy", Some(2))?;
        Ok(to_py1(py, self.inner.world_point([v[0], v[1]]).to_vec()))
    }
    /// Whether this is a paper-style rod chain (joints on unrotated x axes, COMs on the
    /// links, tip at the last joint's link end, joint 1 alone passive, one torque limit).
    #[getter]
    fn is_rod_chain(&self) -> bool {
        self.inner.is_rod_chain()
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

    /// Joint accelerations qdd = M⁻¹(B·tau + f_friction(qd) − C·qd − G), (n,), rad/s².
    ///
    /// ``q``: (n,) rad, ``qd``: (n,) rad/s, ``tau``: (n_actuated,) N·m on the actuated joints;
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
    /// The entries of the passive joints (the grip's, entry 0, for the paper's robot) are the
    /// torques they would need: all zero exactly when ``qdd`` (n,) rad/s² is reachable with the
    /// actuators alone; the actuated joints' entries are their torques (the joint friction is
    /// overcome too).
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

    /// The inverse-dynamics regressor Y(q, qd, qdd): ``Y @ parameters()`` equals
    /// ``inverse_dynamics(q, qd, qdd)`` (N·m, all n joints, row 0 the grip's).
    ///
    /// ``q`` rad, ``qd`` rad/s, ``qdd`` rad/s²: each (n,), giving (n, 7n); or each (K, n) for K
    /// samples, giving (K, n, 7n). Columns in the order of ``parameter_names()``.
    fn regressor<'py>(
        &self,
        py: Python<'py>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        qdd: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyAny>> {
        let n = self.inner.n();
        let p = self.inner.n_parameters();
        let ndim: usize = py
            .import("numpy")?
            .call_method1("ndim", (q,))
            .and_then(|d| d.extract())
            .unwrap_or(0);
        if ndim != 2 {
            let qdd = vec1(qdd, "qdd", Some(n))?;
            let y = self
                .inner
                .regressor(&self.q(q)?, &self.qd(qd)?, &qdd)
                .map_err(PyCoreError::from)?;
            return Ok(mat_to_py(py, &y).into_any());
        }
        let (k, qv) = mat2(q, "q", None, n)?;
        let (_, qdv) = mat2(qd, "qd", Some(k), n)?;
        let (_, qddv) = mat2(qdd, "qdd", Some(k), n)?;
        let r = self.inner.clone();
        let out = py
            .detach(move || r.regressor_batch(&qv, &qdv, &qddv))
            .map_err(PyCoreError::from)?;
        let arr = numpy::ndarray::Array3::from_shape_vec((k, n, p), out)
            .map_err(|e| super::ShapeError::new_err(e.to_string()))?;
        Ok(numpy::IntoPyArray::into_pyarray(arr, py).into_any())
    }

    /// Names of the 7n dynamic parameters, in the order of ``parameters()``: per link
    /// ``m_i`` (kg), ``mcx_i``, ``mcy_i`` (first moment m·c in link i's frame, kg·m), ``I_i``
    /// (inertia about joint i, ``I_c + m·|c|²``, kg·m²); then ``armature_i`` (kg·m²),
    /// ``damping_i`` (N·m·s/rad), ``friction_i`` (Coulomb, N·m) per joint; i counts from 1.
    fn parameter_names(&self) -> Vec<String> {
        self.inner.parameter_names()
    }

    /// The dynamic parameters π, (7n,), in the order and units of ``parameter_names()``.
    fn parameters<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.parameters())
    }

    /// The same robot (placements, tip, limits, actuation, plane kept) with the dynamic
    /// parameters ``pi`` (7n,): COM ``c = (mcx, mcy)/m``, inertia about the COM ``I − m·|c|²``.
    ///
    /// Raises:
    ///     ParameterError: a mass ≤ 0, an inertia about the COM ≤ 0, negative armature,
    ///         damping or friction (the message names the parameter).
    ///     ShapeError: ``pi`` is not (7n,).
    ///     NonFiniteError: ``pi`` holds NaN or inf.
    fn with_parameters(&self, pi: &Bound<'_, PyAny>) -> CoreResult<Self> {
        let pi = vec1(pi, "pi", Some(self.inner.n_parameters()))?;
        Ok(PyRobot {
            inner: self.inner.with_parameters(&pi)?,
        })
    }

    /// Positions of the grip, the joints 2…n and the tip, (n + 1, 2), m. ``q``: (n,) rad.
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
    /// Returns ``(A, B)``: ``A = ∂f/∂x`` (2n, 2n) and ``B = ∂f/∂u`` (2n, n_actuated), with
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
        let r = &self.inner;
        if r.is_rod_chain() {
            let coms: Vec<f64> = r.coms().iter().map(|c| c[0]).collect();
            format!(
                "Robot(n={}, lengths={:?}, masses={:?}, coms={:?}, inertias={:?}, link_radius={}, torque_limit={})",
                r.n(),
                r.lengths(),
                r.masses(),
                coms,
                r.inertias(),
                r.link_radius(),
                r.torque_limits()[0]
            )
        } else {
            format!(
                "Robot(n={}, placements={:?}, tip_offset={:?}, masses={:?}, coms={:?}, inertias={:?}, actuated={:?}, link_radius={}, torque_limit={:?})",
                r.n(),
                r.placements(),
                r.tip_offset(),
                r.masses(),
                r.coms(),
                r.inertias(),
                r.actuated(),
                r.link_radius(),
                r.torque_limits()
            )
        }
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    fn __reduce__<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyAny>, Bound<'py, PyAny>)> {
        let from_dict = py.get_type::<PyRobot>().getattr("from_dict")?;
        let args = (self.to_dict(py)?,).into_pyobject(py)?.into_any();
        Ok((from_dict, args))
    }
}

/// RK4 rollout with zero-order-hold torques (the GIL is released while it runs).
///
/// Args:
///     robot: the model.
///     x0: (2n,) initial state [q, qd], rad and rad/s.
///     tau: (K, n_actuated) torques, N·m; row k is held constant over step k.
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
    m.add("MAX_COORDINATE", crate::model::MAX_COORDINATE)?;
    m.add_class::<PyRobot>()?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    Ok(())
}
