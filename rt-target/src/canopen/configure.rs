//! The SDO configuration a master writes to each node at boot, derived from the bus
//! description: the device profile's identity checks, SYNC and cycle, every PDO (by the CiA 301
//! procedure: invalidate, clear mapping, write entries, set count, set transmission type,
//! validate), the profile's parameters (mode, limits, quick stop option), heartbeat, the
//! profile's read-backs.

use super::cob;
use super::od::{self, PdoObject};
use super::pdo::MAX_PDOS;
use super::profile::ProfileSteps;
use crate::bus::description::NodeConfig;

/// Bit 31 of a PDO COB-ID: the PDO is invalid (does not exist).
const INVALID: u32 = 1 << 31;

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
}

impl Plan<'_> {
    /// The plan of a drive of the description.
    pub fn of_drive(node: &NodeConfig) -> Plan<'_> {
        Plan {
            node_id: node.node_id,
            rpdo: node.rpdo.iter().map(Vec::as_slice).collect(),
            tpdo: node.tpdo.iter().map(Vec::as_slice).collect(),
            heartbeat_ms: node.heartbeat_ms,
        }
    }
}

fn w(index: u16, sub: u8, value: u32, len: u8) -> Step {
    Step::Write { index, sub, value, len }
}

/// The configuration script of `node` for SYNC COB-ID `sync_cob` and cycle `cycle_us`, around
/// the steps of its device profile.
pub fn script(node: &Plan, profile: ProfileSteps, sync_cob: u16, cycle_us: u32) -> Vec<Step> {
    let id = node.node_id;
    let mut s = profile.identity;
    s.extend([w(od::SYNC_COB_ID, 0, u32::from(sync_cob), 4), w(od::COMM_CYCLE_PERIOD, 0, cycle_us, 4)]);
    let pdos = [
        (od::RPDO_COMM, od::RPDO_MAP, &node.rpdo, cob::rpdo as fn(usize, u8) -> u16),
        (od::TPDO_COMM, od::TPDO_MAP, &node.tpdo, cob::tpdo),
    ];
    for (comm, map, objects, cob_of) in pdos {
        for i in 0..MAX_PDOS {
            let (comm, map, cob_id) = (comm + i as u16, map + i as u16, u32::from(cob_of(i, id)));
            s.push(w(comm, 1, INVALID | cob_id, 4));
            if let Some(objs) = objects.get(i) {
                s.push(w(map, 0, 0, 1));
                for (k, o) in objs.iter().enumerate() {
                    s.push(w(map, k as u8 + 1, o.mapping_entry(), 4));
                }
                s.push(w(map, 0, objs.len() as u32, 1));
                s.push(w(comm, 2, 1, 1));
                s.push(w(comm, 1, cob_id, 4));
            }
        }
    }
    s.extend(profile.parameters);
    s.push(w(od::PRODUCER_HEARTBEAT, 0, u32::from(node.heartbeat_ms), 2));
    s.extend(profile.verification);
    s
}
