//! The Chula III slave arm: an anthropomorphic 6R arm with a spherical wrist, joints 2 and 3
//! driven through the parallelogram [`FiveBar`]. The geometry is an assumption (the paper
//! gives none) and lives in `data/chula3.json`.
//!
//! Inverse kinematics is closed-form: the wrist centre fixes joints 1–3 (two shoulder ×
//! two elbow branches), the wrist orientation fixes joints 4–6 (two flips): up to eight
//! solutions, of which [`Chula3::inverse`] returns the one nearest the current configuration
//! that respects the joint limits.

use super::dh::{DhChain, DhLink, JointKind};
use super::five_bar::FiveBar;
use crate::math::real::{asin, atan2, cos, sin, sqrt};
use crate::math::{rot_from_row_major, rot_x, wrap_angle, EulerZyz, Pose, Rot3, Vec3, PI};
use nalgebra::Matrix6;
use serde::Deserialize;

/// Thresholds below which a configuration is flagged as near a singularity.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SingularityThresholds {
    /// Wrist centre closer than this to the base axis (m): joint 1 undetermined.
    pub shoulder_radius: f64,
    /// `|cos(theta3)|` below this: arm stretched or folded.
    pub elbow_cos: f64,
    /// `|sin(theta5)|` below this: joints 4 and 6 aligned.
    pub wrist_sin: f64,
}

/// Chula III data (the `data/chula3.json` file).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Chula3Params {
    /// Free text for people editing the file.
    #[serde(default)]
    pub notes: serde::de::IgnoredAny,
    /// Height of the shoulder axis above the base frame, m.
    pub shoulder_height: f64,
    /// Shoulder to elbow, m.
    pub upper_arm: f64,
    /// Elbow to wrist centre, m.
    pub forearm: f64,
    /// Wrist centre to tool point along the tool axis, m.
    pub tool: f64,
    /// Five-bar offset `phi3 - (theta2 + theta3)`, rad.
    pub phi3_offset: f64,
    /// Home tool position, m.
    pub home_position: [f64; 3],
    /// Home tool orientation, row-major.
    pub home_rotation: [f64; 9],
    /// Lower DH joint limits, rad.
    pub joint_min: [f64; 6],
    /// Upper DH joint limits, rad.
    pub joint_max: [f64; 6],
    /// Weights of the joint distance used to pick the nearest IK solution.
    pub ik_weights: [f64; 6],
    /// Singularity flags.
    pub singularity: SingularityThresholds,
}

/// Which singularities a configuration is near (bit set).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Singularities(pub u8);

impl Singularities {
    /// Wrist centre on the base axis.
    pub const SHOULDER: u8 = 1;
    /// Arm stretched or folded.
    pub const ELBOW: u8 = 2;
    /// Joints 4 and 6 aligned.
    pub const WRIST: u8 = 4;

    /// True when no flag is set.
    pub fn is_empty(&self) -> bool {
        self.0 == 0
    }

    /// True when `flag` is set.
    pub fn contains(&self, flag: u8) -> bool {
        self.0 & flag != 0
    }
}

/// Why a pose has no inverse kinematics solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum IkError {
    /// A non-finite number in the pose.
    NonFinite,
    /// The wrist centre is out of the arm's reach; `excess` is by how much, m (< 0: too close).
    Unreachable {
        /// Distance beyond (> 0) the outer or inside (< 0) the inner reach, m.
        excess: f64,
    },
    /// Every geometric solution violates a joint limit.
    JointLimits,
}

/// An inverse kinematics solution.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolution {
    /// DH joint angles, rad.
    pub q: [f64; 6],
    /// Singularities the pose is near.
    pub near: Singularities,
}

/// Up to eight geometric solutions (before joint limits).
#[derive(Clone, Copy, Debug)]
pub struct IkSolutions {
    /// The solutions; the first `count` are valid.
    pub q: [[f64; 6]; 8],
    /// How many there are.
    pub count: usize,
    /// Singularities the pose is near.
    pub near: Singularities,
}

/// The Chula III's kinematics.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chula3 {
    /// The data it was built from.
    pub params: Chula3Params,
    chain: DhChain<6>,
    five_bar: FiveBar,
}

