//! The operator FMU under abuse: implausible stick inputs, huge parameters, edited FMU
//! states, edited or missing data files.

#[path = "../../tests/fmi_harness/mod.rs"]
mod harness;

use harness::Fmu;
use modeldescription::ffi::{FMI2_ERROR, FMI2_OK};
use operator::OperatorFmu;
use plant_fmus::models::defaults::OPERATOR_JSON;
use teleop_core::params::MASTER_ARM_JSON;

fn api() -> harness::Api {
    fmi_api!(operator::__fmi2_exports)
}

#[test]
fn stick_inputs_no_master_arm_produces_make_the_hand_let_go_with_finite_outputs() {
    let fmu = Fmu::<OperatorFmu>::ready(api(), &[]);
    fmu.run(0.0, 1e-3, 5);
    assert!(fmu.get_bool("deadman"));
    let home = fmu.get_array::<3>("x");
    let mut t = 0.005;
    for (name, value) in [("v[1]", 1e308), ("v[2]", -1e308), ("w[3]", 1e308), ("x[1]", 1e308), ("x[2]", 50.0)] {
        fmu.set(name, value);
        assert_eq!(fmu.step(t, 1e-3), FMI2_OK, "{name} = {value}: {:?}", fmu.messages().last());
        t += 1e-3;
        assert!(fmu.non_finite().is_empty(), "{name} = {value}: {:?}", fmu.non_finite());
        assert!(!fmu.get_bool("deadman"), "{name} = {value}: the hand holds a stick no arm has");
        assert_eq!(fmu.get_array::<3>("hand.F"), [0.0; 3]);
        fmu.set(name, 0.0);
        fmu.set_array("x", &home);
    }
    fmu.run(t, 1e-3, 1);
    assert!(fmu.get_bool("deadman"), "a plausible stick is held again");
}

#[test]
fn parameters_beyond_the_data_file_ranges_are_refused() {
    let fmu = Fmu::<OperatorFmu>::new(api());
    for (name, value) in
        [("amplitude_rot", 1e308), ("amplitude", 1e308), ("K", 1e308), ("x0[1]", 1e308), ("period", 1e308)]
    {
        let vr = fmu.vr(name);
        let st = unsafe { (api().set_real)(fmu.component(), &vr, 1, &value) };
        assert_eq!(st, FMI2_ERROR, "{name} = {value}");
    }
}

#[test]
fn every_edited_state_is_refused_or_runs_on_finite() {
    let fmu = Fmu::<OperatorFmu>::ready(api(), &[]);
    fmu.run(0.0, 1e-3, 20);
    let good = fmu.state_bytes();
    let (refused, accepted) = fmu.abuse_state(&good, 1e-3, 3);
    assert!(refused > 0 && accepted > 0, "refused {refused}, accepted {accepted}");
}

#[test]
fn its_data_files_are_used_or_refused_never_ignored() {
    let files = [("master_arm.json", MASTER_ARM_JSON), ("operator.json", OPERATOR_JSON)];
    harness::check_resources::<OperatorFmu>(api, &files, ("master_arm.json", "/links/2/d", 1e308, "links[2].d"));
    harness::check_resources::<OperatorFmu>(api, &files, ("operator.json", "/amplitude_rot", 1e308, "amplitude_rot"));
    // master_arm.json is the one used: with slow joints, a stick moving at 0.5 m/s is none.
    let slow = harness::edit_json(
        MASTER_ARM_JSON,
        "/plausible/max_rate",
        serde_json::json!([0.01, 0.01, 0.01, 0.01, 0.01, 0.01]),
    );
    let (dir, uri) = harness::resource_folder(
        "operator-edited",
        &[("master_arm.json", slow), ("operator.json", OPERATOR_JSON.into())],
    );
    for (resources, held) in [(Some(uri.as_str()), false), (None, true)] {
        let fmu = Fmu::<OperatorFmu>::with_resources(api(), resources).unwrap();
        fmu.initialize(&[]);
        fmu.set("v[1]", 0.5);
        fmu.run(0.0, 1e-3, 1);
        assert_eq!(fmu.get_bool("deadman"), held, "{resources:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
