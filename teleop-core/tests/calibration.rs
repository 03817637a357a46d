//! Calibrated kinematics and the identification of a calibration: the calibrated Chula III's
//! closed-form inverse against its own forward kinematics, corrections recovered from poses of
//! a known geometry, and the controller taking a calibration (file, checks, a change between
//! ticks without a jump).

mod common;

use common::Rng;
use teleop_core::controller::ControllerParams;
use teleop_core::kinematics::calibration::{
    Calibration, Chula3Calibration, Chula3Lengths, MasterCalibration, PoseSample, Residuals,
};
use teleop_core::kinematics::{Chula3, MasterArm};
use teleop_core::math::rotation_angle;
use teleop_core::params::{self, defaults};
use teleop_core::Controller;

fn some_slave_calibration(rng: &mut Rng) -> Chula3Calibration {
    Chula3Calibration {
        length_error: Chula3Lengths::from_array(core::array::from_fn(|_| rng.uniform(-0.5e-3, 0.5e-3))),
        zero_offset: core::array::from_fn(|_| rng.uniform(-0.005, 0.005)),
    }
}

fn some_master_calibration(rng: &mut Rng) -> MasterCalibration {
    MasterCalibration {
        d_error: core::array::from_fn(|_| rng.uniform(-0.5e-3, 0.5e-3)),
        zero_offset: core::array::from_fn(|_| rng.uniform(-0.005, 0.005)),
    }
}

/// Joints within the middle of the limits (away from the stops, so the nearest solution is
/// the one the pose came from).
fn inner(rng: &mut Rng, lo: &[f64; 6], hi: &[f64; 6]) -> [f64; 6] {
    let (a, b): ([f64; 6], [f64; 6]) = (
        core::array::from_fn(|i| lo[i] + 0.2 * (hi[i] - lo[i])),
        core::array::from_fn(|i| hi[i] - 0.2 * (hi[i] - lo[i])),
    );
    rng.within(&a, &b)
}

#[test]
fn the_calibrated_slaves_inverse_inverts_its_forward_kinematics() {
    let mut rng = Rng::new(7);
    let nominal = Chula3::new(defaults::chula3());
    for _ in 0..50 {
        let arm = nominal.calibrated(&some_slave_calibration(&mut rng));
        let q = inner(&mut rng, &arm.params.joint_min, &arm.params.joint_max);
        let pose = arm.forward(&q);
        let near: [f64; 6] = core::array::from_fn(|i| q[i] + 0.01);
        let sol = arm.inverse(&pose, &near).expect("reachable");
        // The encoders' joints come back (not the geometry's, which differ by the zeros).
        assert!(sol.q.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-8), "{:?} vs {q:?}", sol.q);
        let back = arm.forward(&sol.q);
        assert!((back.p - pose.p).norm() < 1e-12 && rotation_angle(&back.r, &pose.r) < 1e-9);
        // The nominal arm puts the same encoder reading elsewhere: the calibration matters.
        assert!((nominal.forward(&q).p - pose.p).norm() > 1e-5);
        // Every geometric solution is one of the calibrated arm's.
        let all = arm.inverse_all(&pose, &near).unwrap();
        for s in &all.q[..all.count] {
            let p = arm.forward(s);
            assert!((p.p - pose.p).norm() < 1e-9 && rotation_angle(&p.r, &pose.r) < 1e-8);
        }
    }
}

#[test]
fn a_calibration_replaces_the_one_before() {
    let mut rng = Rng::new(3);
    let (c1, c2) = (some_master_calibration(&mut rng), some_master_calibration(&mut rng));
    let m = MasterArm::new(defaults::master_arm());
    assert_eq!(m.calibrated(&c1).calibrated(&c2), m.calibrated(&c2));
    assert_eq!(m.calibrated(&MasterCalibration::default()), m);
    let s = Chula3::new(defaults::chula3());
    let (d1, d2) = (some_slave_calibration(&mut rng), some_slave_calibration(&mut rng));
    assert_eq!(s.calibrated(&d1).calibrated(&d2), s.calibrated(&d2));
}

