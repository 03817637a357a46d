//! The master's own heartbeat: produced on its bus every period of the description's
//! `master.heartbeat_ms`, from the first boot step on, whatever the loop does with SYNC. Every
//! drive consumes it (0x1016, configured at boot) and leaves "operation enabled" when it stops
//! (0x6007): the drives' way of noticing a master that died.

use super::CanopenMaster;
use crate::bus::CanBus;
use crate::canopen::nmt::{self, NmtState};

/// When the master's heartbeat is next due.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Producer {
    node: u8,
    period_us: u64,
    next_us: Option<u64>,
}

impl Producer {
    /// The heartbeat of master node `node` every `period_us`.
    pub fn new(node: u8, period_us: u64) -> Producer {
        Producer { node, period_us, next_us: None }
    }

    /// Whether one is due at `now_us`; if so, the next is one period later (or, after a stall
    /// of more than a period, one period after now: no burst of late heartbeats).
    fn due(&mut self, now_us: u64) -> bool {
        match self.next_us {
            Some(t) if now_us < t => false,
            Some(t) => {
                let next = t + self.period_us;
                self.next_us = Some(if next <= now_us { now_us + self.period_us } else { next });
                true
            }
            None => {
                self.next_us = Some(now_us + self.period_us);
                true
            }
        }
    }
}

impl CanopenMaster {
    /// A cycle of a bus that waits (booted, while another bus boots): what came is taken, the
    /// heartbeat goes on, no SYNC is sent. Without it the drives of the first bus up would take
    /// the wait for a dead master.
    pub fn keep_alive<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) {
        self.drain(bus, now_us);
        self.produce_heartbeat(bus, now_us);
    }

    /// Sends the master's heartbeat when it is due. The master reports itself operational:
    /// it is the bus's NMT master and SYNC producer once it runs at all.
    /// A bus without drives (the wrist sensor's own) carries none: nothing on it watches.
    pub(super) fn produce_heartbeat<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) {
        if self.axes > 0 && self.heartbeat.due(now_us) {
            // A refused frame is counted; the next period tries again.
            let _ = self.counters.send(bus, &nmt::heartbeat_frame(self.heartbeat.node, NmtState::Operational));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn due_once_per_period_and_never_in_a_burst_after_a_stall() {
        let mut p = Producer::new(127, 10_000);
        let sent: Vec<u64> = (0..=30_000).step_by(1000).filter(|&t| p.due(t)).collect();
        assert_eq!(sent, [0, 10_000, 20_000, 30_000]);
        // 55 ms without a call: one heartbeat, then the period again from there.
        let sent: Vec<u64> = (85_000..=105_000).step_by(1000).filter(|&t| p.due(t)).collect();
        assert_eq!(sent, [85_000, 95_000, 105_000]);
    }
}
