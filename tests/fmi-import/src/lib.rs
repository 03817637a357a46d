//! Helpers of the import tests (`tests/`): where the packaged controller FMU is, and its
//! variables by name, as an importer that knows only the FMU file sees them.
#![deny(missing_docs)]

use std::path::PathBuf;

use fmi::fmi2::import::Fmi2Import;
use fmi::traits::FmiImport;

/// `dist/teleop_controller.fmu` of this workspace (written by `cargo xtask dist`).
pub fn controller_fmu_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../dist/teleop_controller.fmu")
}

/// The controller FMU, unpacked and its model description parsed by the `fmi` crate.
///
/// # Panics
/// When the FMU has not been built, with the command that builds it, or when the crate
/// cannot read it.
pub fn import_controller() -> Fmi2Import {
    let path = controller_fmu_path();
    assert!(path.is_file(), "{} is missing: build it first with `cargo xtask dist`", path.display());
    fmi::import::from_path(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The value reference of variable `name`.
///
/// # Panics
/// When the FMU has no such variable.
pub fn value_reference(import: &Fmi2Import, name: &str) -> u32 {
    import.model_description().model_variable_by_name(name).unwrap_or_else(|e| panic!("{name}: {e}")).value_reference
}

/// The value references of the array `name[1..=N]`.
pub fn array_references<const N: usize>(import: &Fmi2Import, name: &str) -> [u32; N] {
    std::array::from_fn(|i| value_reference(import, &format!("{name}[{}]", i + 1)))
}
