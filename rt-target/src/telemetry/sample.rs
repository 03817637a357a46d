//! The values the loop pushes: a sample of the rig's state, one timing record per cycle, and
//! events (state changes, faults, injections). All `Copy`, no heap.

use crate::teleop::{Fault, Injection, TeleopState};
use teleop_core::{TickInputs, TickOutputs};

/// The rig's state in one cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// Loop cycle.
    pub cycle: u64,
    /// Time since the start, ns.
    pub t_ns: u64,
    /// Wall clock, ns since the Unix epoch.
    pub wall_ns: u64,
    /// Teleoperation state.
    pub state: TeleopState,
    /// Operator switches.
    pub enable: bool,
    /// Deadman.
    pub deadman: bool,
    /// Clutch.
    pub clutch: bool,
    /// The latched fault.
    pub fault: Option<Fault>,
    /// The controller core's inputs this cycle: the joints read, their filtered rates, the
    /// enable and clutch the state gave it, the wrist sensor.
    pub inputs: TickInputs,
    /// Slave torques commanded (the core's, through the safety layer).
    pub slave_tau: [f64; 6],
    /// Master torques commanded (likewise).
    pub master_tau: [f64; 6],
    /// The controller core's outputs this cycle (mode, status, poses, errors, wall; its
    /// torques before the safety layer).
    pub out: TickOutputs,
    /// This cycle's wake-up latency, ns.
    pub latency_ns: u64,
    /// Deadlines missed so far.
    pub misses: u64,
    /// Deadlines missed in a row.
    pub consecutive_misses: u32,
    /// Malformed PDOs dropped, all buses.
    pub malformed_pdos: u64,
    /// Frames the masters could not send.
    pub send_failures: u64,
}

/// Timing of one cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct TimingSample {
    /// Wake-up latency, ns.
    pub latency_ns: u32,
    /// Wake-up to wake-up, ns (0 for the first cycle).
    pub period_ns: u32,
    /// Work time, ns.
    pub work_ns: u32,
    /// A deadline was missed after this cycle.
    pub missed: bool,
}

/// What happened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum EventKind {
    /// The state changed.
    State {
        /// From.
        from: TeleopState,
        /// To.
        to: TeleopState,
    },
    /// A fault was latched; the safe stop was commanded in the same cycle.
    Fault(Fault),
    /// A fault was injected.
    Injected(Injection),
    /// An explicit fault reset.
    Reset,
    /// The position gain changed.
    Gain(f64),
    /// The virtual fixtures were replaced: this many in force.
    Walls(usize),
    /// A command was refused (`'static` reason).
    Refused(&'static str),
    /// The run ends (Ctrl-C, `--duration`, a stop signal, `quit`).
    Stopping,
    /// The first safe stop after an injection, `cycles` after it (its own reaction time).
    Reaction {
        /// What was injected.
        injection: Injection,
        /// Cycles from the injection to the safe stop.
        cycles: u64,
        /// The bound those cycles must stay within.
        bound: u32,
    },
    /// The slave's hold gave way to a quick stop: no trusted feedback of slave joint `joint`
    /// (1..=6) to hold at (never received, stale or invalid).
    HoldLost {
        /// The slave joint.
        joint: u8,
    },
}

/// An event with when it happened.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    /// Loop cycle.
    pub cycle: u64,
    /// Time since the start, ns.
    pub t_ns: u64,
    /// Wall clock, ns since the Unix epoch.
    pub wall_ns: u64,
    /// What.
    pub kind: EventKind,
}
