//! An emulated node's NMT announcements (the drives' and the wrist sensor's alike): its
//! boot-up message once after power-on or a reset, then its heartbeat every producer period.

use crate::bus::Frame;
use crate::canopen::nmt::{self, NmtState};

/// When a node last announced itself, and whether its boot-up is still owed.
#[derive(Clone, Copy, Debug)]
pub struct Heartbeat {
    booting: bool,
    last_us: u64,
}

impl Heartbeat {
    /// Powered on: the boot-up is owed.
    pub fn new() -> Self {
        Heartbeat { booting: true, last_us: 0 }
    }

    /// Reset at `now_us`: the boot-up is owed again.
    pub fn restart(&mut self, now_us: u64) {
        (self.booting, self.last_us) = (true, now_us);
    }

    /// Whether the boot-up is still owed (the node answers nothing until it is sent).
    pub fn booting(&self) -> bool {
        self.booting
    }

    /// The frame node `node` sends at `now_us`, in state `state`, with producer period
    /// `period_ms` (0: no heartbeat): its boot-up if owed (after which it is pre-operational:
    /// `state` is set so), else its heartbeat once the period has passed.
    pub fn poll(&mut self, node: u8, state: &mut NmtState, period_ms: u16, now_us: u64) -> Option<Frame> {
        if self.booting {
            (self.booting, self.last_us) = (false, now_us);
            *state = NmtState::PreOperational;
            return Some(nmt::heartbeat_frame(node, NmtState::BootUp));
        }
        let period = u64::from(period_ms) * 1000;
        if period > 0 && now_us.saturating_sub(self.last_us) >= period {
            self.last_us = now_us;
            return Some(nmt::heartbeat_frame(node, *state));
        }
        None
    }
}

impl Default for Heartbeat {
    fn default() -> Self {
        Self::new()
    }
}
