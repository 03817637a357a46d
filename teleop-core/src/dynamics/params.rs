//! Inertial data as the data files give it.
//!
//! [`ArmDynamics`] is the `dynamics` object of `teleop-core/data/master_arm.json` and
//! `chula3.json`: the arm's nominal inertias, motors and gravity, read by the controller (its
//! model of the arm) and by the plant models (which add their own deviations of the true rig).
//!
//! A chain file (`std` only; the plants' tests) has two parts, each of which also stands alone:
//!
//! ```json
//! {
//!   "description": "free text: where the numbers come from",
//!   "kinematics": {
//!     "links": [ { "alpha": 0.0, "a": 0.0, "d": 0.0, "theta": 0.0, "kind": "revolute" } ],
//!     "tool": { "p": [0.0, 0.0, 0.1], "r": [1, 0, 0, 0, 1, 0, 0, 0, 1] }
//!   },
//!   "dynamics": {
//!     "gravity": [0.0, 0.0, -9.81],
//!     "links": [ { "mass": 1.0, "com": [0.1, 0.0, 0.0],
//!                  "inertia": [[0.01, 0, 0], [0, 0.01, 0], [0, 0, 0.01]],
//!                  "armature": 0.0 } ]
//!   }
//! }
//! ```
//!
//! SI units throughout: angles in rad, lengths in m, masses in kg, inertias in kg·m² about
//! the link's centre of mass in the link's DH frame. `tool` is optional (identity), and so is
//! its row-major rotation `r`.

use super::chain::ChainDynamics;
use super::error::{DynamicsError, InertiaError};
use super::inertia::LinkInertia;
use crate::math::{Mat3, Vec3};
use crate::params::{range, FieldRange};
use serde::Deserialize;

/// One rigid body as a data file gives it: mass (kg), centre of mass (m) and inertia about
/// the centre of mass (kg·m²), in the link's DH frame.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyData {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the link frame, m.
    pub com: [f64; 3],
    /// Inertia about the centre of mass, link-frame axes, kg·m², row by row.
    pub inertia: [[f64; 3]; 3],
}

impl BodyData {
    /// The checked [`LinkInertia`] of this body.
    pub fn to_inertia(&self) -> Result<LinkInertia, InertiaError> {
        let inertia = Mat3::from_fn(|r, c| self.inertia[r][c]);
        LinkInertia::new(self.mass, Vec3::from(self.com), inertia)
    }
}

/// A motor behind a transmission of ratio `n` (motor rad per joint rad, or per joint metre).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorData {
    /// Rotor inertia `J_m`, kg·m².
    pub rotor_inertia: f64,
    /// Transmission ratio `n`, rad/rad (rad/m for a prismatic joint).
    pub ratio: f64,
}

impl MotorData {
    /// The rotor's inertia seen at the joint, `n^2 J_m` (kg·m², kg for a prismatic joint).
    pub fn reflected_inertia(&self) -> f64 {
        self.ratio * self.ratio * self.rotor_inertia
    }
}

/// An arm's nominal inertial model: gravity, one body per link, one motor per joint (the master)
/// or per actuator (the Chula III, whose actuators 2 and 3 drive through the five-bar).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmDynamics {
    /// Gravitational acceleration in the base frame, m/s².
    pub gravity: [f64; 3],
    /// Link bodies in their DH frames.
    pub links: [BodyData; 6],
    /// The motors.
    pub motors: [MotorData; 6],
}

impl ArmDynamics {
    /// The ranges of the numbers of an `ArmDynamics` object in a data file.
    pub const RANGES: [FieldRange; 6] = [
        range("gravity", -100.0, 100.0),
        range("mass", 1e-6, 1e3),
        range("com", -2.0, 2.0),
        range("inertia", -1e2, 1e2),
        range("rotor_inertia", 0.0, 1.0),
        range("ratio", 1e-3, 1e4),
    ];

