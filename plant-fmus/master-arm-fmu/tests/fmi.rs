//! The master_arm FMU through its generated fmi2* functions: start pose against Table 1's
//! forward kinematics, FMU state, reset, a discarded step, the integrator parameter.

#[path = "../../tests/common/mod.rs"]
mod common;
#[path = "../../tests/fmi_harness/mod.rs"]
mod harness;

use harness::Fmu;
use master_arm::MasterArmFmu;
use modeldescription::ffi::{FMI2_DISCARD, FMI2_ERROR};
use teleop_core::kinematics::MasterArm;
use teleop_core::math::rot_to_row_major;

fn api() -> harness::Api {
    fmi_api!(master_arm::__fmi2_exports)
}

#[test]
fn start_pose_is_table_1s_forward_kinematics_of_q0() {
    let arm = teleop_core::params::defaults::master_arm();
    let fk = MasterArm::new(arm);
    let mut rng = common::Rng::new(7);
    for _ in 0..20 {
        let q0: [f64; 6] = core::array::from_fn(|i| rng.uniform(arm.joint_min[i], arm.joint_max[i]));
        let params: Vec<(String, f64)> = (0..6).map(|i| (format!("q0[{}]", i + 1), q0[i])).collect();
        let params: Vec<(&str, f64)> = params.iter().map(|(n, v)| (n.as_str(), *v)).collect();
        // The exact model: its pose is Table 1's (the true rig's is off by its calibration).
        let fmu = Fmu::<MasterArmFmu>::new(api());
        fmu.set_bool("rig", false);
        fmu.initialize(&params);
        let pose = fk.forward(&q0);
        let (x, r) = (fmu.get_array::<3>("x"), fmu.get_array::<9>("R"));
        let expect_r = rot_to_row_major(&pose.r);
        for i in 0..3 {
            assert!((x[i] - pose.p[i]).abs() < 1e-15, "x[{}]: {} vs {}", i + 1, x[i], pose.p[i]);
        }
        for i in 0..9 {
            assert!((r[i] - expect_r[i]).abs() < 1e-15, "R[{}]", i + 1);
        }
        assert_eq!(fmu.get_array::<3>("v"), [0.0; 3]);
    }
}

#[test]
fn fmu_state_round_trip_and_reset() {
    let fmu = Fmu::<MasterArmFmu>::ready(api(), &[]);
    fmu.set_array("hand.F", &[1.0, -2.0, 3.0]);
    fmu.set_array("tau", &[0.1, 0.0, 0.5, 0.01, 0.0, 0.0]);
    let outputs = ["q[1]", "q[2]", "q[3]", "q[6]", "qd[1]", "qd[3]", "x[1]", "x[3]", "v[2]", "R[5]", "w[1]", "time"];
    fmu.check_state_and_reset(&[], &outputs, 1e-3, 100, 100);
}

/// Full torque for 10 s in 10 ms internal steps: far beyond what the wrist's friction and
/// stops allow an explicit method.
fn hammer(fmu: &Fmu<MasterArmFmu>) -> i32 {
    fmu.set_array("tau", &[3.0, 3.0, 20.0, 0.5, 0.5, 0.5]);
    let mut t = 0.0;
    loop {
        let s = fmu.step(t, 0.01);
        t += 0.01;
        if s != 0 || t > 10.0 {
            break s;
        }
    }
}

#[test]
fn a_step_that_blows_up_is_discarded_with_a_message() {
    let fmu = Fmu::<MasterArmFmu>::new(api());
    fmu.set_integer("integrator", 2);
    fmu.initialize(&[("h_internal", 0.01)]);
    let status = hammer(&fmu);
    assert_eq!(status, FMI2_DISCARD, "{:?}", fmu.messages());
    assert!(fmu.messages().iter().any(|m| m.contains("non-finite")), "{:?}", fmu.messages());
    assert!(fmu.get("q[1]").is_finite(), "the state before the failed step is kept");
}

#[test]
fn the_implicit_default_survives_steps_that_break_rk4() {
    let fmu = Fmu::<MasterArmFmu>::ready(api(), &[("h_internal", 0.01)]);
    assert_eq!(hammer(&fmu), 0, "{:?}", fmu.messages());
    // Every joint ends pressed into its upper stop, at rest.
    let max = teleop_core::params::defaults::master_arm().joint_max;
    for i in 0..6 {
        assert!(fmu.get(&format!("q[{}]", i + 1)) > max[i], "joint {}", i + 1);
        assert!(fmu.get(&format!("qd[{}]", i + 1)).abs() < 1e-3, "joint {}", i + 1);
    }
    let refused = Fmu::<MasterArmFmu>::new(api());
    assert_eq!(refused.try_set_integer("integrator", 3), FMI2_ERROR, "outside [1, 2]");
    assert!(refused.messages().iter().any(|m| m.contains("integrator")), "{:?}", refused.messages());
}

/// A state taken on the exact model and restored into an instance initialized on the true rig
/// (the default) brings its model along: the two then move alike under the same inputs.
#[test]
fn a_restored_state_brings_its_rig() {
    let exact = Fmu::<MasterArmFmu>::new(api());
    exact.set_bool("rig", false);
    exact.initialize(&[]);
    let rig = Fmu::<MasterArmFmu>::ready(api(), &[]);
    assert!(rig.get_bool("rig") && !exact.get_bool("rig"));
    assert_ne!(rig.get_array::<3>("x"), exact.get_array::<3>("x"), "the rig's stick is off the nominal pose");
    let outputs = ["q[1]", "q[2]", "q[3]", "q[5]", "qd[2]", "x[1]", "x[3]", "R[5]", "time"];
    for fmu in [&exact, &rig] {
        fmu.set_array("hand.F", &[1.0, -2.0, 3.0]);
    }
    let t = exact.run(0.0, 1e-3, 20);
    let s = exact.save();
    rig.restore(s);
    exact.run(t, 1e-3, 300);
    rig.run(t, 1e-3, 300);
    assert_eq!(rig.outputs(&outputs), exact.outputs(&outputs));
    assert!(!rig.get_bool("rig"));
    exact.free_state(s);
}
