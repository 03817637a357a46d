//! Drive emulation: CiA 402 nodes that speak CANopen on a bus and move an [`axis::Axis`]
//! (the built-in inertia, or a plant model plugged in by the caller); beside them the slave's
//! wrist force/torque sensor ([`ft_sensor`]).

pub mod axis;
pub mod dictionary;
pub mod drive;
pub mod ft_sensor;
pub mod heartbeat;
pub mod rack;

pub use axis::{Axis, InertiaAxis, Setpoint};
pub use drive::DriveEmulator;
pub use ft_sensor::FtSensorEmulator;
pub use rack::DriveRack;
