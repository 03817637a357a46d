//! Force feedback on the in-process virtual rig with the wrist sensor on its bus
//! (`data/bus-ft.json`), simulated time: refused without a sensor, accepted with one; the
//! controller sees the payload's weight; the sensor's silence and a clipped reading are faults
//! whose safe stop zeroes the master's torques (so no stale or clipped force is reflected) and
//! stops the slave (quick stop, or the hold at trusted positions when asked for); without force
//! feedback the sensor's silence is no fault.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use rt_target::bus::description::BusDescription;
use rt_target::bus::inproc::InprocEndpoint;
use rt_target::hw::canopen::CanopenHardware;
use rt_target::rig::in_process_hardware;
use rt_target::rt::{Control, CycleTask, LoopTiming};
use rt_target::teleop::config::SlaveStop;
use rt_target::teleop::cycle::RunOptions;
use rt_target::teleop::{Command, FaultKind, Injection, Outlets, Teleop, TeleopConfig, TeleopState};
use teleop_core::controller::Controller;
use teleop_core::force::FeedbackMode;

const FT_BUS_JSON: &str = include_str!("../data/bus-ft.json");
const SENSOR: u8 = 20;

type Rig = Teleop<CanopenHardware<InprocEndpoint>>;

fn controller(mode: FeedbackMode) -> Controller {
    let mut c = Controller::from_defaults();
    let mut p = *c.params();
    p.force_feedback.mode = mode;
    c.set_params(p).unwrap();
    c
}

fn teleop(desc: &BusDescription, cfg: &TeleopConfig, mode: FeedbackMode) -> Result<Rig, String> {
    let hw = in_process_hardware(desc, &cfg.virtual_rig).unwrap();
    let options = RunOptions { rate_hz: 1000.0, duration_s: None, injections: vec![], script: true };
    Teleop::new(hw, controller(mode), cfg, desc, &options, Outlets::default(), Arc::new(AtomicBool::new(false)))
}

struct Steps(u64);

impl Steps {
    fn one(&mut self, t: &mut Rig) {
        let now = self.0 * 1_000_000;
        let timing = LoopTiming { cycle: self.0, deadline_ns: now, wake_ns: now, start_ns: 0, ..LoopTiming::default() };
        assert_eq!(t.cycle(&timing), Control::Continue);
        self.0 += 1;
    }
    /// Cycles until `done` (at most `max`): how many it took.
    fn until(&mut self, t: &mut Rig, max: u64, done: impl Fn(&Rig) -> bool) -> Option<u64> {
        (1..=max).find(|_| {
            self.one(t);
            done(t)
        })
    }
}

/// The rig with force feedback (direct), enabled and run for half a second.
fn enabled(cfg: &TeleopConfig) -> (Rig, Steps) {
    let desc = BusDescription::from_json(FT_BUS_JSON).unwrap();
    let mut t = teleop(&desc, cfg, FeedbackMode::Direct).expect("accepted with a sensor");
    let mut s = Steps(0);
    s.until(&mut t, 3000, |t| t.state() == TeleopState::Enabled).expect("enabled within 3 s");
    for _ in 0..500 {
        s.one(&mut t);
    }
    assert_eq!(t.state(), TeleopState::Enabled, "{:?}", t.fault());
    (t, s)
}

#[test]
fn force_feedback_is_refused_without_a_sensor_and_accepted_with_one() {
    let cfg = TeleopConfig::defaults();
    let plain = BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap();
    let e = teleop(&plain, &cfg, FeedbackMode::Passive).err().expect("refused");
    assert!(e.contains("bus description has none") && e.contains("add an `ft_sensor`"), "{e}");
    assert!(teleop(&plain, &cfg, FeedbackMode::Off).is_ok(), "no force feedback, no sensor needed");
    let ft = BusDescription::from_json(FT_BUS_JSON).unwrap();
    assert!(teleop(&ft, &cfg, FeedbackMode::Passive).is_ok());
}

