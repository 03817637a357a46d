//! Parameter files: every robot number (lengths, limits, gains) comes from a JSON file in
//! `data/`, never from code. The files shipped in `data/` are compiled in as defaults; a user
//! with the real arm loads their own with [`load`].

#[cfg(feature = "std")]
use serde::de::DeserializeOwned;

/// The master arm shipped in `data/master_arm.json`.
pub const MASTER_ARM_JSON: &str = include_str!("../data/master_arm.json");
/// The Chula III shipped in `data/chula3.json`.
pub const CHULA3_JSON: &str = include_str!("../data/chula3.json");
/// The controller gains shipped in `data/controller.json`.
pub const CONTROLLER_JSON: &str = include_str!("../data/controller.json");

/// A parameter file that could not be used.
#[cfg(feature = "std")]
#[derive(Debug)]
pub enum ParamError {
    /// The file could not be read.
    Io(std::path::PathBuf, std::io::Error),
    /// The JSON does not fit the expected structure.
    Json(String, serde_json::Error),
}

#[cfg(feature = "std")]
impl core::fmt::Display for ParamError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ParamError::Io(p, e) => write!(f, "cannot read {}: {e}", p.display()),
            ParamError::Json(what, e) => write!(f, "invalid {what}: {e}"),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ParamError {}

/// Parses parameters from JSON text; `what` names the source in the error.
#[cfg(feature = "std")]
pub fn parse<T: DeserializeOwned>(what: &str, json: &str) -> Result<T, ParamError> {
    serde_json::from_str(json).map_err(|e| ParamError::Json(what.to_string(), e))
}

/// Loads parameters from a JSON file.
#[cfg(feature = "std")]
pub fn load<T: DeserializeOwned>(path: impl AsRef<std::path::Path>) -> Result<T, ParamError> {
    let path = path.as_ref();
    let text = std::fs::read_to_string(path).map_err(|e| ParamError::Io(path.to_path_buf(), e))?;
    parse(&path.display().to_string(), &text)
}

/// The shipped defaults, parsed. They are tested, so these cannot fail at run time.
#[cfg(feature = "std")]
pub mod defaults {
    use super::*;
    use crate::kinematics::{Chula3Params, MasterArmParams};

    /// `data/master_arm.json`.
    pub fn master_arm() -> MasterArmParams {
        parse("data/master_arm.json", MASTER_ARM_JSON).expect("shipped master_arm.json is valid")
    }

    /// `data/chula3.json`.
    pub fn chula3() -> Chula3Params {
        parse("data/chula3.json", CHULA3_JSON).expect("shipped chula3.json is valid")
    }

    /// `data/controller.json`.
    pub fn controller() -> crate::controller::ControllerParams {
        parse("data/controller.json", CONTROLLER_JSON).expect("shipped controller.json is valid")
    }
}
