//! Path generation of the slave (paper §4): master pose → desired slave pose.
//!
//! Translation: `X_sd = X_sr + G_p (X_m - X_mr)`, with `G_p` a scalar or a 3×3 matrix.
//! Orientation, in one of two modes:
//! - [`OrientationMode::PaperZyz`]: the paper's Z-Y-Z Euler scaling,
//!   `euler(R_sd) = euler(R_sr) + G_r (euler(R_m) - euler(R_mr))`, kept exactly, with atan2
//!   and differences wrapped into `(-pi, pi]` (so an atan2 branch cut does not become a 2π
//!   jump). It is singular where `sin(beta) = 0` ([`crate::math::EulerZyz::from_rotation`]).
//!   The angles are taken in a fixed *mapping frame* per arm ([`MappingFrames`]): of
//!   `R F` rather than `R`, with `F` a constant rotation fixed to the stick or the tool, and
//!   the target is `R_sd = R(euler_sd) F_s^T`. The shipped frames put both arms' homes at
//!   `beta = 90°`, where the Chula III's tool pointing down would otherwise sit exactly on the
//!   singularity (`beta = 180°`).
//! - [`OrientationMode::So3`]: `R_sd = exp(G_r log(R_m R_mr^T)) R_sr`, singularity-free; with
//!   `G_r = 1` it reproduces the master's relative rotation exactly.
//!
//! Each mapped pose carries the matrix that turns the master's angular velocity into the
//! target's ([`MappedPose::angular_rate`]): the time derivative of the mapping, which the
//! slave's reference rates use.
//!
//! The anchors `X_mr, R_mr, X_sr, R_sr` are re-taken ([`Mapping::anchor`]) at enable, at
//! clutch release and at every gain change, with the slave anchor at the *current desired*
//! pose, so `X_sd` never jumps.
//!
//! # Example
//!
//! ```
//! use teleop_core::mapping::{Mapping, OrientationMode, PositionGain};
//! use teleop_core::{Pose, Rot3, Vec3};
//!
//! let mut map = Mapping::new(PositionGain::scalar(2.0), 2.0, OrientationMode::So3);
//! let master = Pose { p: Vec3::new(0.425, 0.010, 0.0), r: Rot3::identity() };
//! let slave = Pose { p: Vec3::new(0.357, 0.0, 0.182), r: Rot3::identity() };
//! map.anchor(&master, &slave);
//!
//! // The stick 10 mm along x and turned 0.1 rad about z: at G_p = G_r = 2 the desired tool
//! // pose is 20 mm along x and 0.2 rad about z from the slave's anchor.
//! let turned = Rot3::from_axis_angle(&Vec3::z_axis(), 0.1);
//! let moved = Pose { p: master.p + Vec3::new(0.010, 0.0, 0.0), r: turned };
//! let desired = map.map(&moved).pose;
//! assert!((desired.p - Vec3::new(0.377, 0.0, 0.182)).norm() < 1e-12);
//! assert!((desired.r.angle() - 0.2).abs() < 1e-12);
//! ```

use crate::controller::StateVisitor;
use crate::math::{
    real, so3_exp, so3_left_jacobian, so3_left_jacobian_inverse, so3_log, wrap_angle, EulerZyz, Mat3, Pose, Rot3, Vec3,
    ZYZ_DEGENERATE_SIN, ZYZ_RATE_MIN_SIN,
};

crate::coded! {
    /// The orientation mapping in use (FMU parameter `orientation_mode`, `controller.json`'s
    /// `orientation_mode`: read as its code).
    #[derive(serde::Deserialize)]
    #[serde(try_from = "i32")]
    pub enum OrientationMode {
        PaperZyz = 1, "paper_zyz", "the paper's Z-Y-Z Euler-angle scaling in the mapping frames mapping.frame_m, mapping.frame_s (singular at sin(beta) = 0, which the shipped frames keep off both homes)";
        So3 = 2, "so3", "scaling on SO(3) through exp/log (the default)";
    }
}

/// How far from orthonormal (largest entry of `F F^T - I`) a mapping frame may be: rounding of
/// 9 typed numbers, not a different matrix.
pub const FRAME_TOLERANCE: f64 = 1e-6;

/// A mapping frame `F`: a rotation, fixed to the stick or the tool, in which the paper's
/// Z-Y-Z angles are taken (of `R F`). Built only from a rotation (row-major, orthonormal
/// within [`FRAME_TOLERANCE`], determinant +1), so every one in use is one.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize)]
#[serde(try_from = "[[f64; 3]; 3]")]
pub struct MappingFrame(Rot3);