    /// The checked bodies with `armature` on the joints and this gravity.
    pub fn chain_dynamics(&self, armature: [f64; 6]) -> Result<ChainDynamics<6>, DynamicsError> {
        let mut links = [LinkInertia::new(1.0, Vec3::zeros(), Mat3::identity()).expect("a unit body is valid"); 6];
        for (i, body) in self.links.iter().enumerate() {
            links[i] = body.to_inertia().map_err(|error| DynamicsError::Link { link: i + 1, error })?;
        }
        Ok(ChainDynamics { links, armature, gravity: Vec3::from(self.gravity) })
    }

    /// Each motor's inertia seen at its joint (or actuator), `n^2 J_m`.
    pub fn reflected_inertias(&self) -> [f64; 6] {
        self.motors.map(|m| m.reflected_inertia())
    }
}

/// Whole chain files (JSON text, `std` only).
#[cfg(feature = "std")]
mod files {
    use super::BodyData;
    use crate::dynamics::chain::{Chain, ChainDynamics};
    use crate::dynamics::error::DynamicsError;
    use crate::dynamics::inertia::LinkInertia;
    use crate::kinematics::dh::{DhChain, DhLink};
    use crate::math::{rot_from_row_major, Pose, Vec3};
    use serde::Deserialize;

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct LinkFile {
        mass: f64,
        com: [f64; 3],
        inertia: [[f64; 3]; 3],
        armature: f64,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct DynamicsFile {
        #[serde(default)]
        #[allow(dead_code)] // documentation for the reader of the file
        description: String,
        gravity: [f64; 3],
        links: Vec<LinkFile>,
    }

    const IDENTITY: [f64; 9] = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct ToolFile {
        p: [f64; 3],
        #[serde(default = "identity")]
        r: [f64; 9],
    }

    fn identity() -> [f64; 9] {
        IDENTITY
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct KinematicsFile {
        links: Vec<DhLink>,
        tool: Option<ToolFile>,
    }

    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct ChainFile {
        #[serde(default)]
        #[allow(dead_code)] // documentation for the reader of the file
        description: String,
        kinematics: KinematicsFile,
        dynamics: DynamicsFile,
    }

    fn exactly<T: Copy, const N: usize>(items: &[T]) -> Result<[T; N], DynamicsError> {
        items.try_into().map_err(|_| DynamicsError::LinkCount { expected: N, found: items.len() })
    }

    impl<const N: usize> ChainDynamics<N> {
        /// Parses and checks the `dynamics` object of a chain file (see the [module](self) docs).
        pub fn from_json(text: &str) -> Result<Self, DynamicsError> {
            Self::from_file(serde_json::from_str(text)?)
        }

        fn from_file(file: DynamicsFile) -> Result<Self, DynamicsError> {
            let links: Vec<LinkInertia> = file
                .links
                .iter()
                .enumerate()
                .map(|(i, l)| {
                    BodyData { mass: l.mass, com: l.com, inertia: l.inertia }
                        .to_inertia()
                        .map_err(|error| DynamicsError::Link { link: i + 1, error })
                })
                .collect::<Result<_, _>>()?;
            let armature: Vec<f64> = file.links.iter().map(|l| l.armature).collect();
            Ok(ChainDynamics {
                links: exactly(&links)?,
                armature: exactly(&armature)?,
                gravity: Vec3::from(file.gravity),
            })
        }
    }

    impl<const N: usize> Chain<N> {
        /// Parses and checks a whole chain file (see the [module](self) docs): its kinematics must
        /// have `N` links, its dynamics `N` entries, and every check of [`Chain::new`] and
        /// [`LinkInertia::new`] must pass.
        pub fn from_json(text: &str) -> Result<Self, DynamicsError> {
            let file: ChainFile = serde_json::from_str(text)?;
            let tool = file
                .kinematics
                .tool
                .map_or(Pose::identity(), |t| Pose { p: Vec3::from(t.p), r: rot_from_row_major(&t.r) });
            let kinematics = DhChain { links: exactly(&file.kinematics.links)?, tool };
            Chain::new(kinematics, ChainDynamics::from_file(file.dynamics)?)
        }
    }
}
