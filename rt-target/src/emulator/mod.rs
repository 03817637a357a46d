//! Drive emulation: CiA 402 nodes that speak CANopen on a bus and move an [`axis::Axis`]
//! (the built-in inertia, or a plant model plugged in by the caller).

pub mod axis;
pub mod dictionary;
pub mod drive;
pub mod rack;

pub use axis::{Axis, InertiaAxis};
pub use drive::DriveEmulator;
pub use rack::DriveRack;
