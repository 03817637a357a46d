//! The Chula III slave arm: an anthropomorphic 6R arm with a spherical wrist, joints 2 and 3
//! driven through the parallelogram [`FiveBar`]. The geometry is an assumption (the paper
//! gives none) and lives in `data/chula3.json`.
//!
//! Inverse kinematics is closed-form: the wrist centre fixes joints 1–3 (two shoulder ×
//! two elbow branches), the wrist orientation fixes joints 4–6 (two flips): up to eight
//! solutions, of which [`Chula3::inverse`] returns the one nearest the current configuration
//! that respects the joint limits.

use super::calibration::{corrected_chain, Chula3Calibration};
use super::dh::{ChainFrames, DhChain, DhLink, JointKind};
use super::five_bar::FiveBar;
use super::Plausible;
use crate::dynamics::params::ArmDynamics;
use crate::math::real::{asin, atan2, sin, sqrt};
use crate::math::{rot_from_row_major, wrap_angle, EulerZyz, Mat3, Pose, Rot3, Vec3, PI};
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
    /// The nominal inertias (payload not included), actuator motors and gravity (the
    /// controller's feed-forward; the plant's base).
    pub dynamics: ArmDynamics,
    /// The envelope of measurements the arm can produce: DH joints (from the actuator angles)
    /// against the joint limits, actuator rates against `max_rate`.
    pub plausible: Plausible,
}

#[cfg(feature = "std")]
impl crate::params::DataFile for Chula3Params {
    const RANGES: &'static [crate::params::FieldRange] = {
        use crate::params::range;
        const TURN: f64 = 2.0 * PI;
        &crate::params::join::<15, 6, 21>(
            [
                range("shoulder_height", 0.0, 2.0),
                range("upper_arm", 1e-3, 2.0),
                range("forearm", 1e-3, 2.0),
                range("tool", 0.0, 1.0),
                range("phi3_offset", -PI, PI),
                range("home_position", -5.0, 5.0),
                range("home_rotation", -1.0, 1.0),
                range("joint_min", -TURN, TURN),
                range("joint_max", -TURN, TURN),
                range("ik_weights", 0.0, 1e3),
                range("shoulder_radius", 0.0, 1.0),
                range("elbow_cos", 0.0, 1.0),
                range("wrist_sin", 0.0, 1.0),
                range("position_margin", 0.0, 1.0),
                range("max_rate", 1e-3, 1e3),
            ],
            ArmDynamics::RANGES,
        )
    };
    fn check(&self) -> Result<(), String> {
        crate::params::check_limits(&self.joint_min, &self.joint_max, None)?;
        let r = Mat3::from_row_slice(&self.home_rotation);
        if (r * r.transpose() - Mat3::identity()).amax() > 1e-6 || r.determinant() <= 0.0 {
            return Err(format!("home_rotation {:?} is not a rotation matrix", self.home_rotation));
        }
        Chula3::new(*self).home_joints().map(|_| ()).map_err(|e| {
            format!("home_position / home_rotation: the home pose is not reachable within the joint limits ({e:?})")
        })
    }
}

