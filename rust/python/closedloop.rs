//! Bindings of the resumable closed loop and the event monitor (`rust/control/runner.rs`,
//! `rust/control/monitor.rs`); the in-loop re-planner (`brachiation/replan.py`) drives them.

use std::sync::Arc;

use pyo3::prelude::*;

use super::contact::PyContactModel;
use super::control::{reference, with_controller, ResetMode};
use super::convert::{to_py1, vec1, CoreResult, PyCoreError};
use super::grasp::PyGrasp;
use super::robot::PyRobot;
use super::run::{run_options, Hardware, PushTuple, PyRunResult};
use super::settings::PyMonitorSettings;
use super::StateError;
use crate::control::{predict_closed_loop, ClosedLoop, Monitor, Pause, Trigger};
use crate::plant::{Hooks, PlantHook};

/// Why the monitor fired: run time ``t`` of the measurement it fired on, ``t_detect`` of
/// the first threshold crossing, ``reason`` (``"rate_jump"`` or ``"tip_deviation"``) and
/// the signal ``value`` (rad/s or m).
#[pyclass(name = "Trigger", module = "brachiation._core", get_all, frozen)]
#[derive(Clone)]
pub struct PyTrigger {
    /// Time of the measurement it fired on, s.
    pub t: f64,
    /// First threshold crossing, s.
    pub t_detect: f64,
    /// ``"rate_jump"`` or ``"tip_deviation"``.
    pub reason: String,
    /// The signal at detection, rad/s or m.
    pub value: f64,
}

impl From<Trigger> for PyTrigger {
    fn from(t: Trigger) -> Self {
        PyTrigger {
            t: t.t,
            t_detect: t.t_detect,
            reason: t.reason.to_string(),
            value: t.value,
        }
    }
}

#[pymethods]
impl PyTrigger {
    fn __repr__(&self) -> String {
        format!(
            "Trigger(t={:.4}, t_detect={:.4}, reason={:?}, value={:.4})",
            self.t, self.t_detect, self.reason, self.value
        )
    }
}

/// The measurement-only event monitor: the model's one-step prediction against the
/// measured rates, and the tip's deviation from the reference. Call
/// ``update(t, q, qd, applied, tip_ref)`` per control step on a real robot or another
/// simulator; ``ClosedLoop.advance`` calls it inside the loop.
///
/// Args:
///     robot: the model robot that predicts the rates.
///     settings: the thresholds (``None``: ``MonitorSettings()``).
#[pyclass(name = "Monitor", module = "brachiation._core")]
pub struct PyMonitor {
    pub inner: Monitor,
}

#[pymethods]
impl PyMonitor {
    #[new]
    #[pyo3(signature = (robot, settings=None))]
    fn new(robot: &PyRobot, settings: Option<PyRef<'_, PyMonitorSettings>>) -> PyResult<Self> {
        let s = settings.map(|s| s.inner).unwrap_or_default();
        Ok(PyMonitor {
            inner: Monitor::new(&robot.inner, s).map_err(PyCoreError::from)?,
        })
    }

    /// Feeds one measurement (``q``, ``qd`` (n,) rad, rad/s at ``t`` s), the torque
    /// ``applied`` (n_actuated,) N·m from ``t`` on, and the reference tip (2,) m at ``t``;
    /// returns a
    /// ``Trigger`` when the monitor fires, else ``None``.
    fn update(
        &mut self,
        t: f64,
        q: &Bound<'_, PyAny>,
        qd: &Bound<'_, PyAny>,
        applied: &Bound<'_, PyAny>,
        tip_ref: &Bound<'_, PyAny>,
    ) -> PyResult<Option<PyTrigger>> {
        let n = q.len()?;
        let mut x = vec1(q, "q", Some(n)).or_else(|_| nan_ok(q, "q", n))?;
        x.extend(nan_ok(qd, "qd", n)?);
        let a = vec1(applied, "applied", None)?;
        let tr = vec1(tip_ref, "tip_ref", Some(2))?;
        Ok(self
            .inner
            .update(t, &x, &a, [tr[0], tr[1]])
            .map_err(PyCoreError::from)?
            .map(PyTrigger::from))
    }

    /// Forgets the previous measurement and any armed event.
    fn reset(&mut self) {
        self.inner.reset();
    }

    /// ``(prediction error rad/s, tip deviation m)`` of the last update.
    #[getter]
    fn last_signals(&self) -> (f64, f64) {
        self.inner.last_signals()
    }

    /// The thresholds in use.
    #[getter]
    fn settings(&self) -> PyMonitorSettings {
        PyMonitorSettings {
            inner: self.inner.settings(),
        }
    }
}

