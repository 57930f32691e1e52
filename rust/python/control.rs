//! Controllers (`MpcCore`, `NmpcCore`, `OpenLoopCore`, `PdCore`, `TvlqrCore`); their settings
//! are bound in `settings.rs`, the closed loop's typed result in `run.rs` (the loop itself in
//! `closedloop.rs`). The public Python faces (`br.MPC`, `br.NMPC`, `br.track`, …) resample the
//! plan and call these. Mechanical only: every rule
//! (defaults, parsing, validation, the blocks of a new horizon) is the core's.
//!
//! Over 600 lines because the five classes share one `controller_class!` expansion (reset,
//! step, hold, counters) that has to sit beside them; each class's own part is short.

use std::sync::Arc;

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use super::collision::obstacle_list;
use super::convert::{mat2, to_py1, to_py2, vec1, CoreResult, PyCoreError};
use super::robot::PyRobot;
use super::run::PyRunResult;
use super::settings::{count, number, PyMpcSettings, PyQpSnapshot, PyTvlqrSettings};
use super::{NotResetError, ParameterError};
use crate::control::{
    Controller, Nmpc, NmpcConfig, OpenLoop, PdFeedforward, Reference, StepInfo, Tvlqr,
};
use crate::error::Result as CoreRes;
use crate::model::Robot;
use crate::mpc::{Mpc, MpcConfig};

/// Builds a reference for `robot` from plan arrays `t (M+1,)`, `q`, `qd (M+1, n)`,
/// `tau (M+1, n_actuated)`.
pub(super) fn reference(
    robot: &Robot,
    t: &Bound<'_, PyAny>,
    q: &Bound<'_, PyAny>,
    qd: &Bound<'_, PyAny>,
    tau: &Bound<'_, PyAny>,
) -> PyResult<Arc<Reference>> {
    let t = vec1(t, "plan.t", None)?;
    let rows = Some(t.len());
    let (_, q) = mat2(q, "plan.q", rows, robot.n())?;
    let (_, qd) = mat2(qd, "plan.qd", rows, robot.n())?;
    let (_, tau) = mat2(tau, "plan.tau", rows, robot.nu())?;
    Ok(Arc::new(
        Reference::new(robot, t, q, qd, tau).map_err(PyCoreError::from)?,
    ))
}

/// A 1-D float vector, NaN allowed (a sensor glitch must not raise); its length is checked by
/// the controller.
fn measurement(obj: &Bound<'_, PyAny>, arg: &str) -> PyResult<Vec<f64>> {
    match vec1(obj, arg, None) {
        Ok(v) => Ok(v),
        Err(e) if super::NonFiniteError::matches(obj.py(), &e) => {
            let np = obj.py().import("numpy")?;
            let arr = np.call_method1("asarray", (obj, "float64"))?;
            arr.call_method0("tolist")?.extract()
        }
        Err(e) => Err(e),
    }
}

/// What a controller did since its last reset: its reference, the caller's clock time of the
/// reference's start, and its step counts. Kept by the binding beside each core controller and
/// updated on every path that drives it (Python's `step`, `track`'s closed loop, the
/// re-planner's), so the Python object only reads it.
#[derive(Default)]
pub(super) struct Tally {
    reference: Option<Arc<Reference>>,
    t0: f64,
    steps: usize,
    fallbacks: usize,
    last_fallback: bool,
}

/// What a reset does to the [`Tally`].
#[derive(Clone, Copy)]
pub(super) enum ResetMode {
    /// A new plan: counts from zero, its time 0 at `t0` on the caller's clock.
    Fresh {
        /// s.
        t0: f64,
    },
    /// The same run continues on a new plan (a re-plan): counts kept, its time 0 at `t0` s.
    Continue {
        /// s.
        t0: f64,
    },
}

/// A core controller with its tally: forwards every call and counts.
struct Counted<'a> {
    inner: &'a mut dyn Controller,
    tally: &'a mut Tally,
    mode: ResetMode,
}

