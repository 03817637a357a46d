//! A node as the master knows it: its configuration from the bus description (where it is,
//! its PDO layouts, the SDO script that configures it), and the parts of its state that each
//! job of the master owns.

use super::boot::NodeBoot;
use super::cyclic::NodePdos;
use super::health::NodeMonitor;
use crate::bus::description::{Arm, FtSensorConfig, MasterNode, NodeConfig};
use crate::canopen::configure::{self, Plan, Step};
use crate::canopen::pdo::{PdoLayout, MAX_PDOS};
use crate::canopen::profile::ft_sensor::{self, FtSensorProfile};
use crate::canopen::profile::{self, DriveProfile};

/// What every node of one bus shares: its timing and frame size.
#[derive(Clone, Copy, Debug)]
pub(crate) struct BusParams {
    /// One SDO request → response, µs.
    pub sdo_timeout_us: u64,
    /// Bytes a PDO may carry (8 classic, 64 FD).
    pub max_bytes: usize,
    /// COB-ID of the SYNC.
    pub sync_cob: u16,
    /// SYNC period, µs.
    pub cycle_us: u32,
    /// The master as the drives see it (its heartbeat, what they do when it stops).
    pub master: MasterNode,
}

/// The joint of the sensor's node: none (it drives nothing).
pub(crate) const NO_JOINT: u8 = 0;

/// What the description says about a node, fixed once the master is made.
pub(crate) struct NodeSetup {
    /// Node id.
    pub id: u8,
    /// The arm it drives (the slave for the wrist sensor).
    pub arm: Arm,
    /// The joint, 1..=6 ([`NO_JOINT`] for the sensor).
    pub joint: u8,
    /// Silent after this long without a heartbeat.
    pub heartbeat_timeout_us: u64,
    rpdo: [PdoLayout; MAX_PDOS],
    tpdo: [PdoLayout; MAX_PDOS],
    n_rpdo: usize,
    n_tpdo: usize,
    /// The SDO configuration, in order.
    pub script: Vec<Step>,
}

impl NodeSetup {
    /// The RPDOs the node has, in order.
    pub fn rpdos(&self) -> &[PdoLayout] {
        &self.rpdo[..self.n_rpdo]
    }

    /// TPDO `k` (0-based), if the node has it.
    pub fn tpdo(&self, k: usize) -> Option<&PdoLayout> {
        self.tpdo[..self.n_tpdo].get(k)
    }
}

/// One node: its setup, and the state of each job.
pub(crate) struct Node {
    /// From the description.
    pub setup: NodeSetup,
    /// Boot progress.
    pub boot: NodeBoot,
    /// Cyclic PDO state.
    pub pdos: NodePdos,
    /// Heartbeat, NMT, EMCY and frame counters.
    pub monitor: NodeMonitor,
    /// The drive profile (with the drive's application state).
    pub profile: Box<dyn DriveProfile>,
}

impl Node {
    /// The drive of `n` on a bus of `bus`.
    pub fn new(n: &NodeConfig, bus: &BusParams) -> Node {
        let plan = Plan { master: Some(bus.master), ..Plan::of_drive(n) };
        Node::of(plan, n.arm, n.joint, n.heartbeat_timeout_ms, profile::build(n), bus)
    }

    /// The wrist sensor of `s` on a bus of `bus`.
    pub fn sensor(s: &FtSensorConfig, bus: &BusParams) -> Node {
        let plan = Plan {
            node_id: s.node_id,
            rpdo: Vec::new(),
            tpdo: ft_sensor::TPDOS.to_vec(),
            heartbeat_ms: s.heartbeat_ms,
            // The sensor moves nothing: it streams on whether the master lives or not.
            master: None,
        };
        Node::of(plan, Arm::Slave, NO_JOINT, s.heartbeat_timeout_ms, Box::new(FtSensorProfile::new(s)), bus)
    }

