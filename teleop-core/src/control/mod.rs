//! Joint-level control: slave PID, master friction compensation and damping.

pub mod friction;
pub mod pid;

pub use friction::{FrictionCompensation, JointFriction};
pub use pid::{Pid, PidGains, PidMemory, PidOutput};