impl Controller for Counted<'_> {
    fn name(&self) -> &'static str {
        self.inner.name()
    }
    fn reset(&mut self, reference: &Arc<Reference>) -> CoreRes<()> {
        self.inner.reset(reference)?;
        let t = &mut *self.tally;
        match self.mode {
            ResetMode::Fresh { t0 } => {
                *t = Tally {
                    t0,
                    ..Tally::default()
                }
            }
            ResetMode::Continue { t0 } => t.t0 = t0,
        }
        t.reference = Some(Arc::clone(reference));
        Ok(())
    }
    fn step(&mut self, t: f64, q: &[f64], qd: &[f64], tau: &mut [f64]) -> CoreRes<StepInfo> {
        let info = self.inner.step(t, q, qd, tau)?;
        self.tally.steps += 1;
        self.tally.fallbacks += usize::from(info.fallback);
        self.tally.last_fallback = info.fallback;
        Ok(info)
    }
    fn duplicate(&self) -> CoreRes<Box<dyn Controller>> {
        self.inner.duplicate()
    }
    fn current_reference(&self) -> Option<(&Arc<Reference>, f64)> {
        self.inner.current_reference()
    }
}

/// `reset`, `step` and the tally's getters of a controller class whose fields `inner` and
/// `tally` are the core controller and its [`Tally`]: written once for all four.
macro_rules! controller_class {
    ($class:ty) => {
        impl $class {
            fn counted(&mut self, mode: ResetMode) -> Counted<'_> {
                Counted {
                    inner: &mut self.inner,
                    tally: &mut self.tally,
                    mode,
                }
            }
        }

        #[pymethods]
        impl $class {
            /// Sets the reference from plan arrays at the control rate (``robot``: the chain they
            /// belong to), GIL released; ``t0``: the caller's clock time (s) of the plan's start.
            /// Clears the step counts.
            #[pyo3(signature = (robot, t, q, qd, tau, t0=0.0))]
            #[allow(clippy::too_many_arguments)]
            fn reset(
                &mut self,
                py: Python<'_>,
                robot: &PyRobot,
                t: &Bound<'_, PyAny>,
                q: &Bound<'_, PyAny>,
                qd: &Bound<'_, PyAny>,
                tau: &Bound<'_, PyAny>,
                t0: f64,
            ) -> CoreResult<()> {
                let r = reference(&robot.inner, t, q, qd, tau)?;
                let mut c = self.counted(ResetMode::Fresh { t0 });
                Ok(py.detach(|| c.reset(&r))?)
            }

            /// Torque (n_actuated,) N·m for the measured state ``q``, ``qd`` (n,) at time ``t`` s
            /// (the
            /// plan's time).
            fn step<'py>(
                &mut self,
                py: Python<'py>,
                t: f64,
                q: &Bound<'py, PyAny>,
                qd: &Bound<'py, PyAny>,
            ) -> CoreResult<Bound<'py, PyArray1<f64>>> {
                Ok(self.step_with_info(py, t, q, qd)?.0)
            }

            /// ``step``, and whether it fell back to the saturated reference torque.
            fn step_with_info<'py>(
                &mut self,
                py: Python<'py>,
                t: f64,
                q: &Bound<'py, PyAny>,
                qd: &Bound<'py, PyAny>,
            ) -> CoreResult<(Bound<'py, PyArray1<f64>>, bool)> {
                // Non-finite states are the controller's business (it falls back), and so
                // are the lengths (named in its error).
                let q = measurement(q, "q")?;
                let qd = measurement(qd, "qd")?;
                let nu = self
                    .tally
                    .reference
                    .as_ref()
                    .map_or(q.len().saturating_sub(1), |r| r.nu());
                let mut tau = vec![0.0; nu];
                let info = self
                    .counted(ResetMode::Fresh { t0: 0.0 })
                    .step(t, &q, &qd, &mut tau)?;
                Ok((to_py1(py, tau), info.fallback))
            }

            /// The hold after a catch (torque (n_actuated,) N·m for the measured ``q``, ``qd``
            /// (n,) at the plan's time ``t`` s): a joint PD about the reference at ``t`` (past
            /// the end: the final pose with the grasp-holding torque) with its torque as
            /// feedforward, saturated — the law ``track(grasp=)`` applies once the gripper has
            /// closed. Counted as a step; ``NotResetError`` before any reset.
            fn hold_step<'py>(
                &mut self,
                py: Python<'py>,
                t: f64,
                q: &Bound<'py, PyAny>,
                qd: &Bound<'py, PyAny>,
            ) -> PyResult<Bound<'py, PyArray1<f64>>> {
                let plan = self.tally.reference.clone().ok_or_else(|| {
                    super::NotResetError::new_err(
                        "`hold` before `reset(plan)`: the controller has no plan",
                    )
                })?;
                // A re-planning controller holds about its own latest reference.
                let (r, t) = match self.inner.current_reference() {
                    Some((r, t_ref)) => (Arc::clone(r), t - t_ref),
                    None => (plan, t),
                };
                let q = vec1(q, "q", Some(r.n()))?;
                let qd = vec1(qd, "qd", Some(r.n()))?;
                let mut tau = vec![0.0; r.nu()];
                r.hold(t, &q, &qd, &mut tau).map_err(PyCoreError::from)?;
                self.tally.steps += 1;
                self.tally.last_fallback = false;
                Ok(to_py1(py, tau))
            }

            /// Counts a step whose torque the caller chose itself (zero torque past the plan's end
            /// with ``after_end="passive"``): not a fallback.
            fn count_passive_step(&mut self) {
                self.tally.steps += 1;
                self.tally.last_fallback = false;
            }

            /// Control updates since the last reset (every caller's: ``step``, ``track``, the
            /// re-planner's loop, which keeps counting across its re-plans).
            #[getter]
            fn steps(&self) -> usize {
                self.tally.steps
            }

            /// Steps since the last reset whose torque fell back to the saturated reference.
            #[getter]
            fn fallbacks(&self) -> usize {
                self.tally.fallbacks
            }

            /// Whether the last step fell back.
            #[getter]
            fn last_fallback(&self) -> bool {
                self.tally.last_fallback
            }

            /// The reference tracked since the last reset (``None`` before any).
            #[getter]
            fn reference(&self) -> Option<PyReference> {
                self.tally.reference.as_ref().map(|r| PyReference {
                    inner: Arc::clone(r),
                })
            }

            /// ``(reference, start)``: the reference the controller tracks now and its start,
            /// s on the plan's clock — a re-planning controller's (the NMPC's) latest, else the
            /// reset's with start 0 (``None`` before any reset).
            #[getter]
            fn current_reference(&self) -> Option<(PyReference, f64)> {
                match self.inner.current_reference() {
                    Some((r, origin)) => Some((
                        PyReference {
                            inner: Arc::clone(r),
                        },
                        origin,
                    )),
                    None => self.tally.reference.as_ref().map(|r| {
                        (
                            PyReference {
                                inner: Arc::clone(r),
                            },
                            0.0,
                        )
                    }),
                }
            }

            /// The caller's clock time (s) of the reference's start.
            #[getter]
            fn t0(&self) -> f64 {
                self.tally.t0
            }

            /// The reference's swing time, s; ``NotResetError`` before any reset.
            #[getter]
            #[allow(non_snake_case)]
            fn T(&self) -> PyResult<f64> {
                self.tally
                    .reference
                    .as_ref()
                    .map(|r| r.duration())
                    .ok_or_else(|| {
                        NotResetError::new_err(
                            "`T` before `reset(plan)`: the controller has no plan",
                        )
                    })
            }
        }
    };
}

