//! Force feedback in the closed loop without FMI: `teleop-core`'s controller at 1 kHz against
//! the master arm, the scripted operator and the true-rig Chula III (2 kg, its wrist sensor with
//! bias, noise, low-pass and counts), the tool lowered onto a table at z = 150 mm and pressed
//! with 5 N by the hand (operator task 7).
//!
//! - The drives apply each tick's torques over the next tick, as the FMUs' exchange and the
//!   rig's bus do: a zero-delay loop flatters force feedback (it held 10^5 N/m here, which the
//!   delayed loop does not).
//! - Steady pressing on 10^3 and 10^4 N/m tables with the passivity controller (mode 2) at
//!   G_p 1, Kf 1: the table pushes back the hand's force (within 10 %), the contact holds, its
//!   force steady (standard deviation under 5 % of the mean); without the contact damping
//!   10^4 N/m bounces.
//! - Gravity removal: the payload at rest in 20 poses, the sensor's bias taken at the first,
//!   leaves less than 0.1 N of estimated contact force.

use plant_fmus::models::ft_sensor::FtSensor;
use plant_fmus::models::{defaults, environment, Chula3Plant, MasterArmPlant, MasterInputs, Operator, StickState};
use teleop_core::controller::ControllerParams;
use teleop_core::force::FeedbackMode;
use teleop_core::mapping::PositionGain;
use teleop_core::math::{rot_from_row_major, Pose, Vec3};
use teleop_core::{Controller, TickInputs};

const TS: f64 = 1e-3;
const TABLE_Z: f64 = 0.150;
const HAND_FORCE: f64 = 5.0;

/// One pressing run's settings.
#[derive(Clone, Copy)]
struct Press {
    stiffness: f64,
    gp: f64,
    mode: FeedbackMode,
    kf: f64,
    seconds: f64,
}

/// What a run measured over its last second.
#[derive(Debug)]
struct Measured {
    /// Mean of the table's force (z), N.
    mean: f64,
    /// Its standard deviation, N.
    sd: f64,
    /// Mean of the hand's force on the stick along -z, N.
    hand: f64,
    /// Ticks without contact in the last second.
    lost: usize,
    /// Least observer energy over the whole run, J.
    least_energy: f64,
}

fn press(p: Press) -> Measured {
    press_with(*Controller::from_defaults().params(), p)
}

fn press_with(mut params: ControllerParams, p: Press) -> Measured {
    let mut ctl = Controller::from_defaults();
    params.force_feedback.mode = p.mode;
    params.force_feedback.kf = p.kf;
    ctl.set_params(params).expect("valid settings");
    ctl.set_gains(PositionGain::scalar(p.gp), p.gp).expect("valid gain");
    let mut master = MasterArmPlant::from_defaults();
    let mut slave = Chula3Plant::from_defaults(2.0).expect("slave data");
    let mut specs = [environment::ObjectSpec::default(); environment::MAX_OBJECTS];
    specs[0] = environment::ObjectSpec {
        shape: 1,
        center: [0.0, 0.0, TABLE_Z],
        axis: [0.0, 0.0, 1.0],
        stiffness: p.stiffness,
        damping: 0.0,
        friction: 0.3,
        ..Default::default()
    };
    slave.set_environment(environment::Environment::from_specs(&specs).expect("a table"));
    let mut sensor = FtSensor::new(defaults::chula3().ft_sensor, 1);
    let m0 = master.outputs();
    let start = Pose { p: Vec3::from(m0.x), r: rot_from_row_major(&m0.r) };
    let mut data = defaults::operator();
    // Down at 20 mm/s of the stick (the slave G_p times that), pressing with at most 5 N.
    (data.task, data.direction, data.amplitude, data.period, data.force) = (7, [0.0, 0.0, -1.0], 0.02, 1.0, HAND_FORCE);
    let hand = Operator::new(data, start).expect("operator data");
    let steps = (p.seconds / TS).round() as usize;
    let tail = steps - 1000;
    let (mut forces, mut hands, mut lost, mut least) = (Vec::new(), Vec::new(), 0, f64::INFINITY);
    // The drives apply a tick's torques over the next tick, as the FMUs' exchange and the rig's
    // bus do (outputs at the next SYNC): one tick of delay in the loop.
    let mut applied = (slave.holding_torques(&slave.state().q), [0.0; 6]);
    for k in 0..steps {
        let t = k as f64 * TS;
        let (m, s) = (master.outputs(), slave.outputs());
        let stick = StickState { x: m.x.into(), v: m.v.into(), r: rot_from_row_major(&m.r), w: m.w.into() };
        let wrench = hand.wrench(t, &hand.reference(t), &stick);
        let reading = sensor.sample(&slave.wrist_wrench(&applied.0), TS);
        let out = ctl.step(&TickInputs {
            master_q: m.q,
            master_qd: m.qd,
            slave_theta: s.theta,
            slave_thetad: s.thetad,
            enable: true,
            clutch: false,
            slave_ft: reading.wrench,
        });
        least = least.min(out.passivity_energy);
        if k >= tail {
            forces.push(s.contact_force[2]);
            hands.push(-wrench.force.z);
            lost += usize::from(!s.contact);
        }
        let inputs = MasterInputs { tau: applied.1, force: wrench.force.into(), moment: wrench.moment.into() };
        master.advance(&inputs, TS).expect("master step");
        slave.advance(&applied.0, TS).expect("slave step");
        applied = (out.slave_tau, out.master_tau);
    }
    let n = forces.len() as f64;
    let mean = forces.iter().sum::<f64>() / n;
    let sd = (forces.iter().map(|f| (f - mean) * (f - mean)).sum::<f64>() / n).sqrt();
    Measured { mean, sd, hand: hands.iter().sum::<f64>() / n, lost, least_energy: least }
}

