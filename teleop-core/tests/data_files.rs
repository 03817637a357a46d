//! The data files are checked when read: every number within its field's range, fields that
//! relate consistent, and the error names the file, the field and the value.

use teleop_core::controller::ControllerParams;
use teleop_core::kinematics::{Chula3Params, MasterArmParams};
use teleop_core::params::{self, DataFile, CHULA3_JSON, CONTROLLER_JSON, MASTER_ARM_JSON};

/// The shipped text with the number at `pointer` (a JSON pointer) replaced by `value`.
fn edited(json: &str, pointer: &str, value: serde_json::Value) -> String {
    let mut v: serde_json::Value = serde_json::from_str(json).unwrap();
    *v.pointer_mut(pointer).unwrap_or_else(|| panic!("no {pointer}")) = value;
    v.to_string()
}

fn refused<T: DataFile + std::fmt::Debug>(json: &str, pointer: &str, value: f64, field: &str) -> String {
    let text = edited(json, pointer, serde_json::json!(value));
    let e = params::parse::<T>("my.json", &text).expect_err(&format!("{pointer} = {value} accepted")).to_string();
    assert!(e.starts_with("my.json: "), "{e}");
    assert!(e.contains(field) && e.contains(&format!("{value}")), "{pointer} = {value}: {e}");
    e
}

#[test]
fn the_shipped_files_pass() {
    params::parse::<MasterArmParams>("master_arm.json", MASTER_ARM_JSON).unwrap();
    params::parse::<Chula3Params>("chula3.json", CHULA3_JSON).unwrap();
    params::parse::<ControllerParams>("controller.json", CONTROLLER_JSON).unwrap();
}

#[test]
fn numbers_outside_their_range_are_refused_naming_file_field_and_value() {
    // A negative torque limit made the tick's clamp panic (min > max).
    let e = refused::<MasterArmParams>(MASTER_ARM_JSON, "/torque_limit/1", -3.0, "`torque_limit[1]` = -3");
    assert!(e.contains("outside its range [0.000001, 10000]"), "{e}");
    // A link length of 1e308 gave NaN positions.
    refused::<MasterArmParams>(MASTER_ARM_JSON, "/links/2/d", 1e308, "`links[2].d`");
    refused::<MasterArmParams>(MASTER_ARM_JSON, "/plausible/max_rate/0", 0.0, "`plausible.max_rate[0]`");
    // A least-squares damping of 1.2e77 overflowed to NaN torques.
    refused::<ControllerParams>(CONTROLLER_JSON, "/reference_rate_damping", 1.2e77, "`reference_rate_damping`");
    refused::<ControllerParams>(CONTROLLER_JSON, "/slave_pid/3/output_limit", -1.0, "`slave_pid[3].output_limit`");
    refused::<ControllerParams>(CONTROLLER_JSON, "/ts", 0.0, "`ts`");
    refused::<Chula3Params>(CHULA3_JSON, "/upper_arm", 1e300, "`upper_arm`");
    refused::<Chula3Params>(CHULA3_JSON, "/home_rotation/4", -2.0, "`home_rotation[4]`");
}

#[test]
fn fields_that_contradict_each_other_are_refused() {
    let swapped = edited(MASTER_ARM_JSON, "/joint_min/0", serde_json::json!(1.5));
    let e = params::parse::<MasterArmParams>("m.json", &swapped).unwrap_err().to_string();
    assert!(e.contains("joint_min[0] = 1.5 must be below joint_max[0]"), "{e}");
    let home_out = edited(MASTER_ARM_JSON, "/home/2", serde_json::json!(0.9));
    let e = params::parse::<MasterArmParams>("m.json", &home_out).unwrap_err().to_string();
    assert!(e.contains("home[2] = 0.9 is outside"), "{e}");
    let unreachable = edited(CHULA3_JSON, "/home_position/0", serde_json::json!(3.0));
    let e = params::parse::<Chula3Params>("c.json", &unreachable).unwrap_err().to_string();
    assert!(e.contains("not reachable"), "{e}");
}

#[test]
fn a_number_without_a_declared_range_is_refused() {
    let v: serde_json::Value = serde_json::from_str(MASTER_ARM_JSON).unwrap();
    let e = params::check_ranges(
        "m.json",
        &serde_json::json!({ "mystery": 1.0, "a": v["links"][0]["a"] }),
        MasterArmParams::RANGES,
    )
    .unwrap_err();
    assert!(e.contains("`mystery` = 1: no range is declared"), "{e}");
}

#[test]
fn load_names_the_path() {
    let dir = std::env::temp_dir().join(format!("teleop-data-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("master_arm.json");
    std::fs::write(&path, edited(MASTER_ARM_JSON, "/torque_limit/0", serde_json::json!(-1.0))).unwrap();
    let e = params::load::<MasterArmParams>(&path).unwrap_err().to_string();
    assert!(e.starts_with(&format!("{}: field `torque_limit[0]` = -1", path.display())), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn orientation_mode_is_read_as_a_code_of_its_table() {
    use teleop_core::codes::Coded;
    use teleop_core::mapping::OrientationMode;
    // The file's range is the table's codes.
    let r = params::range_of::<ControllerParams>("orientation_mode");
    assert_eq!((r.min, r.max), (f64::from(OrientationMode::min_code()), f64::from(OrientationMode::max_code())));
    for row in OrientationMode::TABLE {
        let text = edited(CONTROLLER_JSON, "/orientation_mode", serde_json::json!(row.code));
        let p: ControllerParams = serde_json::from_str(&text).unwrap();
        assert_eq!(p.orientation_mode, row.value);
    }
    // A number inside the range that is not a code would be refused by the conversion too.
    let e =
        serde_json::from_str::<ControllerParams>(&edited(CONTROLLER_JSON, "/orientation_mode", serde_json::json!(3)))
            .unwrap_err()
            .to_string();
    assert!(e.contains("3 is not a code of OrientationMode"), "{e}");
}
