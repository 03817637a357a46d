//! The CANopen master of one bus, one module per job:
//!
//! - [`node`]: each node's configuration from the bus description (PDO layouts, the SDO
//!   script) and the parts of it that the other jobs own;
//! - [`boot`]: the boot sequencer (NMT reset, SDO configuration, NMT start, the drives to
//!   "operation enabled"), driven over cycles by [`CanopenMaster::poll_boot`];
//! - [`cyclic`]: the cyclic exchange: received frames dispatched to the job they belong to,
//!   [`CanopenMaster::read`] (TPDOs → SI feedback), [`CanopenMaster::write`] (RPDOs, then
//!   SYNC) and the intents (enable, quick stop, disable, fault reset);
//! - [`health`]: heartbeats, NMT states, EMCYs, the counters, [`CanopenMaster::health`];
//! - [`heartbeat`]: the master's own heartbeat, which the drives watch.
//!
//! The wrist force/torque sensor, when the description puts it on the bus, is one more node
//! after the drives: booted, configured and watched as they are, its TPDOs decoded by its
//! profile into [`Feedback::wrench`].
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
pub mod heartbeat;
pub mod node;

pub use super::profile::Intent;
pub use boot::BootProgress;
pub use cyclic::{AxisCommand, AxisFeedback, Commands, Feedback, WrenchFeedback};

use super::cob;
use crate::bus::description::{Arm, BusDescription, DescriptionError, Timeouts};
use crate::bus::load::{bus_load, LoadError};
use node::{BusParams, Node};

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
    /// The drives (`axes` of them, in the description's order), then the sensor if any.
    nodes: Vec<Node>,
    axes: usize,
    by_id: [u8; 128],
    sequencer: boot::Sequencer,
    /// SYNCs sent.
    cycle: u64,
    counters: health::Counters,
    heartbeat: heartbeat::Producer,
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
        let load = bus_load(desc, bus);
        if load.load > desc.load_limit {
            return Err(ConfigError::Load(LoadError { limit: desc.load_limit, loads: vec![load] }));
        }
        let cycle_us = desc.cycle_us();
        let params = BusParams {
            sdo_timeout_us: u64::from(desc.timeouts.sdo_ms) * 1000,
            max_bytes: if cfg.is_fd() { 64 } else { 8 },
            sync_cob: cob::SYNC,
            cycle_us: cycle_us as u32,
            master: desc.master,
        };
        let mut nodes: Vec<Node> = cfg.nodes.iter().map(|n| Node::new(n, &params)).collect();
        nodes.extend(cfg.ft_sensor.iter().map(|s| Node::sensor(s, &params)));
        let mut by_id = [NO_NODE; 128];
        for (i, n) in nodes.iter().enumerate() {
            by_id[usize::from(n.setup.id)] = i as u8;
        }
        Ok(CanopenMaster {
            name: cfg.name.clone(),
            fd: cfg.is_fd(),
            brs: cfg.brs(),
            cycle_us,
            timeouts: desc.timeouts,
            axes: cfg.nodes.len(),
            nodes,
            by_id,
            sequencer: boot::Sequencer::default(),
            cycle: 0,
            counters: health::Counters::default(),
            heartbeat: heartbeat::Producer::new(desc.master.node_id, desc.master.heartbeat_us()),
        })
    }

    /// The bus name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of axes (drives) on this bus.
    pub fn len(&self) -> usize {
        self.axes
    }

    /// True for a bus without axes (one that carries only the wrist sensor).
    pub fn is_empty(&self) -> bool {
        self.axes == 0
    }

    /// True when the wrist sensor is on this bus.
    pub fn has_ft_sensor(&self) -> bool {
        self.nodes.len() > self.axes
    }

    /// The index in [`Commands::axes`] / [`Feedback::axes`] of the axis driving `joint` of
    /// `arm`, if it is on this bus.
    pub fn axis_index(&self, arm: Arm, joint: u8) -> Option<usize> {
        self.nodes[..self.axes].iter().position(|n| n.setup.arm == arm && n.setup.joint == joint)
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

/// What the unit tests of the jobs share.
#[cfg(test)]
pub(crate) mod testing;
