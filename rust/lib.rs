//! # brachiation
//!
//! Dynamics, simulation, collision and model-predictive control of planar underactuated
//! brachiation robots: a chain of `n ≥ 2` links hanging from a passive grip joint, joints
//! `2…n` actuated.
//!
//! Equations of motion, in the coordinates of Ji et al. ("Trajectory Generation and Tracking
//! based on Energy Minimization for a Four-Link Brachiation Robot"): `q1` absolute from +x,
//! `q2…qn` relative, counter-clockwise positive,
//!
//! ```text
//! M(q) q̈ + C(q, q̇) q̇ + G(q) = B τ,     B = [0; I_{n−1}].
//! ```
//!
//! With absolute angles `θ = S q` the mass matrix is `M_θ[i][j] = h_ij cos(θ_i − θ_j)` with
//! constant `h`, so every quantity here is closed form in O(n²) (O(n³) only for the n×n
//! Cholesky). Pure Rust: the Python bindings live in [`python`] behind the `python` feature.
#![warn(missing_docs)]

pub mod collision;
pub mod contact;
pub mod control;
pub mod dynamics;
pub mod error;
pub mod export;
pub mod grasp;
pub mod import;
pub mod integrate;
pub mod kinematics;
pub mod linear;
pub mod model;
pub mod mpc;
pub mod ocp;
pub mod plant;
pub mod scene;

#[cfg(feature = "python")]
pub mod python;

pub use contact::{ContactEvent, ContactModel, ContactParams, Participant};
pub use control::{Controller, Reference};
pub use dynamics::Workspace;
pub use error::{Error, Result};
pub use export::{MjIntegrator, MjcfOptions};
pub use integrate::{rollout, Rk4};
pub use model::{Robot, GRAVITY};
pub use mpc::{Mpc, MpcConfig};
pub use scene::{FreeBody, Obstacle};
