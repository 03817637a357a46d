//! The slave's hold in a safe stop holds only positions from trusted feedback: the last fresh,
//! finite position of each joint's drive, not the controller's target; when that feedback goes
//! stale the hold gives way to the quick stop. And each injection keeps its own reaction.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use rt_target::bus::description::BusDescription;
use rt_target::bus::inproc::InprocEndpoint;
use rt_target::hw::canopen::CanopenHardware;
use rt_target::rig::in_process_hardware;
use rt_target::rt::{Control, CycleTask, LoopTiming};
use rt_target::telemetry::{Event, EventKind};
use rt_target::teleop::config::SlaveStop;
use rt_target::teleop::cycle::RunOptions;
use rt_target::teleop::hold::TrustedFeedback;
use rt_target::teleop::{Command, FaultKind, Injection, Outlets, Teleop, TeleopConfig, TeleopState};
use teleop_core::controller::Controller;

type Rig = Teleop<CanopenHardware<InprocEndpoint>>;

fn desc() -> BusDescription {
    BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap()
}

fn options(injections: Vec<(f64, Injection)>) -> RunOptions {
    RunOptions { rate_hz: 1000.0, duration_s: None, injections, script: true }
}

fn rig(cfg: &TeleopConfig, events: Option<rt_target::rt::Producer<Event>>) -> Rig {
    let d = desc();
    let hw = in_process_hardware(&d, &cfg.virtual_rig).unwrap();
    let outlets = Outlets { events, ..Outlets::default() };
    let stop = Arc::new(AtomicBool::new(false));
    Teleop::new(hw, Controller::from_defaults(), cfg, &d, &options(vec![]), outlets, stop).unwrap()
}

struct Steps(u64);

impl Steps {
    fn one(&mut self, t: &mut Rig) {
        let now = self.0 * 1_000_000;
        let timing = LoopTiming { cycle: self.0, deadline_ns: now, wake_ns: now, ..LoopTiming::default() };
        assert_eq!(t.cycle(&timing), Control::Continue);
        self.0 += 1;
    }
    fn until(&mut self, t: &mut Rig, max: u64, done: impl Fn(&Rig) -> bool) -> u64 {
        for _ in 0..max {
            self.one(t);
            if done(t) {
                return self.0 - 1;
            }
        }
        panic!("not within {max} cycles: state {:?}", t.state());
    }
}

#[test]
fn trusted_feedback_is_only_fresh_finite_positions_never_a_default() {
    let mut tf = TrustedFeedback::default();
    // Never received: no target, whatever the age allowed.
    assert_eq!(tf.target(u32::MAX), Err(1));
    let q = [0.1, 0.2, 0.3, 0.4, 0.5, 0.6];
    // Joint 4 undecodable (NaN) and joint 6 not fresh: still no target, naming the first.
    let mut bad = q;
    bad[3] = f64::NAN;
    tf.update(&bad, &[true, true, true, true, true, false]);
    assert_eq!(tf.target(5), Err(4));
    tf.update(&q, &[true; 6]);
    assert_eq!(tf.target(5), Ok(q));
    // Five cycles without fresh feedback is the most a 5-cycle timeout allows; six are stale.
    let later = [9.0; 6];
    for _ in 0..5 {
        tf.update(&later, &[false; 6]);
    }
    assert_eq!(tf.target(5), Ok(q), "the last trusted positions, not the unfresh readings");
    tf.update(&later, &[false; 6]);
    assert_eq!(tf.target(5), Err(1));
}

