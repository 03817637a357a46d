//! The teleop cycle on the in-process virtual rig, stepped on simulated time: the scripted
//! operator brings it to "enabled" and the slave follows; each safety reaction (a silent node,
//! a position limit, a following error, a NaN, overruns) gives a safe stop within its bound;
//! a reset brings the rig back.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use rt_target::bus::description::BusDescription;
use rt_target::bus::inproc::InprocEndpoint;
use rt_target::hw::canopen::CanopenHardware;
use rt_target::hw::{Hardware, HwCommands, HwFeedback};
use rt_target::rig::in_process_hardware;
use rt_target::rt::{run, Control, CycleTask, LoopTiming, SimClock, TimingStats};
use rt_target::teleop::cycle::RunOptions;
use rt_target::teleop::{Command, FaultKind, Injection, Outlets, Teleop, TeleopConfig, TeleopState};
use teleop_core::controller::Controller;

const PERIOD_NS: u64 = 1_000_000;

fn desc() -> BusDescription {
    BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap()
}

fn hardware(desc: &BusDescription, cfg: &TeleopConfig) -> CanopenHardware<InprocEndpoint> {
    in_process_hardware(desc, &cfg.virtual_rig).unwrap()
}

fn teleop<H: Hardware>(hw: H, desc: &BusDescription, cfg: &TeleopConfig) -> Teleop<H> {
    teleop_with(hw, desc, cfg, Outlets::default())
}

fn teleop_with<H: Hardware>(hw: H, desc: &BusDescription, cfg: &TeleopConfig, outlets: Outlets) -> Teleop<H> {
    let options = RunOptions { rate_hz: 1000.0, duration_s: None, injections: vec![], script: true };
    let stop = Arc::new(AtomicBool::new(false));
    Teleop::new(hw, Controller::from_defaults(), cfg, desc, &options, outlets, stop).unwrap()
}

/// Steps a task on exact simulated time.
struct Steps {
    cycle: u64,
}

impl Steps {
    fn one<T: CycleTask>(&mut self, t: &mut T) {
        let now = self.cycle * PERIOD_NS;
        let timing =
            LoopTiming { cycle: self.cycle, deadline_ns: now, wake_ns: now, start_ns: 0, ..LoopTiming::default() };
        assert_eq!(t.cycle(&timing), Control::Continue);
        self.cycle += 1;
    }
    /// Steps until `done` or `max` cycles; the cycle it became true.
    fn until<H: Hardware>(&mut self, t: &mut Teleop<H>, max: u64, done: impl Fn(&Teleop<H>) -> bool) -> Option<u64> {
        for _ in 0..max {
            self.one(t);
            if done(t) {
                return Some(self.cycle - 1);
            }
        }
        None
    }
}

