//! The CiA 402 (IEC 61800-7-201) drive state machine: statusword decoding, controlword
//! commands, the drive-side transitions and the master-side step toward "operation enabled".

use serde::Deserialize;

/// Modes of operation (object 0x6060) this rig uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OperationMode {
    /// Cyclic synchronous position, mode 8.
    Csp,
    /// Cyclic synchronous torque, mode 10.
    Cst,
}

impl OperationMode {
    /// The value of 0x6060 / 0x6061.
    pub fn code(self) -> i8 {
        match self {
            OperationMode::Csp => 8,
            OperationMode::Cst => 10,
        }
    }
    /// The mode for a 0x6060 value, if supported.
    pub fn from_code(code: i8) -> Option<OperationMode> {
        match code {
            8 => Some(OperationMode::Csp),
            10 => Some(OperationMode::Cst),
            _ => None,
        }
    }
}

/// The states of the CiA 402 power drive system finite state automaton.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DriveState {
    /// Initialising; no power stage, no commands accepted.
    NotReadyToSwitchOn,
    /// Initialised, waiting for "shutdown".
    SwitchOnDisabled,
    /// High voltage may be applied; power stage off.
    ReadyToSwitchOn,
    /// Power stage on, no torque.
    SwitchedOn,
    /// The drive follows its targets.
    OperationEnabled,
    /// Quick stop function being executed (or done, holding).
    QuickStopActive,
    /// A fault occurred; the fault reaction is running.
    FaultReactionActive,
    /// Fault; power stage off until a fault reset.
    Fault,
}

/// Statusword bits (0x6041).
pub mod sw {
    /// Ready to switch on.
    pub const READY_TO_SWITCH_ON: u16 = 1 << 0;
    /// Switched on.
    pub const SWITCHED_ON: u16 = 1 << 1;
    /// Operation enabled.
    pub const OPERATION_ENABLED: u16 = 1 << 2;
    /// Fault.
    pub const FAULT: u16 = 1 << 3;
    /// Voltage enabled.
    pub const VOLTAGE_ENABLED: u16 = 1 << 4;
    /// Quick stop (active low: 0 means a quick stop is in progress).
    pub const QUICK_STOP: u16 = 1 << 5;
    /// Switch on disabled.
    pub const SWITCH_ON_DISABLED: u16 = 1 << 6;
    /// Warning.
    pub const WARNING: u16 = 1 << 7;
    /// Remote: the drive is controlled over the network.
    pub const REMOTE: u16 = 1 << 9;
    /// Target reached.
    pub const TARGET_REACHED: u16 = 1 << 10;
    /// Internal limit active.
    pub const INTERNAL_LIMIT: u16 = 1 << 11;
}

/// Controlword bits (0x6040).
pub mod cw {
    /// Switch on.
    pub const SWITCH_ON: u16 = 1 << 0;
    /// Enable voltage.
    pub const ENABLE_VOLTAGE: u16 = 1 << 1;
    /// Quick stop (active low).
    pub const QUICK_STOP: u16 = 1 << 2;
    /// Enable operation.
    pub const ENABLE_OPERATION: u16 = 1 << 3;
    /// Fault reset (acts on the 0 → 1 edge).
    pub const FAULT_RESET: u16 = 1 << 7;
    /// Halt.
    pub const HALT: u16 = 1 << 8;
}

impl DriveState {
    /// Decodes a statusword with the masks of CiA 402 table "state coding"; `None` for a bit
    /// pattern that is no state (a drive or wire error).
    pub fn from_statusword(word: u16) -> Option<DriveState> {
        use DriveState::*;
        Some(match (word & 0x4F, word & 0x6F) {
            (0x00, _) => NotReadyToSwitchOn,
            (0x40, _) => SwitchOnDisabled,
            (_, 0x21) => ReadyToSwitchOn,
            (_, 0x23) => SwitchedOn,
            (_, 0x27) => OperationEnabled,
            (_, 0x07) => QuickStopActive,
            (0x0F, _) => FaultReactionActive,
            (0x08, _) => Fault,
            _ => return None,
        })
    }

    /// The state bits (0, 1, 2, 3, 5, 6) a drive in this state reports.
    pub fn statusword_bits(self) -> u16 {
        use DriveState::*;
        match self {
            NotReadyToSwitchOn => 0x00,
            SwitchOnDisabled => 0x40,
            ReadyToSwitchOn => 0x21,
            SwitchedOn => 0x23,
            OperationEnabled => 0x27,
            QuickStopActive => 0x07,
            FaultReactionActive => 0x0F,
            Fault => 0x08,
        }
    }

    /// True in the states where the power stage drives the motor.
    pub fn power_on(self) -> bool {
        matches!(self, DriveState::OperationEnabled | DriveState::QuickStopActive | DriveState::FaultReactionActive)
    }

