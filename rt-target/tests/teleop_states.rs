//! The teleoperation state machine alone: every transition, the fault latch and its reset,
//! the edges required of the enable switch and the deadman, the enable timeout.

use rt_target::teleop::state::{StateInputs, StateMachine, TeleopState::*};
use rt_target::teleop::{Fault, FaultKind};

const ALIGN: u32 = 3;
const TIMEOUT: u64 = 100;

fn step(sm: &mut StateMachine, cycle: &mut u64, i: StateInputs) {
    sm.step(*cycle, &i, ALIGN, TIMEOUT);
    *cycle += 1;
}

fn on(enable: bool, deadman: bool, ready: bool) -> StateInputs {
    StateInputs { enable, deadman, drives_ready: ready, ..StateInputs::default() }
}

#[test]
fn enable_align_deadman_and_back() {
    let (mut sm, mut c) = (StateMachine::new(), 0);
    assert_eq!(sm.state(), Disabled);
    step(&mut sm, &mut c, on(false, false, false));
    assert_eq!(sm.state(), Disabled);
    step(&mut sm, &mut c, on(true, false, false));
    assert_eq!(sm.state(), Enabling);
    // Aligned after ALIGN cycles of ready drives in a row; a gap restarts the count.
    step(&mut sm, &mut c, on(true, false, true));
    step(&mut sm, &mut c, on(true, false, false));
    for _ in 0..ALIGN - 1 {
        step(&mut sm, &mut c, on(true, false, true));
        assert_eq!(sm.state(), Enabling);
    }
    step(&mut sm, &mut c, on(true, false, true));
    assert_eq!(sm.state(), Aligned);
    step(&mut sm, &mut c, on(true, true, true));
    assert_eq!(sm.state(), Enabled);
    step(&mut sm, &mut c, on(true, false, true));
    assert_eq!(sm.state(), Aligned, "deadman released");
    step(&mut sm, &mut c, on(true, true, true));
    assert_eq!(sm.state(), Enabled);
    step(&mut sm, &mut c, on(false, true, true));
    assert_eq!(sm.state(), Disabled, "enable switch off from enabled");
}

#[test]
fn a_deadman_held_from_before_does_not_start_teleoperation() {
    let (mut sm, mut c) = (StateMachine::new(), 0);
    step(&mut sm, &mut c, on(true, true, true));
    for _ in 0..ALIGN + 5 {
        step(&mut sm, &mut c, on(true, true, true));
    }
    assert_eq!(sm.state(), Aligned, "held through alignment: no start");
    step(&mut sm, &mut c, on(true, false, true));
    step(&mut sm, &mut c, on(true, true, true));
    assert_eq!(sm.state(), Enabled, "a fresh press does");
}

#[test]
fn faults_latch_until_reset_with_the_deadman_released_then_need_a_new_enable() {
    let (mut sm, mut c) = (StateMachine::new(), 0);
    step(&mut sm, &mut c, on(true, false, true));
    for _ in 0..ALIGN {
        step(&mut sm, &mut c, on(true, false, true));
    }
    step(&mut sm, &mut c, on(true, true, true));
    assert_eq!(sm.state(), Enabled);
    let f = Fault::new(FaultKind::FeedbackLost, c);
    step(&mut sm, &mut c, StateInputs { fault: Some(f), ..on(true, true, true) });
    assert_eq!(sm.state(), Fault);
    assert_eq!(sm.fault(), Some(f));
    // Latched: the condition gone, the switches as they were, a later fault does not replace it.
    step(&mut sm, &mut c, on(true, true, true));
    let later = Fault::new(FaultKind::BusOff, c);
    step(&mut sm, &mut c, StateInputs { fault: Some(later), ..on(true, true, true) });
    step(&mut sm, &mut c, on(false, false, true));
    assert_eq!((sm.state(), sm.fault()), (Fault, Some(f)));
    // A reset with the deadman held is ignored.
    step(&mut sm, &mut c, StateInputs { reset: true, ..on(true, true, true) });
    assert_eq!(sm.state(), Fault);
    step(&mut sm, &mut c, StateInputs { reset: true, ..on(true, false, true) });
    assert_eq!((sm.state(), sm.fault()), (Disabled, None));
    // The enable switch was on through the reset: it must be pressed again.
    step(&mut sm, &mut c, on(true, false, true));
    assert_eq!(sm.state(), Disabled);
    step(&mut sm, &mut c, on(false, false, true));
    step(&mut sm, &mut c, on(true, false, true));
    assert_eq!(sm.state(), Enabling);
}

#[test]
fn enabling_that_takes_too_long_is_a_fault() {
    let (mut sm, mut c) = (StateMachine::new(), 0);
    step(&mut sm, &mut c, on(true, false, false));
    let start = sm.since_cycle();
    while sm.state() == Enabling {
        step(&mut sm, &mut c, on(true, false, false));
    }
    assert_eq!(sm.state(), Fault);
    let f = sm.fault().unwrap();
    assert_eq!(f.kind, FaultKind::EnableTimeout);
    assert_eq!(f.cycle - start, TIMEOUT + 1);
}

#[test]
fn every_status_bit_of_the_core_has_a_telemetry_name() {
    use rt_target::telemetry::json::status_names;
    use teleop_core::controller::Status;
    let bits = [
        Status::NON_FINITE_INPUT,
        Status::UNREACHABLE,
        Status::JOINT_LIMIT,
        Status::NEAR_SINGULARITY,
        Status::WALL_NOT_PASSIVE,
        Status::MASTER_SATURATED,
        Status::SLAVE_SATURATED,
        Status::EULER_DEGENERATE,
        Status::IMPLAUSIBLE_INPUT,
    ];
    for b in bits {
        assert_eq!(status_names(b).len(), 1, "bit {b:?}");
    }
    assert_eq!(status_names(Status::IMPLAUSIBLE_INPUT), ["implausible_input"]);
    assert_eq!(status_names(bits.iter().fold(Status::empty(), |a, b| a | *b)).len(), bits.len());
    // Every bit of the core's table has a distinct name.
    let names: Vec<_> = status_names(Status::all());
    assert_eq!(names.len(), Status::TABLE.len());
    assert!(names.iter().enumerate().all(|(i, n)| !names[i + 1..].contains(n)));
}
