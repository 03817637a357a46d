//! The values the loop pushes: a sample of the rig's state, one timing record per cycle, and
//! events (state changes, faults, injections). All `Copy`, no heap.

use crate::teleop::{Fault, Injection, TeleopState};

/// The rig's state in one cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Sample {
    /// Loop cycle.
    pub cycle: u64,
    /// Time since the start, ns.
    pub t_ns: u64,
    /// Teleoperation state.
    pub state: TeleopState,
    /// The controller core's mode code (0 disabled, 1 enabled, 2 clutched).
    pub mode: i32,
    /// Operator switches.
    pub enable: bool,
    /// Deadman.
    pub deadman: bool,
    /// Clutch.
    pub clutch: bool,
    /// The core's status bits.
    pub status: u32,
    /// The latched fault.
    pub fault: Option<Fault>,
    /// Master joints.
    pub master_q: [f64; 6],
    /// Master joint rates (filtered).
    pub master_qd: [f64; 6],
    /// Master torques commanded.
    pub master_tau: [f64; 6],
    /// Slave actuators.
    pub slave_theta: [f64; 6],
    /// Slave actuator rates (filtered).
    pub slave_thetad: [f64; 6],
    /// Slave targets.
    pub slave_theta_des: [f64; 6],
    /// Slave torques commanded.
    pub slave_tau: [f64; 6],
    /// Master stick position, m.
    pub x_m: [f64; 3],
    /// Master stick orientation, row-major.
    pub r_m: [f64; 9],
    /// Slave tool position, m.
    pub x_s: [f64; 3],
    /// Slave tool orientation.
    pub r_s: [f64; 9],
    /// Desired slave tool position, m.
    pub x_sd: [f64; 3],
    /// Position error, m.
    pub err_pos: f64,
    /// Orientation error, rad.
    pub err_rot: f64,
    /// Wall force on the stick, N.
    pub wall_f: [f64; 3],
    /// In contact with a wall.
    pub wall_contact: bool,
    /// Wall penetration, m.
    pub wall_penetration: f64,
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
    /// What.
    pub kind: EventKind,
}