#[test]
fn a_hold_holds_the_trusted_position_and_gives_way_to_the_quick_stop_when_it_goes_stale() {
    let mut cfg = TeleopConfig::defaults();
    cfg.safety.following_error_max[0] = 2e-4;
    cfg.safety.slave_stop = SlaveStop::Hold;
    let (tx, mut rx) = rt_target::rt::ring::<Event>(256);
    let mut t = rig(&cfg, Some(tx));
    let mut s = Steps(0);
    s.until(&mut t, 3000, |t| t.state() == TeleopState::Enabled);
    s.until(&mut t, 5000, |t| t.state() == TeleopState::Fault);
    let f = t.fault().unwrap();
    assert_eq!(f.kind, FaultKind::FollowingError);
    // Held at the measured positions of the fault's cycle (fresh feedback), not at the
    // controller's target, which is where the slave could not follow.
    let measured = t.feedback().slave.q;
    let held = t.commands().slave_position;
    for j in 0..6 {
        assert!((held[j] - measured[j]).abs() < 1e-12, "joint {}: held {} measured {}", j + 1, held[j], measured[j]);
    }
    assert!((t.outputs().slave_theta_des[0] - held[0]).abs() > 2e-4, "the target is not what is held");
    for _ in 0..200 {
        s.one(&mut t);
        assert_eq!(t.commands().slave_position, held, "the held target stays");
    }
    assert!(t.feedback().slave.enabled.iter().all(|&e| e), "holding: the slave's drives stay on");
    assert!(t.commands().slave_tau.iter().any(|&x| x != 0.0), "holding: the PIDs carry the load");
    let speed: f64 = t.feedback().slave.qd.iter().map(|v| v.abs()).fold(0.0, f64::max);
    assert!(speed < 0.05, "slave at rest while holding: {speed} rad/s");
    // Slave joint 2's drive (node 12) goes silent: after the feedback timeout its last position
    // is stale, the hold ends: torque off and the quick stop.
    t.command(Command::Inject(Injection::Silence(12)));
    let timeout = u64::from(cfg.safety.feedback_timeout_cycles);
    for _ in 0..timeout {
        s.one(&mut t);
        assert!(t.commands().slave_tau.iter().any(|&x| x != 0.0), "still trusted within the timeout");
    }
    s.one(&mut t);
    assert_eq!(t.commands().slave_tau, [0.0; 6], "stale: no more hold torque");
    for _ in 0..20 {
        s.one(&mut t);
        assert_eq!(t.commands().slave_tau, [0.0; 6]);
    }
    let fb = t.feedback().slave;
    for j in [0, 2, 3, 4, 5] {
        assert!(fb.quick_stopped[j], "slave joint {} quick-stopped: {fb:?}", j + 1);
    }
    let mut lost = None;
    while let Some(e) = rx.pop() {
        if let EventKind::HoldLost { joint } = e.kind {
            lost = Some(joint);
        }
    }
    assert_eq!(lost, Some(2), "the event names the joint whose feedback went stale");
}

#[test]
fn each_injection_keeps_its_own_reaction_time() {
    let cfg = TeleopConfig::defaults();
    let mut t = rig(&cfg, None);
    let mut s = Steps(0);
    s.until(&mut t, 3000, |t| t.state() == TeleopState::Enabled);
    t.command(Command::Inject(Injection::Restore(13)));
    s.one(&mut t);
    // A command applied between cycles is recorded in the cycle that just ran.
    let first = s.0 - 1;
    t.command(Command::Inject(Injection::Silence(12)));
    s.one(&mut t);
    s.one(&mut t);
    let second = s.0 - 1;
    let tpdo13 = u32::from(rt_target::canopen::cob::tpdo(0, 13));
    t.command(Command::Inject(Injection::Corrupt { id: tpdo13, count: 50 }));
    let at = s.until(&mut t, 100, |t| t.state() == TeleopState::Fault);
    let r = t.record();
    assert_eq!(r.injections_total, 3);
    let recs: Vec<_> = r.injections.iter().flatten().collect();
    assert_eq!(recs.len(), 3);
    assert_eq!(recs[0].injection, Injection::Restore(13));
    assert_eq!(recs[0].reaction_cycles, None, "a restore owes no stop");
    assert_eq!((recs[1].cycle, recs[1].reaction_cycles), (first, Some(at - first)));
    assert_eq!((recs[2].cycle, recs[2].reaction_cycles), (second, Some(at - second)));
    let bound = u64::from(Injection::reaction_bound_cycles(&cfg.safety));
    assert_eq!(at - first, bound, "the silence's own reaction: no feedback from the next cycle on");
}

#[test]
fn injections_naming_nothing_are_refused_at_the_start() {
    let (cfg, d) = (TeleopConfig::defaults(), desc());
    for bad in [
        Injection::Silence(200),
        Injection::Restore(0),
        Injection::BusOff(4),
        Injection::Corrupt { id: 0x1C8, count: 1 },
    ] {
        let hw = in_process_hardware(&d, &cfg.virtual_rig).unwrap();
        let stop = Arc::new(AtomicBool::new(false));
        let made = Teleop::new(
            hw,
            Controller::from_defaults(),
            &cfg,
            &d,
            &options(vec![(1.0, bad)]),
            Outlets::default(),
            stop,
        );
        let e = made.err().unwrap_or_else(|| panic!("{bad} accepted"));
        assert!(e.contains(&bad.to_string()) && (e.contains("no node") || e.contains("no bus")), "{e}");
    }
    assert!(Injection::Silence(12).check(&d).is_ok());
    assert!(Injection::BusOn(3).check(&d).is_ok());
}
