//! The operator FMU through its generated fmi2* functions: no force at the start, the
//! spring-damper formula, letting go of a stick that is not a pose, FMU state, reset.

#[path = "../../tests/fmi_harness/mod.rs"]
mod harness;

use harness::Fmu;
use operator::OperatorFmu;

fn api() -> harness::Api {
    fmi_api!(operator::__fmi2_exports)
}

#[test]
fn reference_starts_at_the_stick_so_nothing_pushes_at_first() {
    let fmu = Fmu::<OperatorFmu>::new(api());
    // The stick somewhere else than the master's home.
    fmu.set_array("x", &[0.40, 0.05, 0.02]);
    fmu.initialize(&[]);
    assert_eq!(fmu.get_array::<3>("x_ref"), [0.40, 0.05, 0.02]);
    assert_eq!(fmu.get_array::<3>("hand.F"), [0.0; 3]);
    fmu.run(0.0, 1e-3, 1);
    let f = fmu.get_array::<3>("hand.F");
    assert!(f.iter().all(|v| v.abs() < 1e-6), "{f:?}");
}

#[test]
fn hand_force_is_k_times_the_offset_minus_b_times_the_velocity() {
    let fmu = Fmu::<OperatorFmu>::ready(api(), &[("K", 250.0), ("B", 6.0)]);
    let t = fmu.run(0.0, 1e-3, 1500);
    let (x, v) = ([0.43, 0.02, -0.01], [0.1, -0.2, 0.05]);
    fmu.set_array("x", &x);
    fmu.set_array("v", &v);
    fmu.run(t, 1e-3, 1);
    let (f, x_ref) = (fmu.get_array::<3>("hand.F"), fmu.get_array::<3>("x_ref"));
    for i in 0..3 {
        assert_eq!(f[i], 250.0 * (x_ref[i] - x[i]) - 6.0 * v[i], "hand.F[{}]", i + 1);
    }
}

#[test]
fn fmu_state_round_trip_and_reset() {
    let fmu = Fmu::<OperatorFmu>::ready(api(), &[]);
    fmu.set_array("v", &[0.01, 0.0, -0.02]);
    let outputs = ["hand.F[1]", "hand.F[3]", "hand.M[2]", "x_ref[1]", "x_ref[2]", "R_ref[4]", "time"];
    fmu.check_state_and_reset(&[], &outputs, 1e-3, 300, 300);
}

/// What `fmpy.ssp.simulate_ssp` sends in its first step: every connection at 0, so `R` is
/// not a rotation. The hand lets go (no wrench, deadman off) and grips the first real pose.
#[test]
fn the_hand_lets_go_of_a_stick_that_is_not_a_pose_and_grips_the_first_real_one() {
    let fmu = Fmu::<OperatorFmu>::ready(api(), &[]);
    assert!(fmu.get_bool("deadman"), "on the stick at its start values (the master's home)");
    for name in ["x", "v", "w"] {
        fmu.set_array(name, &[0.0; 3]);
    }
    fmu.set_array("R", &[0.0; 9]);
    assert!(!fmu.get_bool("deadman"), "deadman depends on the stick directly");
    let t = fmu.run(0.0, 1e-3, 1);
    assert!(!fmu.get_bool("deadman"));
    assert_eq!((fmu.get_array::<3>("hand.F"), fmu.get_array::<3>("hand.M")), ([0.0; 3], [0.0; 3]));

    let arm = teleop_core::params::defaults::master_arm();
    let pose = teleop_core::kinematics::MasterArm::new(arm).forward(&[0.1, 1.3, 0.45, 0.2, -0.3, 0.1]);
    fmu.set_array("x", pose.p.as_slice());
    fmu.set_array("R", &teleop_core::math::rot_to_row_major(&pose.r));
    fmu.run(t, 1e-3, 1);
    assert!(fmu.get_bool("deadman"));
    // The script fades in from the gripped pose: 2 ms in, the reference has hardly left it.
    let (x_ref, f) = (fmu.get_array::<3>("x_ref"), fmu.get_array::<3>("hand.F"));
    for i in 0..3 {
        assert!((x_ref[i] - pose.p[i]).abs() < 1e-6, "x_ref {x_ref:?} vs {:?}", pose.p);
        assert!(f[i].abs() < 1e-3, "hand.F {f:?}");
    }
}

/// Two importers reaching the same communication points by different arithmetic, `k h` and
/// `h` added up (as `fmpy.ssp.simulate_ssp` does: a few ulps apart), get the same hand:
/// otherwise the closed loop amplifies the rounding into visible differences between them.
#[test]
fn communication_points_a_few_ulps_apart_drive_the_same_motion() {
    let (grid, summed) = (Fmu::<OperatorFmu>::ready(api(), &[]), Fmu::<OperatorFmu>::ready(api(), &[]));
    let h = 1e-3;
    let mut t_summed = 0.0;
    let mut apart = 0;
    let outputs =
        ["hand.F[1]", "hand.F[2]", "hand.F[3]", "hand.M[1]", "hand.M[2]", "hand.M[3]", "x_ref[1]", "R_ref[2]"];
    for k in 0..2000 {
        let t_grid = k as f64 * h;
        apart += usize::from(t_grid != t_summed);
        assert_eq!(grid.step(t_grid, h), 0);
        assert_eq!(summed.step(t_summed, h), 0);
        t_summed += h;
        assert_eq!(grid.outputs(&outputs), summed.outputs(&outputs), "after the step from {t_grid} s");
    }
    assert!(apart > 1000, "the two time bases differ at most points: {apart}");
}
