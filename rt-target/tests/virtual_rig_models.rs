//! The default virtual rig moves the plant models of `plant-fmus`. On the in-process bus, on
//! simulated time, with the shipped settings: the script brings the rig to "enabled" and the
//! slave's tool follows `G_p` times the stick's motion; a long run (several clutch presses)
//! stays fault-free and the slave does not walk away; the brakes hold the Chula III under
//! gravity while its drives are off. Poses come from teleop-core's kinematics on the drives'
//! feedback (the stick: the master arm's FK of the joint positions; the tool: the Chula III's
//! FK of the actuator positions), not from the controller's outputs.

use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use rt_target::bus::description::BusDescription;
use rt_target::bus::inproc::InprocEndpoint;
use rt_target::emulator::Axis;
use rt_target::hw::canopen::CanopenHardware;
use rt_target::rig::{in_process_hardware, ArmLink, ArmPlant, Chula3Arm};
use rt_target::rt::{Control, CycleTask, LoopTiming, SimClock, TimingStats};
use rt_target::teleop::cycle::RunOptions;
use rt_target::teleop::{Outlets, Teleop, TeleopConfig, TeleopState};
use teleop_core::controller::Controller;
use teleop_core::kinematics::{Chula3, MasterArm};
use teleop_core::mapping::PositionGain;
use teleop_core::math::{Mat3, Vec3};

type Rig = Teleop<CanopenHardware<InprocEndpoint>>;

const RATE_HZ: f64 = 1000.0;

fn desc() -> BusDescription {
    BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap()
}

fn rig(cfg: &TeleopConfig, script: bool) -> Rig {
    rig_with(cfg, script, Controller::from_defaults())
}

fn rig_with(cfg: &TeleopConfig, script: bool, controller: Controller) -> Rig {
    let desc = desc();
    let hw = in_process_hardware(&desc, &cfg.virtual_rig).unwrap();
    let options = RunOptions { rate_hz: RATE_HZ, duration_s: None, injections: vec![], script };
    let stop = Arc::new(AtomicBool::new(false));
    Teleop::new(hw, controller, cfg, &desc, &options, Outlets::default(), stop).unwrap()
}

/// Runs `t` on exact simulated time for `seconds`, calling `each` after every cycle.
fn run(t: &mut Rig, seconds: f64, mut each: impl FnMut(u64, &mut Rig)) {
    let period_ns = (1e9 / RATE_HZ) as u64;
    for c in 0..(seconds * RATE_HZ).round() as u64 {
        let now = c * period_ns;
        let timing = LoopTiming { cycle: c, deadline_ns: now, wake_ns: now, start_ns: 0, ..LoopTiming::default() };
        assert_eq!(t.cycle(&timing), Control::Continue);
        each(c, t);
    }
}

/// Stick and tool positions from the feedback, by teleop-core's forward kinematics.
struct Poses {
    master: MasterArm,
    slave: Chula3,
}

impl Poses {
    fn new() -> Poses {
        Poses {
            master: MasterArm::new(teleop_core::params::defaults::master_arm()),
            slave: Chula3::new(teleop_core::params::defaults::chula3()),
        }
    }
    fn of(&self, t: &Rig) -> (Vec3, Vec3) {
        let fb = t.feedback();
        (self.master.forward(&fb.master.q).p, self.slave.forward_actuators(&fb.slave.q).p)
    }
}

/// What a run of the default rig showed.
#[derive(Default)]
struct Followed {
    states: Vec<TeleopState>,
    /// Worst `|dx_s - G_p dx_m|` while enabled and not clutched, from the last anchor, m.
    worst: f64,
    /// Largest stick travel from an anchor, m.
    travel: f64,
    /// Cycles compared.
    compared: u64,
}

/// Runs the shipped settings with `controller` for `seconds` and compares the tool's motion
/// with `G_p` times the stick's from each anchor (enable and clutch release).
fn follow(seconds: f64, controller: Controller) -> Followed {
    let cfg = TeleopConfig::defaults();
    let gp: Mat3 = *controller.mapping().gp().matrix();
    let mut t = rig_with(&cfg, true, controller);
    let poses = Poses::new();
    let mut f = Followed { states: vec![t.state()], ..Followed::default() };
    let mut anchor: Option<(Vec3, Vec3)> = None;
    run(&mut t, seconds, |c, t| {
        if *f.states.last().unwrap() != t.state() {
            f.states.push(t.state());
        }
        assert!(t.fault().is_none(), "fault at cycle {c}: {:?}", t.fault());
        let following = t.state() == TeleopState::Enabled && !t.inputs().clutch;
        if !following {
            anchor = None;
            return;
        }
        let (xm, xs) = poses.of(t);
        let (xm0, xs0) = *anchor.get_or_insert((xm, xs));
        let err = ((xs - xs0) - gp * (xm - xm0)).norm();
        f.worst = f.worst.max(err);
        f.travel = f.travel.max((xm - xm0).norm());
        f.compared += 1;
    });
    f
}

