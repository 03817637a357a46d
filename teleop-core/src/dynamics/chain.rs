//! A serial chain with its inertial data: `teleop-core`'s DH kinematics, one [`LinkInertia`]
//! per link, one armature per joint, and gravity.

use super::error::{DynamicsError, InertiaError};
use super::inertia::LinkInertia;
use super::spatial::{cross_motion, sv, SMat, SVec, Xform};
use crate::kinematics::dh::{DhChain, JointKind};
use crate::math::{Mat3, Vec3};

/// How far a tool rotation may be from orthonormal before it is refused.
const ROTATION_TOL: f64 = 1e-9;

/// The inertial half of a chain: what the DH table does not say.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ChainDynamics<const N: usize> {
    /// Link `i + 1`'s mass, centre of mass and inertia, in its own DH frame.
    pub links: [LinkInertia; N],
    /// Per joint, an inertia added to the diagonal of the joint-space mass matrix: rotor and
    /// pulley inertia reflected through the transmission, `n^2 J_m` (kg·m²; kg for a prismatic
    /// joint). It carries kinetic energy `0.5 armature qd^2` and no gravity or Coriolis terms.
    pub armature: [f64; N],
    /// Gravitational acceleration in the base frame, m/s² (e.g. `[0, 0, -9.81]`).
    pub gravity: Vec3,
}

/// A wrench applied **by the environment on the tool** (for the master arm: the operator's
/// hand on the stick), both parts in base-frame coordinates.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wrench {
    /// Force, N.
    pub force: Vec3,
    /// Moment about the tool point, N·m.
    pub moment: Vec3,
}

impl Wrench {
    /// No force, no moment.
    pub fn zero() -> Self {
        Wrench { force: Vec3::zeros(), moment: Vec3::zeros() }
    }
}

/// Joint positions and velocities: the state a plant model integrates (rad, m; rad/s, m/s).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState<const N: usize> {
    /// Joint positions.
    pub q: [f64; N],
    /// Joint velocities.
    pub qd: [f64; N],
}

/// Kinetic and potential energy of a chain, J.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Energy {
    /// `0.5 qd^T M(q) qd`, armature included.
    pub kinetic: f64,
    /// `-sum_i m_i g . p_com_i` (zero with every centre of mass at the base origin).
    pub potential: f64,
}

impl Energy {
    /// Kinetic plus potential.
    pub fn total(&self) -> f64 {
        self.kinetic + self.potential
    }
}

/// A serial chain ready for dynamics: kinematics, inertias, armature and gravity, checked
/// together. All algorithms are `O(N)` or `O(N^2)` on the stack; none allocates.
#[derive(Clone, Debug)]
pub struct Chain<const N: usize> {
    kinematics: DhChain<N>,
    dynamics: ChainDynamics<N>,
    /// Spatial inertia of each link about its frame origin, precomputed.
    spatial: [SMat; N],
    /// Index of each joint's axis in a spatial vector: 2 (rotation about z) or 5 (along z).
    axis: [usize; N],
}

/// Velocities and transforms of one configuration, shared by the recursive algorithms.
pub(crate) struct Pass<const N: usize> {
    /// `^i X_{i-1}`.
    pub(crate) x: [Xform; N],
    /// Spatial velocity of each link, own coordinates.
    pub(crate) v: [SVec; N],
    /// Velocity-product acceleration `v_i x S_i qd_i`.
    pub(crate) c: [SVec; N],
}

impl<const N: usize> Chain<N> {
    /// Pairs kinematics with inertial data, refusing NaN/inf, an improper tool rotation, a
    /// negative armature or a non-finite gravity vector.
    pub fn new(kinematics: DhChain<N>, dynamics: ChainDynamics<N>) -> Result<Self, DynamicsError> {
        // Every algorithm indexes the last link; a chain without one is a type error.
        const { assert!(N > 0, "a Chain needs at least one joint") };
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        let dh_ok = kinematics.links.iter().all(|l| finite(&[l.alpha, l.a, l.d, l.theta]));
        if !(dh_ok && finite(kinematics.tool.p.as_slice())) {
            return Err(DynamicsError::Kinematics);
        }
        let r = kinematics.tool.r.matrix();
        let deviation = (r * r.transpose() - Mat3::identity()).amax();
        if !(deviation <= ROTATION_TOL && r.determinant() > 0.0) {
            return Err(DynamicsError::ToolRotation(deviation));
        }
        for (i, &value) in dynamics.armature.iter().enumerate() {
            if !(value.is_finite() && value >= 0.0) {
                return Err(DynamicsError::Armature { joint: i + 1, value });
            }
        }
        if !finite(dynamics.gravity.as_slice()) {
            return Err(DynamicsError::Gravity);
        }
        let spatial = core::array::from_fn(|i| dynamics.links[i].spatial());
        let axis = core::array::from_fn(|i| match kinematics.links[i].kind {
            JointKind::Revolute => 2,
            JointKind::Prismatic => 5,
        });
        Ok(Chain { kinematics, dynamics, spatial, axis })
    }

