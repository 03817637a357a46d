//! Joint-level control: slave PID, master friction compensation and damping, the master's
//! virtual static friction.

pub mod friction;
pub mod pid;
pub mod stiction;

pub use friction::{FrictionCompensation, JointFriction};
pub use pid::{Pid, PidGains, PidMemory, PidOutput};
pub use stiction::{JointStiction, Stiction, StictionSettings};
