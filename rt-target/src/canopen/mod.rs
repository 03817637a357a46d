//! CANopen: the CiA 301 services this rig uses (NMT, SYNC, heartbeat, expedited SDO, PDO,
//! EMCY), the CiA 402 drive profile, unit conversion and the master.

pub mod cia402;
pub mod cob;
pub mod configure;
pub mod emcy;
pub mod health;
pub mod master;
pub mod nmt;
pub mod od;
pub mod pdo;
pub mod sdo;
pub mod units;

pub use health::{BootError, HealthReport, NodeHealth, NodeSet};
pub use master::{AxisCommand, AxisFeedback, BootProgress, CanopenMaster, Commands, ConfigError, Feedback, Intent};