const HALF_PI: f64 = PI / 2.0;

impl Chula3 {
    /// The arm described by `params`.
    pub fn new(params: Chula3Params) -> Self {
        let r = |alpha: f64, a: f64, d: f64| DhLink { alpha, a, d, theta: 0.0, kind: JointKind::Revolute };
        let links = [
            r(0.0, 0.0, params.shoulder_height),
            r(-HALF_PI, 0.0, 0.0),
            r(0.0, params.upper_arm, 0.0),
            r(-HALF_PI, 0.0, params.forearm),
            r(HALF_PI, 0.0, 0.0),
            r(-HALF_PI, 0.0, 0.0),
        ];
        let tool = Pose { p: Vec3::new(0.0, 0.0, params.tool), r: Rot3::identity() };
        Chula3 { params, chain: DhChain { links, tool }, five_bar: FiveBar { phi3_offset: params.phi3_offset } }
    }

    /// The serial chain in DH joint angles.
    pub fn chain(&self) -> &DhChain<6> {
        &self.chain
    }

    /// The five-bar between actuator and DH joint angles.
    pub fn five_bar(&self) -> &FiveBar {
        &self.five_bar
    }

    /// The home tool pose of the data file.
    pub fn home_pose(&self) -> Pose {
        Pose { p: Vec3::from(self.params.home_position), r: rot_from_row_major(&self.params.home_rotation) }
    }

    /// The home configuration: the IK solution of the home pose on the elbow-up, wrist
    /// "unflipped" branch (the one nearest all-zero joints).
    pub fn home_joints(&self) -> Result<IkSolution, IkError> {
        self.inverse(&self.home_pose(), &[0.0; 6])
    }

    /// Tool pose from DH joint angles.
    pub fn forward(&self, q: &[f64; 6]) -> Pose {
        self.chain.forward(q)
    }

    /// Tool pose from actuator angles.
    pub fn forward_actuators(&self, a: &[f64; 6]) -> Pose {
        self.forward(&self.five_bar.joints_from_actuators(a))
    }

    /// Geometric Jacobian (base frame; rows v, w) with respect to the DH joint rates.
    pub fn jacobian(&self, q: &[f64; 6]) -> Matrix6<f64> {
        self.chain.jacobian(q)
    }

    /// True when every joint is within its limits.
    pub fn within_limits(&self, q: &[f64; 6]) -> bool {
        (0..6).all(|i| q[i] >= self.params.joint_min[i] && q[i] <= self.params.joint_max[i])
    }

    /// The wrist centre for a tool pose.
    pub fn wrist_centre(&self, pose: &Pose) -> Vec3 {
        pose.p - pose.r.matrix().column(2) * self.params.tool
    }

    /// All geometric solutions for a tool pose; `current` settles the free angles at
    /// singularities (joint 1 on the base axis, joint 4 when joints 4 and 6 align).
    pub fn inverse_all(&self, pose: &Pose, current: &[f64; 6]) -> Result<IkSolutions, IkError> {
        let finite = pose.p.iter().chain(pose.r.matrix().iter()).all(|v| v.is_finite());
        if !finite {
            return Err(IkError::NonFinite);
        }
        let p = &self.params;
        let (l2, l3) = (p.upper_arm, p.forearm);
        let w = self.wrist_centre(pose);
        let mut near = Singularities::default();

        let rho = sqrt(w.x * w.x + w.y * w.y);
        let theta1_front = if rho < p.singularity.shoulder_radius {
            near.0 |= Singularities::SHOULDER;
            if rho < 1e-12 {
                current[0]
            } else {
                atan2(w.y, w.x)
            }
        } else {
            atan2(w.y, w.x)
        };

        let s = w.z - p.shoulder_height;
        let d2 = rho * rho + s * s;
        // Law of cosines in the arm plane: r^2 + s^2 = L2^2 + L3^2 - 2 L2 L3 sin(theta3).
        let mut k = (l2 * l2 + l3 * l3 - d2) / (2.0 * l2 * l3);
        if !(-1.0 - 1e-12..=1.0 + 1e-12).contains(&k) {
            let d = sqrt(d2);
            let excess = if k < 0.0 { d - (l2 + l3) } else { d - libm::fabs(l2 - l3) };
            return Err(IkError::Unreachable { excess });
        }
        k = k.clamp(-1.0, 1.0);

        let mut out = IkSolutions { q: [[0.0; 6]; 8], count: 0, near };
        for theta1 in [theta1_front, wrap_angle(theta1_front + PI)] {
            let (s1, c1) = (sin(theta1), cos(theta1));
            let r = c1 * w.x + s1 * w.y;
            let theta3_a = asin(k);
            for theta3 in [theta3_a, wrap_angle(PI - theta3_a)] {
                let (s3, c3) = (sin(theta3), cos(theta3));
                if libm::fabs(c3) < p.singularity.elbow_cos {
                    out.near.0 |= Singularities::ELBOW;
                }
                let a = l2 - l3 * s3;
                let b = l3 * c3;
                let theta2 = atan2(-(b * r + a * s), a * r - b * s);
                self.push_wrist_solutions(pose, [theta1, theta2, theta3], current, &mut out);
                if libm::fabs(k) >= 1.0 {
                    break; // the two elbow branches coincide
                }
            }
        }
        Ok(out)
    }