/// A plan's reference at the control rate, evaluated at any time: the samples
/// interpolated linearly, then the final pose at rest with the grasp-holding torque (the
/// core's ``Reference``, as every controller and the runner see it).
#[pyclass(name = "ReferenceCore", module = "brachiation._core", frozen)]
pub struct PyReference {
    inner: Arc<Reference>,
}

#[pymethods]
impl PyReference {
    #[new]
    fn new(
        robot: &PyRobot,
        t: &Bound<'_, PyAny>,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        tau: &Bound<'_, PyAny>,
    ) -> PyResult<Self> {
        Ok(PyReference {
            inner: reference(&robot.inner, t, q, qd, tau)?,
        })
    }
    /// Time of the last sample (the swing time T), s.
    #[getter]
    fn duration(&self) -> f64 {
        self.inner.duration()
    }
    /// ``(q (n,), qd (n,), tau (n_actuated,), tip (2,))`` at ``t`` s.
    #[allow(clippy::type_complexity)]
    fn at<'py>(
        &self,
        py: Python<'py>,
        t: f64,
    ) -> (
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
    ) {
        let r = &self.inner;
        let (mut q, mut qd, mut tau) = (vec![0.0; r.n()], vec![0.0; r.n()], vec![0.0; r.n() - 1]);
        r.state_at(t, &mut q, &mut qd);
        r.tau_at(t, &mut tau);
        let tip = r.tip_at(t).to_vec();
        (
            to_py1(py, q),
            to_py1(py, qd),
            to_py1(py, tau),
            to_py1(py, tip),
        )
    }
}