#[test]
fn identification_recovers_a_known_geometry() {
    let mut rng = Rng::new(11);
    // The Chula III: all ten corrections are seen.
    let nominal = Chula3::new(defaults::chula3());
    let truth = some_slave_calibration(&mut rng);
    let arm = nominal.calibrated(&truth);
    let samples: Vec<_> = (0..30)
        .map(|_| {
            let q = inner(&mut rng, &arm.params.joint_min, &arm.params.joint_max);
            PoseSample { q, pose: arm.forward(&q) }
        })
        .collect();
    let (found, fit) = Chula3Calibration::identify(&nominal, &samples);
    assert_eq!(fit.rank, Chula3Calibration::PARAMETERS);
    assert!(fit.residuals.max_position < 1e-9 && fit.residuals.max_rotation < 1e-8, "{:?}", fit.residuals);
    let (a, b) = (found.length_error.to_array(), truth.length_error.to_array());
    assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9), "{a:?} vs {b:?}");
    assert!(found.zero_offset.iter().zip(&truth.zero_offset).all(|(x, y)| (x - y).abs() < 1e-9));

    // The master: rank 10 (the rod's twist and joint 4's zero turn about one axis; the
    // slider's zero and d4 slide along it), yet every pose is fitted.
    let nominal = MasterArm::new(defaults::master_arm());
    let truth = some_master_calibration(&mut rng);
    let arm = nominal.calibrated(&truth);
    let pose_at = |rng: &mut Rng| {
        let q = inner(rng, &arm.params.joint_min, &arm.params.joint_max);
        PoseSample { q, pose: arm.forward(&q) }
    };
    let samples: Vec<_> = (0..30).map(|_| pose_at(&mut rng)).collect();
    let (found, fit) = MasterCalibration::identify(&nominal, &samples);
    assert_eq!(fit.rank, 10);
    let unseen: Vec<_> = (0..30).map(|_| pose_at(&mut rng)).collect();
    let check = Residuals::of(&unseen, |q| nominal.calibrated(&found).forward(q));
    assert!(check.max_position < 1e-9 && check.max_rotation < 1e-8, "{check:?}");
    assert!((found.zero_offset[2] + found.zero_offset[3] - truth.zero_offset[2] - truth.zero_offset[3]).abs() < 1e-9);
    assert!((found.d_error[1] - truth.d_error[1]).abs() < 1e-9);
}

#[test]
fn the_controller_takes_a_calibration_from_its_file_and_checks_it() {
    let text = params::CONTROLLER_JSON.replacen(
        "\"ts\"",
        "\"calibration\": { \"master\": { \"d_error\": [0, 0.0004, 0, 0, 0, 0], \"zero_offset\": [0.002, 0, 0, 0, 0, 0] }, \
         \"slave\": { \"length_error\": { \"shoulder_height\": 0.0003, \"upper_arm\": 0, \"forearm\": 0, \"tool\": 0 }, \
         \"zero_offset\": [0, 0, 0, 0, 0, 0.003] } },\n  \"ts\"",
        1,
    );
    let p: ControllerParams = params::parse("controller.json", &text).unwrap();
    assert_eq!(p.calibration.master.d_error[1], 0.0004);
    assert_eq!(p.calibration.slave.length_error.shoulder_height, 0.0003);
    let ctl = Controller::new(MasterArm::new(defaults::master_arm()), Chula3::new(defaults::chula3()), p).unwrap();
    assert_eq!(ctl.master().calibration(), &p.calibration.master);
    assert_eq!(ctl.slave().calibration(), &p.calibration.slave);

    // A zero offset of 11 degrees is a wrong data file, not a calibration.
    let bad = text.replacen("\"zero_offset\": [0.002", "\"zero_offset\": [0.2", 1);
    let e = params::parse::<ControllerParams>("controller.json", &bad).unwrap_err().to_string();
    assert!(e.contains("zero_offset") && e.contains("0.2"), "{e}");
    let mut p = defaults::controller();
    p.calibration.master.d_error[0] = f64::NAN;
    assert!(Controller::new(MasterArm::new(defaults::master_arm()), Chula3::new(defaults::chula3()), p).is_err());
}

#[test]
fn a_new_calibration_between_ticks_does_not_move_the_slaves_target() {
    let mut ctl = Controller::from_defaults();
    let inp = common::home_inputs(true);
    for _ in 0..5 {
        ctl.step(&inp);
    }
    let before = ctl.step(&inp);
    let mut p = *ctl.params();
    p.calibration = Calibration {
        master: some_master_calibration(&mut Rng::new(5)),
        slave: some_slave_calibration(&mut Rng::new(6)),
    };
    ctl.set_params(p).unwrap();
    let after = ctl.step(&inp);
    // The estimates move with the geometry (the slave's tool by about a millimetre) ...
    let moved = (0..3).map(|i| (after.x_s[i] - before.x_s[i]).powi(2)).sum::<f64>().sqrt();
    assert!(moved > 1e-4, "the slave's pose estimate moved {moved} m");
    // ... but the mapping re-anchors there: the joint target stays where the slave is.
    let jump = (0..6).map(|i| (after.slave_q_des[i] - before.slave_q_des[i]).abs()).fold(0.0, f64::max);
    assert!(jump < 1e-6, "the target jumped {jump} rad");
}
