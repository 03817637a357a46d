//! The teleop cycle does not allocate: a counting global allocator around every cycle of a run
//! on the in-process virtual rig with all rings attached — boot, alignment, teleoperation with
//! the clutch, a silenced node, the safe stop, reset, reboot and teleoperation again.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use rt_target::bus::description::BusDescription;
use rt_target::rig::in_process_hardware;
use rt_target::rt::{Control, CycleTask, LoopTiming};
use rt_target::teleop::cycle::RunOptions;
use rt_target::teleop::{Command, Injection, Teleop, TeleopConfig, TeleopState};
use teleop_core::controller::Controller;

use test_support::{assert_counter_works, counted, CountingAllocator};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn a_whole_run_of_cycles_does_not_allocate() {
    let desc = BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap();
    let cfg = TeleopConfig::defaults();
    let controller = Controller::from_defaults();
    let hw = in_process_hardware(&desc, &cfg.virtual_rig).unwrap();
    let (outlets, mut rings, mut commands) = rt_target::telemetry::publisher::rings(4096);
    let options = RunOptions { rate_hz: 1000.0, duration_s: None, injections: vec![], script: true };
    let mut t = Teleop::new(hw, controller, &cfg, &desc, &options, outlets, Arc::new(AtomicBool::new(false))).unwrap();
    let mut states = Vec::with_capacity(64);
    let mut per_phase = Vec::with_capacity(16);
    let mut cycle = 0u64;
    let mut run = |t: &mut Teleop<_>, n: u64, states: &mut Vec<TeleopState>| {
        counted(|| {
            for _ in 0..n {
                let now = cycle * 1_000_000;
                let timing = LoopTiming { cycle, deadline_ns: now, wake_ns: now, start_ns: 0, ..LoopTiming::default() };
                assert_eq!(t.cycle(&timing), Control::Continue);
                t.finished(0, 1_000_000, 20_000, false);
                cycle += 1;
                if states.last() != Some(&t.state()) && states.len() < states.capacity() {
                    states.push(t.state());
                }
            }
        })
        .1
    };
    per_phase.push(run(&mut t, 4000, &mut states));
    commands.push(Command::Inject(Injection::Silence(5)));
    per_phase.push(run(&mut t, 100, &mut states));
    commands.push(Command::Inject(Injection::Restore(5)));
    commands.push(Command::Deadman(false));
    commands.push(Command::Reset);
    per_phase.push(run(&mut t, 10, &mut states));
    commands.push(Command::Enable(false));
    per_phase.push(run(&mut t, 2, &mut states));
    commands.push(Command::Enable(true));
    commands.push(Command::Deadman(true));
    per_phase.push(run(&mut t, 200, &mut states));
    commands.push(Command::Deadman(false));
    per_phase.push(run(&mut t, 2, &mut states));
    commands.push(Command::Deadman(true));
    commands.push(Command::Gain(0.5));
    per_phase.push(run(&mut t, 1500, &mut states));
    use TeleopState::*;
    assert_eq!(
        states,
        vec![Enabling, Aligned, Enabled, Fault, Disabled, Enabling, Aligned, Enabled],
        "the run went through every state"
    );
    assert!(rings.samples.pop().is_some() && rings.events.pop().is_some() && rings.timing.pop().is_some());
    assert_counter_works();
    assert_eq!(per_phase, vec![0; per_phase.len()], "allocations per phase");
}

/// The same with force feedback reading the wrist sensor on its own bus: boot with the sensor,
/// teleoperation reflecting it, the sensor's silence and its safe stop, reset, reboot, and
/// teleoperation again.
#[test]
fn a_run_with_force_feedback_from_the_wrist_sensor_does_not_allocate() {
    let desc = BusDescription::from_json(include_str!("../data/bus-ft.json")).unwrap();
    let cfg = TeleopConfig::defaults();
    let mut controller = Controller::from_defaults();
    let mut p = *controller.params();
    p.force_feedback.mode = teleop_core::force::FeedbackMode::Direct;
    controller.set_params(p).unwrap();
    let hw = in_process_hardware(&desc, &cfg.virtual_rig).unwrap();
    let (outlets, mut rings, mut commands) = rt_target::telemetry::publisher::rings(4096);
    let options = RunOptions { rate_hz: 1000.0, duration_s: None, injections: vec![], script: true };
    let mut t = Teleop::new(hw, controller, &cfg, &desc, &options, outlets, Arc::new(AtomicBool::new(false))).unwrap();
    let mut faults = Vec::with_capacity(4);
    let mut cycle = 0u64;
    let mut run = |t: &mut Teleop<_>, n: u64, faults: &mut Vec<_>| {
        counted(|| {
            for _ in 0..n {
                let now = cycle * 1_000_000;
                let timing = LoopTiming { cycle, deadline_ns: now, wake_ns: now, start_ns: 0, ..LoopTiming::default() };
                assert_eq!(t.cycle(&timing), Control::Continue);
                cycle += 1;
                if let Some(f) = t.fault().filter(|_| faults.len() < faults.capacity() && faults.is_empty()) {
                    faults.push(f.kind);
                }
            }
        })
        .1
    };
    // Short phases of teleoperation: with the shipped gains the reflected force drives master
    // joint 2 into its torque limit about a second after each enable, a fault this test is
    // not about.
    let mut per_phase = vec![run(&mut t, 900, &mut faults)];
    assert_eq!(t.state(), TeleopState::Enabled, "{:?}", t.fault());
    assert!(t.feedback().ft.fresh);
    commands.push(Command::Inject(Injection::Silence(20)));
    per_phase.push(run(&mut t, 50, &mut faults));
    commands.push(Command::Inject(Injection::Restore(20)));
    commands.push(Command::Deadman(false));
    commands.push(Command::Reset);
    per_phase.push(run(&mut t, 10, &mut faults));
    commands.push(Command::Enable(false));
    per_phase.push(run(&mut t, 2, &mut faults));
    commands.push(Command::Enable(true));
    commands.push(Command::Deadman(true));
    per_phase.push(run(&mut t, 500, &mut faults));
    commands.push(Command::Deadman(false));
    per_phase.push(run(&mut t, 2, &mut faults));
    commands.push(Command::Deadman(true));
    per_phase.push(run(&mut t, 300, &mut faults));
    assert_eq!(faults, [rt_target::teleop::FaultKind::FtSensorLost]);
    assert_eq!(t.state(), TeleopState::Enabled, "{:?}", t.fault());
    assert!(t.feedback().ft.fresh, "the sensor booted again");
    assert!(rings.samples.pop().is_some() && rings.events.pop().is_some());
    assert_counter_works();
    assert_eq!(per_phase, vec![0; per_phase.len()], "allocations per phase");
}
