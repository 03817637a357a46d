//! The tendon-pulley master arm: 5 revolute joints and one prismatic joint (joint 3, the
//! sliding-rotating link), modified DH parameters of the paper's Table 1.
//!
//! Joint vector `q = [theta1, theta2, d3, theta4, theta5, theta6]` (rad, rad, m, rad...).
//! The stick point is the origin of frame 6 (joints 4–6 intersect there, so the stick's
//! orientation does not move its position).

use super::calibration::{corrected_chain, MasterCalibration};
use super::dh::{ChainFrames, DhChain, DhLink};
use super::Plausible;
use crate::dynamics::params::ArmDynamics;
use crate::math::{Pose, Vec3};
use nalgebra::{Matrix6, Vector6};
use serde::Deserialize;

/// `(SI unit, display unit)` of each joint variable, for user interfaces (FMU variables,
/// reports): joint 3 is the prismatic slider.
pub const JOINT_UNITS: [(&str, &str); 6] =
    [("rad", "deg"), ("rad", "deg"), ("m", "mm"), ("rad", "deg"), ("rad", "deg"), ("rad", "deg")];
/// Units of the joint rates.
pub const JOINT_RATE_UNITS: [(&str, &str); 6] = [
    ("rad/s", "deg/s"),
    ("rad/s", "deg/s"),
    ("m/s", "mm/s"),
    ("rad/s", "deg/s"),
    ("rad/s", "deg/s"),
    ("rad/s", "deg/s"),
];
/// Units of the joint efforts (no display unit: "" ).
pub const JOINT_EFFORT_UNITS: [(&str, &str); 6] =
    [("N.m", ""), ("N.m", ""), ("N", ""), ("N.m", ""), ("N.m", ""), ("N.m", "")];

/// Master-arm data (the `data/master_arm.json` file).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MasterArmParams {
    /// Free text for people editing the file.
    #[serde(default)]
    pub notes: serde::de::IgnoredAny,
    /// Table 1 of the paper.
    pub links: [DhLink; 6],
    /// Home configuration (stick at `[425, 10, 0]` mm).
    pub home: [f64; 6],
    /// Lower joint limits.
    pub joint_min: [f64; 6],
    /// Upper joint limits.
    pub joint_max: [f64; 6],
    /// Motor torque limits at the joints, N·m (N for joint 3).
    pub torque_limit: [f64; 6],
    /// The nominal inertias, motors and gravity (gravity compensation; the plant's base).
    pub dynamics: ArmDynamics,
    /// The envelope of joint measurements the arm can produce.
    pub plausible: Plausible,
}

/// Angles of a DH table and joint limits: within a turn either way, rad.
#[cfg(feature = "std")]
const TURN: f64 = 2.0 * core::f64::consts::PI;

#[cfg(feature = "std")]
impl crate::params::DataFile for MasterArmParams {
    const RANGES: &'static [crate::params::FieldRange] = {
        use crate::params::range;
        &crate::params::join::<10, 6, 16>(
            [
                range("alpha", -TURN, TURN),
                range("a", -2.0, 2.0),
                range("d", -2.0, 2.0),
                range("theta", -TURN, TURN),
                // Joint values: rad, and m for the slider (well within a turn's number).
                range("home", -TURN, TURN),
                range("joint_min", -TURN, TURN),
                range("joint_max", -TURN, TURN),
                // Strictly positive: a clamp to [-limit, limit] needs limit > 0.
                range("torque_limit", 1e-6, 1e4),
                range("position_margin", 0.0, 1.0),
                range("max_rate", 1e-3, 1e3),
            ],
            ArmDynamics::RANGES,
        )
    };
    fn check(&self) -> Result<(), String> {
        crate::params::check_limits(&self.joint_min, &self.joint_max, Some(&self.home))
    }
}

/// The master arm's kinematics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MasterArm {
    /// The data it was built from (the nominal geometry).
    pub params: MasterArmParams,
    calibration: MasterCalibration,
    chain: DhChain<6>,
}

/// The master's state in Cartesian space at one tick.
#[derive(Clone, Copy, Debug)]
pub struct MasterState {
    /// Stick pose in the master base frame.
    pub pose: Pose,
    /// Geometric Jacobian of the stick point in the base frame.
    pub jacobian: Matrix6<f64>,
    /// Stick linear velocity, m/s.
    pub v: Vec3,
    /// Stick angular velocity, rad/s.
    pub w: Vec3,
    /// The chain's frames at this configuration (for the gravity model, which needs no second
    /// pass over the chain).
    pub frames: ChainFrames<6>,
}

impl MasterArm {
    /// The arm described by `params`.
    pub fn new(params: MasterArmParams) -> Self {
        let chain = DhChain { links: params.links, tool: Pose::identity() };
        MasterArm { params, calibration: MasterCalibration::default(), chain }
    }

    /// The arm of the same data with the calibration `c` (in place of any it had): the chain's
    /// DH constants corrected, joint limits and home unchanged (they are the encoders').
    pub fn calibrated(&self, c: &MasterCalibration) -> Self {
        let nominal = DhChain { links: self.params.links, tool: Pose::identity() };
        MasterArm { params: self.params, calibration: *c, chain: corrected_chain(&nominal, &c.d_error, &c.zero_offset) }
    }

    /// The calibration applied (zero: the nominal geometry).
    pub fn calibration(&self) -> &MasterCalibration {
        &self.calibration
    }

    /// Whether measured joints `q` and rates `qd` are within the arm's plausible envelope.
    pub fn plausible(&self, q: &[f64; 6], qd: &[f64; 6]) -> bool {
        self.params.plausible.contains(&self.params.joint_min, &self.params.joint_max, q, qd)
    }

    /// An upper bound of the stick's distance from the base origin: the DH offsets and the
    /// slider's largest travel, summed (for checks of restored states).
    pub fn reach(&self) -> f64 {
        let travel = self.params.joint_min.iter().chain(&self.params.joint_max).fold(0.0_f64, |m, v| m.max(v.abs()));
        self.params.links.iter().map(|l| l.a.abs() + l.d.abs()).sum::<f64>() + travel
    }

    /// The serial chain (Table 1, with the calibration's corrections).
    pub fn chain(&self) -> &DhChain<6> {
        &self.chain
    }

    /// Stick pose at `q`.
    pub fn forward(&self, q: &[f64; 6]) -> Pose {
        self.chain.forward(q)
    }

    /// Geometric Jacobian at `q` (base frame; rows: v, w).
    pub fn jacobian(&self, q: &[f64; 6]) -> Matrix6<f64> {
        self.chain.jacobian(q)
    }

    /// Pose, Jacobian and stick twist from one pass over the chain.
    pub fn state(&self, q: &[f64; 6], qd: &[f64; 6]) -> MasterState {
        let frames = self.chain.frames(q);
        let jacobian = self.chain.jacobian_from_frames(&frames);
        let twist = jacobian * Vector6::from_column_slice(qd);
        MasterState {
            pose: frames.tool,
            jacobian,
            v: Vec3::new(twist[0], twist[1], twist[2]),
            w: Vec3::new(twist[3], twist[4], twist[5]),
            frames,
        }
    }

    /// Joint torques `tau = J^T [f; m]` that render force `f` (N) and moment `m` (N·m) at the
    /// stick, both in the base frame.
    pub fn joint_torques(&self, jacobian: &Matrix6<f64>, f: &Vec3, m: &Vec3) -> Vector6<f64> {
        jacobian.transpose() * Vector6::new(f.x, f.y, f.z, m.x, m.y, m.z)
    }
}
