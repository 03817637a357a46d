//! The chula3 FMU under abuse: huge steps, edited FMU states, edited or missing data files.

#[path = "../../tests/fmi_harness/mod.rs"]
mod harness;

use chula3::Chula3Fmu;
use harness::Fmu;
use modeldescription::ffi::{FMI2_ERROR, FMI2_OK};
use plant_fmus::fmu::MAX_INTERNAL_STEPS;
use plant_fmus::models::defaults::CHULA3_DYNAMICS_JSON;
use teleop_core::params::CHULA3_JSON;

fn api() -> harness::Api {
    fmi_api!(chula3::__fmi2_exports)
}

#[test]
fn a_step_of_more_internal_steps_than_the_bound_is_refused_at_once_and_changes_nothing() {
    let fmu = Fmu::<Chula3Fmu>::ready(api(), &[]);
    fmu.run(0.0, 1e-3, 3);
    let before = fmu.all_reals();
    for h in [1e3, 1e308, 1e-3 * (MAX_INTERNAL_STEPS + 1) as f64] {
        let started = std::time::Instant::now();
        assert_eq!(fmu.step(0.003, h), FMI2_ERROR, "h = {h}");
        assert!(started.elapsed().as_secs_f64() < 0.05, "h = {h} took {:?}", started.elapsed());
        let last = fmu.messages().last().cloned().unwrap_or_default();
        assert!(last.contains(&format!("more than the {MAX_INTERNAL_STEPS} one fmi2DoStep")), "{last}");
        assert_eq!(fmu.all_reals(), before, "h = {h}: nothing changed");
    }
    // At the bound a step is taken (and the instance goes on).
    assert_eq!(fmu.step(0.003, 1e-3 * MAX_INTERNAL_STEPS as f64 / 100.0), FMI2_OK);
}

#[test]
fn every_edited_state_is_refused_or_runs_on_finite() {
    let fmu = Fmu::<Chula3Fmu>::ready(api(), &[]);
    fmu.set_array("tau", &[5.0, -20.0, 10.0, 1.0, 0.5, 0.2]);
    fmu.run(0.0, 1e-3, 20);
    let good = fmu.state_bytes();
    let (refused, accepted) = fmu.abuse_state(&good, 1e-3, 3);
    assert!(refused > 0 && accepted > 0, "refused {refused}, accepted {accepted}");
}

#[test]
fn its_data_files_are_used_or_refused_never_ignored() {
    let files = [("chula3.json", CHULA3_JSON), ("chula3_dynamics.json", CHULA3_DYNAMICS_JSON)];
    harness::check_resources::<Chula3Fmu>(
        api,
        &files,
        ("chula3_dynamics.json", "/actuators/2/torque_limit", -150.0, "actuators[2].torque_limit"),
    );
    // A file edited within range is the one used: a lower torque limit saturates.
    let low = harness::edit_json(CHULA3_DYNAMICS_JSON, "/actuators/0/torque_limit", serde_json::json!(1.0));
    let (dir, uri) = harness::resource_folder(
        "chula3-edited",
        &[("chula3.json", CHULA3_JSON.into()), ("chula3_dynamics.json", low)],
    );
    for (resources, saturated) in [(Some(uri.as_str()), 1), (None, 0)] {
        let fmu = Fmu::<Chula3Fmu>::with_resources(api(), resources).unwrap();
        fmu.initialize(&[]);
        fmu.set("tau[1]", 5.0);
        fmu.run(0.0, 1e-3, 1);
        assert_eq!(fmu.get_integer("saturated") & 1, saturated, "{resources:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}
