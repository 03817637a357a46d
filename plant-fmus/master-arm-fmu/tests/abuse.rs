//! The master_arm FMU under abuse: huge steps, edited FMU states, edited or missing data files.

#[path = "../../tests/fmi_harness/mod.rs"]
mod harness;

use harness::Fmu;
use master_arm::MasterArmFmu;
use modeldescription::ffi::FMI2_ERROR;
use plant_fmus::fmu::MAX_INTERNAL_STEPS;
use plant_fmus::models::defaults::MASTER_ARM_DYNAMICS_JSON;
use teleop_core::params::MASTER_ARM_JSON;

fn api() -> harness::Api {
    fmi_api!(master_arm::__fmi2_exports)
}

#[test]
fn a_step_of_more_internal_steps_than_the_bound_is_refused_at_once() {
    let fmu = Fmu::<MasterArmFmu>::ready(api(), &[]);
    let before = fmu.all_reals();
    for h in [1e3, 1e308] {
        let started = std::time::Instant::now();
        assert_eq!(fmu.step(0.0, h), FMI2_ERROR);
        assert!(started.elapsed().as_secs_f64() < 0.05, "h = {h} took {:?}", started.elapsed());
        let last = fmu.messages().last().cloned().unwrap_or_default();
        assert!(last.contains(&format!("more than the {MAX_INTERNAL_STEPS} one fmi2DoStep")), "{last}");
        assert_eq!(fmu.all_reals(), before);
    }
}

#[test]
fn every_edited_state_is_refused_or_runs_on_finite() {
    let fmu = Fmu::<MasterArmFmu>::ready(api(), &[]);
    fmu.set_array("hand.F", &[2.0, -1.0, 3.0]);
    fmu.run(0.0, 1e-3, 20);
    let good = fmu.state_bytes();
    let (refused, accepted) = fmu.abuse_state(&good, 1e-3, 3);
    assert!(refused > 0 && accepted > 0, "refused {refused}, accepted {accepted}");
}

#[test]
fn a_start_no_arm_can_be_in_is_refused_at_initialization() {
    let fmu = Fmu::<MasterArmFmu>::new(api());
    fmu.set("q0[2]", 1e300);
    assert_eq!(fmu.try_initialize(), FMI2_ERROR);
    let last = fmu.messages().last().cloned().unwrap_or_default();
    assert!(last.contains("q0: q = [") && last.contains("outside the arm's plausible envelope"), "{last}");
}

#[test]
fn its_data_files_are_used_or_refused_never_ignored() {
    let files = [("master_arm.json", MASTER_ARM_JSON), ("master_arm_dynamics.json", MASTER_ARM_DYNAMICS_JSON)];
    harness::check_resources::<MasterArmFmu>(
        api,
        &files,
        ("master_arm.json", "/torque_limit/0", -3.0, "torque_limit[0]"),
    );
    // A file edited within range is the one used: with joint 1's range starting at 0.05 rad,
    // the home (0) is in its end stop.
    let moved = harness::edit_json(MASTER_ARM_JSON, "/joint_min/0", serde_json::json!(-0.05));
    let moved = harness::edit_json(&moved, "/joint_max/0", serde_json::json!(-0.01));
    let moved = harness::edit_json(&moved, "/home/0", serde_json::json!(-0.02));
    let (dir, uri) = harness::resource_folder(
        "master-edited",
        &[("master_arm.json", moved), ("master_arm_dynamics.json", MASTER_ARM_DYNAMICS_JSON.into())],
    );
    for (resources, limits) in [(Some(uri.as_str()), 1), (None, 0)] {
        let fmu = Fmu::<MasterArmFmu>::with_resources(api(), resources).unwrap();
        fmu.initialize(&[]);
        assert_eq!(fmu.get_integer("limits") & 1, limits, "{resources:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