#[test]
fn pressing_a_table_with_passive_feedback_it_pushes_back_the_hands_force() {
    // G_p 1, Kf 1 on 10^3 and 10^4 N/m. With the loop's tick of delay, higher loop gains
    // (G_p 2 or Kf 2) leave the force 40 % high and 10^5 N/m bounces: not yet held.
    let mut failures = Vec::new();
    for stiffness in [1e3, 1e4] {
        let m = press(Press { stiffness, gp: 1.0, mode: FeedbackMode::Passive, kf: 1.0, seconds: 5.0 });
        eprintln!("k = {stiffness:.0e} N/m: {m:?}");
        let held = (m.mean - m.hand).abs() <= 0.1 * m.hand && m.lost == 0 && m.sd <= 0.05 * m.mean;
        if !held || m.least_energy < -1e-3 {
            failures.push(format!("k = {stiffness:.0e} N/m: {m:?}"));
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}

#[test]
fn without_contact_damping_a_10_4_n_per_m_table_bounces() {
    // The control for the contact damping: the passivity controller alone keeps the channel
    // passive, but nothing takes the touch's energy away.
    let mut params = *Controller::from_defaults().params();
    params.force_feedback.contact_damping = 0.0;
    let m = press_with(params, Press { stiffness: 1e4, gp: 1.0, mode: FeedbackMode::Passive, kf: 1.0, seconds: 5.0 });
    eprintln!("{m:?}");
    assert!(m.lost > 100, "held without contact damping: {m:?}");
}

#[test]
fn at_rest_in_20_poses_the_payloads_weight_leaves_under_0_1_n_of_contact_force() {
    let mut ctl = Controller::from_defaults();
    let mut params = *ctl.params();
    params.force_feedback.mode = FeedbackMode::Direct;
    // Calibrated as the rig's calibration finds it (cosim's `calibrate`; here its data):
    // the orientation the sensor's weight is resolved in is the true one.
    params.calibration.slave = defaults::chula3().rig.calibration();
    ctl.set_params(params).expect("valid settings");
    let mut slave = Chula3Plant::from_defaults(2.0).expect("slave data");
    let mut sensor = FtSensor::new(defaults::chula3().ft_sensor, 5);
    let master = MasterArmPlant::from_defaults().outputs();
    let home = slave.state().q;
    let mut rng = 0x2545_f491_4f6c_dd1d_u64;
    let mut uniform = || {
        rng ^= rng << 13;
        rng ^= rng >> 7;
        rng ^= rng << 17;
        (rng >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let mut worst: f64 = 0.0;
    for pose in 0..20 {
        // Wrist and arm turned by up to +-0.4 rad (+-1.2 rad at the wrist) from home, at rest.
        let theta: [f64; 6] = core::array::from_fn(|i| home[i] + uniform() * if i < 3 { 0.8 } else { 2.4 });
        slave.set_state(plant_fmus::dynamics::JointState { q: theta, qd: [0.0; 6] });
        let hold = slave.holding_torques(&theta);
        let mut estimate = [0.0; 3];
        for k in 0..200 {
            let s = slave.outputs();
            let reading = sensor.sample(&slave.wrist_wrench(&hold), TS);
            let out = ctl.step(&TickInputs {
                master_q: master.q,
                master_qd: master.qd,
                slave_theta: s.theta,
                slave_thetad: s.thetad,
                // The bias at the first pose's enable, then enabled throughout.
                enable: pose > 0 || k > 0,
                clutch: false,
                slave_ft: reading.wrench,
            });
            estimate = out.force_estimate;
        }
        let residual = Vec3::from(estimate).norm();
        eprintln!("pose {pose}: residual {residual:.4} N");
        worst = worst.max(residual);
    }
    assert!(worst < 0.1, "largest residual {worst} N");
}

#[test]
fn a_non_finite_sensor_reading_is_a_fault_only_where_force_feedback_reads_it() {
    let master = MasterArmPlant::from_defaults().outputs();
    let slave = Chula3Plant::from_defaults(2.0).expect("slave data").outputs();
    for mode in [FeedbackMode::Off, FeedbackMode::Direct, FeedbackMode::Passive] {
        let mut ctl = Controller::from_defaults();
        let mut params = *ctl.params();
        params.force_feedback.mode = mode;
        ctl.set_params(params).expect("valid settings");
        let mut inputs = TickInputs {
            master_q: master.q,
            master_qd: master.qd,
            slave_theta: slave.theta,
            slave_thetad: slave.thetad,
            enable: true,
            clutch: false,
            slave_ft: [0.0, 0.0, -19.62, 0.0, 0.0, 0.0],
        };
        ctl.step(&inputs);
        inputs.slave_ft[2] = f64::NAN;
        let out = ctl.step(&inputs);
        let faulted = out.status.contains(teleop_core::Status::NON_FINITE_INPUT);
        assert_eq!(faulted, mode != FeedbackMode::Off, "{mode:?}");
        let finite =
            out.master_tau.iter().chain(&out.force_reflected).chain(&out.force_estimate).all(|v| v.is_finite());
        assert!(finite, "{mode:?}: {out:?}");
    }
}
