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
    /// A number is outside its field's range, or fields contradict each other; the text
    /// names the file, the field and the value.
    Invalid(String),
}

#[cfg(feature = "std")]
impl core::fmt::Display for ParamError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ParamError::Io(p, e) => write!(f, "cannot read {}: {e}", p.display()),
            ParamError::Json(what, e) => write!(f, "invalid {what}: {e}"),
            ParamError::Invalid(why) => f.write_str(why),
        }
    }
}

#[cfg(feature = "std")]
impl std::error::Error for ParamError {}

/// The closed range a number of a data file must lie in, by its field's name (the numbers of
/// an array or a matrix take their field's range).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FieldRange {
    /// The JSON key.
    pub field: &'static str,
    /// Smallest value allowed.
    pub min: f64,
    /// Largest value allowed.
    pub max: f64,
}

impl FieldRange {
    /// Whether `x` is finite and within the range.
    pub fn contains(&self, x: f64) -> bool {
        x.is_finite() && self.min <= x && x <= self.max
    }

    /// `Err` naming `what` (a field's path, a parameter), the value and the range when `x` is
    /// outside it: the one message of a data file's check and a tuning command's.
    #[cfg(feature = "std")]
    pub fn check(&self, what: &str, x: f64) -> Result<(), String> {
        if self.contains(x) {
            Ok(())
        } else {
            Err(format!("{what} = {x} is outside its range [{}, {}]", self.min, self.max))
        }
    }
}

/// Shorthand for a [`FieldRange`] in the tables of the data files.
pub const fn range(field: &'static str, min: f64, max: f64) -> FieldRange {
    FieldRange { field, min, max }
}

/// The ranges `a` followed by those of `b`, for a data file whose objects declare their own
/// (`C` must be `A + B`; a wrong `C` does not compile).
pub const fn join<const A: usize, const B: usize, const C: usize>(
    a: [FieldRange; A],
    b: [FieldRange; B],
) -> [FieldRange; C] {
    assert!(A + B == C, "join: C must be A + B");
    let mut out = [range("", 0.0, 0.0); C];
    let mut i = 0;
    while i < C {
        out[i] = if i < A { a[i] } else { b[i - A] };
        i += 1;
    }
    out
}

/// A data file: the range of every number in it, and the checks that relate its fields.
/// [`parse`] and [`load`] apply both, so no file reaches a model unchecked (no clamp with
/// `min > max`, no NaN from a length of 1e308).
#[cfg(feature = "std")]
pub trait DataFile: DeserializeOwned {
    /// Every numeric field's range; a number whose field has none is refused.
    const RANGES: &'static [FieldRange];
    /// Checks across fields (limits ordered, home within them); `Err` names the fields.
    fn check(&self) -> Result<(), String> {
        Ok(())
    }
}

/// The range `T` declares for `field` (for FMU parameters that override a data file's value:
/// one range for both).
#[cfg(feature = "std")]
pub fn range_of<T: DataFile>(field: &str) -> FieldRange {
    *T::RANGES.iter().find(|r| r.field == field).unwrap_or_else(|| panic!("no range declared for `{field}`"))
}

/// Checks every number of `value` against `ranges`; `Err` names the file, the field (as a
/// path, `links[2].a`) and the value.
#[cfg(feature = "std")]
pub fn check_ranges(what: &str, value: &serde_json::Value, ranges: &[FieldRange]) -> Result<(), String> {
    fn walk(what: &str, path: &str, key: &str, v: &serde_json::Value, ranges: &[FieldRange]) -> Result<(), String> {
        use serde_json::Value;
        match v {
            Value::Object(map) => map.iter().try_for_each(|(k, child)| {
                let sub = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                walk(what, &sub, k, child, ranges)
            }),
            Value::Array(items) => items
                .iter()
                .enumerate()
                .try_for_each(|(i, child)| walk(what, &format!("{path}[{i}]"), key, child, ranges)),
            Value::Number(n) => {
                let x = n.as_f64().unwrap_or(f64::NAN);
                let Some(r) = ranges.iter().find(|r| r.field == key) else {
                    return Err(format!("{what}: field `{path}` = {x}: no range is declared for `{key}`"));
                };
                r.check(&format!("{what}: field `{path}`"), x)
            }
            Value::Null | Value::Bool(_) | Value::String(_) => Ok(()),
        }
    }
    walk(what, "", "", value, ranges)
}

/// `Err` naming the first joint whose `min[i] < max[i]` fails, or `home` (if given) outside.
#[cfg(feature = "std")]
pub fn check_limits(min: &[f64; 6], max: &[f64; 6], home: Option<&[f64; 6]>) -> Result<(), String> {
    if let Some(i) = (0..6).find(|&i| min[i].partial_cmp(&max[i]) != Some(core::cmp::Ordering::Less)) {
        return Err(format!("joint_min[{i}] = {} must be below joint_max[{i}] = {}", min[i], max[i]));
    }
    match home.and_then(|h| (0..6).find(|&i| !(min[i] <= h[i] && h[i] <= max[i])).map(|i| (i, h[i]))) {
        Some((i, x)) => {
            Err(format!("home[{i}] = {x} is outside [joint_min[{i}], joint_max[{i}]] = [{}, {}]", min[i], max[i]))
        }
        None => Ok(()),
    }
}

/// Parses a data file from JSON text and checks it ([`DataFile`]); `what` names the source
/// in the error.
#[cfg(feature = "std")]
pub fn parse<T: DataFile>(what: &str, json: &str) -> Result<T, ParamError> {
    let value: serde_json::Value = serde_json::from_str(json).map_err(|e| ParamError::Json(what.to_string(), e))?;
    check_ranges(what, &value, T::RANGES).map_err(ParamError::Invalid)?;
    let t: T = serde_json::from_value(value).map_err(|e| ParamError::Json(what.to_string(), e))?;
    t.check().map_err(|e| ParamError::Invalid(format!("{what}: {e}")))?;
    Ok(t)
}

/// Loads a data file and checks it ([`DataFile`]).
#[cfg(feature = "std")]
pub fn load<T: DataFile>(path: impl AsRef<std::path::Path>) -> Result<T, ParamError> {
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