/// The `robot` getter of a controller class with a `robot` field.
macro_rules! robot_getter {
    ($class:ty) => {
        #[pymethods]
        impl $class {
            /// The model robot the controller was built for.
            #[getter]
            fn robot(&self) -> PyRobot {
                PyRobot {
                    inner: self.robot.clone(),
                }
            }
        }
    };
}

/// The linear MPC (``rust/mpc``): linearise at the measured state, discretise, condense
/// over the horizon with blocked torque deviations from the plan, solve the box-constrained
/// QP with Clarabel, apply the first input. Use ``brachiation.MPC``, which documents the
/// defaults.
///
/// Args:
///     robot: the model robot the controller predicts with.
///     settings: every option (``None``: ``MPCSettings()``).
///
/// Raises:
///     ShapeError: a weight of the wrong size for ``robot``.
///     ParameterError: a weight that is not symmetric positive semidefinite.
#[pyclass(name = "MpcCore", module = "brachiation._core")]
pub struct PyMpc {
    inner: Mpc,
    tally: Tally,
    robot: Robot,
}

controller_class!(PyMpc);
robot_getter!(PyMpc);

#[pymethods]
impl PyMpc {
    #[new]
    #[pyo3(signature = (robot, settings=None))]
    fn new(robot: &PyRobot, settings: Option<PyRef<'_, PyMpcSettings>>) -> CoreResult<Self> {
        let r = &robot.inner;
        let cfg = settings.map_or_else(MpcConfig::default, |s| s.inner.clone());
        Ok(PyMpc {
            inner: Mpc::new(r, cfg)?,
            tally: Tally::default(),
            robot: r.clone(),
        })
    }

    /// The condensed QP at (t, q, qd) and Clarabel's solution, without applying it.
    fn qp(
        &mut self,
        t: f64,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
    ) -> PyResult<PyQpSnapshot> {
        let n = self.robot.n();
        let q = vec1(q, "q", Some(n))?;
        let qd = vec1(qd, "qd", Some(n))?;
        let inner = self
            .inner
            .qp_snapshot(t, &q, &qd)
            .map_err(PyCoreError::from)?;
        Ok(PyQpSnapshot { inner })
    }

    /// The settings in effect, every field resolved (blocks and weights included).
    #[getter]
    fn settings(&self) -> PyMpcSettings {
        PyMpcSettings {
            inner: self.inner.config().clone(),
        }
    }
    /// QP variables, ``len(blocks)·(n_actuated)``.
    #[getter]
    fn n_variables(&self) -> usize {
        self.inner.n_variables()
    }
    /// Clarabel's status of the last step (``None``: it fell back before solving).
    #[getter]
    fn last_status(&self) -> Option<String> {
        self.inner.stats().status.map(|s| format!("{s:?}"))
    }
    /// Clarabel's iterations at the last step.
    #[getter]
    fn last_iterations(&self) -> u32 {
        self.inner.stats().iterations
    }
    /// Wall times of the last step, s: (linearise + discretise + condense, QP solve).
    #[getter]
    fn last_times(&self) -> (f64, f64) {
        let s = self.inner.stats();
        (s.build_time, s.qp_time)
    }
    /// The torque (n_actuated,) N·m the actuators really applied over the last step: the next
    /// linearisation is about it.
    fn set_applied(&mut self, tau: &Bound<'_, PyAny>) -> PyResult<()> {
        let tau = vec1(tau, "applied", None)?;
        Ok(self.inner.set_applied(&tau).map_err(PyCoreError::from)?)
    }
}

// --- nonlinear MPC --------------------------------------------------------------------------