fn enabled_rig(cfg: &TeleopConfig, desc: &BusDescription) -> (Teleop<CanopenHardware<InprocEndpoint>>, Steps) {
    let mut t = teleop(hardware(desc, cfg), desc, cfg);
    let mut s = Steps { cycle: 0 };
    s.until(&mut t, 3000, |t| t.state() == TeleopState::Enabled).expect("enabled within 3 s");
    (t, s)
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

#[test]
fn the_script_enables_the_rig_and_the_slave_follows_the_master_with_clutch() {
    let (cfg, desc) = (TeleopConfig::defaults(), desc());
    let mut t = teleop(hardware(&desc, &cfg), &desc, &cfg);
    let mut s = Steps { cycle: 0 };
    let mut seen = vec![t.state()];
    for _ in 0..1500 {
        s.one(&mut t);
        if *seen.last().unwrap() != t.state() {
            seen.push(t.state());
        }
    }
    use TeleopState::*;
    assert_eq!(seen, vec![Disabled, Enabling, Aligned, Enabled], "{seen:?}");
    // Enabled: the mapping (G_p = 1) moves X_sd with the stick, and the slave tracks X_sd.
    let (xm0, xsd0) = (t.outputs().x_m, t.outputs().x_sd);
    let mut worst_err: f64 = 0.0;
    for _ in 0..500 {
        s.one(&mut t);
        worst_err = worst_err.max(t.outputs().err_pos);
    }
    let (xm1, xsd1) = (t.outputs().x_m, t.outputs().x_sd);
    let moved = dist(xm1, xm0);
    assert!(moved > 0.005, "the operator's hand moved the stick {moved} m");
    let d_m: Vec<f64> = (0..3).map(|i| xm1[i] - xm0[i]).collect();
    let d_s: Vec<f64> = (0..3).map(|i| xsd1[i] - xsd0[i]).collect();
    for i in 0..3 {
        assert!((d_m[i] - d_s[i]).abs() < 1e-6, "X_sd moves as X_m with G_p = 1: {d_m:?} vs {d_s:?}");
    }
    assert!(worst_err < 0.01, "slave tracking error {worst_err} m");
    assert!(!t.outputs().status.contains(teleop_core::Status::NON_FINITE_INPUT));
    // The clutch (2 s after enabled in the script): the slave's target holds while the stick moves.
    s.until(&mut t, 2000, |t| t.inputs().clutch).expect("clutch pressed");
    s.one(&mut t);
    let (xm_c, xsd_c) = (t.outputs().x_m, t.outputs().x_sd);
    for _ in 0..800 {
        s.one(&mut t);
        assert!(dist(t.outputs().x_sd, xsd_c) < 1e-9, "held while clutched");
    }
    assert!(dist(t.outputs().x_m, xm_c) > 0.002, "the stick moved during the clutch");
    // Release: re-anchored, no jump of the target.
    let before = t.outputs().x_sd;
    s.until(&mut t, 4000, |t| !t.inputs().clutch).expect("clutch released");
    assert!(dist(t.outputs().x_sd, before) < 1e-3, "no jump at clutch release");
    assert_eq!(t.state(), Enabled);
}

#[test]
fn a_silent_node_gives_a_quick_stop_within_the_feedback_timeout() {
    let (cfg, desc) = (TeleopConfig::defaults(), desc());
    // Commands through the ring, as stdin sends them: applied at the start of the next cycle.
    let (tx, rx) = rt_target::rt::ring::<Command>(16);
    let outlets = Outlets { commands: Some(rx), ..Outlets::default() };
    let mut t = teleop_with(hardware(&desc, &cfg), &desc, &cfg, outlets);
    let mut s = Steps { cycle: 0 };
    s.until(&mut t, 3000, |t| t.state() == TeleopState::Enabled).expect("enabled");
    for _ in 0..50 {
        s.one(&mut t);
    }
    let injected = s.cycle;
    let mut tx = tx;
    assert!(tx.push(Command::Inject(Injection::Silence(12))));
    let at = s.until(&mut t, 100, |t| t.state() == TeleopState::Fault).expect("fault");
    let f = t.fault().unwrap();
    assert_eq!((f.kind, f.node, f.joint), (FaultKind::FeedbackLost, 12, 2));
    let bound = u64::from(cfg.safety.feedback_timeout_cycles) + 1;
    // No feedback from the injection's cycle on: the fault comes when the count exceeds the timeout.
    assert_eq!(at - injected, u64::from(cfg.safety.feedback_timeout_cycles), "reaction in cycles");
    assert!(at - injected <= bound);
    assert_eq!(t.record().reaction_cycles, Some(at - injected));
    // The safe stop went out in the same cycle: no master torque, no slave torque...
    assert_eq!(t.commands().master_tau, [0.0; 6]);
    assert_eq!(t.commands().slave_tau, [0.0; 6]);
    // ... and the slave drives, all but the cut one, report quick stop active a few cycles later.
    s.until(&mut t, 10, |t| (0..6).filter(|&j| t.feedback().slave.quick_stopped[j]).count() >= 3);
    let fb = t.feedback().slave;
    for j in [0, 2, 3, 4, 5] {
        assert!(fb.quick_stopped[j], "slave joint {} not quick-stopped: {fb:?}", j + 1);
    }
    assert!(t.feedback().master.enabled.iter().all(|&e| e), "the master's drives stay on, at zero torque");
    // Latched: still in fault after the node comes back...
    t.command(Command::Inject(Injection::Restore(12)));
    for _ in 0..200 {
        s.one(&mut t);
    }
    assert_eq!(t.state(), TeleopState::Fault);
    // ...until an explicit reset; the enable switch must be pressed again, then the rig reboots
    // the drives and comes back to enabled.
    t.command(Command::Reset);
    s.one(&mut t);
    assert_eq!(t.state(), TeleopState::Disabled);
    for _ in 0..5 {
        s.one(&mut t);
    }
    assert_eq!(t.state(), TeleopState::Disabled, "no re-enable without a new press");
    t.command(Command::Enable(false));
    s.one(&mut t);
    t.command(Command::Enable(true));
    s.until(&mut t, 3000, |t| t.state() == TeleopState::Enabled).expect("enabled again after reset");
}

#[test]
fn a_joint_beyond_its_position_limit_stops_the_rig() {
    let cfg = TeleopConfig::defaults();
    let mut desc = desc();
    // The hand's script swings master joint 1 by about ±0.05 rad: a 0.03 rad limit is crossed.
    desc.buses[0].nodes[0].limits.position_max = 0.03;
    let (mut t, mut s) = enabled_rig(&cfg, &desc);
    let mut last_q = t.feedback().master.q[0];
    for _ in 0..5000 {
        s.one(&mut t);
        if t.state() == TeleopState::Fault {
            break;
        }
        last_q = t.feedback().master.q[0];
    }
    let f = t.fault().expect("fault");
    assert_eq!((f.kind, f.node, f.joint), (FaultKind::PositionLimit, 1, 1));
    assert!(f.value > 0.03 && last_q <= 0.03, "first cycle beyond: {last_q} then {}", f.value);
    assert_eq!(f.limit, 0.03);
    assert_eq!(t.commands().master_tau, [0.0; 6]);
}

#[test]
fn a_following_error_stops_the_rig_and_hold_keeps_the_slave_under_control() {
    let mut cfg = TeleopConfig::defaults();
    cfg.safety.following_error_max[0] = 2e-4;
    cfg.safety.slave_stop = rt_target::teleop::config::SlaveStop::Hold;
    let desc = desc();
    let (mut t, mut s) = enabled_rig(&cfg, &desc);
    s.until(&mut t, 5000, |t| t.state() == TeleopState::Fault).expect("fault");
    let f = t.fault().unwrap();
    assert_eq!((f.kind, f.joint), (FaultKind::FollowingError, 1));
    assert!(f.value.abs() > 2e-4);
    let fe = t.outputs().slave_theta_des[0] - t.feedback().slave.q[0];
    assert!((fe - f.value).abs() < 1e-12, "the fault's value is theta_des - theta");
    // Hold: master torques zero, the slave's drives stay enabled and hold their target.
    for _ in 0..300 {
        s.one(&mut t);
        assert_eq!(t.commands().master_tau, [0.0; 6]);
    }
    assert!(t.feedback().slave.enabled.iter().all(|&e| e));
    let speed: f64 = t.feedback().slave.qd.iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(speed < 0.05, "slave at rest while holding: {speed} rad/s");
}

/// Hardware that turns one slave position into NaN from a given cycle on.
struct NanAfter<H> {
    inner: H,
    cycles: u64,
    from: u64,
}

impl<H: Hardware> Hardware for NanAfter<H> {
    fn read(&mut self, now_us: u64, fb: &mut HwFeedback) {
        self.inner.read(now_us, fb);
        self.cycles += 1;
        if self.cycles > self.from {
            fb.slave.q[2] = f64::NAN;
        }
    }
    fn write(&mut self, cmd: &HwCommands) {
        assert!(cmd.slave_tau.iter().chain(&cmd.master_tau).all(|v| v.is_finite()), "a NaN reached a drive");
        assert!(cmd.slave_position.iter().all(|v| v.is_finite()));
        self.inner.write(cmd)
    }
    fn enable(&mut self) {
        self.inner.enable()
    }
    fn disable(&mut self) {
        self.inner.disable()
    }
    fn quick_stop(&mut self, arm: rt_target::bus::description::Arm) {
        self.inner.quick_stop(arm)
    }
    fn fault_reset(&mut self) {
        self.inner.fault_reset()
    }
}

#[test]
fn a_nan_in_the_feedback_is_a_fault_and_never_reaches_a_drive() {
    let (cfg, desc) = (TeleopConfig::defaults(), desc());
    let hw = NanAfter { inner: hardware(&desc, &cfg), cycles: 0, from: 1200 };
    let mut t = teleop(hw, &desc, &cfg);
    let mut s = Steps { cycle: 0 };
    let at = s.until(&mut t, 3000, |t| t.state() == TeleopState::Fault).expect("fault");
    assert_eq!(at, 1200, "detected in the first cycle with the NaN");
    assert_eq!(t.record().furthest, TeleopState::Enabled);
    assert_eq!(t.fault().unwrap().kind, FaultKind::NonFinite);
    for _ in 0..20 {
        s.one(&mut t);
    }
}

/// Runs the real loop driver on a simulated clock, for `cycles` cycles.
struct Bounded<T> {
    inner: T,
    left: u64,
}

impl<H: Hardware> CycleTask for Bounded<Teleop<H>> {
    fn cycle(&mut self, t: &LoopTiming) -> Control {
        self.inner.cycle(t);
        self.left -= 1;
        if self.left == 0 || self.inner.state() == TeleopState::Fault {
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

#[test]
fn consecutive_overruns_stop_the_rig_after_the_configured_number() {
    let (cfg, desc) = (TeleopConfig::defaults(), desc());
    let limit = u64::from(cfg.safety.overrun_limit);
    // From cycle 1500 (enabled by then), every cycle takes 1.5 periods: each misses a deadline.
    let mut clock = SimClock::new(0, |c| if c >= 1500 { 3 * PERIOD_NS / 2 } else { PERIOD_NS / 10 });
    let mut task = Bounded { inner: teleop(hardware(&desc, &cfg), &desc, &cfg), left: 5000 };
    let mut stats = TimingStats::new(5000);
    run(&mut clock, PERIOD_NS, &mut task, &mut stats);
    let f = task.inner.fault().expect("fault");
    assert_eq!(f.kind, FaultKind::Overruns);
    assert_eq!(f.cycle, 1500 + limit, "the cycle after the {limit}th miss in a row");
    assert_eq!(f.value, limit as f64);
    // The detecting cycle overran too (the loop ends after it).
    assert_eq!(stats.max_consecutive as u64, limit + 1);
    assert_eq!(stats.misses, limit + 1);
    assert_eq!(task.inner.record().furthest, TeleopState::Enabled);
    // Nothing missed before.
    assert_eq!(stats.work.count(), 1500 + limit + 1);
}

#[test]
fn disabling_powers_every_drive_off() {
    let (cfg, desc) = (TeleopConfig::defaults(), desc());
    let (mut t, mut s) = enabled_rig(&cfg, &desc);
    let fb = t.feedback();
    assert!(fb.master.enabled.iter().chain(&fb.slave.enabled).all(|&e| e));
    t.command(Command::Enable(false));
    s.one(&mut t);
    assert_eq!(t.state(), TeleopState::Disabled);
    for _ in 0..5 {
        s.one(&mut t);
    }
    let fb = t.feedback();
    assert!(fb.master.enabled.iter().chain(&fb.slave.enabled).all(|&e| !e), "power off when disabled");
    assert_eq!(t.commands().slave_tau, [0.0; 6]);
    assert_eq!(t.commands().master_tau, [0.0; 6]);
}