crate::flags! {
    /// Which singularities a configuration is near.
    pub struct Singularities: u8 {
        SHOULDER = 1, "shoulder", "wrist centre on the base axis";
        ELBOW = 2, "elbow", "arm stretched or folded";
        WRIST = 4, "wrist", "joints 4 and 6 aligned";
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
    /// The data it was built from (the nominal geometry).
    pub params: Chula3Params,
    calibration: Chula3Calibration,
    /// `params` with the calibration's lengths (what the closed-form inverse solves with).
    geometry: Chula3Params,
    /// The chain of `geometry`, each DH `theta` shifted by its joint's zero offset.
    chain: DhChain<6>,
    five_bar: FiveBar,
}

const HALF_PI: f64 = PI / 2.0;

impl Chula3 {
    /// The arm described by `params`.
    pub fn new(params: Chula3Params) -> Self {
        Self::build(params, Chula3Calibration::default())
    }

    /// The arm of the same data with the calibration `c` (in place of any it had): the lengths
    /// corrected, each DH joint's zero shifted; joint limits and home unchanged (they are the
    /// encoders').
    pub fn calibrated(&self, c: &Chula3Calibration) -> Self {
        Self::build(self.params, *c)
    }

    /// The calibration applied (zero: the nominal geometry).
    pub fn calibration(&self) -> &Chula3Calibration {
        &self.calibration
    }

    fn build(params: Chula3Params, calibration: Chula3Calibration) -> Self {
        let e = calibration.length_error;
        let mut geometry = params;
        geometry.shoulder_height += e.shoulder_height;
        geometry.upper_arm += e.upper_arm;
        geometry.forearm += e.forearm;
        geometry.tool += e.tool;
        let g = &geometry;
        let r = |alpha: f64, a: f64, d: f64| DhLink { alpha, a, d, theta: 0.0, kind: JointKind::Revolute };
        let links = [
            r(0.0, 0.0, g.shoulder_height),
            r(-HALF_PI, 0.0, 0.0),
            r(0.0, g.upper_arm, 0.0),
            r(-HALF_PI, 0.0, g.forearm),
            r(HALF_PI, 0.0, 0.0),
            r(-HALF_PI, 0.0, 0.0),
        ];
        let tool = Pose { p: Vec3::new(0.0, 0.0, g.tool), r: Rot3::identity() };
        let chain = corrected_chain(&DhChain { links, tool }, &[0.0; 6], &calibration.zero_offset);
        Chula3 { params, calibration, geometry, chain, five_bar: FiveBar { phi3_offset: params.phi3_offset } }
    }

    /// Encoder-side DH joints to the geometry's (true) DH angles: `q + zero_offset`.
    fn geometric_angles(&self, q: &[f64; 6]) -> [f64; 6] {
        core::array::from_fn(|i| q[i] + self.calibration.zero_offset[i])
    }

    /// The geometry's DH angles back to the encoders': `q - zero_offset`.
    fn encoder_angles(&self, q: &[f64; 6]) -> [f64; 6] {
        core::array::from_fn(|i| q[i] - self.calibration.zero_offset[i])
    }

    /// The serial chain in DH joint angles (the encoders'; the calibration inside).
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

    /// Whether measured actuator angles `theta` (as DH joints `q`) and actuator rates `thetad`
    /// are within the arm's plausible envelope.
    pub fn plausible(&self, q: &[f64; 6], thetad: &[f64; 6]) -> bool {
        self.params.plausible.contains(&self.params.joint_min, &self.params.joint_max, q, thetad)
    }

    /// An upper bound of the tool point's distance from the base origin.
    pub fn reach(&self) -> f64 {
        let p = &self.geometry;
        p.shoulder_height + p.upper_arm + p.forearm + p.tool
    }

    /// True when every joint is within its limits.
    pub fn within_limits(&self, q: &[f64; 6]) -> bool {
        (0..6).all(|i| q[i] >= self.params.joint_min[i] && q[i] <= self.params.joint_max[i])
    }

    /// The wrist centre for a tool pose.
    pub fn wrist_centre(&self, pose: &Pose) -> Vec3 {
        pose.p - pose.r.matrix().column(2) * self.geometry.tool
    }

    /// Joint rates for a tool twist `(v, w)` (base frame) at the configuration whose frames
    /// are given, by damped least squares in two 3×3 blocks: joints 4–6 do not move the wrist
    /// centre, so joints 1–3 are solved from the wrist centre's velocity
    /// `v - w × (p_tool - p_wc)`, then joints 4–6 from what is left of `w`. `damping` (λ)
    /// keeps the rates bounded near singularities; λ = 0 is the exact inverse.
    pub fn joint_rates(&self, frames: &ChainFrames<6>, v: &Vec3, w: &Vec3, damping: f64) -> [f64; 6] {
        let wc = frames.frames[3].p;
        let v_wc = v - w.cross(&(frames.tool.p - wc));
        let z = |i: usize| -> Vec3 { frames.frames[i].r.matrix().column(2).into_owned() };
        let (z1, z2, z3) = (z(0), z(1), z(2));
        let arm = Mat3::from_columns(&[
            z1.cross(&(wc - frames.frames[0].p)),
            z2.cross(&(wc - frames.frames[1].p)),
            z3.cross(&(wc - frames.frames[2].p)),
        ]);
        let qa = damped_solve(&arm, &v_wc, damping);
        let w_rest = w - (z1 * qa.x + z2 * qa.y + z3 * qa.z);
        let wrist = Mat3::from_columns(&[z(3), z(4), z(5)]);
        let qw = damped_solve(&wrist, &w_rest, damping);
        [qa.x, qa.y, qa.z, qw.x, qw.y, qw.z]
    }

    /// The (up to four) solutions of joints 1–3 that put the wrist centre at `w`: two shoulder
    /// branches (`theta1`, `theta1 + pi`) times two elbow branches; with `prune`, a shoulder
    /// branch beyond joint 1's limits is left out.
    fn arm_solutions(&self, w: &Vec3, current: &[f64; 6], prune: bool) -> Result<ArmSolutions, IkError> {
        let p = &self.geometry;
        let (l2, l3) = (p.upper_arm, p.forearm);
        let mut out =
            ArmSolutions { q: [[0.0; 3]; 4], trig: [ArmTrig::default(); 4], count: 0, near: Singularities::default() };

        let rho = sqrt(w.x * w.x + w.y * w.y);
        if rho < p.singularity.shoulder_radius {
            out.near |= Singularities::SHOULDER;
        }
        // On the base axis any theta1 works: keep the current one.
        let (theta1_front, trig1_front) = if rho < 1e-12 {
            (current[0], libm::sincos(current[0]))
        } else {
            (atan2(w.y, w.x), (w.y / rho, w.x / rho))
        };

        let s = w.z - p.shoulder_height;
        let d2 = rho * rho + s * s;
        // Law of cosines in the arm plane: r^2 + s^2 = L2^2 + L3^2 - 2 L2 L3 sin(theta3).
        let k = (l2 * l2 + l3 * l3 - d2) / (2.0 * l2 * l3);
        if !(-1.0 - 1e-12..=1.0 + 1e-12).contains(&k) {
            let d = sqrt(d2);
            let excess = if k < 0.0 { d - (l2 + l3) } else { d - libm::fabs(l2 - l3) };
            return Err(IkError::Unreachable { excess });
        }
        let k = k.clamp(-1.0, 1.0);
        let theta3_a = asin(k);
        let elbows = if libm::fabs(k) >= 1.0 { 1 } else { 2 }; // stretched: the branches coincide
                                                               // The back branch is the front turned by pi: its sine and cosine are the front's negated.
        let back = (-trig1_front.0, -trig1_front.1);
        for (theta1, (s1, c1)) in [(theta1_front, trig1_front), (wrap_angle(theta1_front + PI), back)] {
            if prune && self.nearest_within_limits::<1>(&[theta1], current, 0).is_none() {
                continue; // this shoulder branch is beyond joint 1's limits whatever the rest
            }
            let r = c1 * w.x + s1 * w.y;
            // sin(theta3) = k on both elbows, cos(theta3) = +-sqrt(1 - k^2) (asin's branch has
            // cos >= 0, its mirror pi - theta3 the opposite): no trigonometry per elbow.
            let c3_a = sqrt((1.0 - k) * (1.0 + k));
            for (theta3, c3) in [(theta3_a, c3_a), (wrap_angle(PI - theta3_a), -c3_a)].into_iter().take(elbows) {
                let s3 = k;
                if libm::fabs(c3) < p.singularity.elbow_cos {
                    out.near |= Singularities::ELBOW;
                }
                let a = l2 - l3 * s3;
                let b = l3 * c3;
                let (y, x) = (-(b * r + a * s), a * r - b * s);
                let theta2 = atan2(y, x);
                // (x, y) = h (cos theta2, sin theta2) with h = |(a, b)| |(r, s)|.
                let theta23_scaled = (y * c3 + x * s3, x * c3 - y * s3);
                out.q[out.count] = [theta1, theta2, theta3];
                out.trig[out.count] = ArmTrig { theta1: (s1, c1), theta23_scaled };
                out.count += 1;
            }
        }
        Ok(out)
    }

    /// The (one or two) wrist solutions for given joints 1–3; at the wrist singularity joint 4
    /// keeps `current[3]` and joint 6 takes the rest.
    fn wrist_solutions(&self, pose: &Pose, arm: &[f64; 3], trig: &ArmTrig, current: &[f64; 6]) -> WristSolutions {
        // R03 = RotZ(θ1) RotX(-90°) RotZ(θ2 + θ3), from the first three rows of the table.
        let (s1, c1) = trig.theta1;
        let (s23, c23) = trig.theta23(arm[1] + arm[2]);
        let r03 = Mat3::new(c1 * c23, -c1 * s23, -s1, s1 * c23, -s1 * s23, c1, -s23, -c23, 0.0);
        // With this wrist, R36 = RotX(-90°) RotZ(θ4) RotY(-θ5) RotZ(θ6), so
        // RotX(90°) R03^T R06 is the Z-Y-Z rotation (θ4, -θ5, θ6).
        let r36 = r03.transpose() * pose.r.matrix();
        let zyz = Rot3::from_matrix_unchecked(ROT_X_90 * r36);
        let (e, degenerate) = EulerZyz::from_rotation(&zyz, current[3]);
        let near = degenerate || libm::fabs(sin(e.beta)) < self.params.singularity.wrist_sin;
        let mut out = WristSolutions { q: [[e.alpha, -e.beta, e.gamma]; 2], count: 1, near };
        if !degenerate {
            out.q[1] = [wrap_angle(e.alpha + PI), e.beta, wrap_angle(e.gamma + PI)];
            out.count = 2;
        }
        out
    }

    fn check_finite(pose: &Pose) -> Result<(), IkError> {
        let finite = pose.p.iter().chain(pose.r.matrix().iter()).all(|v| v.is_finite());
        if finite {
            Ok(())
        } else {
            Err(IkError::NonFinite)
        }
    }

    /// All geometric solutions for a tool pose (before joint limits); `current` settles the
    /// free angles at singularities (joint 1 on the base axis, joint 4 when joints 4 and 6
    /// align).
    pub fn inverse_all(&self, pose: &Pose, current: &[f64; 6]) -> Result<IkSolutions, IkError> {
        Self::check_finite(pose)?;
        let current = &self.geometric_angles(current);
        let arms = self.arm_solutions(&self.wrist_centre(pose), current, false)?;
        let mut out = IkSolutions { q: [[0.0; 6]; 8], count: 0, near: arms.near };
        for (arm, trig) in arms.q[..arms.count].iter().zip(&arms.trig) {
            let wrist = self.wrist_solutions(pose, arm, trig, current);
            if wrist.near {
                out.near |= Singularities::WRIST;
            }
            for w in &wrist.q[..wrist.count] {
                out.q[out.count] = self.encoder_angles(&[arm[0], arm[1], arm[2], w[0], w[1], w[2]]);
                out.count += 1;
            }
        }
        Ok(out)
    }

    /// The solution nearest `current` (weighted squared joint distance, each angle taken at
    /// the multiple of 2π nearest `current` that lies within the limits).
    ///
    /// Branch and bound: arm branches are visited nearest first, and a branch whose joints 1–3
    /// alone are already farther than the best full solution is not completed. While tracking,
    /// that leaves one wrist solve per call.
    pub fn inverse(&self, pose: &Pose, current: &[f64; 6]) -> Result<IkSolution, IkError> {
        Self::check_finite(pose)?;
        // Solved in the geometry's angles, the limits shifted with them.
        let current = &self.geometric_angles(current);
        let arms = self.arm_solutions(&self.wrist_centre(pose), current, true)?;
        let wts = &self.params.ik_weights;
        let mut ranked: [(f64, [f64; 3], ArmTrig); 4] = [(f64::INFINITY, [0.0; 3], ArmTrig::default()); 4];
        let mut n = 0;
        for (arm, trig) in arms.q[..arms.count].iter().zip(&arms.trig) {
            if let Some(a) = self.nearest_within_limits::<3>(arm, current, 0) {
                let d = (0..3).map(|i| wts[i] * (a[i] - current[i]) * (a[i] - current[i])).sum();
                ranked[n] = (d, a, *trig);
                n += 1;
            }
        }
        ranked[..n].sort_unstable_by(|x, y| x.0.total_cmp(&y.0));

        let mut near = arms.near;
        let mut best: Option<([f64; 6], f64)> = None;
        for (d_arm, arm, trig) in &ranked[..n] {
            if best.is_some_and(|(_, d)| *d_arm >= d) {
                break;
            }
            let wrist = self.wrist_solutions(pose, arm, trig, current);
            for w in &wrist.q[..wrist.count] {
                if let Some(w) = self.nearest_within_limits::<3>(w, current, 3) {
                    let d = d_arm
                        + (0..3).map(|i| wts[i + 3] * (w[i] - current[i + 3]) * (w[i] - current[i + 3])).sum::<f64>();
                    if best.is_none_or(|(_, b)| d < b) {
                        best = Some(([arm[0], arm[1], arm[2], w[0], w[1], w[2]], d));
                        near.remove(Singularities::WRIST);
                        if wrist.near {
                            near |= Singularities::WRIST;
                        }
                    }
                }
            }
        }
        match best {
            Some((q, _)) => Ok(IkSolution { q: self.encoder_angles(&q), near }),
            None => Err(IkError::JointLimits),
        }
    }

    /// Moves each angle of `cand` (joints `first..first + M`, geometric angles) by whole turns
    /// to the value nearest `current` within the limits (shifted by the zero offsets);
    /// `None` if some joint has no such value.
    fn nearest_within_limits<const M: usize>(
        &self,
        cand: &[f64; M],
        current: &[f64; 6],
        first: usize,
    ) -> Option<[f64; M]> {
        let mut q = [0.0; M];
        let two_pi = 2.0 * PI;
        for k in 0..M {
            let i = first + k;
            let zero = self.calibration.zero_offset[i];
            let (lo, hi) = (self.params.joint_min[i] + zero, self.params.joint_max[i] + zero);
            let mut v = current[i] + wrap_angle(cand[k] - current[i]);
            // Walk to the limits' side if the nearest turn falls outside them.
            if v > hi {
                v -= two_pi * libm::ceil((v - hi) / two_pi);
            } else if v < lo {
                v += two_pi * libm::ceil((lo - v) / two_pi);
            }
            if v < lo || v > hi {
                return None;
            }
            q[k] = v;
        }
        Some(q)
    }
}

/// `RotX(90°)`, exact.
const ROT_X_90: Mat3 = Mat3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);