/// Why 9 numbers are not a mapping frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NotARotation;

impl core::fmt::Display for NotARotation {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "a mapping frame must be a rotation (orthonormal within {FRAME_TOLERANCE}, determinant +1)")
    }
}

impl MappingFrame {
    /// The identity: the angles of `R` itself, as the paper takes them.
    pub fn identity() -> Self {
        MappingFrame(Rot3::identity())
    }

    /// The frame of 9 numbers in row-major order (the FMU layout), if they are a rotation.
    pub fn from_row_major(r: &[f64; 9]) -> Result<Self, NotARotation> {
        let m = Mat3::from_row_slice(r);
        let orthonormal = (m * m.transpose() - Mat3::identity()).amax() <= FRAME_TOLERANCE;
        // The negated test also refuses NaN.
        if !(orthonormal && m.determinant() > 0.0) {
            return Err(NotARotation);
        }
        Ok(MappingFrame(Rot3::from_matrix_unchecked(m)))
    }

    /// The rotation `F`.
    pub fn rotation(&self) -> &Rot3 {
        &self.0
    }
}

impl Default for MappingFrame {
    fn default() -> Self {
        MappingFrame::identity()
    }
}

impl TryFrom<[[f64; 3]; 3]> for MappingFrame {
    type Error = NotARotation;
    fn try_from(rows: [[f64; 3]; 3]) -> Result<Self, NotARotation> {
        let [a, b, c] = rows;
        MappingFrame::from_row_major(&[a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]])
    }
}

/// The mapping frames of both arms (`controller.json`'s `mapping`, the FMU's `mapping.frame_m`
/// and `mapping.frame_s`): used by [`OrientationMode::PaperZyz`] only. The default, identity
/// for both, takes the angles of the arms' own orientations as the paper does.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MappingFrames {
    /// Free text for people editing the file.
    #[serde(default)]
    pub notes: serde::de::IgnoredAny,
    /// `F_m`, fixed to the master's stick: the angles are those of `R_m F_m`.
    pub frame_m: MappingFrame,
    /// `F_s`, fixed to the slave's tool: the angles are those of `R_s F_s`.
    pub frame_s: MappingFrame,
}

impl MappingFrames {
    /// The same frames (the notes aside).
    pub fn same_as(&self, other: &MappingFrames) -> bool {
        self.frame_m == other.frame_m && self.frame_s == other.frame_s
    }
}

/// The position gain `G_p`: the paper's scalar, or a full 3×3 matrix (anisotropic scaling,
/// or a rotation between the master's and the slave's base frames).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionGain(pub Mat3);

impl PositionGain {
    /// `G_p = g I`.
    pub fn scalar(g: f64) -> Self {
        PositionGain(Mat3::identity() * g)
    }

    /// The matrix.
    pub fn matrix(&self) -> &Mat3 {
        &self.0
    }

    /// `G_p^-1`, if `G_p` is invertible.
    pub fn inverse(&self) -> Option<Mat3> {
        self.0.try_inverse()
    }
}

/// The affine map between master and slave positions at the current anchors:
/// `x_s = x_sr + G_p (x_m - x_mr)`. Virtual walls use it to render slave-space surfaces on the
/// master (by the chain rule, `grad_m phi = G_p^T grad_s phi`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AffineMap {
    /// Master anchor `X_mr`, m.
    pub x_mr: Vec3,
    /// Slave anchor `X_sr`, m.
    pub x_sr: Vec3,
    /// The gain `G_p`.
    pub gp: Mat3,
}

impl AffineMap {
    /// Slave position for a master position.
    pub fn to_slave(&self, x_m: &Vec3) -> Vec3 {
        self.x_sr + self.gp * (x_m - self.x_mr)
    }

    /// Slave velocity for a master velocity.
    pub fn velocity_to_slave(&self, v_m: &Vec3) -> Vec3 {
        self.gp * v_m
    }
}

