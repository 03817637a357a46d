//! Plant models of the 6-DOF master–slave manipulator, to be exported as FMI 2.0 co-simulation
//! FMUs (`master_arm`, `chula3`, `operator`).
//!
//! [`dynamics`] is their physics foundation: the rigid-body dynamics of a serial chain given in
//! modified DH form by `teleop-core`'s kinematics, and a fixed-step RK4 integrator.
#![deny(missing_docs)]

pub mod dynamics;
