//! The binding layer, and nothing else: converts arrays and errors, wraps core types as
//! `PyX` exported as `X`. Every entry point returns `PyResult`; panics are caught by PyO3 and
//! surface as `PanicException`, but the core returns `Err` for every bad input so none occur.
//!
//! Docstrings: the `///` comments of every `#[pyclass]` (with its constructor's arguments, as
//! PyO3 drops the doc of `#[new]`), `#[pymethods]` method, getter and `#[pyfunction]` are the
//! Python `__doc__`, and the one source of the stub's docstrings: `.ci/sync_stub_docs.py`
//! copies them into `python/brachiation/_core.pyi` (`--check` lists drift). Write them as the
//! API pages read them: reStructuredText (``code`` in double backticks), Google-style `Args:`
//! sections, SI units and shapes such as `(n,)`, text lines of at most 86 characters (the
//! stub indents them by up to 14). PyO3 adds the signature (`__text_signature__`) itself.

mod closedloop;
mod collision;
mod contact;
mod control;
mod convert;
mod export;
mod grasp;
mod import;
mod ocp;
mod robot;
mod run;
mod scene;
mod settings;

use pyo3::prelude::*;

pub use convert::{
    BrachiationError, ModelFileError, NonFiniteError, NotResetError, ParameterError, ShapeError,
    SolverError, StateError, UnreachableTargetError,
};

/// The compiled core of ``brachiation`` (dynamics, simulation, collision, MPC).
#[pymodule]
#[pyo3(name = "_core")]
fn core_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("BrachiationError", BrachiationError::type_object(py))?;
    m.add("ShapeError", ShapeError::type_object(py))?;
    m.add("NonFiniteError", NonFiniteError::type_object(py))?;
    m.add("ParameterError", ParameterError::type_object(py))?;
    m.add("SolverError", SolverError::type_object(py))?;
    m.add("StateError", StateError::type_object(py))?;
    m.add("NotResetError", NotResetError::type_object(py))?;
    m.add("ModelFileError", ModelFileError::type_object(py))?;
    m.add(
        "UnreachableTargetError",
        UnreachableTargetError::type_object(py),
    )?;
    m.add("DEFAULT_MARGIN", crate::scene::DEFAULT_MARGIN)?;
    robot::register(m)?;
    scene::register(m)?;
    contact::register(m)?;
    control::register(m)?;
    closedloop::register(m)?;
    grasp::register(m)?;
    ocp::register(m)?;
    Ok(())
}
