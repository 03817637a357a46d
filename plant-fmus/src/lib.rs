//! Plant models of the 6-DOF master–slave manipulator, exported as FMI 2.0 co-simulation
//! FMUs (`master_arm`, `chula3`, `operator`; one small cdylib crate each, beside this one).
//!
//! [`dynamics`] is their physics foundation: the rigid-body dynamics of a serial chain given in
//! modified DH form by `teleop-core`'s kinematics, and fixed-step integrators (the linearly
//! implicit ROS2, the default, and RK4). [`models`] are the three physical models as plain
//! structs, usable without FMI; `fmu` (feature `fmu`) the declarations their FMU crates share
//! (which save their hidden state with `modeldescription::codec`).
#![deny(missing_docs)]
// Scalar functions from the pure-Rust libm only (clippy.toml says why).
#![cfg_attr(not(test), deny(clippy::disallowed_methods))]

pub mod dynamics;
#[cfg(feature = "fmu")]
pub mod fmu;
pub mod models;
