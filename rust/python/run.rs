//! `RunResult`, the closed loop's typed histories, and the run options shared by the loop's
//! entry points (`closedloop.rs`).

use numpy::{PyArray1, PyArray2};
use pyo3::prelude::*;

use super::convert::{to_py1, to_py2, PyCoreError};
use crate::control::{Push, RunOptions, RunResult};

/// Histories of one closed-loop run (the core ``RunResult``), ``K`` steps of ``dt``.
#[pyclass(name = "RunResult", module = "brachiation._core", frozen)]
pub struct PyRunResult {
    pub(super) inner: RunResult,
}

/// The `(rows, cols)` array getters of `RunResult`, one per history field.
macro_rules! history_getters {
    ($($name:ident: $cols:expr, $doc:literal;)*) => {
        #[pymethods]
        impl PyRunResult {
            $(
                #[doc = $doc]
                #[getter]
                fn $name<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
                    let cols: usize = ($cols)(&self.inner);
                    let v = self.inner.$name.clone();
                    to_py2(py, v.len() / cols.max(1), cols, v)
                }
            )*
        }
    };
}

history_getters! {
    q: |r: &RunResult| r.n, "(K+1, n) plant joint angles, rad.";
    qd: |r: &RunResult| r.n, "(K+1, n) plant joint rates, rad/s.";
    tau: |r: &RunResult| r.actuated.len(), "(K, n−1) applied torques, N·m; row k held over step k.";
    tip: |_: &RunResult| 2, "(K+1, 2) tip positions, m.";
    tip_ref: |_: &RunResult| 2, "(K+1, 2) reference tip, m.";
    q_ref: |r: &RunResult| r.n, "(K+1, n) reference angles, rad.";
    qd_ref: |r: &RunResult| r.n, "(K+1, n) reference rates, rad/s.";
    tau_ref: |r: &RunResult| r.actuated.len(), "(K, n−1) reference torques, N·m.";
}

#[pymethods]
impl PyRunResult {
    /// (K+1,) times, s.
    #[getter]
    fn t<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.t.clone())
    }
    /// (K,) wall time of each controller step, s.
    #[getter]
    fn solve_times<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        to_py1(py, self.inner.solve_times.clone())
    }
    /// Control period, s.
    #[getter]
    fn dt(&self) -> f64 {
        self.inner.dt
    }
    /// Steps simulated, K (fewer than requested if the run stopped early).
    #[getter]
    fn steps(&self) -> usize {
        self.inner.steps()
    }
    /// Signed actuator work ``Σ_k τ_k·(q_{k+1} − q_k)`` over the actuated joints, J.
    #[getter]
    fn energy(&self) -> f64 {
        self.inner.energy()
    }
    /// Absolute actuator work ``Σ_k Σ_i |τ_k,i·(q_{k+1,i+1} − q_{k,i+1})|``, J.
    #[getter]
    fn energy_abs(&self) -> f64 {
        self.inner.energy_abs()
    }
    /// ``"ok"`` or what went wrong (early stop, fallback count).
    #[getter]
    fn status(&self) -> String {
        self.inner.status()
    }
    /// Steps that fell back to the saturated reference torque.
    #[getter]
    fn fallbacks(&self) -> usize {
        self.inner.fallbacks
    }
    /// Why the run stopped early (plant integration failed or diverged), or None.
    #[getter]
    fn failure(&self) -> Option<String> {
        self.inner.failure.clone()
    }
    fn __repr__(&self) -> String {
        format!(
            "RunResult({} steps, dt={}, status={:?})",
            self.inner.steps(),
            self.inner.dt,
            self.inner.status()
        )
    }
}

/// A push as the Python layer passes it: `(t, link, fx, fy, duration, s)`.
pub(super) type PushTuple = (f64, usize, f64, f64, f64, Option<f64>);

/// The sensors, motors, control period and compensation of a run as the Python layer passes
/// them (``brachiation.sensing`` builds them): `imu` is `(angle_bias, angle_noise, rate_bias,
/// rate_noise)`, `actuators` `(lag, response, noise)`, `compensation` `(model, delay, lag,
/// response)`.
#[derive(Default)]
pub(super) struct Hardware {
    pub encoder_counts: Option<u32>,
    pub velocity_taps: Vec<f64>,
    pub imu: Option<(f64, f64, f64, f64)>,
    pub actuators: Option<(f64, f64, f64)>,
    pub control_every: Option<usize>,
    pub compensation: Option<(crate::model::Robot, usize, f64, f64)>,
    /// Joint torque pulses `(t, duration, joint, torque)`.
    pub pulses: Vec<(f64, f64, usize, f64)>,
}

/// The core run options from the binding arguments (pushes validated against `robot`).
#[allow(clippy::too_many_arguments)]
pub(super) fn run_options(
    robot: &crate::model::Robot,
    dt: f64,
    steps: usize,
    (noise_q, noise_qd): (f64, f64),
    delay: usize,
    pushes: Vec<PushTuple>,
    seed: u64,
    hw: Hardware,
) -> PyResult<RunOptions> {
    use crate::control::{Actuators, Compensation, Imu, Pulse, Sensors};
    let pushes = pushes
        .into_iter()
        .map(|(t, link, fx, fy, dur, s)| Push::new(robot, t, link, [fx, fy], dur, s))
        .collect::<crate::error::Result<Vec<_>>>()
        .map_err(PyCoreError::from)?;
    let pulses = hw
        .pulses
        .iter()
        .map(|&(t, d, j, tau)| Pulse::new(robot, t, d, j, tau))
        .collect::<crate::error::Result<Vec<_>>>()
        .map_err(PyCoreError::from)?;
    let motors = |(lag, response, noise): (f64, f64, f64)| Actuators {
        lag,
        response,
        noise,
    };
    let opts = RunOptions {
        dt,
        steps,
        noise_q,
        noise_qd,
        delay,
        pushes,
        pulses,
        seed,
        sensors: Sensors {
            encoder_counts: hw.encoder_counts,
            velocity_taps: hw.velocity_taps,
            imu: hw
                .imu
                .map(|(angle_bias, angle_noise, rate_bias, rate_noise)| Imu {
                    angle_bias,
                    angle_noise,
                    rate_bias,
                    rate_noise,
                }),
        },
        actuators: hw.actuators.map(motors).unwrap_or_default(),
        control_every: hw.control_every.unwrap_or(1),
        compensation: hw
            .compensation
            .map(|(model, delay, lag, response)| Compensation {
                model,
                delay,
                actuators: motors((lag, response, 0.0)),
            }),
    };
    Ok(opts)
}