/// The nonlinear MPC (``rust/control/nmpc.rs``): every ``period`` s the rest of the swing is
/// re-optimised from the measured state by ``iterations`` box-FDDP iterations of the swing
/// problem (real-time iteration, warm from the last solution shifted), and the linear MPC
/// tracks the latest solution at every step. Use ``brachiation.NMPC``, which documents the
/// defaults.
///
/// Args:
///     robot: the model robot.
///     target: (2,) the bar, m.
///     period: update period, s.
///     iterations: DDP iterations per update.
///     knot_step: largest knot step at reset, s.
///     min_remaining: no update once less of the swing is left, s.
///     estimate_time_constant: of the state estimate that starts each update, s (0: the
///         measurement itself).
///     t_extra: latest end after the plan's, s.
///     torque_headroom: fraction of the torque limits the solutions use.
///     Q1: (n, n) joint-speed weight (default ``I``).
///     R1: (n_actuated, n_actuated) torque weight (default ``10·I``).
///     obstacles: sequence of ``Obstacle`` kept clear by the swing problem.
///     margin: their clearance, m.
///     mpc: the tracking MPC's ``MPCSettings`` (default ``MPCSettings()``).
///
/// Raises:
///     ParameterError: a setting out of range, named.
///     UnreachableTargetError: a target beyond the chain's reach or inside an obstacle.
///     ShapeError: a weight of the wrong size.
#[pyclass(name = "NmpcCore", module = "brachiation._core")]
pub struct PyNmpc {
    inner: Nmpc,
    tally: Tally,
    robot: Robot,
}

controller_class!(PyNmpc);
robot_getter!(PyNmpc);

#[pymethods]
impl PyNmpc {
    #[new]
    #[pyo3(signature = (robot, target, *, period=None, iterations=None, knot_step=None,
                        min_remaining=None, estimate_time_constant=None, t_extra=None,
                        torque_headroom=None, Q1=None,
                        R1=None, obstacles=None, margin=None, mpc=None))]
    #[allow(clippy::too_many_arguments, non_snake_case)]
    fn new(
        robot: &PyRobot,
        target: &Bound<'_, PyAny>,
        period: Option<&Bound<'_, PyAny>>,
        iterations: Option<&Bound<'_, PyAny>>,
        knot_step: Option<&Bound<'_, PyAny>>,
        min_remaining: Option<&Bound<'_, PyAny>>,
        estimate_time_constant: Option<&Bound<'_, PyAny>>,
        t_extra: Option<&Bound<'_, PyAny>>,
        torque_headroom: Option<&Bound<'_, PyAny>>,
        Q1: Option<&Bound<'_, PyAny>>,
        R1: Option<&Bound<'_, PyAny>>,
        obstacles: Option<&Bound<'_, PyAny>>,
        margin: Option<&Bound<'_, PyAny>>,
        mpc: Option<PyRef<'_, PyMpcSettings>>,
    ) -> CoreResult<Self> {
        let r = &robot.inner;
        let t = vec1(target, "target", Some(2))?;
        let mut cfg = NmpcConfig::new([t[0], t[1]]);
        // Every setting converted here names itself; the core checks the values.
        let real = |o: Option<&Bound<'_, PyAny>>, name: &str, default: f64| {
            o.filter(|o| !o.is_none())
                .map_or(Ok(default), |o| number(o, name))
        };
        cfg.period = real(period, "period", cfg.period)?;
        cfg.knot_step = real(knot_step, "knot_step", cfg.knot_step)?;
        cfg.min_remaining = real(min_remaining, "min_remaining", cfg.min_remaining)?;
        cfg.estimate_time_constant = real(
            estimate_time_constant,
            "estimate_time_constant",
            cfg.estimate_time_constant,
        )?;
        cfg.t_extra = real(t_extra, "t_extra", cfg.t_extra)?;
        cfg.torque_headroom = real(torque_headroom, "torque_headroom", cfg.torque_headroom)?;
        cfg.margin = real(margin, "margin", cfg.margin)?;
        if let Some(i) = iterations.filter(|o| !o.is_none()) {
            cfg.iterations = count(i, "iterations")?;
        }
        if let Some(q1) = Q1 {
            cfg.q1 = Some(mat2(q1, "Q1", Some(r.n()), r.n())?.1);
        }
        if let Some(r1) = R1 {
            cfg.r1 = Some(mat2(r1, "R1", Some(r.nu()), r.nu())?.1);
        }
        if let Some(o) = obstacles {
            if !o.is_none() {
                cfg.obstacles = obstacle_list(o, "obstacles")?;
            }
        }
        if let Some(m) = mpc {
            cfg.mpc = m.inner.clone();
        }
        Ok(PyNmpc {
            inner: Nmpc::new(r, cfg)?,
            tally: Tally::default(),
            robot: r.clone(),
        })
    }

    /// The settings in effect: ``{"target", "period", "iterations", "knot_step",
    /// "min_remaining", "estimate_time_constant", "t_extra", "torque_headroom", "margin"}``
    /// (SI units).
    #[getter]
    fn options(&self, py: Python<'_>) -> PyResult<Py<PyAny>> {
        let c = self.inner.config();
        let d = pyo3::types::PyDict::new(py);
        d.set_item("target", (c.target[0], c.target[1]))?;
        d.set_item("period", c.period)?;
        d.set_item("iterations", c.iterations)?;
        d.set_item("knot_step", c.knot_step)?;
        d.set_item("min_remaining", c.min_remaining)?;
        d.set_item("estimate_time_constant", c.estimate_time_constant)?;
        d.set_item("t_extra", c.t_extra)?;
        d.set_item("torque_headroom", c.torque_headroom)?;
        d.set_item("margin", c.margin)?;
        Ok(d.into_any().unbind())
    }

    /// The tracking MPC's settings.
    #[getter]
    fn mpc_settings(&self) -> PyMpcSettings {
        PyMpcSettings {
            inner: self.inner.mpc().config().clone(),
        }
    }

    /// The updates since the last reset, an array (K, 5): run time (s), wall time (s), the
    /// adopted solution's largest constraint violation (NaN: not adopted), 1.0 if adopted and
    /// the swing end after the update (s).
    #[getter]
    fn updates<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        let u = self.inner.updates();
        let flat: Vec<f64> = u
            .iter()
            .flat_map(|u| {
                [
                    u.t,
                    u.wall,
                    u.violation,
                    f64::from(u8::from(u.adopted)),
                    u.end,
                ]
            })
            .collect();
        to_py2(py, u.len(), 5, flat)
    }

    /// End of the latest solution, s on the plan's clock: the NMPC's own swing end (the
    /// plan's ``T`` until the first update).
    #[getter]
    fn swing_end(&self) -> f64 {
        self.inner.swing_end()
    }

    /// The torque (n_actuated,) N·m the actuators really applied over the last step: the
    /// tracking MPC linearises about it and the state estimate predicts with it.
    fn set_applied(&mut self, tau: &Bound<'_, PyAny>) -> PyResult<()> {
        let tau = vec1(tau, "applied", None)?;
        Ok(self.inner.set_applied(&tau).map_err(PyCoreError::from)?)
    }

    /// The latest solution ``(t0, h, xs (N+1, 2n), us (N, n_actuated))``: its start (s, the
    /// plan's clock), step (s), knots and held torques.
    #[getter]
    fn solution<'py>(
        &self,
        py: Python<'py>,
    ) -> (
        f64,
        f64,
        Bound<'py, PyArray2<f64>>,
        Bound<'py, PyArray2<f64>>,
    ) {
        let (t0, h, xs, us) = self.inner.solution();
        let (nx, nu) = (2 * self.robot.n(), self.robot.nu());
        (
            t0,
            h,
            to_py2(py, xs.len() / nx, nx, xs.to_vec()),
            to_py2(py, us.len() / nu.max(1), nu, us.to_vec()),
        )
    }
}

