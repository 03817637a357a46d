//! The reference rates the tick feeds its slave PIDs are the time derivative of the target it
//! feeds them: checked against the finite difference of `slave.theta_des` over the ticks while
//! the stick turns smoothly, in both orientation modes.

use teleop_core::controller::{ControllerParams, SlaveFeedForward};
use teleop_core::kinematics::{Chula3, MasterArm};
use teleop_core::mapping::{OrientationMode, PositionGain};
use teleop_core::params::defaults;
use teleop_core::{Controller, TickInputs};

/// Settings under which each slave torque is exactly its actuator's reference rate: a pure
/// setpoint-rate derivative term (`kd = 1`, weight 1, no filter, `kp = ki = 0`) against a
/// measured rate of zero, no output limit in reach, no feed-forward, and no damping of the
/// rate solve.
fn rate_probe(mode: OrientationMode) -> ControllerParams {
    let mut p = defaults::controller();
    for g in &mut p.slave_pid {
        (g.kp, g.ki, g.kd, g.tf, g.setpoint_rate_weight, g.output_limit) = (0.0, 0.0, 1.0, 0.0, 1.0, 1e4);
    }
    p.orientation_mode = mode;
    p.reference_rate_damping = 0.0;
    p.slave_feedforward = SlaveFeedForward::None;
    p
}

/// Worst `|thetad_des - d(theta_des)/dt|` over a smooth turn of the stick's wrist (central
/// differences over 1 ms ticks), and the largest reference rate, rad/s.
fn worst_rate_error(mode: OrientationMode, gr: f64, master_q0: [f64; 6]) -> (f64, f64) {
    let master = MasterArm::new(defaults::master_arm());
    let slave = Chula3::new(defaults::chula3());
    let mut ctl = Controller::new(master, slave, rate_probe(mode)).unwrap();
    ctl.set_gains(PositionGain::scalar(1.0), gr).unwrap();
    let ts = ctl.params().ts;
    let home = slave.home_joints().unwrap().q;
    // Wrist rates of the stick, rad/s: every direction of rotation at once.
    let qd = [0.0, 0.0, 0.0, 0.4, -0.3, 0.5];
    let mut inp = TickInputs {
        master_q: master_q0,
        master_qd: qd,
        slave_theta: slave.five_bar().actuators_from_joints(&home),
        enable: true,
        ..Default::default()
    };
    let mut thetas = Vec::new();
    let mut rates = Vec::new();
    for _ in 0..400 {
        // The target does not depend on the measured slave: a trial tick gives it, and the
        // slave is put there, so the rates are solved with the target's own Jacobian.
        inp.slave_theta = ctl.clone().step(&inp).slave_theta_des;
        let out = ctl.step(&inp);
        assert!(out.slave_tau.iter().all(|t| t.is_finite()));
        thetas.push(out.slave_theta_des);
        rates.push(out.slave_tau);
        for i in 0..6 {
            inp.master_q[i] += qd[i] * ts;
        }
    }
    let (mut worst, mut largest) = (0.0f64, 0.0f64);
    // The first tick anchors (its rate is that of the next).
    for k in 2..thetas.len() - 1 {
        for i in 0..6 {
            let fd = (thetas[k + 1][i] - thetas[k - 1][i]) / (2.0 * ts);
            worst = worst.max((rates[k][i] - fd).abs());
            largest = largest.max(fd.abs());
        }
    }
    (worst, largest)
}

fn homes() -> [[f64; 6]; 2] {
    let home = defaults::master_arm().home;
    // The paper runs' start: the wrist bent off the stick's gimbal singularity.
    let mut bent = home;
    bent[4] = 0.6;
    [home, bent]
}

#[test]
fn zyz_mode_reference_rates_are_the_targets_derivative() {
    for q0 in homes() {
        for gr in [0.5, 1.0, 2.0, 3.0] {
            let (worst, largest) = worst_rate_error(OrientationMode::PaperZyz, gr, q0);
            assert!(largest > 0.1, "the target turns ({largest} rad/s)");
            // The central difference's error, O(ts^2). (G_r w_m was off by twice the
            // largest rate: the target's rate about one axis reversed.)
            assert!(worst < 1e-4 * largest, "G_r {gr}, q0 {q0:?}: off by {worst} rad/s of {largest}");
        }
    }
}

#[test]
fn so3_mode_reference_rates_are_the_targets_derivative() {
    for q0 in homes() {
        for gr in [0.5, 1.0, 2.0, 3.0] {
            let (worst, largest) = worst_rate_error(OrientationMode::So3, gr, q0);
            assert!(largest > 0.1, "the target turns ({largest} rad/s)");
            // (G_r w_m was off by 0.7 % to 7 % of the largest rate after a 0.2 rad turn at
            // G_r != 1: the rate of exp(G_r phi) is J(G_r phi) G_r J(phi)^-1 w_m.)
            assert!(worst < 1e-4 * largest, "G_r {gr}, q0 {q0:?}: off by {worst} rad/s of {largest}");
        }
    }
}