/// The desired slave pose with the Z-Y-Z angles the paper reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MappedPose {
    /// `X_sd`, `R_sd`.
    pub pose: Pose,
    /// True when the master's Z-Y-Z angles or the target's sit at `sin(beta) = 0` this time
    /// (PaperZyz mode only): the master's are ill-defined, or the target has lost a direction
    /// of rotation (without mapping frames, the Chula III's home).
    pub euler_degenerate: bool,
    /// `A` with `w_sd = A w_m`: the angular velocity of `R_sd` for the master's angular
    /// velocity `w_m` (both in their base frames), the time derivative of the mapping at this
    /// pose. [`OrientationMode::So3`]: `J(G_r phi) G_r J(phi)^-1`, `phi = log(R_m R_mr^T)`,
    /// with `J` the left Jacobian of SO(3) ([`crate::math::so3_left_jacobian`]).
    /// [`OrientationMode::PaperZyz`]:
    /// `E(euler_sd) G_r E(euler_m)^-1`, with `E` the Z-Y-Z rate matrix
    /// ([`EulerZyz::rate_matrix`]; the mapping frames are fixed to the bodies, so the angular
    /// velocities of `R F` and `R` are the same), and within [`ZYZ_RATE_MIN_SIN`] of the
    /// master's singularity the damped inverse of [`EulerZyz::rate_inverse`]: bounded, never
    /// infinite.
    pub angular_rate: Mat3,
}

/// The mapping state: gains, mode and anchors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mapping {
    gp: PositionGain,
    gr: f64,
    mode: OrientationMode,
    master_ref: Pose,
    slave_ref: Pose,
    frames: MappingFrames,
    euler_mr: EulerZyz,
    euler_sr: EulerZyz,
    last_alpha_m: f64,
}

impl Mapping {
    /// A mapping with gains `G_p` (position) and `G_r` (orientation), anchored at identity.
    pub fn new(gp: PositionGain, gr: f64, mode: OrientationMode) -> Self {
        let zero = EulerZyz { alpha: 0.0, beta: 0.0, gamma: 0.0 };
        Mapping {
            gp,
            gr,
            mode,
            master_ref: Pose::identity(),
            slave_ref: Pose::identity(),
            frames: MappingFrames::default(),
            euler_mr: zero,
            euler_sr: zero,
            last_alpha_m: 0.0,
        }
    }

    /// Re-takes the anchors: the master's current pose and the slave pose it must map to.
    pub fn anchor(&mut self, master: &Pose, slave: &Pose) {
        self.master_ref = *master;
        self.slave_ref = *slave;
        let (emr, _) = EulerZyz::from_rotation(&(master.r * self.frames.frame_m.0), 0.0);
        let (esr, _) = EulerZyz::from_rotation(&(slave.r * self.frames.frame_s.0), 0.0);
        self.euler_mr = emr;
        self.euler_sr = esr;
        self.last_alpha_m = emr.alpha;
    }

    /// Changes the gains. The caller re-anchors before the next [`Mapping::map`] (the
    /// controller does so at once), which keeps `X_sd` continuous.
    pub fn set_gains(&mut self, gp: PositionGain, gr: f64) {
        self.gp = gp;
        self.gr = gr;
    }

    /// Changes the orientation mode (re-anchor afterwards, as for a gain change).
    pub fn set_mode(&mut self, mode: OrientationMode) {
        self.mode = mode;
    }

    /// Changes the mapping frames (re-anchor afterwards, as for a gain change).
    pub fn set_frames(&mut self, frames: &MappingFrames) {
        self.frames = *frames;
    }

    /// The mapping frames in use.
    pub fn frames(&self) -> &MappingFrames {
        &self.frames
    }

    /// Current `G_p`.
    pub fn gp(&self) -> &PositionGain {
        &self.gp
    }

    /// Current `G_r`.
    pub fn gr(&self) -> f64 {
        self.gr
    }

    /// Current orientation mode.
    pub fn mode(&self) -> OrientationMode {
        self.mode
    }

    /// The master anchor `X_mr, R_mr`.
    pub fn master_ref(&self) -> &Pose {
        &self.master_ref
    }

    /// The slave anchor `X_sr, R_sr`.
    pub fn slave_ref(&self) -> &Pose {
        &self.slave_ref
    }

    /// The translational map at the current anchors.
    pub fn affine(&self) -> AffineMap {
        AffineMap { x_mr: self.master_ref.p, x_sr: self.slave_ref.p, gp: self.gp.0 }
    }

