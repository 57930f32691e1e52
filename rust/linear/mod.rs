//! Linear models shared by the controllers below `control` and `mpc`: discretisation of the
//! exact continuous linearisation ([`crate::model::Robot::linearize_into`]) over one step, and
//! the small dense column-major kernels the condensed QP is assembled from.

mod discretize;
pub(crate) mod small;

pub use discretize::{Discretization, Discretizer};