    fn of(
        plan: Plan,
        arm: Arm,
        joint: u8,
        heartbeat_timeout_ms: u16,
        mut profile: Box<dyn DriveProfile>,
        bus: &BusParams,
    ) -> Node {
        let layouts = |pdos: &[&[crate::canopen::od::PdoObject]]| {
            let mut l = [PdoLayout::EMPTY; MAX_PDOS];
            for (k, objs) in pdos.iter().enumerate() {
                l[k] = PdoLayout::from_objects(objs, bus.max_bytes).expect("validated PDO sizes");
            }
            l
        };
        let context = profile::BusContext { cycle_us: bus.cycle_us, master: bus.master };
        let script = configure::script(&plan, profile.configuration(&context), bus.sync_cob);
        Node {
            setup: NodeSetup {
                id: plan.node_id,
                arm,
                joint,
                heartbeat_timeout_us: u64::from(heartbeat_timeout_ms) * 1000,
                rpdo: layouts(&plan.rpdo),
                tpdo: layouts(&plan.tpdo),
                n_rpdo: plan.rpdo.len(),
                n_tpdo: plan.tpdo.len(),
                script,
            },
            boot: NodeBoot::new(plan.node_id, bus.sdo_timeout_us),
            pdos: NodePdos::default(),
            monitor: NodeMonitor::default(),
            profile,
        }
    }

    /// A new boot: every job forgets what it knew of the drive.
    pub fn restart(&mut self) {
        self.boot.restart();
        self.pdos.restart();
        self.monitor.restart();
        self.profile.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::canopen::cob;

    #[test]
    fn the_setup_follows_the_description() {
        let desc = super::super::testing::desc();
        let n = &desc.buses[0].nodes[0];
        let bus =
            BusParams { sdo_timeout_us: 1000, max_bytes: 8, sync_cob: cob::SYNC, cycle_us: 1000, master: desc.master };
        let node = Node::new(n, &bus);
        assert_eq!((node.setup.id, node.setup.arm, node.setup.joint), (n.node_id, n.arm, n.joint));
        assert_eq!(node.setup.heartbeat_timeout_us, u64::from(n.heartbeat_timeout_ms) * 1000);
        assert_eq!(node.setup.rpdos().len(), n.rpdo.len());
        for (k, objs) in n.tpdo.iter().enumerate() {
            assert_eq!(node.setup.tpdo(k).unwrap().objects(), &objs[..]);
        }
        assert!(node.setup.tpdo(n.tpdo.len()).is_none(), "no TPDO beyond those described");
        // The script: the profile's identity checks first, its read-back last, and every PDO
        // of the node mapped in between (CiA 301: count 0, entries, count).
        let s = &node.setup.script;
        assert!(matches!(s[0], Step::Check { index: 0x1000, expect: 402, .. }), "{:?}", s[0]);
        assert!(matches!(s[s.len() - 1], Step::Check { index: 0x6061, .. }));
        let entries = |map: u16| {
            s.iter().filter(|st| matches!(st, Step::Write { index, sub, .. } if *index == map && *sub > 0)).count()
        };
        assert_eq!(entries(0x1600), n.rpdo[0].len());
        assert_eq!(entries(0x1A00), n.tpdo[0].len());
        // Every TPDO COB-ID says "no RTR" (bit 30); an RPDO's leaves the reserved bit 0.
        let cob_ids = |comm: u16| -> Vec<u32> {
            s.iter()
                .filter_map(|st| match st {
                    Step::Write { index, sub: 1, value, .. } if (comm..comm + 4).contains(index) => Some(*value),
                    _ => None,
                })
                .collect()
        };
        assert!(cob_ids(0x1800).len() >= 4 && cob_ids(0x1800).iter().all(|v| v & 1 << 30 != 0));
        assert!(cob_ids(0x1400).len() >= 4 && cob_ids(0x1400).iter().all(|v| v & 1 << 30 == 0));
    }
}