/// A 1-D vector of length `n` where NaN/inf are allowed (the monitor skips them).
fn nan_ok(obj: &Bound<'_, PyAny>, arg: &str, n: usize) -> PyResult<Vec<f64>> {
    let np = obj.py().import("numpy")?;
    let arr = np.call_method1("asarray", (obj, "float64"))?;
    let v: Vec<f64> = arr
        .call_method0("ravel")?
        .call_method0("tolist")?
        .extract()?;
    if v.len() != n {
        return Err(super::ShapeError::new_err(format!(
            "`{arg}` must have shape ({n},), got {} values",
            v.len()
        )));
    }
    Ok(v)
}

/// The closed loop in pieces (``rust/control/runner.rs``): ``advance`` until a step or an
/// event, ``switch_reference`` to a new plan, ``predict`` from a measurement, ``finish``
/// for the histories (as ``run_closed_loop`` returns them).
#[pyclass(name = "ClosedLoop", module = "brachiation._core")]
pub struct PyClosedLoop {
    inner: Option<ClosedLoop>,
    n: usize,
}

fn finished() -> PyErr {
    StateError::new_err("this ClosedLoop has already finished: `finish()` ended it")
}

impl PyClosedLoop {
    fn get(&mut self) -> PyResult<&mut ClosedLoop> {
        self.inner.as_mut().ok_or_else(finished)
    }
}

#[pymethods]
impl PyClosedLoop {
    #[new]
    #[pyo3(signature = (plant, controller, t, q, qd, tau, dt, steps, noise_q=0.0, noise_qd=0.0,
                        delay=0, pushes=Vec::new(), seed=0, *, encoder_counts=None,
                        velocity_taps=Vec::new(), imu=None, actuators=None, control_every=None,
                        compensation=None, pulses=Vec::new()))]
    #[allow(clippy::too_many_arguments)]
    fn new<'py>(
        py: Python<'py>,
        plant: &PyRobot,
        controller: &Bound<'py, PyAny>,
        t: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        dt: f64,
        steps: usize,
        noise_q: f64,
        noise_qd: f64,
        delay: usize,
        pushes: Vec<PushTuple>,
        seed: u64,
        encoder_counts: Option<u32>,
        velocity_taps: Vec<f64>,
        imu: Option<(f64, f64, f64, f64)>,
        actuators: Option<(f64, f64, f64)>,
        control_every: Option<usize>,
        compensation: Option<(PyRef<'py, PyRobot>, usize, f64, f64)>,
        pulses: Vec<(f64, f64, usize, f64)>,
    ) -> PyResult<Self> {
        let robot = plant.inner.clone();
        let reference = reference(&robot, t, q, qd, tau)?;
        let hw = Hardware {
            encoder_counts,
            velocity_taps,
            imu,
            actuators,
            control_every,
            compensation: compensation.map(|(m, d, lag, r)| (m.inner.clone(), d, lag, r)),
            pulses,
        };
        let opts = run_options(
            &robot,
            dt,
            steps,
            (noise_q, noise_qd),
            delay,
            pushes,
            seed,
            hw,
        )?;
        let fresh = ResetMode::Fresh { t0: 0.0 };
        let run = with_controller(py, controller, fresh, |c| {
            ClosedLoop::new(&robot, &reference, c, &opts)
        })?
        .map_err(PyCoreError::from)?;
        Ok(PyClosedLoop {
            inner: Some(run),
            n: robot.n(),
        })
    }

    /// Simulates up to step ``until`` (GIL released); returns ``None`` when it got there, a
    /// ``Trigger`` when ``monitor`` fired, or the string ``"failed"`` when the plant failed.
    /// ``contact`` and ``grasp`` are the plant hooks (contacts first).
    #[pyo3(signature = (controller, until, contact=None, monitor=None, grasp=None))]
    fn advance<'py>(
        &mut self,
        py: Python<'py>,
        controller: &Bound<'py, PyAny>,
        until: usize,
        contact: Option<&Bound<'py, PyContactModel>>,
        monitor: Option<&Bound<'py, PyMonitor>>,
        grasp: Option<&Bound<'py, PyGrasp>>,
    ) -> PyResult<Py<PyAny>> {
        let run = self.get()?;
        // Free bodies and walls, then the grasp: the run's plant hooks (contacts first).
        let mut contact = contact.map(|c| c.try_borrow_mut()).transpose()?;
        let mut grasp = grasp.map(|g| g.try_borrow_mut()).transpose()?;
        let mut hooks: Vec<&mut dyn PlantHook> = Vec::new();
        if let Some(m) = contact.as_deref_mut() {
            hooks.push(&mut m.inner);
        }
        if let Some(g) = grasp.as_deref_mut() {
            hooks.push(&mut g.inner);
        }
        let mut monitor = monitor.map(|m| m.try_borrow_mut()).transpose()?;
        let mon = monitor.as_deref_mut().map(|m| &mut m.inner);
        let pause = with_controller(py, controller, ResetMode::Fresh { t0: 0.0 }, |c| {
            let mut all = Hooks(hooks);
            let hook = (!all.0.is_empty()).then_some(&mut all as &mut dyn PlantHook);
            run.advance(c, hook, until, mon)
        })?
        .map_err(PyCoreError::from)?;
        Ok(match pause {
            Pause::Reached => py.None(),
            Pause::Failed => "failed".into_pyobject(py)?.into_any().unbind(),
            Pause::Event(t) => Py::new(py, PyTrigger::from(t))?.into_any(),
        })
    }

    /// Tracks the plan ``(t, q, qd, tau)`` from the next step on; its time 0 is run time
    /// ``t_origin`` s (≤ now). The controller is reset on it (its step counts carry on).
    #[allow(clippy::too_many_arguments)]
    fn switch_reference<'py>(
        &mut self,
        py: Python<'py>,
        controller: &Bound<'py, PyAny>,
        t: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        tau: &Bound<'py, PyAny>,
        t_origin: f64,
    ) -> CoreResult<()> {
        let run = self.get()?;
        let reference = reference(run.result_robot(), t, q, qd, tau)?;
        let r = Arc::clone(&reference);
        // A re-plan continues the run: the controller's step counts carry on.
        let mode = ResetMode::Continue { t0: t_origin };
        with_controller(py, controller, mode, |c| {
            run.switch_reference(&r, t_origin, c)
        })??;
        Ok(())
    }

    /// Predicts the state ``steps`` control periods after run time ``t0`` from the measured
    /// ``q``, ``qd`` (n,): the robot ``model`` in closed loop with a duplicate of
    /// ``controller`` tracking the current reference (the core's ``predict_closed_loop``).
    /// Returns ``(q, qd)``.
    #[allow(clippy::too_many_arguments)]
    fn predict<'py>(
        &mut self,
        py: Python<'py>,
        model: &PyRobot,
        controller: &Bound<'py, PyAny>,
        q: &Bound<'py, PyAny>,
        qd: &Bound<'py, PyAny>,
        t0: f64,
        steps: usize,
    ) -> PyResult<Pair<'py>> {
        let run = self.get()?;
        let (reference, t_origin, dt) = (Arc::clone(run.reference()), run.t_origin(), run.dt());
        let ahead = Ahead {
            t_origin,
            t0,
            dt,
            steps,
        };
        predict(py, model, controller, &reference, q, qd, ahead)
    }

    /// The measurement the controller saw at the last step: ``(q, qd)`` (n,) each.
    fn last_measurement<'py>(&mut self, py: Python<'py>) -> PyResult<Pair<'py>> {
        let n = self.n;
        let m = self.get()?.last_measurement().to_vec();
        Ok((to_py1(py, m[..n].to_vec()), to_py1(py, m[n..].to_vec())))
    }

    /// Run time now, s.
    #[getter]
    fn time(&mut self) -> PyResult<f64> {
        Ok(self.get()?.time())
    }

    /// Control steps simulated so far.
    #[getter]
    fn step_index(&mut self) -> PyResult<usize> {
        Ok(self.get()?.step_index())
    }

    /// Ends the run: its histories (as ``run_closed_loop`` returns them). Every call after it
    /// (a second ``finish`` included) raises ``StateError``.
    fn finish(&mut self) -> PyResult<PyRunResult> {
        let run = self.inner.take().ok_or_else(finished)?;
        Ok(PyRunResult {
            inner: run.finish(),
        })
    }
}

