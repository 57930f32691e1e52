//! One error type for the whole core; the binding layer maps each variant to a Python exception.

use thiserror::Error;

/// Everything that can go wrong in the core. Bad input never panics: it becomes one of these.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum Error {
    /// A robot or controller parameter is non-physical (non-positive, non-finite, out of range).
    #[error("invalid parameter `{field}`: {reason}")]
    InvalidParameter {
        /// Name of the offending field, as the user spelled it.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// An array argument has the wrong length or shape.
    #[error("`{arg}` has the wrong shape: expected {expected}, got {got}")]
    Shape {
        /// Name of the argument.
        arg: String,
        /// Expected shape, human readable (e.g. "4" or "(K, 3)").
        expected: String,
        /// Shape that was passed.
        got: String,
    },
    /// An array argument holds NaN or ±inf.
    #[error("`{arg}` contains a non-finite value (NaN or inf)")]
    NonFinite {
        /// Name of the argument.
        arg: String,
    },
    /// The mass matrix lost positive definiteness (only reachable with a non-finite state).
    #[error("mass matrix is not positive definite at this state (non-finite state?)")]
    SingularMassMatrix,
    /// A model file (URDF, MJCF) that cannot be read as a planar chain.
    #[error("model file: {element}: {reason}")]
    ModelFile {
        /// The element at fault, as the file names it (e.g. "joint `elbow`", "XML").
        element: String,
        /// What is wrong with it, and how to fix it when there is a way.
        reason: String,
    },
    /// A target (a bar) the chain cannot reach: beyond its reach, or within an obstacle's
    /// clearance. Its own variant so that callers can tell it from a mistyped setting.
    #[error("unreachable `{field}`: {reason}")]
    Unreachable {
        /// Name of the offending argument (e.g. "target").
        field: String,
        /// Where it is and why the chain cannot get there.
        reason: String,
    },
    /// A numerical solver did not return a usable solution.
    #[error("solver failed with status {status}")]
    Solver {
        /// The solver's own status string.
        status: String,
    },
}

/// Result alias of the crate.
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    pub(crate) fn param(field: &str, reason: impl Into<String>) -> Self {
        Error::InvalidParameter {
            field: field.to_string(),
            reason: reason.into(),
        }
    }

    pub(crate) fn unreachable(field: &str, reason: impl Into<String>) -> Self {
        Error::Unreachable {
            field: field.to_string(),
            reason: reason.into(),
        }
    }

    pub(crate) fn shape(arg: &str, expected: impl ToString, got: impl ToString) -> Self {
        Error::Shape {
            arg: arg.to_string(),
            expected: expected.to_string(),
            got: got.to_string(),
        }
    }
}

/// `Err(Shape)` unless `v` has exactly `n` entries.
pub(crate) fn check_len(arg: &str, v: &[f64], n: usize) -> Result<()> {
    if v.len() == n {
        Ok(())
    } else {
        Err(Error::shape(
            arg,
            format!("({n},)"),
            format!("({},)", v.len()),
        ))
    }
}

/// `Err(NonFinite)` if any entry of `v` is NaN or infinite.
pub(crate) fn check_finite(arg: &str, v: &[f64]) -> Result<()> {
    if v.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite {
            arg: arg.to_string(),
        })
    }
}
