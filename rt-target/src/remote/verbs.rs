//! The network's commands: each one's key suffix under `teleop/<rig>/cmd/`, its payload and
//! what it is for. Declared once here: the queryable, the clients and the help text read it.

/// A command the network may give.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verb {
    /// Set a named parameter ([`super::validate::TUNABLES`]).
    Set,
    /// Replace the virtual fixtures with a wall-set file's.
    Fixtures,
    /// Fault reset (only with the local enable switch off).
    Reset,
    /// Disable the rig (the enable switch off; only the local switch enables it again).
    Disable,
}

/// Every verb: (verb, key suffix after `teleop/<rig>/cmd/`, payload, what it does).
pub const VERBS: [(Verb, &str, &str, &str); 4] = [
    (Verb::Set, "set", r#"{"name": NAME, "value": NUMBER}"#, "set a parameter (Gp)"),
    (
        Verb::Fixtures,
        "fixtures",
        "a wall-set file's JSON (teleop-core/data/walls/*.json)",
        "replace the virtual fixtures",
    ),
    (Verb::Reset, "reset", "none", "fault reset, with the local enable switch off"),
    (Verb::Disable, "disable", "none", "stop the rig: the enable switch off until the local switch enables it"),
];

/// The commands' key prefix under the rig's.
pub const CMD_PREFIX: &str = "cmd";

/// The largest payload a command takes, bytes (a wall-set file of the most walls is ~4 KB).
pub const MAX_PAYLOAD_BYTES: usize = 16 * 1024;

impl Verb {
    /// The key suffix after `teleop/<rig>/cmd/`.
    pub fn name(self) -> &'static str {
        VERBS.iter().find(|v| v.0 == self).map_or("", |v| v.1)
    }

    /// The verb of key suffix `name`.
    pub fn from_name(name: &str) -> Option<Verb> {
        VERBS.iter().find(|v| v.1 == name).map(|v| v.0)
    }

    /// The verbs' names, for a refusal that lists them.
    pub fn names() -> String {
        VERBS.iter().map(|v| v.1).collect::<Vec<_>>().join(", ")
    }
}

/// The full key of `verb` for rig `rig`: `teleop/<rig>/cmd/<verb>`.
pub fn key(rig: &str, verb: Verb) -> String {
    crate::telemetry::key(rig, &format!("{CMD_PREFIX}/{}", verb.name()))
}