    /// Short name for reports.
    pub fn name(self) -> &'static str {
        use DriveState::*;
        match self {
            NotReadyToSwitchOn => "not ready to switch on",
            SwitchOnDisabled => "switch on disabled",
            ReadyToSwitchOn => "ready to switch on",
            SwitchedOn => "switched on",
            OperationEnabled => "operation enabled",
            QuickStopActive => "quick stop active",
            FaultReactionActive => "fault reaction active",
            Fault => "fault",
        }
    }
}

/// The device-control commands of CiA 402, as the master sends them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// xxxx x110: → ready to switch on (transitions 2, 6, 8).
    Shutdown,
    /// xxxx 0111: → switched on (transition 3); also "disable operation" (transition 5).
    SwitchOn,
    /// xxxx 1111: → operation enabled (transitions 4, 16; 3+4 from ready to switch on).
    EnableOperation,
    /// xxxx xx0x: → switch on disabled (transitions 7, 9, 10, 12).
    DisableVoltage,
    /// xxxx x01x: → quick stop active (11) or switch on disabled (7, 10).
    QuickStop,
    /// Bit 7 set: in Fault, its rising edge resets the fault (transition 15).
    FaultReset,
}

impl Command {
    /// The controlword for this command (other bits zero).
    pub fn controlword(self) -> u16 {
        match self {
            Command::Shutdown => cw::QUICK_STOP | cw::ENABLE_VOLTAGE,
            Command::SwitchOn => cw::QUICK_STOP | cw::ENABLE_VOLTAGE | cw::SWITCH_ON,
            Command::EnableOperation => cw::ENABLE_OPERATION | cw::QUICK_STOP | cw::ENABLE_VOLTAGE | cw::SWITCH_ON,
            Command::DisableVoltage => 0,
            Command::QuickStop => cw::ENABLE_VOLTAGE,
            Command::FaultReset => cw::FAULT_RESET,
        }
    }

    /// Decodes a controlword (bits 0-3 and 7) the way a drive does; fault reset is reported
    /// only on the rising edge of bit 7 against the previous controlword. `None` for the
    /// patterns CiA 402 leaves undefined.
    pub fn from_controlword(word: u16, previous: u16) -> Option<Command> {
        if word & cw::FAULT_RESET != 0 {
            return (previous & cw::FAULT_RESET == 0).then_some(Command::FaultReset);
        }
        if word & cw::ENABLE_VOLTAGE == 0 {
            return Some(Command::DisableVoltage);
        }
        if word & cw::QUICK_STOP == 0 {
            return Some(Command::QuickStop);
        }
        match word & 0x0F {
            0x06 | 0x0E => Some(Command::Shutdown),
            0x07 => Some(Command::SwitchOn),
            0x0F => Some(Command::EnableOperation),
            _ => None,
        }
    }
}

/// Whether the quick-stop function ends in "switch on disabled" (option codes 1-4) or stays in
/// "quick stop active" (5-8), from object 0x605A.
pub fn quick_stop_holds(option_code: i16) -> bool {
    (5..=8).contains(&option_code)
}

/// The drive-side transition for `command` in `state` (CiA 402 transitions 2-12, 15, 16);
/// faults (13, 14) and automatic transitions (0, 1, end of quick stop) are the drive's own.
/// A command with no transition from `state` leaves it unchanged.
pub fn transition(state: DriveState, command: Command, quick_stop_option: i16) -> DriveState {
    use Command as C;
    use DriveState::*;
    match (state, command) {
        (SwitchOnDisabled, C::Shutdown) => ReadyToSwitchOn,
        (ReadyToSwitchOn, C::SwitchOn) => SwitchedOn,
        // Transition 3 then 4 in one step, as drives accept "enable operation" directly.
        (ReadyToSwitchOn | SwitchedOn, C::EnableOperation) => OperationEnabled,
        (OperationEnabled, C::SwitchOn) => SwitchedOn,
        (SwitchedOn | OperationEnabled, C::Shutdown) => ReadyToSwitchOn,
        (ReadyToSwitchOn | SwitchedOn | OperationEnabled | QuickStopActive, C::DisableVoltage) => SwitchOnDisabled,
        (ReadyToSwitchOn | SwitchedOn, C::QuickStop) => SwitchOnDisabled,
        (OperationEnabled, C::QuickStop) => QuickStopActive,
        (QuickStopActive, C::EnableOperation) if quick_stop_holds(quick_stop_option) => OperationEnabled,
        (Fault, C::FaultReset) => SwitchOnDisabled,
        (s, _) => s,
    }
}

/// The command a master sends to move a drive from `state` one step toward "operation
/// enabled". From Fault this is `DisableVoltage` (bit 7 low), so that the fault reset the
/// caller sends next is a rising edge; from "quick stop active" it is `DisableVoltage` too, so
/// that re-enabling after a quick stop is always a deliberate full sequence.
pub fn step_toward_enabled(state: DriveState) -> Command {
    use DriveState::*;
    match state {
        NotReadyToSwitchOn | SwitchOnDisabled => Command::Shutdown,
        ReadyToSwitchOn => Command::SwitchOn,
        SwitchedOn | OperationEnabled => Command::EnableOperation,
        QuickStopActive | FaultReactionActive | Fault => Command::DisableVoltage,
    }
}
