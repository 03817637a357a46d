//! The teleop_controller FMU under abuse: huge steps, impossible measurements, edited FMU
//! states, edited or missing data files.

#[path = "../../plant-fmus/tests/fmi_harness/mod.rs"]
mod harness;

use harness::Fmu;
use modeldescription::ffi::{FMI2_ERROR, FMI2_OK};
use teleop_controller::{TeleopController, MAX_TICKS_PER_STEP};
use teleop_core::params::{CHULA3_JSON, CONTROLLER_JSON, MASTER_ARM_JSON};
use teleop_core::Status;

fn api() -> harness::Api {
    fmi_api!(teleop_controller::__fmi2_exports)
}

const TS: f64 = 0.001;

#[test]
fn a_step_of_more_ticks_than_the_bound_is_refused_at_once_and_changes_nothing() {
    let fmu = Fmu::<TeleopController>::ready(api(), &[]);
    fmu.run(0.0, TS, 3);
    let before = fmu.all_reals();
    for h in [1e308, 1e3, TS * (MAX_TICKS_PER_STEP + 1) as f64] {
        let started = std::time::Instant::now();
        assert_eq!(fmu.step(0.003, h), FMI2_ERROR, "h = {h}");
        assert!(started.elapsed().as_secs_f64() < 0.05, "h = {h} took {:?}", started.elapsed());
        let last = fmu.messages().last().cloned().unwrap_or_default();
        assert!(last.contains(&format!("more than the {MAX_TICKS_PER_STEP} one fmi2DoStep")), "{last}");
        assert_eq!(fmu.all_reals(), before, "h = {h}: nothing changed");
    }
    assert_eq!(fmu.get_integer("ticks"), 3);
    assert_eq!(fmu.step(0.003, 0.5), FMI2_OK);
    assert_eq!(fmu.get_integer("ticks"), 503);
}

#[test]
fn impossible_measurements_are_flagged_with_safe_outputs() {
    let fmu = Fmu::<TeleopController>::ready(api(), &[]);
    fmu.run(0.0, TS, 3);
    let mut t = 0.003;
    let home = fmu.get("master.q[2]");
    for (name, value) in
        [("master.qd[3]", 7e307), ("master.q[2]", home + 10.0), ("master.q[2]", 1e300), ("slave.thetad[1]", 1e300)]
    {
        fmu.set(name, value);
        assert_eq!(fmu.step(t, TS), FMI2_OK, "{name} = {value}");
        t += TS;
        assert!(fmu.non_finite().is_empty(), "{name} = {value}: {:?}", fmu.non_finite());
        assert_eq!(fmu.get_integer("status") & i32::from(Status::IMPLAUSIBLE_INPUT), 256, "{name} = {value}");
        assert_eq!(fmu.get_array::<6>("slave.tau"), [0.0; 6]);
        assert_eq!(fmu.get_array::<6>("master.tau"), [0.0; 6]);
        fmu.set(name, if name == "master.q[2]" { home } else { 0.0 });
    }
    fmu.run(t, TS, 1);
    assert_eq!(fmu.get_integer("status") & i32::from(Status::IMPLAUSIBLE_INPUT), 0, "plausible again");
}

#[test]
fn every_edited_state_is_refused_or_runs_on_finite() {
    // With the paper's cylinder wall, so the state carries a wall proxy.
    let fmu = Fmu::<TeleopController>::new(api());
    fmu.set_integer("wall.shape", 1);
    fmu.initialize(&[]);
    let home = fmu.get("master.q[1]");
    for k in 0..20 {
        fmu.set("master.q[1]", home + 1e-3 * k as f64);
        fmu.run(k as f64 * TS, TS, 1);
    }
    let good = fmu.state_bytes();
    let (refused, accepted) = fmu.abuse_state(&good, TS, 3);
    assert!(refused > 0 && accepted > 0, "refused {refused}, accepted {accepted}");
}

#[test]
fn its_data_files_are_used_or_refused_never_ignored() {
    let files =
        [("master_arm.json", MASTER_ARM_JSON), ("chula3.json", CHULA3_JSON), ("controller.json", CONTROLLER_JSON)];
    let check = |bad| harness::check_resources::<TeleopController>(api, &files, bad);
    check(("controller.json", "/reference_rate_damping", 1.2e77, "reference_rate_damping"));
    check(("master_arm.json", "/torque_limit/2", -20.0, "torque_limit[2]"));
    check(("master_arm.json", "/links/2/d", 1e308, "links[2].d"));
    // A file edited within range is the one used: slower plausible rates flag a rate the
    // shipped file accepts.
    let slow = harness::edit_json(MASTER_ARM_JSON, "/plausible/max_rate/0", serde_json::json!(0.01));
    let edited =
        [("master_arm.json", slow), ("chula3.json", CHULA3_JSON.into()), ("controller.json", CONTROLLER_JSON.into())];
    let (dir, uri) = harness::resource_folder("controller-edited", &edited);
    for (resources, flagged) in [(Some(uri.as_str()), 256), (None, 0)] {
        let fmu = Fmu::<TeleopController>::with_resources(api(), resources).unwrap();
        fmu.initialize(&[]);
        fmu.set("master.qd[1]", 0.1);
        fmu.run(0.0, TS, 1);
        assert_eq!(fmu.get_integer("status") & 256, flagged, "{resources:?}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_mapping_frame_that_is_not_a_rotation_is_refused_with_a_log_line() {
    let mirror = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0];
    let sheared = [1.0, 0.5, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    for name in ["mapping.frame_m", "mapping.frame_s"] {
        for bad in [mirror, sheared] {
            let fmu = Fmu::<TeleopController>::new(api());
            fmu.set_array(name, &bad);
            assert_eq!(fmu.try_initialize(), FMI2_ERROR, "{name} = {bad:?}");
            let log = fmu.messages();
            assert!(log.iter().any(|m| m.contains(name) && m.contains("must be a rotation")), "{log:?}");
        }
    }
    // A rotation is taken: the shipped slave frame turned about its own z axis by 0.6 rad
    // (F_s RotZ(0.6): only gamma moves) keeps the home off the singularity in mode 1.
    let fmu = Fmu::<TeleopController>::new(api());
    fmu.set_integer("orientation_mode", 1);
    let (c, s) = (0.6f64.cos(), 0.6f64.sin());
    fmu.set_array("mapping.frame_s", &[0.0, 0.0, 1.0, -s, -c, 0.0, c, -s, 0.0]);
    assert_eq!(fmu.try_initialize(), FMI2_OK, "{:?}", fmu.messages());
    fmu.run(0.0, TS, 3);
    assert_eq!(fmu.get_integer("status") & i32::from(Status::EULER_DEGENERATE), 0);
    // And it is the one used: the identity puts the tool's home on the singularity.
    let fmu = Fmu::<TeleopController>::new(api());
    fmu.set_integer("orientation_mode", 1);
    fmu.set_array("mapping.frame_s", &[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]);
    assert_eq!(fmu.try_initialize(), FMI2_OK, "{:?}", fmu.messages());
    fmu.run(0.0, TS, 3);
    assert_ne!(fmu.get_integer("status") & i32::from(Status::EULER_DEGENERATE), 0);
}
