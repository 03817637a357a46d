//! The CANopen master of one bus, one module per job:
//!
//! - [`node`]: each node's configuration from the bus description (PDO layouts, the SDO
//!   script) and the parts of it that the other jobs own;
//! - [`boot`]: the boot sequencer (NMT reset, SDO configuration, NMT start, the drives to
//!   "operation enabled"), driven over cycles by [`CanopenMaster::poll_boot`];
//! - [`cyclic`]: the cyclic exchange: received frames dispatched to the job they belong to,
//!   [`CanopenMaster::read`] (TPDOs → SI feedback), [`CanopenMaster::write`] (RPDOs, then
//!   SYNC) and the intents (enable, quick stop, disable, fault reset);
//! - [`health`]: heartbeats, NMT states, EMCYs, the counters, [`CanopenMaster::health`].
//!
//! What the objects in the PDOs mean (CiA 402 today) is each node's drive profile,
//! [`super::profile`].
//!
//! Everything after [`CanopenMaster::new`] works in fixed-size state: `read`, `write`,
//! `poll_boot` and `health` never allocate, block or log. Time is passed in (`now_us`, a
//! monotonic clock in µs), so the same code runs against a real clock or a simulated one.

pub mod boot;
pub mod cyclic;
pub mod health;
pub mod node;

pub use super::profile::Intent;
pub use boot::BootProgress;
pub use cyclic::{AxisCommand, AxisFeedback, Commands, Feedback};

use super::cob;
use crate::bus::description::{Arm, BusDescription, DescriptionError, Timeouts};
use crate::bus::load::{bus_load, LoadError};
use node::Node;

