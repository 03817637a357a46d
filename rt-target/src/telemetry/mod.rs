//! Telemetry: what the loop hands out ([`sample`]: plain `Copy` values pushed into lock-free
//! rings), how it reads as JSON on the zenoh keys ([`json`]), the non-real-time thread that
//! drains the rings, logs events and publishes ([`publisher`]), and the `watch` subscriber.
//!
//! Keys: `teleop/<rig>/{master,slave}/{joint_state,pose,torque}` and
//! `teleop/<rig>/{wall,state,controller,stats,fault}`. The binary subscribes to nothing: it takes no
//! parameters over the network.

pub mod json;
pub mod publisher;
pub mod sample;
#[cfg(feature = "telemetry")]
pub mod watch;

pub use publisher::{spawn, PublisherReport, Rings, Sinks};
pub use sample::{Event, EventKind, Sample, TimingSample};

/// The key suffixes published per sample, in the order [`json::sample_payloads`] returns them
/// (`controller`: every output of the core by its contract name, as the FMU names it).
pub const SAMPLE_KEYS: [&str; 9] = [
    "master/joint_state",
    "master/pose",
    "master/torque",
    "slave/joint_state",
    "slave/pose",
    "slave/torque",
    "wall",
    "state",
    "controller",
];

/// The full key of `suffix` for rig `rig`.
pub fn key(rig: &str, suffix: &str) -> String {
    format!("teleop/{rig}/{suffix}")
}
