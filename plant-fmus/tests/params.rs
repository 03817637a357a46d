//! Chain files: the test data is the paper's Table 1, pairs with teleop-core's master arm, and
//! bad data is refused with an error that names what is wrong.

mod common;

use common::{data, master_arm, max_diff};
use plant_fmus::dynamics::{Chain, ChainDynamics, DynamicsError, InertiaError};
use serde_json::{json, Value};
use teleop_core::kinematics::master::MasterArm;
use teleop_core::params::defaults;

fn master_file() -> Value {
    serde_json::from_str(&data("test_master_arm.json")).expect("valid JSON")
}

fn load(v: &Value) -> Result<Chain<6>, DynamicsError> {
    Chain::from_json(&v.to_string())
}

#[test]
fn test_master_arm_is_table_1_and_pairs_with_teleop_core() {
    let params = defaults::master_arm();
    let chain = master_arm();
    assert_eq!(chain.kinematics().links, params.links, "test data is not teleop-core's Table 1");
    // The paper's home: theta2 = 90 deg, d3 = 425 mm puts the stick at [425, 10, 0] mm.
    let home = chain.kinematics().forward(&params.home).p;
    assert!((home - teleop_core::Vec3::new(0.425, 0.010, 0.0)).norm() < 1e-15, "{home}");

    // The plant models' route: teleop-core's chain plus a dynamics-only file.
    let dynamics_text = master_file()["dynamics"].to_string();
    let dynamics = ChainDynamics::<6>::from_json(&dynamics_text).expect("dynamics part");
    let paired = Chain::new(*MasterArm::new(params).chain(), dynamics).expect("pairs");
    let q = params.home;
    assert!(max_diff(&paired.gravity_torques(&q), &chain.gravity_torques(&q)) < 1e-15);
}

#[test]
fn refuses_bad_files_with_a_clear_error() {
    let expect = |v: Value, want: fn(&DynamicsError) -> bool| {
        let err = load(&v).expect_err("must be refused");
        assert!(want(&err), "unexpected error: {err}");
        assert!(!err.to_string().is_empty());
    };
    let mut v = master_file();
    v["dynamics"]["links"][2]["inertia"] = json!([[0.01, 0.0, 0.0], [0.0, 0.01, 0.0], [0.0, 0.0, 0.03]]);
    expect(v, |e| matches!(e, DynamicsError::Link { link: 3, error: InertiaError::TriangleInequality(_) }));

    let mut v = master_file();
    v["dynamics"]["links"][0]["inertia"][0][1] = json!(0.001);
    expect(v, |e| matches!(e, DynamicsError::Link { link: 1, error: InertiaError::Asymmetric(_) }));

    let mut v = master_file();
    v["dynamics"]["links"][4]["mass"] = json!(-0.1);
    expect(v, |e| matches!(e, DynamicsError::Link { link: 5, error: InertiaError::Mass(_) }));

    let mut v = master_file();
    v["dynamics"]["links"][3]["inertia"] = json!([[0.01, 0.0, 0.0], [0.0, -0.01, 0.0], [0.0, 0.0, 0.01]]);
    expect(v, |e| matches!(e, DynamicsError::Link { link: 4, error: InertiaError::NotPositiveDefinite(_) }));

    let mut v = master_file();
    v["dynamics"]["links"][1]["armature"] = json!(-1e-3);
    expect(v, |e| matches!(e, DynamicsError::Armature { joint: 2, .. }));

    let mut v = master_file();
    v["dynamics"]["links"].as_array_mut().expect("array").pop();
    expect(v, |e| matches!(e, DynamicsError::LinkCount { expected: 6, found: 5 }));

    let mut v = master_file();
    v["kinematics"]["tool"] = json!({ "p": [0.0, 0.0, 0.0], "r": [1, 0, 0, 0, 1, 0, 0, 0, -1] });
    expect(v, |e| matches!(e, DynamicsError::ToolRotation(_)));

    let mut v = master_file();
    v["dynamics"]["links"][0]["masss"] = json!(1.0);
    expect(v, |e| matches!(e, DynamicsError::Json(_)));

    // Six links do not make a five-joint chain.
    let err = Chain::<5>::from_json(&data("test_master_arm.json")).expect_err("wrong N");
    assert_eq!(err, DynamicsError::LinkCount { expected: 5, found: 6 });
}
