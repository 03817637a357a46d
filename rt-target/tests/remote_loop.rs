//! Commands from the network through the loop: each acknowledged with the cycle it took effect
//! in, a gain change without a jump of the slave's target, the network unable to enable the
//! rig, and no allocation in the loop for any of it.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use rt_target::bus::description::BusDescription;
use rt_target::remote::{self, Ack, Request};
use rt_target::rig::in_process_hardware;
use rt_target::rt::{Consumer, CycleTask, LoopTiming, Producer};
use rt_target::teleop::cycle::RunOptions;
use rt_target::teleop::{Command, Outlets, Teleop, TeleopConfig, TeleopState};
use teleop_core::controller::Controller;
use test_support::{counted, CountingAllocator};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

type Rig = Teleop<rt_target::hw::canopen::CanopenHardware<rt_target::bus::inproc::InprocEndpoint>>;

fn rig() -> (Rig, Producer<Request>, Consumer<Ack>) {
    let desc = BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap();
    let cfg = TeleopConfig::defaults();
    let hw = in_process_hardware(&desc, &cfg.virtual_rig).unwrap();
    let ((requests, acks), (rp, ac)) = remote::rings();
    let outlets = Outlets { requests: Some(requests), acks: Some(acks), ..Outlets::default() };
    let options = RunOptions { rate_hz: 1000.0, duration_s: None, injections: vec![], script: true };
    let t =
        Teleop::new(hw, Controller::from_defaults(), &cfg, &desc, &options, outlets, Arc::new(AtomicBool::new(false)))
            .unwrap();
    (t, rp, ac)
}

fn step(t: &mut Rig, cycle: &mut u64) {
    let now = *cycle * 1_000_000;
    t.cycle(&LoopTiming { cycle: *cycle, deadline_ns: now, wake_ns: now, start_ns: 0, ..LoopTiming::default() });
    *cycle += 1;
}

#[test]
fn a_gain_takes_effect_in_the_cycle_acknowledged_without_a_jump_of_the_slaves_target() {
    let (mut t, mut requests, mut acks) = rig();
    let mut cycle = 0;
    while t.state() != TeleopState::Enabled && cycle < 5000 {
        step(&mut t, &mut cycle);
    }
    assert_eq!(t.state(), TeleopState::Enabled);
    for _ in 0..200 {
        step(&mut t, &mut cycle);
    }
    let before = t.outputs().x_sd;
    assert!(requests.push(Request { id: 7, command: Command::Gain(2.0) }));
    let ((), allocations) = counted(|| step(&mut t, &mut cycle));
    assert_eq!(allocations, 0, "a request costs the loop no allocation");
    let ack = acks.pop().expect("acknowledged in the cycle it was applied");
    assert_eq!((ack.id, ack.cycle, ack.refused, ack.gp), (7, cycle - 1, None, 2.0));
    let after = t.outputs().x_sd;
    let jump = (0..3).map(|i| (after[i] - before[i]).abs()).fold(0.0, f64::max);
    // The gain re-anchors: the target of the cycle of the change is the last one (a missing
    // re-anchor jumps it by the stick's whole offset times the gain change, centimetres).
    assert!(jump < 1e-9, "the slave's target moved {jump} m in the cycle of the gain change");
}

#[test]
fn the_network_cannot_enable_the_rig_and_a_refusal_changes_nothing() {
    let (mut t, mut requests, mut acks) = rig();
    let mut cycle = 0;
    while t.state() != TeleopState::Enabled && cycle < 5000 {
        step(&mut t, &mut cycle);
    }
    assert!(requests.push(Request { id: 1, command: Command::Enable(false) }));
    for _ in 0..20 {
        step(&mut t, &mut cycle);
    }
    assert_eq!(acks.pop().map(|a| a.refused), Some(None));
    assert_eq!(t.state(), TeleopState::Disabled, "the network stops the rig");
    for (id, c) in [(2, Command::Enable(true)), (3, Command::Deadman(true)), (4, Command::Quit)] {
        assert!(requests.push(Request { id, command: c }));
        step(&mut t, &mut cycle);
        let ack = acks.pop().unwrap();
        assert_eq!(ack.id, id);
        assert!(ack.refused.is_some(), "{c:?} from the network is refused");
    }
    for _ in 0..2000 {
        step(&mut t, &mut cycle);
    }
    assert_eq!(t.state(), TeleopState::Disabled, "and it stays stopped");
}
