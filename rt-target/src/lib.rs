//! The real-time target of the teleoperation rig.
//!
//! - [`bus`], [`canopen`], [`emulator`]: the CANopen layer (buses, the CiA 301/402 master,
//!   emulated drives).
//! - [`rt`]: the fixed-rate loop (absolute-deadline sleeps, real-time setup, timing statistics,
//!   lock-free rings).
//! - [`hw`]: the `Hardware` trait the loop reads and writes, over CANopen, with fault injection.
//! - [`teleop`]: the teleoperation state machine, the safety monitor and the cycle itself.
//! - [`rig`]: the virtual rig (arm plants behind emulated drives, the operator's hand).
//! - [`telemetry`]: samples and events out of the loop, JSON, zenoh.
//! - [`remote`]: tuning over the network, guarded (zenoh access control, validation, audit).
//!
//! The cyclic path — [`canopen::CanopenMaster::read`], [`canopen::CanopenMaster::write`],
//! [`bus::CanBus`] `send`/`recv`, [`emulator::DriveRack::poll`], the teleop cycle — neither
//! allocates nor blocks.
#![deny(missing_docs)]

pub mod bus;
pub mod canopen;
pub mod console;
pub mod emulator;
pub mod hw;
pub mod remote;
pub mod rig;
pub mod rt;
pub mod telemetry;
pub mod teleop;

/// The default rig description shipped with the crate (`data/bus.json`).
pub const DEFAULT_BUS_JSON: &str = include_str!("../data/bus.json");

/// The default loop, safety, telemetry and virtual-rig settings (`data/teleop.json`).
pub const DEFAULT_TELEOP_JSON: &str = include_str!("../data/teleop.json");
