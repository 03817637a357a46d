//! The chula3 FMU through its generated fmi2* functions: home start, payload, FMU state (also
//! across instances with different payloads), reset.

#[path = "../../tests/fmi_harness/mod.rs"]
mod harness;

use chula3::Chula3Fmu;
use harness::Fmu;

fn api() -> harness::Api {
    fmi_api!(chula3::__fmi2_exports)
}

const OUTPUTS: [&str; 10] =
    ["theta[1]", "theta[2]", "theta[3]", "theta[5]", "thetad[2]", "thetad[3]", "x[1]", "x[3]", "R[1]", "time"];

/// An instance with `rig` set, then `params`, initialized.
fn ready_with_rig(rig: bool, params: &[(&str, f64)]) -> Fmu<Chula3Fmu> {
    let fmu = Fmu::<Chula3Fmu>::new(api());
    fmu.set_bool("rig", rig);
    fmu.initialize(params);
    fmu
}

#[test]
fn starts_at_the_home_pose_of_chula3_json() {
    // The exact model: its pose is chula3.json's (the true rig's is off by its calibration).
    let fmu = ready_with_rig(false, &[]);
    let p = teleop_core::params::defaults::chula3();
    let (x, r) = (fmu.get_array::<3>("x"), fmu.get_array::<9>("R"));
    for i in 0..3 {
        assert!((x[i] - p.home_position[i]).abs() < 1e-4, "x[{}] {} (encoder-free true pose)", i + 1, x[i]);
    }
    for i in 0..9 {
        assert!((r[i] - p.home_rotation[i]).abs() < 1e-9, "R[{}]", i + 1);
    }
    assert_eq!(fmu.get("payload"), 2.0);
}

#[test]
fn fmu_state_round_trip_and_reset() {
    let fmu = Fmu::<Chula3Fmu>::ready(api(), &[]);
    fmu.set_array("tau", &[2.0, -5.0, 3.0, 0.1, -0.2, 0.05]);
    fmu.check_state_and_reset(&[], &OUTPUTS, 1e-3, 50, 200);
}

/// A state taken with 5 kg and restored into an instance initialized with none carries its
/// payload: the two instances then fall alike.
#[test]
fn a_restored_state_brings_its_payload() {
    let heavy = Fmu::<Chula3Fmu>::ready(api(), &[("payload", 5.0)]);
    let light = Fmu::<Chula3Fmu>::ready(api(), &[("payload", 0.0)]);
    let t = heavy.run(0.0, 1e-3, 20);
    let s = heavy.save();
    light.restore(s);
    heavy.run(t, 1e-3, 300);
    light.run(t, 1e-3, 300);
    assert_eq!(light.outputs(&OUTPUTS), heavy.outputs(&OUTPUTS));
    assert_eq!(light.get("payload"), 5.0);
    heavy.free_state(s);
}

/// The true rig by default: at home its tool is off the nominal pose by what the calibration
/// errors make (more than 0.05 mm, less than 2 mm) and it turns by less than a degree; with
/// `rig` false it is not.
#[test]
fn the_true_rig_is_the_default_and_rig_false_is_the_nominal_model() {
    let (rig, exact) = (Fmu::<Chula3Fmu>::ready(api(), &[]), ready_with_rig(false, &[]));
    assert!(rig.get_bool("rig") && !exact.get_bool("rig"));
    let p = teleop_core::params::defaults::chula3();
    let off: f64 = (0..3).map(|i| (rig.get_array::<3>("x")[i] - p.home_position[i]).powi(2)).sum::<f64>().sqrt();
    assert!(off > 0.05e-3 && off < 2e-3, "the rig's tool is {off} m off the nominal home");
    assert_eq!(rig.get_array::<6>("theta"), exact.get_array::<6>("theta"), "both start at the same encoder reading");
}

/// A state taken on the exact model and restored into an instance initialized on the rig
/// brings its model along: the two then fall alike.
#[test]
fn a_restored_state_brings_its_rig() {
    let exact = ready_with_rig(false, &[]);
    let rig = Fmu::<Chula3Fmu>::ready(api(), &[]);
    let t = exact.run(0.0, 1e-3, 20);
    let s = exact.save();
    rig.restore(s);
    exact.run(t, 1e-3, 300);
    rig.run(t, 1e-3, 300);
    assert_eq!(rig.outputs(&OUTPUTS), exact.outputs(&OUTPUTS));
    assert!(!rig.get_bool("rig"));
    exact.free_state(s);
}
