//! Serial chains in modified (Craig) Denavit–Hartenberg form:
//! `T_i = RotX(alpha_{i-1}) TransX(a_{i-1}) RotZ(theta_i) TransZ(d_i)`.
//!
//! The paper's Table 1 is in this form; the Chula III data file uses it too, so one forward
//! kinematics and one geometric Jacobian serve both arms (and the plant models' dynamics).

use crate::math::{Mat3, Pose, Rot3, Vec3};
use nalgebra::{SMatrix, SVector};
use serde::Deserialize;

/// What moves at a joint.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// `theta_i` is the joint variable (rad).
    Revolute,
    /// `d_i` is the joint variable (m).
    Prismatic,
}

/// One row of a modified DH table. The joint variable `q_i` is added to `theta` (revolute) or
/// `d` (prismatic); the other of the two is the constant given here.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DhLink {
    /// `alpha_{i-1}`, rad.
    pub alpha: f64,
    /// `a_{i-1}`, m.
    pub a: f64,
    /// `d_i` (its constant part), m.
    pub d: f64,
    /// `theta_i` (its constant part), rad.
    pub theta: f64,
    /// Revolute or prismatic.
    pub kind: JointKind,
}

impl DhLink {
    /// The transform from frame `i-1` to frame `i` at joint value `q`.
    pub fn transform(&self, q: f64) -> Pose {
        let (theta, d) = match self.kind {
            JointKind::Revolute => (self.theta + q, self.d),
            JointKind::Prismatic => (self.theta, self.d + q),
        };
        let (sa, ca) = twist_trig(self.alpha);
        let (st, ct) = libm::sincos(theta);
        // Craig (3.6): the product of the four elementary transforms, written out.
        let r = Mat3::new(ct, -st, 0.0, st * ca, ct * ca, -sa, st * sa, ct * sa, ca);
        let p = Vec3::new(self.a, -sa * d, ca * d);
        Pose { p, r: Rot3::from_matrix_unchecked(r) }
    }
}

impl DhLink {
    /// `parent * transform(q)`, multiplied out with the link's structure: half the flops of
    /// a general pose product, which matters in the tick (two chains per tick).
    pub fn after(&self, parent: &Pose, q: f64) -> Pose {
        let (theta, d) = match self.kind {
            JointKind::Revolute => (self.theta + q, self.d),
            JointKind::Prismatic => (self.theta, self.d + q),
        };
        let (sa, ca) = twist_trig(self.alpha);
        let (st, ct) = libm::sincos(theta);
        // Columns of the parent's rotation, as plain arrays (nalgebra stores column-major).
        let [u, v, w] = parent.r.matrix().data.0;
        let mut r = [[0.0; 3]; 3];
        let mut p = [0.0; 3];
        for k in 0..3 {
            // RotX(alpha) turns the parent's y and z; RotZ(theta) then turns x and the new y.
            let y1 = v[k] * ca + w[k] * sa;
            let z = w[k] * ca - v[k] * sa;
            r[0][k] = u[k] * ct + y1 * st;
            r[1][k] = y1 * ct - u[k] * st;
            r[2][k] = z;
            p[k] = parent.p[k] + u[k] * self.a + z * d;
        }
        Pose { p: Vec3::from(p), r: Rot3::from_matrix_unchecked(Mat3::from_data(nalgebra::ArrayStorage(r))) }
    }
}

/// `(sin, cos)` of a link twist. The right angles of DH tables cost no trig here and come out
/// exact (`cos(pi/2)` in floating point is 6e-17, not 0).
fn twist_trig(alpha: f64) -> (f64, f64) {
    const HALF_PI: f64 = core::f64::consts::FRAC_PI_2;
    if alpha == 0.0 {
        (0.0, 1.0)
    } else if alpha == HALF_PI {
        (1.0, 0.0)
    } else if alpha == -HALF_PI {
        (-1.0, 0.0)
    } else {
        libm::sincos(alpha)
    }
}

/// The frames of a chain at one configuration: `frames[i]` is frame `i+1` in the base frame,
/// and `tool` is the tool frame.
#[derive(Clone, Copy, Debug)]
pub struct ChainFrames<const N: usize> {
    /// Link frames `1..=N` in the base frame.
    pub frames: [Pose; N],
    /// The tool frame in the base frame.
    pub tool: Pose,
}

/// A serial chain of `N` joints with a fixed tool transform after the last frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DhChain<const N: usize> {
    /// The DH rows, joint 1 first.
    pub links: [DhLink; N],
    /// Tool frame in frame `N`.
    pub tool: Pose,
}

impl<const N: usize> DhChain<N> {
    /// All frames at configuration `q`.
    pub fn frames(&self, q: &[f64; N]) -> ChainFrames<N> {
        let mut frames = [Pose::identity(); N];
        let mut t = Pose::identity();
        for i in 0..N {
            t = self.links[i].after(&t, q[i]);
            frames[i] = t;
        }
        let tool = t.compose(&self.tool);
        ChainFrames { frames, tool }
    }

    /// The tool pose at configuration `q`.
    pub fn forward(&self, q: &[f64; N]) -> Pose {
        self.frames(q).tool
    }

    /// The geometric Jacobian of the tool point in the base frame: rows 0–2 linear velocity,
    /// rows 3–5 angular velocity, `[v; w] = J qd`.
    pub fn jacobian(&self, q: &[f64; N]) -> SMatrix<f64, 6, N> {
        self.jacobian_from_frames(&self.frames(q))
    }

    /// The geometric Jacobian from already computed frames.
    pub fn jacobian_from_frames(&self, f: &ChainFrames<N>) -> SMatrix<f64, 6, N> {
        let mut j = SMatrix::<f64, 6, N>::zeros();
        let p = f.tool.p;
        for i in 0..N {
            // In modified DH, joint i moves about (or along) z of frame i.
            let z = f.frames[i].r.matrix().column(2).into_owned();
            let (lin, ang) = match self.links[i].kind {
                JointKind::Revolute => (z.cross(&(p - f.frames[i].p)), z),
                JointKind::Prismatic => (z, Vec3::zeros()),
            };
            j.fixed_view_mut::<3, 1>(0, i).copy_from(&lin);
            j.fixed_view_mut::<3, 1>(3, i).copy_from(&ang);
        }
        j
    }

    /// Joint torques (N·m; N for prismatic joints) that balance a wrench `[f; m]` applied at
    /// the tool point, both in the base frame: `tau = J^T [f; m]`.
    pub fn joint_torques(&self, q: &[f64; N], force: &Vec3, moment: &Vec3) -> SVector<f64, N> {
        let w = nalgebra::Vector6::new(force.x, force.y, force.z, moment.x, moment.y, moment.z);
        self.jacobian(q).transpose() * w
    }
}