    /// Adds the (one or two) wrist solutions for given joints 1–3.
    fn push_wrist_solutions(&self, pose: &Pose, arm: [f64; 3], current: &[f64; 6], out: &mut IkSolutions) {
        let mut frame = Pose::identity();
        for (link, q) in self.chain.links.iter().zip(arm) {
            frame = frame.compose(&link.transform(q));
        }
        // With this wrist, R36 = RotX(-90°) RotZ(θ4) RotY(-θ5) RotZ(θ6), so
        // RotX(90°) R03^T R06 is the Z-Y-Z rotation (θ4, -θ5, θ6).
        let zyz = rot_x(HALF_PI) * frame.r.inverse() * pose.r;
        let (e, degenerate) = EulerZyz::from_rotation(&zyz, current[3]);
        if degenerate || libm::fabs(sin(e.beta)) < self.params.singularity.wrist_sin {
            out.near.0 |= Singularities::WRIST;
        }
        let first = [arm[0], arm[1], arm[2], e.alpha, -e.beta, e.gamma];
        out.q[out.count] = first;
        out.count += 1;
        if !degenerate {
            out.q[out.count] = [arm[0], arm[1], arm[2], wrap_angle(e.alpha + PI), e.beta, wrap_angle(e.gamma + PI)];
            out.count += 1;
        }
    }

    /// The solution nearest `current` (weighted joint distance, each angle taken at the
    /// multiple of 2π nearest `current` that lies within the limits).
    pub fn inverse(&self, pose: &Pose, current: &[f64; 6]) -> Result<IkSolution, IkError> {
        let all = self.inverse_all(pose, current)?;
        let mut best: Option<([f64; 6], f64)> = None;
        for cand in &all.q[..all.count] {
            if let Some(q) = self.nearest_within_limits(cand, current) {
                let dist: f64 =
                    (0..6).map(|i| self.params.ik_weights[i] * (q[i] - current[i]) * (q[i] - current[i])).sum();
                if best.is_none_or(|(_, d)| dist < d) {
                    best = Some((q, dist));
                }
            }
        }
        match best {
            Some((q, _)) => Ok(IkSolution { q, near: all.near }),
            None => Err(IkError::JointLimits),
        }
    }

    /// Moves each angle of `cand` by whole turns to the value nearest `current` within the
    /// limits; `None` if some joint has no such value.
    fn nearest_within_limits(&self, cand: &[f64; 6], current: &[f64; 6]) -> Option<[f64; 6]> {
        let mut q = [0.0; 6];
        for i in 0..6 {
            let (lo, hi) = (self.params.joint_min[i], self.params.joint_max[i]);
            let two_pi = 2.0 * PI;
            let mut v = current[i] + wrap_angle(cand[i] - current[i]);
            // Walk to the limits' side if the nearest turn falls outside them.
            if v > hi {
                v -= two_pi * libm::ceil((v - hi) / two_pi);
            } else if v < lo {
                v += two_pi * libm::ceil((lo - v) / two_pi);
            }
            if v < lo || v > hi {
                return None;
            }
            q[i] = v;
        }
        Some(q)
    }
}
