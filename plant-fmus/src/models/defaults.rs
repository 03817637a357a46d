//! The shipped data files, compiled in, and loading them (or a user's copies) from disk.

use super::rig::RIG_RANGES;
use super::{Chula3Data, MasterArmData, ModelError, OperatorData};
use std::path::Path;
use teleop_core::params::{self, join, range, DataFile, FieldRange};

/// `plant-fmus/data/master_arm_dynamics.json`.
pub const MASTER_ARM_DYNAMICS_JSON: &str = include_str!("../../data/master_arm_dynamics.json");
/// `plant-fmus/data/chula3_dynamics.json`.
pub const CHULA3_DYNAMICS_JSON: &str = include_str!("../../data/chula3_dynamics.json");
/// `plant-fmus/data/operator.json`.
pub const OPERATOR_JSON: &str = include_str!("../../data/operator.json");

/// Ranges shared by the plants' files: friction, stops, encoders and the integration (a number
/// outside is refused when the file is read).
const DYNAMICS_RANGES: [FieldRange; 9] = [
    range("coulomb", 0.0, 1e3),
    range("viscous", 0.0, 1e3),
    range("smoothing_velocity", 0.0, 10.0),
    range("stiffness", 0.0, 1e7),
    range("damping", 0.0, 1e5),
    range("encoder_counts", 1.0, 1e9),
    // The FMUs' parameter h_internal takes this range too.
    range("h_internal", 1e-6, 0.01),
    range("h_contact", 1e-7, 0.01),
    range("torque_limit", 1e-6, 1e4),
];

impl DataFile for MasterArmData {
    const RANGES: &'static [FieldRange] =
        &join::<18, 1, 19>(join::<9, 9, 18>(DYNAMICS_RANGES, RIG_RANGES), [range("counterbalance", 0.0, 1.5)]);
}

impl DataFile for Chula3Data {
    const RANGES: &'static [FieldRange] =
        &join::<18, 7, 25>(join::<9, 9, 18>(DYNAMICS_RANGES, RIG_RANGES), CHULA3_RANGES);
}

/// The Chula III file's own fields: the payload and the wrist sensor's.
const CHULA3_RANGES: [FieldRange; 7] = [
    range("payload", 0.0, 20.0),
    range("range", 1e-3, 1e5),
    range("resolution", 1e-12, 10.0),
    range("noise", 0.0, 10.0),
    range("bandwidth", 1.0, 1e5),
    range("bias", -100.0, 100.0),
    range("tip", -0.5, 0.5),
];

impl DataFile for OperatorData {
    const RANGES: &'static [FieldRange] = &[
        range("task", 0.0, 7.0),
        range("amplitude", 0.0, 1.0),
        // Within a half turn about each axis: the SO(3) exponential is unique there.
        range("amplitude_rot", 0.0, core::f64::consts::PI),
        range("period", 1e-3, 1e4),
        range("ramp", 0.0, 1e4),
        range("direction", -1e3, 1e3),
        range("axis", -1e3, 1e3),
        range("k", 0.0, 1e5),
        range("b", 0.0, 1e4),
        range("k_rot", 0.0, 1e3),
        range("b_rot", 0.0, 1e2),
        range("force", 0.0, 200.0),
        range("wander", 0.0, 0.1),
    ];
}

/// Parses JSON text and checks it (every number within its field's range); `what` names the
/// source in the error.
pub fn parse<T: DataFile>(what: &str, text: &str) -> Result<T, ModelError> {
    params::parse(what, text).map_err(|e| ModelError::Data(e.to_string()))
}

/// `dir/name` read and checked when the importer gave a resources folder `dir` (a missing or
/// invalid file is an error naming it: a user who replaced a file gets it or an error), else
/// `compiled_in` parsed (no resources at all; the export layer has logged that).
pub fn load_or<T: DataFile>(dir: Option<&Path>, name: &str, compiled_in: &str) -> Result<T, ModelError> {
    match dir {
        Some(dir) => params::load(dir.join(name)).map_err(|e| ModelError::Data(e.to_string())),
        None => parse(name, compiled_in),
    }
}

/// The shipped master-arm dynamics.
pub fn master_arm() -> MasterArmData {
    parse("master_arm_dynamics.json", MASTER_ARM_DYNAMICS_JSON).expect("shipped master_arm_dynamics.json is valid")
}

/// The shipped Chula III dynamics.
pub fn chula3() -> Chula3Data {
    parse("chula3_dynamics.json", CHULA3_DYNAMICS_JSON).expect("shipped chula3_dynamics.json is valid")
}

/// The shipped operator script and hand.
pub fn operator() -> OperatorData {
    parse("operator.json", OPERATOR_JSON).expect("shipped operator.json is valid")
}