// --- baselines ---------------------------------------------------------------------------------

/// Open-loop replay of the reference torques, whatever the state (Rust core).
#[pyclass(name = "OpenLoopCore", module = "brachiation._core")]
pub struct PyOpenLoop {
    inner: OpenLoop,
    tally: Tally,
}

controller_class!(PyOpenLoop);

#[pymethods]
impl PyOpenLoop {
    #[new]
    fn new() -> Self {
        PyOpenLoop {
            inner: OpenLoop::new(),
            tally: Tally::default(),
        }
    }
}

/// PD on the actuated joints plus the planned torque, saturated (Rust core); the passive
/// joint gets no feedback.
///
/// Args:
///     robot: the model robot.
///     kp: proportional gains (1,) (one for every actuated joint) or (n_actuated,), N·m/rad.
///     kd: derivative gains (1,) or (n_actuated,), N·m·s/rad.
///
/// Raises:
///     ShapeError: gains of another length.
///     ParameterError: a gain that is negative or not finite.
#[pyclass(name = "PdCore", module = "brachiation._core")]
pub struct PyPd {
    inner: PdFeedforward,
    tally: Tally,
    robot: Robot,
}

controller_class!(PyPd);
robot_getter!(PyPd);

#[pymethods]
impl PyPd {
    #[new]
    fn new(robot: &PyRobot, kp: &Bound<'_, PyAny>, kd: &Bound<'_, PyAny>) -> PyResult<Self> {
        let kp = vec1(kp, "kp", None)?;
        let kd = vec1(kd, "kd", None)?;
        Ok(PyPd {
            inner: PdFeedforward::new(&robot.inner, &kp, &kd).map_err(PyCoreError::from)?,
            tally: Tally::default(),
            robot: robot.inner.clone(),
        })
    }
    /// Proportional gains (n_actuated,), N·m/rad.
    #[getter]
    fn kp<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.kp().to_vec())
    }
    /// Derivative gains (n_actuated,), N·m·s/rad.
    #[getter]
    fn kd<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.kd().to_vec())
    }
}

