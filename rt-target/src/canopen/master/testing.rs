//! What the unit tests of the master's jobs share: descriptions, a bus on which the test
//! plays the drives, bus 0 of the shipped rig with emulated drives.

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

/// A bus on which the test is every drive: it sees what the master sent (its heartbeats
/// apart, in `heartbeats`) and queues what the master receives; it refuses the next `refuse`
/// sends.
#[derive(Default)]
pub struct Wire {
    pub sent: Vec<Frame>,
    pub heartbeats: Vec<Frame>,
    pub inbox: VecDeque<Frame>,
    pub refuse: usize,
}

impl CanBus for Wire {
    fn send(&mut self, f: &Frame) -> Result<(), BusError> {
        if self.refuse > 0 {
            self.refuse -= 1;
            return Err(BusError::TxFull);
        }
        // The shipped description's master heartbeat COB-ID, parsed once.
        static MASTER_HEARTBEAT: std::sync::OnceLock<u32> = std::sync::OnceLock::new();
        let id = *MASTER_HEARTBEAT
            .get_or_init(|| u32::from(crate::canopen::cob::HEARTBEAT + u16::from(desc().master.node_id)));
        if f.id() == id {
            self.heartbeats.push(*f);
        } else {
            self.sent.push(*f);
        }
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
