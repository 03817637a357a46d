//! The SDO configuration a master writes to each node at boot, derived from the bus
//! description: the device profile's identity checks, SYNC, every PDO (by the CiA 301
//! procedure: invalidate, clear mapping, write entries, set count, set transmission type,
//! validate), the profile's parameters (mode, limits, quick stop option, reaction to a lost
//! master), the node's heartbeat and its consumer entry for the master's, the profile's
//! read-backs.
//!
//! Two objects are deliberately written so as to turn a drive's own monitoring off:
//! the communication cycle period 0x1006 is 0 and the SYNC counter overflow 0x1019 is 0. A
//! drive that knows the period watches the SYNC with it (CANopenNode: no SYNC for 1.5 periods
//! → pre-operational), and the loop skips the SYNC of a cycle it overran: one late cycle would
//! stop the rig. A lost master is the heartbeat consumer's to notice (0x1016, with 0x6007
//! saying what the drive does then). The cycle a drive interpolates over is the profile's
//! (CiA 402: 0x60C2).

use super::cob;
use super::od::{self, PdoObject};
use super::pdo::MAX_PDOS;
use super::profile::ProfileSteps;
use crate::bus::description::{MasterNode, NodeConfig};

/// Bit 31 of a PDO COB-ID: the PDO is invalid (does not exist).
const INVALID: u32 = 1 << 31;

/// Bit 30 of a TPDO COB-ID: no remote request (RTR) for this PDO. This master never asks for a
/// TPDO by RTR, and a drive that offers no RTR (CiA recommends against it; many drives have
/// none) refuses a COB-ID without this bit. In an RPDO's COB-ID the bit is reserved: 0.
const NO_RTR: u32 = 1 << 30;

/// One configuration step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Step {
    /// SDO download.
    Write {
        /// Index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Value.
        value: u32,
        /// Size in bytes.
        len: u8,
    },
    /// SDO upload, then `value & mask == expect`.
    Check {
        /// Index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Bits compared.
        mask: u32,
        /// Expected value of those bits.
        expect: u32,
        /// What the object is, for the error message.
        what: &'static str,
    },
    /// SDO download of an object that not every device has (CiA 301 "optional"): an abort
    /// "object does not exist" or "sub-index does not exist" skips it, any other abort fails
    /// the boot as for [`Step::Write`].
    Try {
        /// Index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Value.
        value: u32,
        /// Size in bytes.
        len: u8,
    },
    /// SDO upload of a value the node's profile takes ([`super::profile::DriveProfile::on_upload`]).
    Read {
        /// Index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// What the object is, for the error message.
        what: &'static str,
    },
}

/// What the CiA 301 part of a node's configuration needs: its id, its PDOs, its heartbeat.
pub struct Plan<'a> {
    /// Node id.
    pub node_id: u8,
    /// Objects of each RPDO, in order.
    pub rpdo: Vec<&'a [PdoObject]>,
    /// Objects of each TPDO, in order.
    pub tpdo: Vec<&'a [PdoObject]>,
    /// Producer heartbeat period, ms.
    pub heartbeat_ms: u16,
    /// The master whose heartbeat the node consumes (none for a node that moves nothing).
    pub master: Option<MasterNode>,
}

impl Plan<'_> {
    /// The plan of a drive of the description.
    pub fn of_drive(node: &NodeConfig) -> Plan<'_> {
        Plan {
            node_id: node.node_id,
            rpdo: node.rpdo.iter().map(Vec::as_slice).collect(),
            tpdo: node.tpdo.iter().map(Vec::as_slice).collect(),
            heartbeat_ms: node.heartbeat_ms,
            master: None,
        }
    }
}

fn w(index: u16, sub: u8, value: u32, len: u8) -> Step {
    Step::Write { index, sub, value, len }
}

/// The configuration script of `node` for SYNC COB-ID `sync_cob` and cycle `cycle_us`, around
/// the steps of its device profile.
pub fn script(node: &Plan, profile: ProfileSteps, sync_cob: u16) -> Vec<Step> {
    let id = node.node_id;
    let optional = |index, sub, value, len| Step::Try { index, sub, value, len };
    let mut s = profile.identity;
    s.extend([
        w(od::SYNC_COB_ID, 0, u32::from(sync_cob), 4),
        optional(od::COMM_CYCLE_PERIOD, 0, 0, 4),
        optional(od::SYNC_COUNTER_OVERFLOW, 0, 0, 1),
    ]);
    let pdos = [
        (od::RPDO_COMM, od::RPDO_MAP, &node.rpdo, cob::rpdo as fn(usize, u8) -> u16),
        (od::TPDO_COMM, od::TPDO_MAP, &node.tpdo, cob::tpdo),
    ];
    for (comm, map, objects, cob_of) in pdos {
        for i in 0..MAX_PDOS {
            let rtr = if comm >= od::TPDO_COMM { NO_RTR } else { 0 };
            let (comm, map, cob_id) = (comm + i as u16, map + i as u16, rtr | u32::from(cob_of(i, id)));
            s.push(w(comm, 1, INVALID | cob_id, 4));
            if let Some(objs) = objects.get(i) {
                s.push(w(map, 0, 0, 1));
                for (k, o) in objs.iter().enumerate() {
                    s.push(w(map, k as u8 + 1, o.mapping_entry(), 4));
                }
                s.push(w(map, 0, objs.len() as u32, 1));
                s.push(w(comm, 2, 1, 1));
                if let (Some(m), true) = (node.master, comm < od::TPDO_COMM) {
                    // The RPDO's event timer: a deadline for its reception, where the drive has
                    // one (CiA 301 4.2: a missed deadline is an RPDO timeout).
                    s.push(optional(comm, 5, u32::from(m.heartbeat_timeout_ms), 2));
                }
                s.push(w(comm, 1, cob_id, 4));
            }
        }
    }
    s.extend(profile.parameters);
    s.push(w(od::PRODUCER_HEARTBEAT, 0, u32::from(node.heartbeat_ms), 2));
    if let Some(m) = node.master {
        s.push(w(od::CONSUMER_HEARTBEAT, 1, consumer_entry(&m), 4));
    }
    s.extend(profile.verification);
    s
}

/// The consumer heartbeat entry (0x1016:1) watching master `m`: node id in bits 16-23, the
/// time in ms in bits 0-15.
pub fn consumer_entry(m: &MasterNode) -> u32 {
    u32::from(m.node_id) << 16 | u32::from(m.heartbeat_timeout_ms)
}
