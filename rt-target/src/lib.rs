//! The real-time target's CANopen layer: buses ([`bus`]: the interface, the in-process bus,
//! SocketCAN, the JSON bus description and its worst-case load), the CANopen master with CiA
//! 402 drive control ([`canopen`]), and emulated drives ([`emulator`]) to run it without
//! hardware.
//!
//! The cyclic path — [`canopen::CanopenMaster::read`], [`canopen::CanopenMaster::write`],
//! [`bus::CanBus`] `send`/`recv`, [`emulator::DriveRack::poll`] — neither allocates nor blocks.
#![deny(missing_docs)]

pub mod bus;
pub mod canopen;
pub mod emulator;

/// The default rig description shipped with the crate (`data/bus.json`).
pub const DEFAULT_BUS_JSON: &str = include_str!("../data/bus.json");
