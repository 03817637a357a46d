//! Holding against gravity, closed loop without FMI: `teleop-core`'s controller at 1 kHz on the
//! master-arm and Chula III plants, nobody's hand on the stick. The plants' own dynamics are the
//! reference: poses are their true outputs, not the controller's estimate.
//!
//! - Hands off, no counterweights at all: the master's gravity compensation keeps the stick
//!   where it was left, and the slave stays with it.
//! - Disabled at random reachable poses with 2 kg: the slave holds where it was.
//!
//! Each has its control: the same run without the compensation or feed-forward moves far more,
//! so the bounds are not met by friction alone.

mod common;

use common::Rng;
use plant_fmus::dynamics::JointState;
use plant_fmus::models::{Chula3Plant, MasterArmPlant, MasterInputs};
use teleop_core::controller::SlaveFeedForward;
use teleop_core::{Controller, TickInputs, Vec3};

const TS: f64 = 1e-3;

/// One controller tick on the plants' outputs, then one plant step on its torques.
fn tick(ctl: &mut Controller, master: &mut MasterArmPlant, slave: &mut Chula3Plant, enable: bool) {
    let (m, s) = (master.outputs(), slave.outputs());
    let out = ctl.step(&TickInputs {
        master_q: m.q,
        master_qd: m.qd,
        slave_theta: s.theta,
        slave_thetad: s.thetad,
        enable,
        clutch: false,
        slave_ft: [0.0; 6],
    });
    master.advance(&MasterInputs { tau: out.master_tau, ..Default::default() }, TS).expect("master step");
    slave.advance(&out.slave_tau, TS).expect("slave step");
}

/// Both arms with nobody at the stick for `seconds`; returns the largest distances the stick
/// and the tool got from where they started, m.
fn hands_off(gravity_compensation: bool, enable: bool, seconds: f64) -> (f64, f64) {
    let mut ctl = Controller::from_defaults();
    let mut p = *ctl.params();
    (p.master_gravity_compensation, p.master_counterbalance) = (gravity_compensation, 0.0);
    ctl.set_params(p).expect("valid settings");
    let mut master = MasterArmPlant::from_defaults();
    master.set_counterbalance(0.0).expect("no counterweights");
    let mut slave = Chula3Plant::from_defaults(2.0).expect("slave data");
    let (x_m0, x_s0) = (Vec3::from(master.outputs().x), Vec3::from(slave.outputs().x));
    let (mut stick, mut tool) = (0.0_f64, 0.0_f64);
    for _ in 0..(seconds / TS).round() as usize {
        tick(&mut ctl, &mut master, &mut slave, enable);
        stick = stick.max((Vec3::from(master.outputs().x) - x_m0).norm());
        tool = tool.max((Vec3::from(slave.outputs().x) - x_s0).norm());
    }
    (stick, tool)
}

#[test]
fn hands_off_without_counterweights_the_stick_and_the_slave_stay_put() {
    for enable in [true, false] {
        let (stick, tool) = hands_off(true, enable, 10.0);
        eprintln!("enable {enable}: stick drift {:.4} mm, tool drift {:.4} mm in 10 s", stick * 1e3, tool * 1e3);
        assert!(stick < 1e-3, "enable {enable}: the stick drifted {:.3} mm", stick * 1e3);
        assert!(tool < 1e-3, "enable {enable}: the tool drifted {:.3} mm", tool * 1e3);
    }
    // Control: without the compensation the released stick falls to its stop.
    let (stick, _) = hands_off(false, true, 1.0);
    assert!(stick > 0.05, "without gravity compensation the stick falls ({:.1} mm)", stick * 1e3);
}

/// Random reachable poses: DH joints drawn within the middle half of each joint's range.
fn random_pose(slave: &Chula3Plant, rng: &mut Rng) -> [f64; 6] {
    let p = &slave.kinematics().params;
    let q: [f64; 6] = core::array::from_fn(|i| {
        let (lo, hi) = (p.joint_min[i], p.joint_max[i]);
        let mid = 0.5 * (lo + hi);
        rng.uniform(mid - 0.25 * (hi - lo), mid + 0.25 * (hi - lo))
    });
    slave.kinematics().five_bar().actuators_from_joints(&q)
}

/// The slave disabled for 2 s at `theta` with 2 kg; the largest distance the tool moved, m.
fn disabled_hold(theta: [f64; 6], feedforward: SlaveFeedForward) -> f64 {
    let mut ctl = Controller::from_defaults();
    let mut p = *ctl.params();
    p.slave_feedforward = feedforward;
    ctl.set_params(p).expect("valid settings");
    let mut master = MasterArmPlant::from_defaults();
    let mut slave = Chula3Plant::from_defaults(2.0).expect("slave data");
    slave.set_state(JointState { q: theta, qd: [0.0; 6] });
    let x0 = Vec3::from(slave.outputs().x);
    let mut moved = 0.0_f64;
    for _ in 0..2000 {
        tick(&mut ctl, &mut master, &mut slave, false);
        moved = moved.max((Vec3::from(slave.outputs().x) - x0).norm());
    }
    moved
}

#[test]
fn disabled_the_slave_holds_random_poses_with_2_kg() {
    let mut rng = Rng::new(7);
    let probe = Chula3Plant::from_defaults(2.0).expect("slave data");
    let mut worst_without = 0.0_f64;
    for k in 0..5 {
        let theta = random_pose(&probe, &mut rng);
        let moved = disabled_hold(theta, SlaveFeedForward::Gravity);
        eprintln!("pose {k}: the tool moved {:.4} mm in 2 s", moved * 1e3);
        assert!(moved < 0.5e-3, "pose {k} ({theta:?}): the tool moved {:.3} mm", moved * 1e3);
        worst_without = worst_without.max(disabled_hold(theta, SlaveFeedForward::None));
    }
    // Control: on the PIDs alone the payload pulls the tool down until the integrators catch up.
    assert!(worst_without > 0.5e-3, "without feed-forward the tool sags ({:.3} mm)", worst_without * 1e3);
}
