//! What the master reports about its drives: sets of nodes, per-node health, boot errors.

use super::cia402::DriveState;
use super::emcy::Emcy;
use super::nmt::NmtState;
use super::sdo::SdoError;
use crate::bus::description::{Arm, MAX_AXES};
use crate::bus::{BusError, BusStatus};

/// A set of node ids (1..=127) without allocation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NodeSet(u128);

impl NodeSet {
    /// The empty set.
    pub const EMPTY: NodeSet = NodeSet(0);
    /// Adds `node`.
    pub fn insert(&mut self, node: u8) {
        self.0 |= 1u128 << (node & 0x7F);
    }
    /// True if `node` is in the set.
    pub fn contains(&self, node: u8) -> bool {
        self.0 & 1u128 << (node & 0x7F) != 0
    }
    /// True for the empty set.
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }
    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.0.count_ones() as usize
    }
    /// The nodes, ascending.
    pub fn iter(&self) -> impl Iterator<Item = u8> + '_ {
        (0u8..128).filter(|&n| self.contains(n))
    }
}

impl core::fmt::Display for NodeSet {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        for (i, n) in self.iter().enumerate() {
            write!(f, "{}{n}", if i > 0 { ", " } else { "" })?;
        }
        Ok(())
    }
}

/// Health of one drive, from the master's last `read`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NodeHealth {
    /// Node id.
    pub node_id: u8,
    /// Arm it drives.
    pub arm: Arm,
    /// Joint, 1..=6 (0 for the wrist sensor).
    pub joint: u8,
    /// No heartbeat within the consumer timeout.
    pub silent: bool,
    /// No TPDO within the configured number of cycles.
    pub stale: bool,
    /// Drive in Fault or fault reaction.
    pub faulted: bool,
    /// Not in "operation enabled".
    pub not_enabled: bool,
    /// Heartbeat reports an NMT state other than Operational, or the node sent a boot-up after
    /// the master configured it (its configuration is lost).
    pub nmt_problem: bool,
    /// CiA 402 state from the last statusword (`None`: undecodable or never received).
    pub state: Option<DriveState>,
    /// NMT state from the last heartbeat.
    pub nmt: Option<NmtState>,
    /// µs since the last heartbeat.
    pub heartbeat_age_us: Option<u64>,
    /// Last emergency message received from the node.
    pub last_emcy: Option<Emcy>,
    /// Emergency messages received since boot.
    pub emcy_count: u32,
    /// PDOs from this node with a wrong length, dropped.
    pub malformed_pdos: u64,
    /// Optional objects of the configuration the node does not have (skipped at boot).
    pub optional_missing: u8,
}

impl NodeHealth {
    /// True when nothing is wrong with the node.
    pub fn ok(&self) -> bool {
        !(self.silent || self.stale || self.faulted || self.not_enabled || self.nmt_problem)
    }
}

/// The master's health report: every node, the bus, the frame counters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HealthReport {
    /// Per node, in description order; `len` are valid.
    pub nodes: [Option<NodeHealth>; MAX_AXES],
    /// The bus endpoint's counters and error state.
    pub bus: BusStatus,
    /// Frames that no node or service of this bus accounts for.
    pub unknown_frames: u64,
    /// Frames the master failed to send since boot.
    pub send_failures: u64,
    /// Command values replaced because they were NaN or infinite.
    pub invalid_commands: u64,
    /// Command values clipped to the limits of the description.
    pub clipped_commands: u64,
}

impl HealthReport {
    /// The nodes that are silent.
    pub fn silent(&self) -> NodeSet {
        self.collect(|n| n.silent)
    }
    /// The nodes whose drive is faulted.
    pub fn faulted(&self) -> NodeSet {
        self.collect(|n| n.faulted)
    }
    /// The nodes with stale feedback.
    pub fn stale(&self) -> NodeSet {
        self.collect(|n| n.stale)
    }
    /// The nodes not in "operation enabled".
    pub fn not_enabled(&self) -> NodeSet {
        self.collect(|n| n.not_enabled)
    }
    /// True when every node and the bus are fine.
    pub fn ok(&self) -> bool {
        !self.bus.bus_off && self.nodes.iter().flatten().all(NodeHealth::ok)
    }
    fn collect(&self, pick: impl Fn(&NodeHealth) -> bool) -> NodeSet {
        let mut s = NodeSet::EMPTY;
        for n in self.nodes.iter().flatten().filter(|n| pick(n)) {
            s.insert(n.node_id);
        }
        s
    }
}

impl core::fmt::Display for HealthReport {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        if self.ok() {
            return write!(f, "all drives ok");
        }
        if self.bus.bus_off {
            write!(f, "bus-off; ")?;
        }
        for n in self.nodes.iter().flatten().filter(|n| !n.ok()) {
            if n.joint == 0 {
                // The wrist sensor's node drives no joint.
                write!(f, "node {} (wrist sensor):", n.node_id)?;
            } else {
                write!(f, "node {} ({:?} joint {}):", n.node_id, n.arm, n.joint)?;
            }
            if n.silent {
                match n.heartbeat_age_us {
                    Some(a) => write!(f, " silent for {} ms", a / 1000)?,
                    None => write!(f, " silent (no heartbeat ever)")?,
                }
            }
            if n.stale {
                write!(f, " no PDO")?;
            }
            if n.faulted {
                write!(f, " FAULT")?;
                if let Some(e) = n.last_emcy {
                    write!(f, " ({e})")?;
                }
            } else if n.not_enabled {
                write!(f, " {}", n.state.map_or("unknown state", DriveState::name))?;
            }
            if n.nmt_problem {
                write!(f, " NMT {:?}", n.nmt)?;
            }
            write!(f, "; ")?;
        }
        Ok(())
    }
}

/// Why the boot sequence failed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum BootError {
    /// These nodes sent no boot-up message after the NMT reset.
    NoBootUp(NodeSet),
    /// An SDO transfer of the configuration failed.
    Sdo {
        /// Node.
        node: u8,
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// What went wrong.
        error: SdoError,
    },
    /// A drive's object does not hold what the description says.
    Mismatch {
        /// Node.
        node: u8,
        /// Object index.
        index: u16,
        /// What the object is.
        what: &'static str,
        /// Expected (masked) value.
        expected: u32,
        /// Value read (masked).
        found: u32,
    },
    /// A value the node's profile reads at boot is one it cannot use (a zero scale).
    Unusable {
        /// Node.
        node: u8,
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// What the object is.
        what: &'static str,
        /// Value read.
        found: u32,
    },
    /// These drives did not reach "operation enabled" in time.
    NotEnabled(NodeSet),
    /// The bus refused a frame.
    Bus(BusError),
}

impl core::fmt::Display for BootError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            BootError::NoBootUp(s) => write!(f, "no boot-up message from node(s) {s} after NMT reset"),
            BootError::Sdo { node, index, sub, error } => write!(f, "node {node}: SDO {index:04X}:{sub:02X} {error}"),
            BootError::Mismatch { node, index, what, expected, found } => {
                write!(f, "node {node}: {what} ({index:04X}) is {found:#x}, the bus description says {expected:#x}")
            }
            BootError::Unusable { node, index, sub, what, found } => {
                write!(f, "node {node}: {what} ({index:04X}:{sub:02X}) reads {found}, which cannot be used")
            }
            BootError::NotEnabled(s) => write!(f, "drive(s) {s} did not reach operation enabled"),
            BootError::Bus(e) => write!(f, "bus: {e}"),
        }
    }
}

impl std::error::Error for BootError {}
