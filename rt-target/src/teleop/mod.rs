//! Teleoperation on the rig: settings ([`config`]), the state machine ([`state`]), the safety
//! monitor ([`safety`]), the operator's inputs and the commands that reach the loop ([`input`]),
//! and the cycle that ties them to the hardware and the controller core ([`cycle`]).

pub mod config;
pub mod cycle;
pub mod hold;
pub mod input;
pub mod ranges;
pub mod safety;
pub mod state;

pub use config::TeleopConfig;
pub use cycle::{Outlets, Teleop};
pub use input::{Command, Injection, OperatorInputs, OperatorScript};
pub use safety::{Fault, FaultKind, SafetyMonitor};
pub use state::{StateMachine, TeleopState};