#[test]
fn the_default_run_reaches_enabled_and_the_tool_follows_the_stick() {
    let f = follow(10.0, Controller::from_defaults());
    use TeleopState::*;
    assert_eq!(f.states, vec![Disabled, Enabling, Aligned, Enabled], "{:?}", f.states);
    // Two stretches of following in 10 s (before the first clutch press and after its release).
    assert!(f.compared > 5000, "{} cycles compared", f.compared);
    assert!(f.travel > 0.015, "the operator's hand moved the stick only {} m", f.travel);
    eprintln!("G_p = 1: stick travel {:.1} mm, worst |dx_s - dx_m| {:.2} mm", f.travel * 1e3, f.worst * 1e3);
    assert!(f.worst < 3e-3, "the tool strayed {:.2} mm from the stick's motion", f.worst * 1e3);
}

#[test]
fn with_g_p_2_the_tool_moves_twice_the_stick() {
    // Orientation gain 1: doubling the script's rotations too would take the slave's wrist
    // past its speed limit near its singularity, which the safety monitor rightly refuses.
    let mut controller = Controller::from_defaults();
    controller.set_gains(PositionGain::scalar(2.0), 1.0).unwrap();
    assert_eq!(*controller.mapping().gp().matrix(), Mat3::identity() * 2.0);
    let f = follow(12.0, controller);
    assert!(f.travel > 0.015 && f.compared > 6000, "travel {} m, {} cycles", f.travel, f.compared);
    eprintln!("G_p = 2: stick travel {:.1} mm, worst |dx_s - 2 dx_m| {:.2} mm", f.travel * 1e3, f.worst * 1e3);
    assert!(f.worst < 5e-3, "the tool strayed {:.2} mm from twice the stick's motion", f.worst * 1e3);
}

/// Regression: the scripted clutch indexes the slave by the stick's travel during each hold.
/// With a hold that was not a whole period of the hand's script (1 s of a 4 s script), every
/// press moved the slave ~31 mm further along y, until after 6-8 presses it reached the edge of
/// its workspace, where the inverse kinematics asks for joint rates beyond the slave's limit
/// (a velocity_limit fault near 60 s, on joint 1 with the old plants, joint 2 with the models).
#[test]
fn a_long_run_with_clutch_presses_keeps_the_slave_in_place_and_has_no_fault() {
    let cfg = TeleopConfig::defaults();
    let (period, clutch_period) = (cfg.virtual_rig.hand_script().period, cfg.operator.clutch_period_s);
    // Sampling every 20 s (a common multiple of the script's and the clutch's periods) meets the
    // stick and the clutch in the same phase each time.
    let every = 20.0;
    assert!((every / period).fract() == 0.0 && (every / clutch_period).fract() == 0.0);
    let mut t = rig(&cfg, true);
    let poses = Poses::new();
    let mut samples = Vec::new();
    let limits = cfg.safety.slave_velocity_max;
    let mut fastest = [0.0_f64; 6];
    run(&mut t, 101.0, |c, t| {
        assert!(t.fault().is_none(), "fault at {} s: {:?}", c as f64 / RATE_HZ, t.fault());
        for (f, v) in fastest.iter_mut().zip(t.feedback().slave.qd) {
            *f = f.max(v.abs());
        }
        if c % (every * RATE_HZ) as u64 == 0 && c > 0 {
            samples.push(poses.of(t));
        }
    });
    assert_eq!(samples.len(), 5);
    let (xm0, xs0) = samples[0];
    for (k, (xm, xs)) in samples.iter().enumerate() {
        eprintln!(
            "{} s: stick moved {:.2} mm, tool {:.2} mm",
            20 * (k + 1),
            (xm - xm0).norm() * 1e3,
            (xs - xs0).norm() * 1e3
        );
        assert!((xm - xm0).norm() < 1e-3, "the script is periodic: the stick is back");
        assert!((xs - xs0).norm() < 2e-3, "the tool walked {:.1} mm in {} s", (xs - xs0).norm() * 1e3, 20 * k);
    }
    for j in 0..6 {
        assert!(
            fastest[j] < 0.8 * limits[j],
            "slave joint {}: {} rad/s near its limit {}",
            j + 1,
            fastest[j],
            limits[j]
        );
    }
}

#[test]
fn a_clutch_hold_that_does_not_bring_the_stick_back_is_refused() {
    let text = rt_target::DEFAULT_TELEOP_JSON.replace("\"clutch_hold_s\": 4.0", "\"clutch_hold_s\": 1.0");
    assert_ne!(text, rt_target::DEFAULT_TELEOP_JSON);
    let e = TeleopConfig::from_json(&text).unwrap_err();
    assert!(e.contains("clutch_hold_s") && e.contains("whole number"), "{e}");
    let two = rt_target::DEFAULT_TELEOP_JSON.replace("\"clutch_hold_s\": 4.0", "\"clutch_hold_s\": 8.0");
    TeleopConfig::from_json(&two).expect("two periods bring it back too");
}

