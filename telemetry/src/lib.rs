//! The teleoperation rig's telemetry as data, shared by the real-time target (`teleop-rt`) and
//! the co-simulation runner (`teleop-cosim`):
//!
//! - [`Key`]: the keys `teleop/<rig>/<suffix>` and what each carries;
//! - [`schema`]: the versioned JSON Schema of every key's payload (shipped as
//!   `docs/telemetry/teleop-telemetry.schema.json`, published on `teleop/<rig>/schema`);
//! - [`payload`]: the payloads of the keys that come from the controller core's inputs and
//!   outputs alone (the rig's state and timing keys are the rig's own);
//! - [`record`]: MCAP recording of those payloads, with Foxglove's frame and pose channels
//!   ([`foxglove`]) beside them.
//!
//! ```
//! use teleop_telemetry::{schema, Key};
//! let s = schema::channel_schema(Key::MasterJointState);
//! assert_eq!(s["properties"]["q"]["maxItems"], 6);
//! assert_eq!(teleop_telemetry::key("sim", Key::MasterJointState), "teleop/sim/master/joint_state");
//! ```

pub mod foxglove;
pub mod payload;
pub mod record;
pub mod schema;

/// The telemetry keys, `teleop/<rig>/<suffix>`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Key {
    MasterJointState,
    MasterPose,
    MasterTorque,
    SlaveJointState,
    SlavePose,
    SlaveTorque,
    Wall,
    State,
    /// Every output of the core by its contract name (the FMU's).
    Controller,
    /// The core's inputs, exactly.
    ControllerInputs,
    Stats,
    Fault,
    /// The controller's parameters, for a replay.
    Parameters,
    /// The schema document itself.
    Schema,
    /// Every command from the network, accepted or refused (`teleop-rt`).
    Audit,
}

impl Key {
    /// Every key, in the order publishers declare them.
    pub const ALL: [Key; 15] = [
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
        Key::Stats,
        Key::Fault,
        Key::Parameters,
        Key::Schema,
        Key::Audit,
    ];

    /// The key's suffix after `teleop/<rig>/`.
    pub const fn suffix(self) -> &'static str {
        match self {
            Key::MasterJointState => "master/joint_state",
            Key::MasterPose => "master/pose",
            Key::MasterTorque => "master/torque",
            Key::SlaveJointState => "slave/joint_state",
            Key::SlavePose => "slave/pose",
            Key::SlaveTorque => "slave/torque",
            Key::Wall => "wall",
            Key::State => "state",
            Key::Controller => "controller",
            Key::ControllerInputs => "controller_inputs",
            Key::Stats => "stats",
            Key::Fault => "fault",
            Key::Parameters => "parameters",
            Key::Schema => "schema",
            Key::Audit => "audit",
        }
    }

    /// The key whose suffix is `suffix`.
    pub fn from_suffix(suffix: &str) -> Option<Key> {
        Key::ALL.into_iter().find(|k| k.suffix() == suffix)
    }

    /// The key of a full key expression `teleop/<rig>/<suffix>`, with its rig.
    pub fn parse(full: &str) -> Option<(&str, Key)> {
        let rest = full.strip_prefix("teleop/")?;
        let (rig, suffix) = rest.split_once('/')?;
        Key::from_suffix(suffix).map(|k| (rig, k))
    }
}

/// The full key of `k` for rig `rig`.
pub fn key(rig: &str, k: Key) -> String {
    format!("teleop/{rig}/{}", k.suffix())
}

/// The wall clock now, ns since the Unix epoch (0 before it). No allocation, no lock: the
/// vDSO's `clock_gettime(CLOCK_REALTIME)`, so the loop may stamp its samples with it.
pub fn wall_clock_ns() -> u64 {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map_or(0, |d| d.as_nanos() as u64)
}