/// When a prediction starts and how far it looks: run times in s, `steps` periods of `dt`.
struct Ahead {
    t_origin: f64,
    t0: f64,
    dt: f64,
    steps: usize,
}

/// `predict_closed_loop` from Python arrays: the predicted `(q, qd)`.
fn predict<'py>(
    py: Python<'py>,
    model: &PyRobot,
    controller: &Bound<'py, PyAny>,
    reference: &Arc<crate::control::Reference>,
    q0: &Bound<'py, PyAny>,
    qd0: &Bound<'py, PyAny>,
    a: Ahead,
) -> PyResult<Pair<'py>> {
    let model = model.inner.clone();
    let n = model.n();
    let mut x0 = vec1(q0, "q", Some(n))?;
    x0.extend(vec1(qd0, "qd", Some(n))?);
    let x = with_controller(py, controller, ResetMode::Fresh { t0: 0.0 }, |c| {
        predict_closed_loop(&model, c, reference, a.t_origin, &x0, a.t0, a.dt, a.steps)
    })?
    .map_err(PyCoreError::from)?;
    Ok((to_py1(py, x[..n].to_vec()), to_py1(py, x[n..].to_vec())))
}

type Pair<'py> = (
    Bound<'py, numpy::PyArray1<f64>>,
    Bound<'py, numpy::PyArray1<f64>>,
);

pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyMonitorSettings>()?;
    m.add_class::<PyTrigger>()?;
    m.add_class::<PyMonitor>()?;
    m.add_class::<PyClosedLoop>()?;
    Ok(())
}
