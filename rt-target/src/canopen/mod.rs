//! CANopen: the CiA 301 services this rig uses (NMT, SYNC, heartbeat, expedited SDO, PDO,
//! EMCY), the CiA 402 state machine, unit conversion, the master (split by job: node
//! configuration, boot, cyclic exchange, health) and the device profiles it drives the
//! application objects with (CiA 402 drives, the wrist force/torque sensor).

pub mod cia402;
pub mod cob;
pub mod configure;
pub mod emcy;
pub mod health;
pub mod master;
pub mod nmt;
pub mod od;
pub mod pdo;
pub mod profile;
pub mod sdo;
pub mod units;

pub use health::{BootError, HealthReport, NodeHealth, NodeSet};
pub use master::{AxisCommand, AxisFeedback, BootProgress, CanopenMaster, Commands, ConfigError, Feedback, Intent};
