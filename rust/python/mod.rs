//! The binding layer, and nothing else: converts arrays and errors, wraps core types as
//! `PyX` exported as `X`. Every entry point returns `PyResult`; panics are caught by PyO3 and
//! surface as `PanicException`, but the core returns `Err` for every bad input so none occur.

mod collision;
mod control;
mod convert;
mod export;
mod robot;
mod scene;

use pyo3::prelude::*;

pub use convert::{BrachiationError, NonFiniteError, ParameterError, ShapeError, SolverError};

/// The compiled core of `brachiation` (dynamics, simulation, collision, MPC).
#[pymodule]
#[pyo3(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("BrachiationError", py.get_type::<BrachiationError>())?;
    m.add("ShapeError", py.get_type::<ShapeError>())?;
    m.add("NonFiniteError", py.get_type::<NonFiniteError>())?;
    m.add("ParameterError", py.get_type::<ParameterError>())?;
    m.add("SolverError", py.get_type::<SolverError>())?;
    robot::register(m)?;
    scene::register(m)?;
    collision::register(m)?;
    control::register(m)?;
    Ok(())
}