/// Time-varying LQR along the reference (Rust core): a discrete Riccati pass at ``reset``
/// gives one gain per grid interval.
///
/// Args:
///     robot: the model robot.
///     settings: every option (``None``: ``TVLQRSettings()``).
///
/// Raises:
///     ShapeError: a weight of the wrong size for ``robot``.
///     ParameterError: ``R`` not symmetric positive definite, or ``Q``, ``W``, ``Qf`` not
///         symmetric positive semidefinite.
#[pyclass(name = "TvlqrCore", module = "brachiation._core")]
pub struct PyTvlqr {
    inner: Tvlqr,
    tally: Tally,
    robot: Robot,
}

controller_class!(PyTvlqr);
robot_getter!(PyTvlqr);

#[pymethods]
impl PyTvlqr {
    #[new]
    #[pyo3(signature = (robot, settings=None))]
    fn new(robot: &PyRobot, settings: Option<PyRef<'_, PyTvlqrSettings>>) -> CoreResult<Self> {
        let r = &robot.inner;
        let cfg = settings.map(|s| s.inner.clone()).unwrap_or_default();
        Ok(PyTvlqr {
            inner: Tvlqr::new(r, cfg)?,
            tally: Tally::default(),
            robot: r.clone(),
        })
    }
    /// The settings in effect, weights resolved for the robot (``Qf`` stays ``None`` when
    /// unset).
    #[getter]
    fn settings(&self) -> PyTvlqrSettings {
        PyTvlqrSettings {
            inner: self.inner.config().clone(),
        }
    }
    /// Gain ``K_k`` (n_actuated, 2n) of grid interval ``k`` of the reference; ``ParameterError``
    /// past the grid or before ``reset``.
    fn gain<'py>(&self, py: Python<'py>, k: usize) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let (n, nu) = (self.robot.n(), self.robot.nu());
        let g = self.inner.gain(k).ok_or_else(|| {
            ParameterError::new_err(format!(
                "`k` = {k} is not a grid interval of the reference (or reset was not called)"
            ))
        })?;
        Ok(to_py2(py, nu, 2 * n, g.to_vec()))
    }
}

// --- closed loop -------------------------------------------------------------------------------

/// Runs `f` on the Rust controller inside any of the core controller classes, GIL released,
/// counting its steps in the controller's [`Tally`] (`mode`: what a reset in `f` does to it).
pub(super) fn with_controller<F, T>(
    py: Python<'_>,
    ctrl: &Bound<'_, PyAny>,
    mode: ResetMode,
    f: F,
) -> PyResult<T>
where
    F: FnOnce(&mut dyn Controller) -> T + Send,
    T: Send,
{
    macro_rules! try_class {
        ($t:ty) => {
            if let Ok(c) = ctrl.cast::<$t>() {
                let mut c = c.try_borrow_mut()?;
                let mut counted = c.counted(mode);
                return Ok(py.detach(move || f(&mut counted)));
            }
        };
    }
    try_class!(PyMpc);
    try_class!(PyTvlqr);
    try_class!(PyPd);
    try_class!(PyOpenLoop);
    try_class!(PyNmpc);
    Err(ParameterError::new_err(
        "`controller` must be a brachiation controller (MPC, NMPC, TVLQR, PDFeedforward, \
         OpenLoop)",
    ))
}

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMpcSettings>()?;
    m.add_class::<PyTvlqrSettings>()?;
    m.add_class::<PyQpSnapshot>()?;
    m.add_class::<PyMpc>()?;
    m.add_class::<PyOpenLoop>()?;
    m.add_class::<PyPd>()?;
    m.add_class::<PyTvlqr>()?;
    m.add_class::<PyNmpc>()?;
    m.add_class::<PyRunResult>()?;
    m.add_class::<PyReference>()?;
    Ok(())
}
