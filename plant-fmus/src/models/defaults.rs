//! The shipped data files, compiled in, and loading them (or a user's copies) from disk.

use super::{Chula3Data, MasterArmData, ModelError, OperatorData};
use serde::de::DeserializeOwned;
use std::path::Path;

/// `plant-fmus/data/master_arm_dynamics.json`.
pub const MASTER_ARM_DYNAMICS_JSON: &str = include_str!("../../data/master_arm_dynamics.json");
/// `plant-fmus/data/chula3_dynamics.json`.
pub const CHULA3_DYNAMICS_JSON: &str = include_str!("../../data/chula3_dynamics.json");
/// `plant-fmus/data/operator.json`.
pub const OPERATOR_JSON: &str = include_str!("../../data/operator.json");

/// Parses JSON text; `what` names the source in the error.
pub fn parse<T: DeserializeOwned>(what: &str, text: &str) -> Result<T, ModelError> {
    serde_json::from_str(text).map_err(|e| ModelError::Data(format!("{what}: {e}")))
}

/// `dir/name` parsed when `dir` is given and holds that file, else `compiled_in` parsed: how
/// an FMU reads its `resources/` folder, falling back to the shipped data.
pub fn load_or<T: DeserializeOwned>(dir: Option<&Path>, name: &str, compiled_in: &str) -> Result<T, ModelError> {
    match dir.map(|d| d.join(name)).filter(|p| p.is_file()) {
        Some(path) => {
            let text =
                std::fs::read_to_string(&path).map_err(|e| ModelError::Data(format!("{}: {e}", path.display())))?;
            parse(&path.display().to_string(), &text)
        }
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