/// Joints 1–3 of up to four branches.
struct ArmSolutions {
    q: [[f64; 3]; 4],
    /// Each branch's `sin/cos` of joint 1 and of joints 2 + 3, as the wrist solve needs them.
    trig: [ArmTrig; 4],
    count: usize,
    near: Singularities,
}

/// The trigonometry of an arm branch that the wrist solve needs, from the arm solve's own
/// terms (whole turns do not change it): `(sin, cos)` of joint 1, and `h (sin, cos)` of joints
/// 2 + 3 for some `h > 0` (normalised only for the branches the wrist solve visits).
#[derive(Clone, Copy, Debug, Default)]
struct ArmTrig {
    theta1: (f64, f64),
    theta23_scaled: (f64, f64),
}

impl ArmTrig {
    /// `(sin, cos)` of joints 2 + 3 (`theta23`, their sum, where the scaled pair is too small
    /// to normalise).
    fn theta23(&self, theta23: f64) -> (f64, f64) {
        let (y, x) = self.theta23_scaled;
        let h = sqrt(x * x + y * y);
        if h > 1e-12 {
            (y / h, x / h)
        } else {
            libm::sincos(theta23)
        }
    }
}

/// Joints 4–6 of one or two wrist branches.
struct WristSolutions {
    q: [[f64; 3]; 2],
    count: usize,
    near: bool,
}

/// `(A^T A + l^2 I)^-1 A^T b` for a 3×3 `A`; zero if that matrix is singular (only possible
/// with `l = 0` at a singularity).
fn damped_solve(a: &Mat3, b: &Vec3, l: f64) -> Vec3 {
    let n = a.tr_mul(a) + Mat3::identity() * (l * l);
    match n.try_inverse() {
        Some(inv) => inv * a.tr_mul(b),
        None => Vec3::zeros(),
    }
}