    /// The desired slave pose for a master pose.
    pub fn map(&mut self, master: &Pose) -> MappedPose {
        let p = self.affine().to_slave(&master.p);
        let (r, degenerate, angular_rate) = match self.mode {
            // G_r = 1: exp(log(R)) = R and the rate map is I (J(phi) J(phi)^-1); the direct form
            // spares the tick both logarithms' trigonometry.
            OrientationMode::So3 if self.gr == 1.0 => {
                (master.r * self.master_ref.r.inverse() * self.slave_ref.r, false, Mat3::identity())
            }
            OrientationMode::So3 => {
                let phi = so3_log(&(master.r * self.master_ref.r.inverse()));
                // w_sd = J(G_r phi) G_r phi', phi' = J(phi)^-1 w_m: G_r w_m only at G_r = 1
                // or while the stick turns about phi.
                let rate = so3_left_jacobian(&(phi * self.gr)) * self.gr * so3_left_jacobian_inverse(&phi);
                (so3_exp(&(phi * self.gr)) * self.slave_ref.r, false, rate)
            }
            OrientationMode::PaperZyz => {
                let in_frame = master.r * self.frames.frame_m.0;
                let (euler_m, degenerate_m) = EulerZyz::from_rotation(&in_frame, self.last_alpha_m);
                self.last_alpha_m = euler_m.alpha;
                let d = Vec3::new(
                    wrap_angle(euler_m.alpha - self.euler_mr.alpha),
                    euler_m.beta - self.euler_mr.beta,
                    wrap_angle(euler_m.gamma - self.euler_mr.gamma),
                );
                let e = EulerZyz {
                    alpha: self.euler_sr.alpha + self.gr * d.x,
                    beta: self.euler_sr.beta + self.gr * d.y,
                    gamma: self.euler_sr.gamma + self.gr * d.z,
                };
                // d(euler_sd)/dt = G_r d(euler_m)/dt, each side through its rate matrix.
                let rate = e.rate_matrix() * self.gr * euler_m.rate_inverse(ZYZ_RATE_MIN_SIN);
                let degenerate_sd = real::abs(real::sin(e.beta)) <= ZYZ_DEGENERATE_SIN;
                (e.to_rotation() * self.frames.frame_s.0.inverse(), degenerate_m || degenerate_sd, rate)
            }
        };
        MappedPose { pose: Pose { p, r }, euler_degenerate: degenerate, angular_rate }
    }
}

impl Mapping {
    /// Walks the whole mapping state (gains, mode, anchors) for saving and restoring
    /// ([`crate::controller::Snapshot::visit`]); a restored one is checked by
    /// [`Mapping::consistent_with`].
    pub fn visit(&mut self, v: &mut impl StateVisitor) {
        v.reals("mapping.gp", self.gp.0.as_mut_slice());
        v.reals("mapping.gr", core::slice::from_mut(&mut self.gr));
        v.choice("mapping.mode", &mut self.mode);
        v.reals("mapping.master_ref.p", self.master_ref.p.as_mut_slice());
        v.reals("mapping.master_ref.r", self.master_ref.r.matrix_mut_unchecked().as_mut_slice());
        v.reals("mapping.slave_ref.p", self.slave_ref.p.as_mut_slice());
        v.reals("mapping.slave_ref.r", self.slave_ref.r.matrix_mut_unchecked().as_mut_slice());
        for (name, e) in [("mapping.euler_mr", &mut self.euler_mr), ("mapping.euler_sr", &mut self.euler_sr)] {
            let mut angles = e.to_array();
            v.reals(name, &mut angles);
            *e = EulerZyz { alpha: angles[0], beta: angles[1], gamma: angles[2] };
        }
        v.reals("mapping.last_alpha_m", core::slice::from_mut(&mut self.last_alpha_m));
    }

    /// Whether this mapping can be one a controller with these gains and mode reached: the
    /// same gains, mode and frames, anchors within the arms' reach (`master_reach`,
    /// `slave_reach`, m) with orthonormal orientations, anchor angles within a turn. For
    /// restored states.
    pub fn consistent_with(&self, other: &Mapping, master_reach: f64, slave_reach: f64) -> bool {
        let rotation = |r: &Rot3| {
            let m = r.matrix();
            (m * m.transpose() - Mat3::identity()).amax() < 1e-6 && m.determinant() > 0.0
        };
        let turn = 2.0 * crate::math::PI;
        let mut angles =
            [self.euler_mr, self.euler_sr].into_iter().flat_map(|e| e.to_array()).chain([self.last_alpha_m]);
        self.gp == other.gp
            && self.gr == other.gr
            && self.mode == other.mode
            && self.frames.same_as(&other.frames)
            && self.master_ref.p.norm() <= master_reach
            && self.slave_ref.p.norm() <= slave_reach
            && rotation(&self.master_ref.r)
            && rotation(&self.slave_ref.r)
            && angles.all(|a| a.abs() <= turn)
    }
}

/// The rotation `R_m R_mr^T` of the master since its anchor, for reports.
pub fn relative_rotation(master: &Rot3, master_ref: &Rot3) -> Rot3 {
    master * master_ref.inverse()
}