/// A description that the master refuses.
#[derive(Clone, Debug, PartialEq)]
pub enum ConfigError {
    /// Invalid description.
    Description(DescriptionError),
    /// Bus load above the limit.
    Load(LoadError),
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ConfigError::Description(e) => e.fmt(f),
            ConfigError::Load(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ConfigError {}

/// The CANopen master of one bus.
pub struct CanopenMaster {
    name: String,
    fd: bool,
    brs: bool,
    cycle_us: u64,
    timeouts: Timeouts,
    nodes: Vec<Node>,
    by_id: [u8; 128],
    sequencer: boot::Sequencer,
    /// SYNCs sent.
    cycle: u64,
    counters: health::Counters,
}

/// `by_id` of an id that is no node of this bus.
const NO_NODE: u8 = u8::MAX;

impl CanopenMaster {
    /// The master of bus `bus` of `desc`; refuses an invalid description or a bus above the
    /// load limit. This is the only call that allocates.
    pub fn new(desc: &BusDescription, bus: usize) -> Result<CanopenMaster, ConfigError> {
        desc.validate().map_err(ConfigError::Description)?;
        let cfg = desc
            .buses
            .get(bus)
            .ok_or_else(|| ConfigError::Description(DescriptionError(format!("no bus number {bus}"))))?;
        let load = bus_load(cfg, desc.cycle_hz);
        if load.load > desc.load_limit {
            return Err(ConfigError::Load(LoadError { limit: desc.load_limit, loads: vec![load] }));
        }
        let cycle_us = desc.cycle_us();
        let max_bytes = if cfg.is_fd() { 64 } else { 8 };
        let sdo_timeout_us = u64::from(desc.timeouts.sdo_ms) * 1000;
        let mut by_id = [NO_NODE; 128];
        let mut nodes = Vec::with_capacity(cfg.nodes.len());
        for (i, n) in cfg.nodes.iter().enumerate() {
            by_id[usize::from(n.node_id)] = i as u8;
            nodes.push(Node::new(n, sdo_timeout_us, max_bytes, cob::SYNC, cycle_us as u32));
        }
        Ok(CanopenMaster {
            name: cfg.name.clone(),
            fd: cfg.is_fd(),
            brs: cfg.brs(),
            cycle_us,
            timeouts: desc.timeouts,
            nodes,
            by_id,
            sequencer: boot::Sequencer::default(),
            cycle: 0,
            counters: health::Counters::default(),
        })
    }

    /// The bus name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of axes on this bus.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True for a bus without axes (never, after validation).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The index in [`Commands::axes`] / [`Feedback::axes`] of the axis driving `joint` of
    /// `arm`, if it is on this bus.
    pub fn axis_index(&self, arm: Arm, joint: u8) -> Option<usize> {
        self.nodes.iter().position(|n| n.setup.arm == arm && n.setup.joint == joint)
    }

    /// True once every drive reached "operation enabled" at boot.
    pub fn is_running(&self) -> bool {
        self.sequencer.is_running()
    }

    /// SYNC cycles sent so far.
    pub fn cycles(&self) -> u64 {
        self.cycle
    }

    fn node_of(&mut self, id: u8) -> Option<&mut Node> {
        let i = self.by_id[usize::from(id & 0x7F)];
        if i == NO_NODE {
            None
        } else {
            self.nodes.get_mut(usize::from(i))
        }
    }
}

/// What the unit tests of the jobs share: descriptions, a bus the test plays the drives on,
/// a booted master with emulated drives.
#[cfg(test)]
pub(crate) mod testing {
    use std::collections::VecDeque;

    use super::CanopenMaster;
    use crate::bus::description::BusDescription;
    use crate::bus::inproc::{InprocBus, InprocEndpoint};
    use crate::bus::{BusError, BusStatus, CanBus, Frame};
    use crate::emulator::{DriveRack, InertiaAxis};

    /// The shipped description (its bus 0: nodes 1, 2, 3 of the master arm, classic CAN).
    pub fn desc() -> BusDescription {
        BusDescription::from_json(crate::DEFAULT_BUS_JSON).unwrap()
    }

    /// A bus on which the test is every drive: it sees what the master sent and queues what the
    /// master receives; it refuses the next `refuse` sends.
    #[derive(Default)]
    pub struct Wire {
        pub sent: Vec<Frame>,
        pub inbox: VecDeque<Frame>,
        pub refuse: usize,
    }

    impl CanBus for Wire {
        fn send(&mut self, f: &Frame) -> Result<(), BusError> {
            if self.refuse > 0 {
                self.refuse -= 1;
                return Err(BusError::TxFull);
            }
            self.sent.push(*f);
            Ok(())
        }
        fn recv(&mut self) -> Result<Option<Frame>, BusError> {
            Ok(self.inbox.pop_front())
        }
        fn status(&self) -> BusStatus {
            BusStatus::default()
        }
    }

    /// Bus 0 of the shipped description with emulated drives, and a third endpoint for the test
    /// to put its own frames on the bus.
    pub struct Rig {
        pub bus: InprocBus,
        pub ep: InprocEndpoint,
        pub rack_ep: InprocEndpoint,
        pub test_ep: InprocEndpoint,
        pub rack: DriveRack<InertiaAxis>,
        pub master: CanopenMaster,
        pub now_us: u64,
        pub cycle_us: u64,
    }

    impl Rig {
        /// Not booted yet.
        pub fn new() -> Rig {
            let desc = desc();
            let bus = InprocBus::new(1024);
            Rig {
                ep: bus.endpoint(),
                rack_ep: bus.endpoint(),
                test_ep: bus.endpoint(),
                bus,
                rack: DriveRack::simulated(&desc.buses[0]).unwrap(),
                master: CanopenMaster::new(&desc, 0).unwrap(),
                now_us: 0,
                cycle_us: desc.cycle_us(),
            }
        }

        /// Booted to "operation enabled".
        pub fn booted() -> Rig {
            let mut r = Rig::new();
            while r.poll_boot().expect("boot") != super::BootProgress::Ready {
                assert!(r.now_us < 5_000_000, "boot ends");
            }
            r
        }

        /// One boot step: the drives answer, the clock moves a cycle, the master polls.
        pub fn poll_boot(&mut self) -> Result<super::BootProgress, crate::canopen::BootError> {
            self.rack.poll(&mut self.rack_ep, self.now_us);
            self.now_us += self.cycle_us;
            self.master.poll_boot(&mut self.ep, self.now_us)
        }

        /// One cycle: read, write zero commands, the drives answer, the clock moves.
        pub fn cycle(&mut self, feedback: &mut super::Feedback) {
            self.master.read(&mut self.ep, self.now_us, feedback);
            self.master.write(&mut self.ep, &super::Commands::default()).unwrap();
            self.rack.poll(&mut self.rack_ep, self.now_us);
            self.now_us += self.cycle_us;
        }
    }
}
