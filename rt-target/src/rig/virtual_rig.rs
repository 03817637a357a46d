//! The drive side of the virtual rig: per bus a rack of emulated drives whose axes are joints
//! of the two arm plants; stepped once per cycle (as a [`Peer`] of the master's hardware in one
//! process, or on its own in `teleop-rt emulate`); the wrist sensor, when the description has
//! one, measures the slave plant's wrist wrench.

use super::plant::{ArmLink, ArmPlant, PlantAxis};
use crate::bus::description::{Arm, BusDescription};
use crate::bus::CanBus;
use crate::emulator::{DriveEmulator, DriveRack, FtSensorEmulator};
use crate::hw::canopen::Peer;

/// Emulated drives on every bus of a description, moving two arm plants.
pub struct VirtualRig<B> {
    racks: Vec<(DriveRack<PlantAxis>, B)>,
    master: ArmLink<Box<dyn ArmPlant>>,
    slave: ArmLink<Box<dyn ArmPlant>>,
}

impl<B: CanBus> VirtualRig<B> {
    /// Drives for every node of `desc` on `buses` (in the description's order), their axes
    /// being the joints of `master` and `slave`.
    pub fn new(
        desc: &BusDescription,
        buses: Vec<B>,
        master: Box<dyn ArmPlant>,
        slave: Box<dyn ArmPlant>,
    ) -> Result<VirtualRig<B>, String> {
        if buses.len() != desc.buses.len() {
            return Err(format!("{} buses given for a description of {}", buses.len(), desc.buses.len()));
        }
        let dt = 1.0 / desc.cycle_hz;
        let (master, slave) = (ArmLink::new(master, dt), ArmLink::new(slave, dt));
        let mut racks = Vec::with_capacity(buses.len());
        for (cfg, bus) in desc.buses.iter().zip(buses) {
            let mut drives = Vec::with_capacity(cfg.nodes.len());
            for n in &cfg.nodes {
                let sim = n.sim.ok_or_else(|| format!("node {}: no `sim` parameters to emulate it", n.node_id))?;
                let link = if n.arm == Arm::Master { &master } else { &slave };
                drives.push(DriveEmulator::new(n, cfg, link.axis(n.joint, &sim), &sim));
            }
            racks.push((DriveRack::new(drives).with_ft_sensor(FtSensorEmulator::emulating(cfg)?), bus));
        }
        Ok(VirtualRig { racks, master, slave })
    }

    /// Serves every bus once, then steps the plants whose drives all took their SYNC.
    pub fn poll(&mut self, now_us: u64) {
        for (rack, bus) in &mut self.racks {
            rack.poll(bus, now_us);
        }
        self.master.service();
        let stepped = self.slave.service();
        // The sensor measures the slave as it is after its step (as the drives' positions are).
        if stepped && self.ft_sensor().is_some() {
            if let (Some(w), Some(s)) = (self.slave.wrist_wrench(), self.ft_sensor_mut()) {
                s.set_load(w);
            }
        }
    }

    /// The emulated wrist sensor, if the description has one.
    pub fn ft_sensor(&self) -> Option<&FtSensorEmulator> {
        self.racks.iter().find_map(|(r, _)| r.ft_sensor())
    }

    /// The emulated wrist sensor, mutably (a push on the tool, silence).
    pub fn ft_sensor_mut(&mut self) -> Option<&mut FtSensorEmulator> {
        self.racks.iter_mut().find_map(|(r, _)| r.ft_sensor_mut())
    }

    /// The master arm's plant and link.
    pub fn master(&self) -> &ArmLink<Box<dyn ArmPlant>> {
        &self.master
    }

    /// The slave arm's plant and link.
    pub fn slave(&self) -> &ArmLink<Box<dyn ArmPlant>> {
        &self.slave
    }

    /// The emulated drive of `node`, to inject a drive fault.
    pub fn drive_mut(&mut self, node: u8) -> Option<&mut DriveEmulator<PlantAxis>> {
        self.racks.iter_mut().find_map(|(r, _)| r.drive_mut(node))
    }

    /// The bus of rack `i` (for fault injection on the drives' side).
    pub fn bus_mut(&mut self, i: usize) -> Option<&mut B> {
        self.racks.get_mut(i).map(|(_, b)| b)
    }
}

impl<B: CanBus + Send> Peer for VirtualRig<B> {
    fn step(&mut self, now_us: u64) {
        self.poll(now_us);
    }
    fn ft_sensor_mut(&mut self) -> Option<&mut FtSensorEmulator> {
        VirtualRig::ft_sensor_mut(self)
    }
}
