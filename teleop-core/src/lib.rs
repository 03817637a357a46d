//! Controller core of the 6-DOF master–slave human-assisted manipulator
//! (Sangveraphunsiri & Ngamvilaikorn): a tendon-pulley master arm driving the Chula III slave.
//!
//! Pure computation in SI units: no I/O, no allocation in the tick, no FMI, no CAN. The same
//! code runs inside the controller FMU and in the real-time target, and builds for `no_std`
//! (maths from `libm`) so it can move onto a drive's MCU.
//!
//! The parts follow the paper's Fig. 10, top to bottom:
//! - [`kinematics`]: the master arm of Table 1 and the Chula III slave (five-bar, closed-form IK);
//! - [`mapping`]: path generation `X_sd = X_sr + G_p (X_m - X_mr)` and the orientation mapping;
//! - [`guidance`]: virtual walls `F = K1 dr n + K2 V n`, rendered on the master as `tau = J^T F`;
//! - [`control`]: slave PID, master friction compensation and damping;
//! - [`controller`]: the tick that joins them.
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]

pub mod codes;
pub mod control;
pub mod controller;
pub mod guidance;
pub mod kinematics;
pub mod mapping;
pub mod math;
pub mod params;
pub mod tick;

pub use controller::{Controller, Status, TickInputs, TickOutputs};
pub use math::{Mat3, Pose, Rot3, Vec3};
