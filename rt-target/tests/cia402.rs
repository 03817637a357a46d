//! The CiA 402 state coding and device-control commands, against the standard's tables.

use rt_target::canopen::cia402::{step_toward_enabled, transition, Command, DriveState};

/// CiA 402 table "state coding": the statusword pattern of each state, bit 15 first, `x` =
/// don't care (only bits 0-3, 5, 6 matter).
const STATE_CODING: [(&str, DriveState); 8] = [
    ("xxxxxxxxx0xx0000", DriveState::NotReadyToSwitchOn),
    ("xxxxxxxxx1xx0000", DriveState::SwitchOnDisabled),
    ("xxxxxxxxx01x0001", DriveState::ReadyToSwitchOn),
    ("xxxxxxxxx01x0011", DriveState::SwitchedOn),
    ("xxxxxxxxx01x0111", DriveState::OperationEnabled),
    ("xxxxxxxxx00x0111", DriveState::QuickStopActive),
    ("xxxxxxxxx0xx1111", DriveState::FaultReactionActive),
    ("xxxxxxxxx0xx1000", DriveState::Fault),
];

fn matches(pattern: &str, word: u16) -> bool {
    pattern.bytes().rev().enumerate().all(|(bit, c)| match c {
        b'x' => true,
        b'1' => word >> bit & 1 == 1,
        _ => word >> bit & 1 == 0,
    })
}

#[test]
fn every_statusword_decodes_to_the_state_whose_pattern_it_matches() {
    for word in 0..=u16::MAX {
        let expected: Vec<DriveState> =
            STATE_CODING.iter().filter(|(p, _)| matches(p, word)).map(|(_, s)| *s).collect();
        assert!(expected.len() <= 1, "patterns overlap at {word:#06x}");
        assert_eq!(DriveState::from_statusword(word), expected.first().copied(), "statusword {word:#06x}");
    }
    // Typical values seen on real drives.
    assert_eq!(DriveState::from_statusword(0x0250), Some(DriveState::SwitchOnDisabled));
    assert_eq!(DriveState::from_statusword(0x0231), Some(DriveState::ReadyToSwitchOn));
    assert_eq!(DriveState::from_statusword(0x0233), Some(DriveState::SwitchedOn));
    assert_eq!(DriveState::from_statusword(0x0237), Some(DriveState::OperationEnabled));
    assert_eq!(DriveState::from_statusword(0x0217), Some(DriveState::QuickStopActive));
    assert_eq!(DriveState::from_statusword(0x0218), Some(DriveState::Fault));
    for (_, s) in STATE_CODING {
        assert_eq!(DriveState::from_statusword(s.statusword_bits()), Some(s));
    }
}

#[test]
fn controlword_commands_follow_the_device_control_table() {
    // CiA 402 "device control commands": bits 7, 3, 2, 1, 0.
    assert_eq!(Command::Shutdown.controlword(), 0b0110);
    assert_eq!(Command::SwitchOn.controlword(), 0b0111);
    assert_eq!(Command::EnableOperation.controlword(), 0b1111);
    assert_eq!(Command::DisableVoltage.controlword(), 0b0000);
    assert_eq!(Command::QuickStop.controlword(), 0b0010);
    assert_eq!(Command::FaultReset.controlword(), 0b1000_0000);
    // Decoding: x means don't care in the table.
    assert_eq!(Command::from_controlword(0b1110, 0), Some(Command::Shutdown));
    assert_eq!(Command::from_controlword(0b0101, 0), Some(Command::DisableVoltage));
    assert_eq!(Command::from_controlword(0b1010, 0), Some(Command::QuickStop));
    assert_eq!(Command::from_controlword(0b1111, 0), Some(Command::EnableOperation));
    // Fault reset acts on the rising edge of bit 7 only.
    assert_eq!(Command::from_controlword(0x80, 0x00), Some(Command::FaultReset));
    assert_eq!(Command::from_controlword(0x80, 0x80), None);
}

#[test]
fn shutdown_switch_on_enable_sequence_reaches_operation_enabled() {
    // The master's step function driving the drive's transition function.
    let mut s = DriveState::SwitchOnDisabled;
    let mut sent = Vec::new();
    while s != DriveState::OperationEnabled {
        let c = step_toward_enabled(s);
        sent.push(c.controlword());
        s = transition(s, c, 6);
        assert!(sent.len() < 5);
    }
    assert_eq!(sent, vec![0x06, 0x07, 0x0F], "shutdown, switch on, enable operation");
}

#[test]
fn transitions_of_the_standard() {
    use Command as C;
    use DriveState::*;
    let table = [
        (SwitchOnDisabled, C::Shutdown, ReadyToSwitchOn),        // 2
        (ReadyToSwitchOn, C::SwitchOn, SwitchedOn),              // 3
        (SwitchedOn, C::EnableOperation, OperationEnabled),      // 4
        (OperationEnabled, C::SwitchOn, SwitchedOn),             // 5 (disable operation)
        (SwitchedOn, C::Shutdown, ReadyToSwitchOn),              // 6
        (ReadyToSwitchOn, C::QuickStop, SwitchOnDisabled),       // 7
        (ReadyToSwitchOn, C::DisableVoltage, SwitchOnDisabled),  // 7
        (OperationEnabled, C::Shutdown, ReadyToSwitchOn),        // 8
        (OperationEnabled, C::DisableVoltage, SwitchOnDisabled), // 9
        (SwitchedOn, C::DisableVoltage, SwitchOnDisabled),       // 10
        (OperationEnabled, C::QuickStop, QuickStopActive),       // 11
        (QuickStopActive, C::DisableVoltage, SwitchOnDisabled),  // 12
        (Fault, C::FaultReset, SwitchOnDisabled),                // 15
        (Fault, C::EnableOperation, Fault),                      // no way out but a reset
        (SwitchOnDisabled, C::EnableOperation, SwitchOnDisabled),
    ];
    for (from, c, to) in table {
        assert_eq!(transition(from, c, 6), to, "{from:?} --{c:?}-->");
    }
    // 16: back from quick stop only with option codes 5-8.
    assert_eq!(transition(QuickStopActive, C::EnableOperation, 6), OperationEnabled);
    assert_eq!(transition(QuickStopActive, C::EnableOperation, 2), QuickStopActive);
}
