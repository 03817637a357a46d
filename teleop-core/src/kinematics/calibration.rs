//! Kinematic calibration: how a built arm's geometry differs from its drawings, as corrections
//! the kinematics apply on top of the nominal data files.
//!
//! A real arm's link lengths and joint zeros are off by fractions of a millimetre and of a
//! degree. Through the nominal geometry the controller then computes a stick and a tool pose
//! that are not where the arms are: up to a millimetre at each arm, and the stick's share is
//! scaled by `G_p`. A calibration, identified once with an external measurement (a laser
//! tracker, a coordinate measuring arm), removes it: [`identify`] fits the corrections to
//! measured poses by least squares.
//!
//! Both arms take the same form of correction: each DH row's constant `theta` gains a joint
//! zero offset (the true DH angle is `q + zero_offset` for the `q` the encoders give, so the
//! joint limits and end stops stay where the encoders see them), and the lengths gain their
//! errors (the master: each DH row's constant `d`, row 3 the slider's zero; the Chula III: the
//! four lengths of its geometry).
//!
//! # Example
//!
//! ```
//! use teleop_core::kinematics::calibration::MasterCalibration;
//! use teleop_core::kinematics::MasterArm;
//! use teleop_core::params::defaults;
//!
//! let nominal = MasterArm::new(defaults::master_arm());
//! let mut c = MasterCalibration::default();
//! c.zero_offset[0] = 0.001; // joint 1's zero is 1 mrad off
//! let calibrated = nominal.calibrated(&c);
//! let q = defaults::master_arm().home;
//! // Joint 1 turns the whole arm about the base axis: the stick moves by its radius x 1 mrad.
//! let p = nominal.forward(&q).p;
//! let moved = (calibrated.forward(&q).p - p).norm();
//! assert!((moved - 1e-3 * p.xy().norm()).abs() < 1e-9);
//! ```

use super::dh::DhChain;
use serde::{Deserialize, Serialize};

/// Corrections of the master arm's DH table (Table 1).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MasterCalibration {
    /// Error of each DH row's constant `d`, m (row 2 the shoulder offset, row 3 the slider's
    /// zero: the true `d3` is the encoder's plus `d_error[2]`).
    pub d_error: [f64; 6],
    /// Error of each DH row's constant `theta`, rad (the joint zeros; row 3, the prismatic
    /// joint, a twist of the rod about its axis).
    pub zero_offset: [f64; 6],
}

/// Errors of the Chula III geometry's lengths, m.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Chula3Lengths {
    /// Of `shoulder_height`.
    pub shoulder_height: f64,
    /// Of `upper_arm`.
    pub upper_arm: f64,
    /// Of `forearm`.
    pub forearm: f64,
    /// Of `tool`.
    pub tool: f64,
}

impl Chula3Lengths {
    /// The four errors in the order of the geometry's fields.
    pub fn to_array(&self) -> [f64; 4] {
        [self.shoulder_height, self.upper_arm, self.forearm, self.tool]
    }

    /// The errors from an array in the order of [`to_array`](Self::to_array).
    pub fn from_array(e: [f64; 4]) -> Self {
        Chula3Lengths { shoulder_height: e[0], upper_arm: e[1], forearm: e[2], tool: e[3] }
    }
}

/// Corrections of the Chula III geometry (`chula3.json`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Chula3Calibration {
    /// Errors of the four lengths, m.
    pub length_error: Chula3Lengths,
    /// Error of each DH joint's zero, rad (the true DH angle is `q + zero_offset`).
    pub zero_offset: [f64; 6],
}

/// Both arms' calibration (`calibration` in `controller.json`; absent: none, the nominal
/// geometry).
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// The master arm's.
    pub master: MasterCalibration,
    /// The Chula III's.
    pub slave: Chula3Calibration,
}

/// Largest correction of a length a calibration may make, m: beyond a centimetre the data
/// file, not a calibration, is wrong.
pub const MAX_LENGTH_ERROR: f64 = 0.01;
/// Largest joint zero offset a calibration may make, rad (about 5.7°).
pub const MAX_ZERO_OFFSET: f64 = 0.1;

/// The ranges of a calibration's numbers, by field (for the data files that hold one).
#[cfg(feature = "std")]
pub const RANGES: [crate::params::FieldRange; 6] = {
    use crate::params::range;
    [
        range("d_error", -MAX_LENGTH_ERROR, MAX_LENGTH_ERROR),
        range("zero_offset", -MAX_ZERO_OFFSET, MAX_ZERO_OFFSET),
        range("shoulder_height", -MAX_LENGTH_ERROR, MAX_LENGTH_ERROR),
        range("upper_arm", -MAX_LENGTH_ERROR, MAX_LENGTH_ERROR),
        range("forearm", -MAX_LENGTH_ERROR, MAX_LENGTH_ERROR),
        range("tool", -MAX_LENGTH_ERROR, MAX_LENGTH_ERROR),
    ]
};

impl Calibration {
    /// Whether every number is finite and within its range ([`MAX_LENGTH_ERROR`],
    /// [`MAX_ZERO_OFFSET`]).
    pub fn is_valid(&self) -> bool {
        let slave_lengths = self.slave.length_error.to_array();
        let mut lengths = self.master.d_error.iter().chain(&slave_lengths);
        let mut zeros = self.master.zero_offset.iter().chain(&self.slave.zero_offset);
        lengths.all(|v| v.is_finite() && v.abs() <= MAX_LENGTH_ERROR)
            && zeros.all(|v| v.is_finite() && v.abs() <= MAX_ZERO_OFFSET)
    }
}

/// `chain` with `d_error` added to each row's `d` and `zero_offset` to each row's `theta`.
pub fn corrected_chain(chain: &DhChain<6>, d_error: &[f64; 6], zero_offset: &[f64; 6]) -> DhChain<6> {
    let mut c = *chain;
    for (i, link) in c.links.iter_mut().enumerate() {
        link.d += d_error[i];
        link.theta += zero_offset[i];
    }
    c
}

#[cfg(feature = "std")]
mod identify;
#[cfg(feature = "std")]
pub use identify::{identify, Fit, PoseSample, Residuals};
