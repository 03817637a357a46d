//! The SDO configuration a master writes to each drive at boot, derived from the bus
//! description: identity checks, SYNC and cycle, every PDO (by the CiA 301 procedure: invalidate,
//! clear mapping, write entries, set count, set transmission type, validate), mode, limits,
//! quick stop option, heartbeat.

use super::cob;
use super::od;
use super::pdo::MAX_PDOS;
use super::units::Scaling;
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
}

fn w(index: u16, sub: u8, value: u32, len: u8) -> Step {
    Step::Write { index, sub, value, len }
}

/// The configuration script of `node` for SYNC COB-ID `sync_cob` and cycle `cycle_us`.
pub fn script(node: &NodeConfig, sync_cob: u16, cycle_us: u32) -> Vec<Step> {
    let id = node.node_id;
    let scaling = Scaling::of(node);
    let rated_mnm = (node.rated_torque * 1000.0).round() as u32;
    let mut s = vec![
        Step::Check { index: od::DEVICE_TYPE, sub: 0, mask: 0xFFFF, expect: 402, what: "device profile" },
        Step::Check {
            index: od::MOTOR_RATED_TORQUE,
            sub: 0,
            mask: u32::MAX,
            expect: rated_mnm,
            what: "motor rated torque (mN·m)",
        },
        w(od::SYNC_COB_ID, 0, u32::from(sync_cob), 4),
        w(od::COMM_CYCLE_PERIOD, 0, cycle_us, 4),
    ];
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
    let max_pm = (node.limits.torque_max / scaling.torque_per_permille).round().clamp(1.0, f64::from(i16::MAX)) as u32;
    s.extend([
        w(od::MODES_OF_OPERATION, 0, u32::from(node.mode.code() as u8), 1),
        w(od::MAX_TORQUE, 0, max_pm, 2),
        w(od::SOFTWARE_POSITION_LIMIT, 1, scaling.position_to_counts(node.limits.position_min) as u32, 4),
        w(od::SOFTWARE_POSITION_LIMIT, 2, scaling.position_to_counts(node.limits.position_max) as u32, 4),
        w(od::QUICK_STOP_OPTION, 0, u32::from(node.quick_stop_option as u16), 2),
        w(od::PRODUCER_HEARTBEAT, 0, u32::from(node.heartbeat_ms), 2),
        Step::Check {
            index: od::MODES_DISPLAY,
            sub: 0,
            mask: 0xFF,
            expect: u32::from(node.mode.code() as u8),
            what: "modes of operation display",
        },
    ]);
    s
}
