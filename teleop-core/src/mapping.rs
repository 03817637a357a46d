//! Path generation of the slave (paper §4): master pose → desired slave pose.
//!
//! Translation: `X_sd = X_sr + G_p (X_m - X_mr)`, with `G_p` a scalar or a 3×3 matrix.
//! Orientation, in one of two modes:
//! - [`OrientationMode::PaperZyz`]: the paper's Z-Y-Z Euler scaling,
//!   `euler(R_sd) = euler(R_sr) + G_r (euler(R_m) - euler(R_mr))`, kept exactly, with atan2
//!   and differences wrapped into `(-pi, pi]` (so an atan2 branch cut does not become a 2π
//!   jump). It is singular where `sin(beta) = 0` ([`crate::math::EulerZyz::from_rotation`]).
//! - [`OrientationMode::So3`]: `R_sd = exp(G_r log(R_m R_mr^T)) R_sr`, singularity-free; with
//!   `G_r = 1` it reproduces the master's relative rotation exactly.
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
use crate::math::{so3_exp, so3_log, wrap_angle, EulerZyz, Mat3, Pose, Rot3, Vec3};

crate::coded! {
    /// The orientation mapping in use (FMU parameter `orientation_mode`, `controller.json`'s
    /// `orientation_mode`: read as its code).
    #[derive(serde::Deserialize)]
    #[serde(try_from = "i32")]
    pub enum OrientationMode {
        PaperZyz = 1, "paper_zyz", "the paper's Z-Y-Z Euler-angle scaling (singular at sin(beta) = 0)";
        So3 = 2, "so3", "scaling on SO(3) through exp/log (the default)";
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
    /// True when a Z-Y-Z decomposition met `sin(beta) = 0` this time (PaperZyz mode only).
    pub euler_degenerate: bool,
}

/// The mapping state: gains, mode and anchors.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mapping {
    gp: PositionGain,
    gr: f64,
    mode: OrientationMode,
    master_ref: Pose,
    slave_ref: Pose,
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
            euler_mr: zero,
            euler_sr: zero,
            last_alpha_m: 0.0,
        }
    }

    /// Re-takes the anchors: the master's current pose and the slave pose it must map to.
    pub fn anchor(&mut self, master: &Pose, slave: &Pose) {
        self.master_ref = *master;
        self.slave_ref = *slave;
        let (emr, _) = EulerZyz::from_rotation(&master.r, 0.0);
        let (esr, _) = EulerZyz::from_rotation(&slave.r, 0.0);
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
        let (r, degenerate) = match self.mode {
            OrientationMode::So3 => {
                let rel = master.r * self.master_ref.r.inverse();
                (so3_exp(&(so3_log(&rel) * self.gr)) * self.slave_ref.r, false)
            }
            OrientationMode::PaperZyz => {
                let (euler_m, degenerate_m) = EulerZyz::from_rotation(&master.r, self.last_alpha_m);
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
                (e.to_rotation(), degenerate_m)
            }
        };
        MappedPose { pose: Pose { p, r }, euler_degenerate: degenerate }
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
    /// same gains and mode, anchors within the arms' reach (`master_reach`, `slave_reach`, m)
    /// with orthonormal orientations, anchor angles within a turn. For restored states.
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
