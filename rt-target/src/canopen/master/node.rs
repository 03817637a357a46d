//! A node as the master knows it: its configuration from the bus description (where it is,
//! its PDO layouts, the SDO script that configures it), and the parts of its state that each
//! job of the master owns.

use super::boot::NodeBoot;
use super::cyclic::NodePdos;
use super::health::NodeMonitor;
use crate::bus::description::{Arm, NodeConfig};
use crate::canopen::configure::{self, Step};
use crate::canopen::od::PdoObject;
use crate::canopen::pdo::{PdoLayout, MAX_PDOS};
use crate::canopen::profile::{self, DriveProfile};

/// What the description says about a node, fixed once the master is made.
pub(crate) struct NodeSetup {
    /// Node id.
    pub id: u8,
    /// The arm it drives.
    pub arm: Arm,
    /// The joint, 1..=6.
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
    /// The node of `n` on a bus whose PDOs carry up to `max_bytes`, configured for SYNC
    /// COB-ID `sync_cob` every `cycle_us`.
    pub fn new(n: &NodeConfig, sdo_timeout_us: u64, max_bytes: usize, sync_cob: u16, cycle_us: u32) -> Node {
        let layouts = |pdos: &Vec<Vec<PdoObject>>| {
            let mut l = [PdoLayout::EMPTY; MAX_PDOS];
            for (k, objs) in pdos.iter().enumerate() {
                l[k] = PdoLayout::from_objects(objs, max_bytes).expect("validated PDO sizes");
            }
            l
        };
        let profile = profile::build(n);
        let script = configure::script(n, profile.configuration(n), sync_cob, cycle_us);
        Node {
            setup: NodeSetup {
                id: n.node_id,
                arm: n.arm,
                joint: n.joint,
                heartbeat_timeout_us: u64::from(n.heartbeat_timeout_ms) * 1000,
                rpdo: layouts(&n.rpdo),
                tpdo: layouts(&n.tpdo),
                n_rpdo: n.rpdo.len(),
                n_tpdo: n.tpdo.len(),
                script,
            },
            boot: NodeBoot::new(n.node_id, sdo_timeout_us),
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
        let node = Node::new(n, 1000, 8, cob::SYNC, 1000);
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
    }
}
