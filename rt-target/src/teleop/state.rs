//! The teleoperation state machine:
//!
//! ```text
//! disabled --enable (rising edge)--> enabling --drives on, pose known--> aligned
//! aligned --deadman pressed--> enabled (clutch inside)     enabled --deadman released--> aligned
//! any --enable off--> disabled       any --fault--> fault (latched)
//! fault --reset, deadman released--> disabled
//! ```
//!
//! "Aligned" is the slave holding where it is with the mapping anchored at both arms' poses;
//! pressing the deadman re-anchors (a clutch release to the core) and teleoperation starts
//! without a jump. Pure logic: no I/O, no time source, allocation-free.

use super::safety::{self, FaultKind};

/// Where the rig is.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TeleopState {
    /// Drives off; no torque.
    #[default]
    Disabled,
    /// Drives being booted / switched on; no torque.
    Enabling,
    /// Drives on, the slave holds, the master is free; waiting for the deadman.
    Aligned,
    /// The slave follows the master (the clutch suspends that inside this state).
    Enabled,
    /// Safe stop after a fault, latched until an explicit reset.
    Fault,
}

impl TeleopState {
    /// The name used in telemetry and logs.
    pub fn name(self) -> &'static str {
        match self {
            TeleopState::Disabled => "disabled",
            TeleopState::Enabling => "enabling",
            TeleopState::Aligned => "aligned",
            TeleopState::Enabled => "enabled",
            TeleopState::Fault => "fault",
        }
    }

    /// 0 disabled, 1 enabling, 2 aligned, 3 enabled, 4 fault.
    pub fn code(self) -> u8 {
        self as u8
    }
}

/// What the state machine looks at in one cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StateInputs {
    /// The enable switch.
    pub enable: bool,
    /// The deadman.
    pub deadman: bool,
    /// An explicit fault reset was asked for this cycle.
    pub reset: bool,
    /// Every drive is enabled and its feedback fresh, finite and within limits.
    pub drives_ready: bool,
    /// A fault detected this cycle.
    pub fault: Option<safety::Fault>,
}

/// The state machine.
#[derive(Clone, Copy, Debug, Default)]
pub struct StateMachine {
    state: TeleopState,
    since_cycle: u64,
    ready_cycles: u32,
    enable_seen_low: bool,
    deadman_seen_low: bool,
    fault: Option<safety::Fault>,
}

impl StateMachine {
    /// Disabled, as if the enable switch had been off before (so an enable that is on from the
    /// first cycle counts as a press).
    pub fn new() -> StateMachine {
        StateMachine { enable_seen_low: true, ..StateMachine::default() }
    }

    /// The state.
    pub fn state(&self) -> TeleopState {
        self.state
    }

    /// The latched fault, while in [`TeleopState::Fault`].
    pub fn fault(&self) -> Option<safety::Fault> {
        self.fault
    }

    /// Cycle at which the current state was entered.
    pub fn since_cycle(&self) -> u64 {
        self.since_cycle
    }

    /// One cycle. `align_cycles`: cycles of `drives_ready` before "aligned";
    /// `enable_timeout_cycles`: the longest "enabling". Returns the new state if it changed.
    pub fn step(
        &mut self,
        cycle: u64,
        i: &StateInputs,
        align_cycles: u32,
        enable_timeout_cycles: u64,
    ) -> Option<TeleopState> {
        use TeleopState::*;
        let from = self.state;
        let enable_edge = i.enable && self.enable_seen_low;
        let deadman_edge = i.deadman && self.deadman_seen_low;
        self.enable_seen_low = !i.enable;
        self.deadman_seen_low |= !i.deadman;
        let next = match (from, i.fault) {
            (Fault, _) => (i.reset && !i.deadman).then_some(Disabled),
            (_, Some(f)) => {
                self.fault = Some(f);
                Some(Fault)
            }
            (_, None) if !i.enable && from != Disabled => Some(Disabled),
            (Disabled, None) => enable_edge.then_some(Enabling),
            (Enabling, None) => {
                self.ready_cycles = if i.drives_ready { self.ready_cycles + 1 } else { 0 };
                if self.ready_cycles >= align_cycles {
                    Some(Aligned)
                } else if cycle - self.since_cycle > enable_timeout_cycles {
                    self.fault = Some(safety::Fault::new(FaultKind::EnableTimeout, cycle));
                    Some(Fault)
                } else {
                    None
                }
            }
            (Aligned, None) => deadman_edge.then_some(Enabled),
            (Enabled, None) => (!i.deadman).then_some(Aligned),
        };
        let next = next.filter(|&n| n != from)?;
        if next == Disabled {
            self.fault = None;
        }
        if next == Aligned {
            // The deadman must be pressed anew once aligned: one held since before does not
            // start teleoperation.
            self.deadman_seen_low = !i.deadman;
        }
        self.ready_cycles = 0;
        self.state = next;
        self.since_cycle = cycle;
        Some(next)
    }
}