#[test]
fn the_controller_sees_the_payloads_weight_from_the_sensor() {
    let desc = BusDescription::from_json(FT_BUS_JSON).unwrap();
    let mut t = teleop(&desc, &TeleopConfig::defaults(), FeedbackMode::Direct).unwrap();
    // Aligned, the deadman kept released: the slave holds still on its PIDs.
    t.command(Command::Deadman(false));
    let mut s = Steps(0);
    s.until(&mut t, 3000, |t| t.state() == TeleopState::Aligned).expect("aligned");
    for _ in 0..500 {
        s.one(&mut t);
    }
    let payload = plant_fmus::models::defaults::chula3().payload;
    let bias = t.hardware_mut().peer_mut().unwrap().ft_sensor_mut().unwrap().data().bias;
    let (n, mut sum) = (200, [0.0; 3]);
    for _ in 0..n {
        s.one(&mut t);
        let ft = t.feedback().ft;
        assert!(ft.present && ft.fresh && !ft.saturated);
        for i in 0..3 {
            sum[i] += (ft.wrench[i] - bias[i]) / f64::from(n);
        }
    }
    assert_eq!(t.state(), TeleopState::Aligned);
    // Each reading carries the payload's inertia too (the PIDs shake it by a few N at 1 kHz);
    // on average, its weight.
    let f = sum.iter().map(|x| x * x).sum::<f64>().sqrt();
    assert!((f - payload * 9.81).abs() < 0.3, "{f} N on average for {payload} kg");
}

fn silence_reacts(cfg: &TeleopConfig) -> Rig {
    let (mut t, mut s) = enabled(cfg);
    t.command(Command::Inject(Injection::Silence(SENSOR)));
    let timeout = BusDescription::from_json(FT_BUS_JSON).unwrap().ft_sensor().unwrap().1.timeout_cycles;
    let n = s.until(&mut t, 100, |t| t.state() == TeleopState::Fault).expect("a fault");
    let f = t.fault().unwrap();
    assert_eq!((f.kind, f.node), (FaultKind::FtSensorLost, SENSOR), "{f}");
    // Its last reading came with the cycle of the cut; the monitor counts `timeout` cycles
    // without one and stops in the next.
    assert_eq!(n, u64::from(timeout) + 1, "{f}");
    assert_eq!(t.commands().master_tau, [0.0; 6], "nothing reflected in the fault's cycle");
    for _ in 0..50 {
        s.one(&mut t);
        assert_eq!(t.commands().master_tau, [0.0; 6]);
    }
    assert_eq!(t.record().injections[0].map(|r| r.owed), Some(true));
    t
}

#[test]
fn a_silent_sensor_is_a_fault_after_its_timeout_and_the_slave_quick_stops() {
    let t = silence_reacts(&TeleopConfig::defaults());
    assert_eq!(t.feedback().slave.quick_stopped, [true; 6]);
}

#[test]
fn with_hold_a_silent_sensor_leaves_the_slave_held_at_its_measured_position() {
    let mut cfg = TeleopConfig::defaults();
    cfg.safety.slave_stop = SlaveStop::Hold;
    let t = silence_reacts(&cfg);
    let fb = t.feedback().slave;
    assert_eq!(fb.quick_stopped, [false; 6], "the joints' feedback is trusted: a hold");
    assert_eq!(fb.enabled, [true; 6]);
    assert!(t.commands().slave_tau.iter().any(|&x| x != 0.0), "the hold's PIDs hold the payload");
}

#[test]
fn a_clipped_reading_is_a_fault_at_once() {
    let (mut t, mut s) = enabled(&TeleopConfig::defaults());
    let sensor = t.hardware_mut().peer_mut().unwrap().ft_sensor_mut().unwrap();
    sensor.set_external([0.0, 0.0, -300.0, 0.0, 0.0, 0.0]);
    let n = s.until(&mut t, 10, |t| t.state() == TeleopState::Fault).expect("a fault");
    let f = t.fault().unwrap();
    assert_eq!((f.kind, f.node), (FaultKind::FtSaturated, SENSOR), "{f}");
    // The sensor samples at the SYNC of the cycle the push came in, the master reads it in the next.
    assert!(n <= 2, "{n} cycles");
    assert_eq!(t.commands().master_tau, [0.0; 6]);
    assert!(f.to_string().starts_with("ft_saturated (node 20)"), "{f}");
}

#[test]
fn without_force_feedback_a_silent_sensor_is_no_fault() {
    let desc = BusDescription::from_json(FT_BUS_JSON).unwrap();
    let mut t = teleop(&desc, &TeleopConfig::defaults(), FeedbackMode::Off).unwrap();
    let mut s = Steps(0);
    s.until(&mut t, 3000, |t| t.state() == TeleopState::Enabled).expect("enabled");
    t.command(Command::Inject(Injection::Silence(SENSOR)));
    for _ in 0..200 {
        s.one(&mut t);
    }
    assert_eq!(t.state(), TeleopState::Enabled, "{:?}", t.fault());
    assert!(!t.feedback().ft.fresh);
    assert_eq!(t.record().injections[0].map(|r| r.owed), Some(false), "no safe stop owed");
}
