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
//!
//! # Example
//!
//! The shipped arms and settings (`data/`), one tick with both arms at home, and the outputs:
//!
//! ```
//! use teleop_core::params::defaults;
//! use teleop_core::{Controller, TickInputs};
//!
//! let mut ctl = Controller::from_defaults();
//! let slave = ctl.slave();
//! let slave_home = slave.home_joints().expect("the shipped home is reachable");
//! let at_home = TickInputs {
//!     master_q: defaults::master_arm().home, // Table 1: θ2 = 90°, d3 = 425 mm
//!     slave_theta: slave.five_bar().actuators_from_joints(&slave_home.q),
//!     enable: true,
//!     ..TickInputs::default()
//! };
//! let out = ctl.step(&at_home);
//!
//! // The first enabled tick anchors the mapping at both arms' poses: the stick is at the
//! // master's home, the desired tool position where the tool is, at the slave's home.
//! let near = |a: [f64; 3], b: [f64; 3]| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-9);
//! assert!(near(out.x_m, [0.425, 0.010, 0.0]));
//! assert!(near(out.x_sd, [0.357, 0.0, 0.182]));
//! assert!(out.err_pos < 1e-9);
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]
// Scalar functions from the pure-Rust libm only (clippy.toml says why).
#![cfg_attr(not(test), deny(clippy::disallowed_methods))]

pub mod codes;
pub mod control;
pub mod controller;
pub mod dynamics;
pub mod force;
pub mod guidance;
pub mod kinematics;
pub mod mapping;
pub mod math;
pub mod params;
pub mod tick;

pub use controller::{Controller, Status, TickInputs, TickOutputs};
pub use math::{Mat3, Pose, Rot3, Vec3};
