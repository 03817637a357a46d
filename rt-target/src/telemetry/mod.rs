//! Telemetry: what the loop hands out ([`sample`]: plain `Copy` values pushed into lock-free
//! rings), how it reads as JSON on the zenoh keys ([`json`]), the non-real-time thread that
//! drains the rings, logs events and publishes ([`publisher`]), and the subscribers `watch`,
//! `record` and `dashboard`.
//!
//! Keys: `teleop/<rig>/{master,slave}/{joint_state,pose,torque}` and
//! `teleop/<rig>/{wall,state,controller,controller_inputs,stats,fault,parameters,schema}`, each
//! described by the JSON Schema of `teleop_telemetry::schema`. The binary subscribes to
//! nothing; its network commands are queryables of [`crate::remote`], on the same session.

#[cfg(feature = "telemetry")]
pub mod dashboard;
pub mod json;
pub mod publisher;
#[cfg(feature = "telemetry")]
pub mod recorder;
pub mod sample;
#[cfg(feature = "telemetry")]
pub mod watch;

pub use publisher::{spawn, PublisherReport, Rings, Sinks};
pub use sample::{Event, EventKind, Sample, TimingSample};
pub use teleop_telemetry::Key;

/// The keys published per sample, in the order [`json::sample_payloads`] returns them
/// (`controller`: every output of the core by its contract name, as the FMU names it;
/// `controller_inputs`: the core's inputs, exactly).
pub const SAMPLE: [Key; 10] = [
    Key::MasterJointState,
    Key::MasterPose,
    Key::MasterTorque,
    Key::SlaveJointState,
    Key::SlavePose,
    Key::SlaveTorque,
    Key::Wall,
    Key::State,
    Key::Controller,
    Key::ControllerInputs,
];

/// The suffixes of [`SAMPLE`].
pub const SAMPLE_KEYS: [&str; SAMPLE.len()] = {
    let mut k = [""; SAMPLE.len()];
    let mut i = 0;
    while i < k.len() {
        k[i] = SAMPLE[i].suffix();
        i += 1;
    }
    k
};

/// The full key of `suffix` for rig `rig`.
pub fn key(rig: &str, suffix: &str) -> String {
    format!("teleop/{rig}/{suffix}")
}
