//! Several emulated drives behind one bus endpoint, like drives daisy-chained on one cable,
//! and the wrist sensor when the bus has it.

use super::axis::{Axis, InertiaAxis};
use super::drive::DriveEmulator;
use super::ft_sensor::FtSensorEmulator;
use crate::bus::description::BusConfig;
use crate::bus::CanBus;

/// The drives of one bus, polled together.
pub struct DriveRack<A: Axis> {
    drives: Vec<DriveEmulator<A>>,
    ft_sensor: Option<FtSensorEmulator>,
    bus_errors: u64,
}

impl DriveRack<InertiaAxis> {
    /// Built-in inertia axes for every node of `bus`, from each node's `sim` parameters, and
    /// its wrist sensor (unloaded until told).
    pub fn simulated(bus: &BusConfig) -> Result<DriveRack<InertiaAxis>, String> {
        let mut drives = Vec::with_capacity(bus.nodes.len());
        for n in &bus.nodes {
            let sim = n
                .sim
                .ok_or_else(|| format!("bus `{}`, node {}: no `sim` parameters to emulate it", bus.name, n.node_id))?;
            drives.push(DriveEmulator::new(n, bus, InertiaAxis::new(sim), &sim));
        }
        Ok(DriveRack::new(drives).with_ft_sensor(FtSensorEmulator::emulating(bus)?))
    }
}

impl<A: Axis> DriveRack<A> {
    /// A rack of these drives.
    pub fn new(drives: Vec<DriveEmulator<A>>) -> DriveRack<A> {
        DriveRack { drives, ft_sensor: None, bus_errors: 0 }
    }

    /// With the wrist sensor `s` on the same cable.
    pub fn with_ft_sensor(mut self, s: Option<FtSensorEmulator>) -> DriveRack<A> {
        self.ft_sensor = s;
        self
    }

    /// Serves every received frame to every drive, then runs their timed duties. Call it at
    /// least once per SYNC period; it does not block or allocate.
    pub fn poll<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) {
        loop {
            match bus.recv() {
                Ok(Some(f)) => {
                    for d in &mut self.drives {
                        d.handle(&f, bus, now_us);
                    }
                    if let Some(s) = &mut self.ft_sensor {
                        s.handle(&f, bus, now_us);
                    }
                }
                Ok(None) => break,
                Err(_) => {
                    self.bus_errors += 1;
                    break;
                }
            }
        }
        for d in &mut self.drives {
            d.poll(bus, now_us);
        }
        if let Some(s) = &mut self.ft_sensor {
            s.poll(bus, now_us);
        }
    }

    /// The wrist sensor, when on this bus.
    pub fn ft_sensor(&self) -> Option<&FtSensorEmulator> {
        self.ft_sensor.as_ref()
    }

    /// The wrist sensor, mutably (its load, faults).
    pub fn ft_sensor_mut(&mut self) -> Option<&mut FtSensorEmulator> {
        self.ft_sensor.as_mut()
    }

    /// The drives.
    pub fn drives(&self) -> &[DriveEmulator<A>] {
        &self.drives
    }

    /// The drives, mutably (fault injection, plant coupling).
    pub fn drives_mut(&mut self) -> &mut [DriveEmulator<A>] {
        &mut self.drives
    }

    /// The drive at `node`.
    pub fn drive_mut(&mut self, node: u8) -> Option<&mut DriveEmulator<A>> {
        self.drives.iter_mut().find(|d| d.node() == node)
    }

    /// Receive errors seen.
    pub fn bus_errors(&self) -> u64 {
        self.bus_errors
    }
}