    /// The DH kinematics (for `frames`, `forward`, `jacobian`).
    pub fn kinematics(&self) -> &DhChain<N> {
        &self.kinematics
    }

    /// The inertial data.
    pub fn dynamics(&self) -> &ChainDynamics<N> {
        &self.dynamics
    }

    /// Replaces the gravity vector (m/s², base frame), e.g. zero for a test in free space.
    pub fn set_gravity(&mut self, gravity: Vec3) -> Result<(), DynamicsError> {
        if !gravity.iter().all(|x| x.is_finite()) {
            return Err(DynamicsError::Gravity);
        }
        self.dynamics.gravity = gravity;
        Ok(())
    }

    /// Adds a point payload of `mass` kg held rigidly at `point` (m, in the **tool** frame) to
    /// the last link, as the Chula III's `payload` parameter needs.
    pub fn add_payload(&mut self, mass: f64, point: &Vec3) -> Result<(), DynamicsError> {
        let tool = &self.kinematics.tool;
        let in_last_frame = tool.p + tool.r * point;
        let last = &mut self.dynamics.links[N - 1];
        *last = last
            .with_point_mass(mass, &in_last_frame)
            .map_err(|error: InertiaError| DynamicsError::Link { link: N, error })?;
        self.spatial[N - 1] = last.spatial();
        Ok(())
    }

    /// `d/dt (q, qd) = (qd, qdd)` under joint torques `tau` and a tool wrench: the right-hand
    /// side a plant model hands to an integrator (the plant models' RK4 and ROS2).
    pub fn state_rate(&self, x: &JointState<N>, tau: &[f64; N], wrench: Option<&Wrench>) -> JointState<N> {
        JointState { q: x.qd, qd: self.forward_dynamics(&x.q, &x.qd, tau, wrench) }
    }

    /// The rigid-body spatial inertia of link `i` (0-based), own frame.
    pub(crate) fn spatial_inertia(&self, i: usize) -> &SMat {
        &self.spatial[i]
    }

    /// `S_i s` as a spatial vector: the joint's unit motion scaled by `s`.
    #[inline]
    pub(crate) fn joint_motion(&self, i: usize, s: f64) -> SVec {
        let mut m = SVec::zeros();
        m[self.axis[i]] = s;
        m
    }

    /// Where joint `i`'s axis sits in a spatial vector, so that `S_i^T f = f[axis_index(i)]`.
    #[inline]
    pub(crate) fn axis_index(&self, i: usize) -> usize {
        self.axis[i]
    }

    /// The fictitious base acceleration `[0; -g]` that puts gravity into every link.
    #[inline]
    pub(crate) fn base_acceleration(&self) -> SVec {
        sv(&Vec3::zeros(), &(-self.dynamics.gravity))
    }

    /// Transforms, velocities and velocity-product accelerations at `(q, qd)`.
    pub(crate) fn pass(&self, q: &[f64; N], qd: &[f64; N]) -> Pass<N> {
        let mut x = [Xform::from_pose(&crate::Pose::identity()); N];
        let mut v = [SVec::zeros(); N];
        let mut c = [SVec::zeros(); N];
        let mut v_parent = SVec::zeros();
        for i in 0..N {
            x[i] = Xform::from_pose(&self.kinematics.links[i].transform(q[i]));
            let vj = self.joint_motion(i, qd[i]);
            v[i] = x[i].motion_to_child(&v_parent) + vj;
            c[i] = cross_motion(&v[i], &vj);
            v_parent = v[i];
        }
        Pass { x, v, c }
    }

    /// The tool wrench as a spatial force on the last link, in its frame at its origin.
    pub(crate) fn wrench_on_last_link(&self, pass: &Pass<N>, w: &Wrench) -> SVec {
        let mut r_last = Mat3::identity();
        for x in &pass.x {
            r_last *= x.rotation();
        }
        let f = r_last.tr_mul(&w.force);
        let n = r_last.tr_mul(&w.moment) + self.kinematics.tool.p.cross(&f);
        sv(&n, &f)
    }
}
