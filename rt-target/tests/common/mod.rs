//! A simulated rig for the integration tests: per bus an in-process bus, a master endpoint and
//! a rack of emulated drives on a second endpoint, all stepped in one thread on a simulated clock.
#![allow(dead_code)]

use rt_target::bus::description::BusDescription;
use rt_target::bus::inproc::{InprocBus, InprocEndpoint};
use rt_target::canopen::{BootError, CanopenMaster, Commands, Feedback};
use rt_target::emulator::{DriveRack, InertiaAxis};

pub struct SimBus {
    pub bus: InprocBus,
    pub master_ep: InprocEndpoint,
    pub rack_ep: InprocEndpoint,
    pub master: CanopenMaster,
    pub rack: DriveRack<InertiaAxis>,
    pub feedback: Feedback,
    pub commands: Commands,
}

pub struct SimRig {
    pub desc: BusDescription,
    pub buses: Vec<SimBus>,
    pub now_us: u64,
    pub cycle_us: u64,
}

impl SimRig {
    pub fn new(desc: BusDescription) -> SimRig {
        let buses = (0..desc.buses.len())
            .map(|i| {
                let bus = InprocBus::new(1024);
                SimBus {
                    master_ep: bus.endpoint(),
                    rack_ep: bus.endpoint(),
                    bus,
                    master: CanopenMaster::new(&desc, i).expect("description accepted"),
                    rack: DriveRack::simulated(&desc.buses[i]).expect("sim parameters"),
                    feedback: Feedback::default(),
                    commands: Commands::default(),
                }
            })
            .collect();
        let cycle_us = desc.cycle_us();
        SimRig { desc, buses, now_us: 0, cycle_us }
    }

    pub fn default_rig() -> SimRig {
        SimRig::new(BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap())
    }

    /// Boots every bus side by side, as the loop does (each bus's master keeps its heartbeat
    /// going, which its drives watch); the drives are polled once per simulated cycle.
    pub fn boot(&mut self) -> Result<(), BootError> {
        use rt_target::canopen::BootProgress;
        let mut ready = vec![false; self.buses.len()];
        for b in &mut self.buses {
            b.master.poll_boot(&mut b.master_ep, self.now_us)?;
        }
        while !ready.iter().all(|&r| r) {
            for b in &mut self.buses {
                b.rack.poll(&mut b.rack_ep, self.now_us);
            }
            self.now_us += self.cycle_us;
            for (b, ready) in self.buses.iter_mut().zip(&mut ready) {
                if !*ready {
                    *ready = b.master.poll_boot(&mut b.master_ep, self.now_us)? == BootProgress::Ready;
                } else {
                    b.master.keep_alive(&mut b.master_ep, self.now_us);
                }
            }
        }
        Ok(())
    }

    /// One control cycle on every bus: read, commands from `control`, write, drives answer.
    pub fn cycle(&mut self, mut control: impl FnMut(usize, &Feedback, &mut Commands)) {
        let now = self.now_us;
        for (i, b) in self.buses.iter_mut().enumerate() {
            b.master.read(&mut b.master_ep, now, &mut b.feedback);
            control(i, &b.feedback, &mut b.commands);
            b.master.write(&mut b.master_ep, &b.commands).expect("write");
            b.rack.poll(&mut b.rack_ep, now);
        }
        self.now_us += self.cycle_us;
    }
}
