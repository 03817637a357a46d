//! The units a variable may name, with their SI base-unit exponents and display units.
//!
//! FMI 2.0 defines a display unit by `value_display = factor * value_unit + offset`, so `mm`
//! of `m` has `factor = 1000` (1 mm = 0.001 m) and `deg` of `rad` has `factor = 180/pi`.

/// A display unit of a [`UnitDef`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisplayUnitDef {
    /// Its name, e.g. `mm`.
    pub name: &'static str,
    /// `value_display = factor * value_unit` (offset is always 0 here).
    pub factor: f64,
}

/// A unit: name, exponents of the SI base units, display units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnitDef {
    /// Its name as variables give it, e.g. `N.m`.
    pub name: &'static str,
    /// Exponents of kg, m, s, A, K, mol, cd, rad (the `BaseUnit` attributes).
    pub base: [i8; 8],
    /// Display units people may choose.
    pub display: &'static [DisplayUnitDef],
}

/// Names of the `BaseUnit` exponent attributes, in the order of [`UnitDef::base`].
pub const BASE_NAMES: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

const DEG_PER_RAD: f64 = 180.0 / std::f64::consts::PI;
const MM: &[DisplayUnitDef] = &[DisplayUnitDef { name: "mm", factor: 1000.0 }];
const DEG: &[DisplayUnitDef] = &[DisplayUnitDef { name: "deg", factor: DEG_PER_RAD }];
const MM_S: &[DisplayUnitDef] = &[DisplayUnitDef { name: "mm/s", factor: 1000.0 }];
const DEG_S: &[DisplayUnitDef] = &[DisplayUnitDef { name: "deg/s", factor: DEG_PER_RAD }];
const N_MM: &[DisplayUnitDef] = &[DisplayUnitDef { name: "N/mm", factor: 0.001 }];
const MJ: &[DisplayUnitDef] = &[DisplayUnitDef { name: "mJ", factor: 1000.0 }];

/// Every unit this project's FMUs use. A variable naming another unit is refused, so the
/// table stays honest; add a line here when a new one is needed.
pub const UNITS: &[UnitDef] = &[
    UnitDef { name: "m", base: [0, 1, 0, 0, 0, 0, 0, 0], display: MM },
    UnitDef { name: "rad", base: [0, 0, 0, 0, 0, 0, 0, 1], display: DEG },
    UnitDef { name: "s", base: [0, 0, 1, 0, 0, 0, 0, 0], display: &[] },
    UnitDef { name: "kg", base: [1, 0, 0, 0, 0, 0, 0, 0], display: &[] },
    UnitDef { name: "N", base: [1, 1, -2, 0, 0, 0, 0, 0], display: &[] },
    UnitDef { name: "N.m", base: [1, 2, -2, 0, 0, 0, 0, 0], display: &[] },
    UnitDef { name: "N.s/m", base: [1, 0, -1, 0, 0, 0, 0, 0], display: &[] },
    UnitDef { name: "Hz", base: [0, 0, -1, 0, 0, 0, 0, 0], display: &[] },
    UnitDef { name: "N/m", base: [1, 0, -2, 0, 0, 0, 0, 0], display: N_MM },
    UnitDef { name: "N.m.s/rad", base: [1, 2, -1, 0, 0, 0, 0, -1], display: &[] },
    UnitDef { name: "N.m/rad", base: [1, 2, -2, 0, 0, 0, 0, -1], display: &[] },
    UnitDef { name: "m/s", base: [0, 1, -1, 0, 0, 0, 0, 0], display: MM_S },
    // Damping per newton of force (the controller's force.contact_damping).
    UnitDef { name: "s/m", base: [0, -1, 1, 0, 0, 0, 0, 0], display: &[] },
    UnitDef { name: "rad/s", base: [0, 0, -1, 0, 0, 0, 0, 1], display: DEG_S },
    UnitDef { name: "m/s2", base: [0, 1, -2, 0, 0, 0, 0, 0], display: &[] },
    UnitDef { name: "rad/s2", base: [0, 0, -2, 0, 0, 0, 0, 1], display: &[] },
    UnitDef { name: "kg.m2", base: [1, 2, 0, 0, 0, 0, 0, 0], display: &[] },
    UnitDef { name: "1/s", base: [0, 0, -1, 0, 0, 0, 0, 0], display: &[] },
    // Energy (the controller's wall.energy); the same base as N.m, a torque.
    UnitDef { name: "J", base: [1, 2, -2, 0, 0, 0, 0, 0], display: MJ },
];

/// The definition of `name`, if it is in [`UNITS`].
pub fn find(name: &str) -> Option<&'static UnitDef> {
    UNITS.iter().find(|u| u.name == name)
}
