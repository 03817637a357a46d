//! The true rig: how each plant deviates from the nominal model the controller computes with
//! (`teleop-core/data/*.json`), as a real arm deviates from its drawings and data sheets.
//!
//! Each plant file's `rig` object gives friction scales per joint (on the file's nominal
//! friction), link-mass scales (each body's mass and inertia about its centre of mass, the
//! centre itself kept), a kinematic calibration error (DH lengths, joint zeros) and, for the
//! Chula III, where the payload's centre of mass really is. With the rig off the plants are the
//! nominal model exactly.
//!
//! Joint zeros: the true DH `theta_i` of every row is the nominal one plus `zero_offset[i]`,
//! so the plant's state and its encoders stay in the controller's joint coordinates and the
//! true pose is the nominal chain's pose at `q + zero_offset` (equivalently: the encoder reads
//! `q_true - zero_offset`). End stops and joint limits stay where the encoders see them.

use serde::Deserialize;
use teleop_core::control::JointFriction;
use teleop_core::dynamics::params::ArmDynamics;
pub use teleop_core::kinematics::calibration::Chula3Lengths;
use teleop_core::kinematics::calibration::{Chula3Calibration, MasterCalibration};
use teleop_core::params::{range, FieldRange};

/// Largest friction deviation of the rig, relative.
const FRICTION_DEVIATION: f64 = 0.3;
/// Largest link-mass deviation of the rig, relative.
const MASS_DEVIATION: f64 = 0.1;
/// Largest calibration error of a DH length, m.
const LENGTH_ERROR: f64 = 0.5e-3;
/// Largest joint zero offset, rad (0.3 degrees).
const ZERO_OFFSET: f64 = 0.3 * core::f64::consts::PI / 180.0;

/// The ranges of the numbers of a `rig` object (both plants).
pub(crate) const RIG_RANGES: [FieldRange; 9] = [
    range("friction_scale", 1.0 - FRICTION_DEVIATION, 1.0 + FRICTION_DEVIATION),
    range("mass_scale", 1.0 - MASS_DEVIATION, 1.0 + MASS_DEVIATION),
    range("d_error", -LENGTH_ERROR, LENGTH_ERROR),
    range("shoulder_height", -LENGTH_ERROR, LENGTH_ERROR),
    range("upper_arm", -LENGTH_ERROR, LENGTH_ERROR),
    range("forearm", -LENGTH_ERROR, LENGTH_ERROR),
    range("tool", -LENGTH_ERROR, LENGTH_ERROR),
    range("zero_offset", -ZERO_OFFSET, ZERO_OFFSET),
    // The payload's centre of mass in the tool frame: within a hand's width of the tool point.
    range("payload_com", -0.1, 0.1),
];

/// The master arm's deviation from its nominal model (`rig` in `master_arm_dynamics.json`).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MasterRig {
    /// Where the numbers come from.
    #[serde(default)]
    pub notes: serde::de::IgnoredAny,
    /// True friction over nominal per joint (Coulomb level and viscous coefficient).
    pub friction_scale: [f64; 6],
    /// True link mass over nominal (the body's inertia scales with it).
    pub mass_scale: [f64; 6],
    /// Error of each DH row's constant `d`, m (row 2 the shoulder offset, row 3 the slider's
    /// zero: the encoder reads `d3_true - d_error[2]`).
    pub d_error: [f64; 6],
    /// Error of each DH row's constant `theta`, rad (the joint zeros).
    pub zero_offset: [f64; 6],
}

impl MasterRig {
    /// The true geometry's deviation as a calibration of the nominal arm (what a perfect
    /// calibration would identify).
    pub fn calibration(&self) -> MasterCalibration {
        MasterCalibration { d_error: self.d_error, zero_offset: self.zero_offset }
    }
}

/// The Chula III's deviation from its nominal model (`rig` in `chula3_dynamics.json`).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Chula3Rig {
    /// Where the numbers come from.
    #[serde(default)]
    pub notes: serde::de::IgnoredAny,
    /// True gear friction over nominal per actuator.
    pub friction_scale: [f64; 6],
    /// True link mass over nominal (the body's inertia scales with it).
    pub mass_scale: [f64; 6],
    /// Errors of the geometry's lengths, m.
    pub length_error: Chula3Lengths,
    /// Error of each DH joint's zero, rad.
    pub zero_offset: [f64; 6],
    /// The payload's centre of mass in the tool frame, m (the controller assumes the tool
    /// point, `[0, 0, 0]`).
    pub payload_com: [f64; 3],
}

impl Chula3Rig {
    /// The true geometry's deviation as a calibration of the nominal arm (what a perfect
    /// calibration would identify).
    pub fn calibration(&self) -> Chula3Calibration {
        Chula3Calibration { length_error: self.length_error, zero_offset: self.zero_offset }
    }
}

/// `friction` with each joint's Coulomb level and viscous coefficient times `scale`.
pub(crate) fn scaled_friction(friction: &[JointFriction; 6], scale: &[f64; 6]) -> [JointFriction; 6] {
    core::array::from_fn(|i| JointFriction {
        coulomb: friction[i].coulomb * scale[i],
        viscous: friction[i].viscous * scale[i],
        smoothing_velocity: friction[i].smoothing_velocity,
    })
}

/// `nominal` with each link's mass and inertia about its centre of mass times `scale` (a body
/// of the same shape and density, heavier or lighter).
pub(crate) fn scaled_masses(nominal: &ArmDynamics, scale: &[f64; 6]) -> ArmDynamics {
    let mut d = *nominal;
    for (body, s) in d.links.iter_mut().zip(scale) {
        body.mass *= s;
        body.inertia = body.inertia.map(|row| row.map(|x| x * s));
    }
    d
}