#[test]
fn the_slave_hangs_on_its_brakes_while_its_drives_are_off_and_falls_without_them() {
    // Through the rig: the enable switch is never pressed, so the drives never servo.
    let cfg = TeleopConfig::defaults();
    let mut t = rig(&cfg, false);
    let poses = Poses::new();
    let mut start = None;
    run(&mut t, 1.0, |c, t| {
        if c == 20 {
            start = Some(poses.of(t).1);
        }
    });
    let moved = (poses.of(&t).1 - start.expect("sampled")).norm();
    assert!(moved < 1e-4, "braked slave moved {moved} m");
    // The same arm on its own, without the brakes and without torque: gravity pulls it down.
    let sim = desc().buses[2].nodes[0].sim.unwrap();
    for brakes in [true, false] {
        let mut link = ArmLink::new(Chula3Arm::chula3(None).unwrap(), 1.0 / RATE_HZ);
        let mut axes: Vec<_> = (1..=6).map(|j| link.axis(j, &sim)).collect();
        let z0 = poses.slave.forward_actuators(&link.plant().q()).p.z;
        for _ in 0..300 {
            for a in &mut axes {
                if brakes {
                    a.apply_brake();
                } else {
                    a.apply_torque(0.0);
                }
                a.advance(1e-3);
            }
            assert!(link.service());
        }
        let dz = poses.slave.forward_actuators(&link.plant().q()).p.z - z0;
        if brakes {
            assert_eq!(dz, 0.0);
            assert_eq!(link.braked(), 0b11_1111);
        } else {
            // Free fall bounded by g t^2 / 2 = 0.44 m; the linkage and friction slow it.
            assert!(dz < -0.01 && dz > -0.45, "unbraked tool dropped {dz} m in 0.3 s");
        }
    }
}

/// Runs the inner task for `left` cycles, then stops it.
struct Bounded {
    inner: Rig,
    left: u64,
    clutched: u64,
    presses: u32,
}

impl CycleTask for Bounded {
    fn cycle(&mut self, t: &LoopTiming) -> Control {
        let was = self.inner.inputs().clutch;
        let c = self.inner.cycle(t);
        let now = self.inner.inputs().clutch;
        self.clutched += u64::from(now);
        self.presses += u32::from(now && !was);
        self.left -= 1;
        if self.left == 0 || c == Control::Stop {
            Control::Stop
        } else {
            c
        }
    }
}

/// Regression: a 60 s `teleop-rt bench` on this VM ended in a `velocity_limit` fault of slave
/// joint 4 right after the first clutch release. The script's switches ran on wall time and
/// the plants on the loop's cycles, so the host's stalls (0.1-0.2 s) shortened the clutch hold
/// in the plants' time: the press indexed the slave's wrist, which the hand's rotations then
/// drove toward its singularity. Through the real loop driver on a clock that stalls 170 ms
/// every 1.7 s: the virtual rig's own overrun limit rides the stalls out (every miss counted),
/// each hold lasts exactly its 4000 cycles, and nothing faults.
#[test]
fn host_stalls_neither_stop_the_virtual_rig_nor_shift_the_script_against_the_plants() {
    let mut cfg = TeleopConfig::defaults();
    let warning = cfg.use_virtual_rig_overrun_limit(&desc()).expect("in-process buses: the virtual rig's limit");
    assert!(warning.contains("2000") && cfg.safety.overrun_limit == 2000, "{warning}");
    let period_ns = (1e9 / RATE_HZ) as u64;
    let stall = 170 * period_ns;
    let mut clock = SimClock::new(0, move |c| if c % 1700 == 1699 { stall } else { period_ns / 20 });
    let cycles = 17_000;
    let mut task = Bounded { inner: rig(&cfg, true), left: cycles, clutched: 0, presses: 0 };
    let mut stats = TimingStats::new(5000);
    rt_target::rt::run(&mut clock, period_ns, &mut task, &mut stats);
    assert_eq!(task.inner.fault(), None);
    assert_eq!(task.inner.state(), TeleopState::Enabled);
    // Ten stalls of 170 periods: each misses 170 deadlines, all counted.
    assert_eq!(stats.misses, 10 * 170, "{}", stats.summary());
    assert_eq!(stats.max_consecutive, 170);
    // Two presses in 17 000 cycles (at 2 s and 12 s after enabled), each held 4000 cycles.
    let hold = (cfg.operator.clutch_hold_s * RATE_HZ).round() as u64;
    assert_eq!((task.presses, task.clutched), (2, 2 * hold));
}

#[test]
fn real_drives_keep_the_safety_overrun_limit() {
    let mut cfg = TeleopConfig::defaults();
    let vcan = BusDescription::from_json(include_str!("../data/bus-vcan.json")).unwrap();
    assert_eq!(cfg.use_virtual_rig_overrun_limit(&vcan), None);
    assert_eq!(cfg.safety.overrun_limit, 20);
}
