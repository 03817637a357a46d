//! Spatial (6-D) vector algebra after Featherstone, *Rigid Body Dynamics Algorithms* (2008):
//! motion vectors `[w; v]` and force vectors `[n; f]`, angular part first, each expressed in a
//! link frame at that frame's origin.

use crate::math::{skew, Mat3, Pose, Vec3};
use nalgebra::{Matrix6, Vector6};

/// A spatial motion or force vector, `[angular; linear]`.
pub(crate) type SVec = Vector6<f64>;
/// A spatial inertia or transform matrix.
pub(crate) type SMat = Matrix6<f64>;

/// Packs `[ang; lin]`.
#[inline]
pub(crate) fn sv(ang: &Vec3, lin: &Vec3) -> SVec {
    SVec::new(ang.x, ang.y, ang.z, lin.x, lin.y, lin.z)
}

/// The angular part.
#[inline]
pub(crate) fn ang(s: &SVec) -> Vec3 {
    Vec3::new(s[0], s[1], s[2])
}

/// The linear part.
#[inline]
pub(crate) fn lin(s: &SVec) -> Vec3 {
    Vec3::new(s[3], s[4], s[5])
}

/// `v x m` for motion vectors (the rate of `m` seen from a frame moving with `v`).
#[inline]
pub(crate) fn cross_motion(v: &SVec, m: &SVec) -> SVec {
    let (w, vl, mw) = (ang(v), lin(v), ang(m));
    sv(&w.cross(&mw), &(w.cross(&lin(m)) + vl.cross(&mw)))
}

/// `v x* f` for a force vector `f`.
#[inline]
pub(crate) fn cross_force(v: &SVec, f: &SVec) -> SVec {
    let (w, vl, fl) = (ang(v), lin(v), lin(f));
    sv(&(w.cross(&ang(f)) + vl.cross(&fl)), &w.cross(&fl))
}

/// The Plücker transform between a parent frame and a child frame, kept as rotation and offset
/// rather than a 6×6 matrix because applying it that way costs a third of the flops.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Xform {
    /// Parent-to-child rotation of coordinates, `R^T`.
    e: Mat3,
    /// Child origin in parent coordinates.
    p: Vec3,
}

impl Xform {
    /// From the pose of the child frame in the parent frame.
    #[inline]
    pub(crate) fn from_pose(child: &Pose) -> Self {
        Xform { e: child.r.matrix().transpose(), p: child.p }
    }

    /// The child frame's orientation in the parent frame, `R`.
    #[inline]
    pub(crate) fn rotation(&self) -> Mat3 {
        self.e.transpose()
    }

    /// A motion vector in parent coordinates, re-expressed in child coordinates.
    #[inline]
    pub(crate) fn motion_to_child(&self, m: &SVec) -> SVec {
        let w = ang(m);
        sv(&(self.e * w), &(self.e * (lin(m) - self.p.cross(&w))))
    }

    /// A force vector in child coordinates, re-expressed in parent coordinates (`X^T f`).
    #[inline]
    pub(crate) fn force_to_parent(&self, f: &SVec) -> SVec {
        let fl = self.e.tr_mul(&lin(f));
        sv(&(self.e.tr_mul(&ang(f)) + self.p.cross(&fl)), &fl)
    }

    /// The 6×6 motion transform `X = [E 0; -E [p]x E]`.
    #[cfg(test)]
    fn matrix(&self) -> SMat {
        let mut x = SMat::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&self.e);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&self.e);
        x.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-self.e * skew(&self.p)));
        x
    }

    /// An inertia (rigid or articulated) in child coordinates, in parent coordinates:
    /// `X^T I X`, by 3×3 blocks. With `I = [A B; B^T C]` rotated into parent axes
    /// (`A' = E^T A E`, ...) and `P = [p]x`: `A'' = A' - B' P + P B'^T - P C' P`,
    /// `B'' = B' + P C'`, `C'' = C'`; about 60 % of the flops of the two 6×6 products.
    #[inline]
    pub(crate) fn inertia_to_parent(&self, i: &SMat) -> SMat {
        let rotate = |m: Mat3| self.e.tr_mul(&(m * self.e));
        let a = rotate(i.fixed_view::<3, 3>(0, 0).into_owned());
        let b = rotate(i.fixed_view::<3, 3>(0, 3).into_owned());
        let c = rotate(i.fixed_view::<3, 3>(3, 3).into_owned());
        let p = skew(&self.p);
        let pc = p * c;
        let b_out = b + pc;
        let a_out = a - b * p + p * b.transpose() - pc * p;
        let mut out = SMat::zeros();
        out.fixed_view_mut::<3, 3>(0, 0).copy_from(&a_out);
        out.fixed_view_mut::<3, 3>(0, 3).copy_from(&b_out);
        out.fixed_view_mut::<3, 3>(3, 0).copy_from(&b_out.transpose());
        out.fixed_view_mut::<3, 3>(3, 3).copy_from(&c);
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::{rot_x, rot_z};

    fn pose() -> Pose {
        Pose { p: Vec3::new(0.3, -0.2, 0.5), r: rot_z(0.7) * rot_x(-1.1) }
    }

    #[test]
    fn transforms_agree_with_the_6x6_matrix_and_preserve_power() {
        let x = Xform::from_pose(&pose());
        let m = SVec::new(0.1, -0.4, 0.9, 1.2, 0.3, -0.8);
        let f = SVec::new(-0.5, 0.2, 0.6, 0.7, -1.3, 0.4);
        assert!((x.motion_to_child(&m) - x.matrix() * m).norm() < 1e-14);
        assert!((x.force_to_parent(&f) - x.matrix().transpose() * f).norm() < 1e-14);
        // Power is frame independent: (X m) . f_child == m . (X^T f_child).
        let power_child = x.motion_to_child(&m).dot(&f);
        assert!((power_child - m.dot(&x.force_to_parent(&f))).abs() < 1e-14);
    }

    #[test]
    fn block_inertia_transform_equals_the_6x6_product() {
        let x = Xform::from_pose(&pose());
        // A symmetric articulated-style inertia with every block populated.
        let g = SMat::from_fn(|r, c| ((r * 7 + c * 3) % 11) as f64 * 0.1 - 0.4);
        let i = g * g.transpose() + SMat::identity();
        let reference = x.matrix().transpose() * i * x.matrix();
        assert!((x.inertia_to_parent(&i) - reference).amax() < 1e-13 * reference.amax());
    }

    #[test]
    fn child_velocity_matches_rigid_body_kinematics() {
        // A body spinning with w about the parent origin, moving at v there: the child origin's
        // velocity is v + w x p, expressed in child axes.
        let pz = pose();
        let x = Xform::from_pose(&pz);
        let (w, v) = (Vec3::new(0.2, -0.1, 0.4), Vec3::new(1.0, 0.5, -0.3));
        let child = x.motion_to_child(&sv(&w, &v));
        let expect_v = pz.r.matrix().transpose() * (v + w.cross(&pz.p));
        assert!((lin(&child) - expect_v).norm() < 1e-15);
        assert!((ang(&child) - pz.r.matrix().transpose() * w).norm() < 1e-15);
    }

    #[test]
    fn force_cross_is_minus_transpose_of_motion_cross() {
        let v = SVec::new(0.3, -0.7, 0.2, 0.5, 0.1, -0.9);
        let a = SVec::new(-0.2, 0.4, 0.8, 0.6, -0.3, 0.1);
        let f = SVec::new(0.9, 0.2, -0.4, -0.1, 0.7, 0.3);
        // (v x a) . f == -a . (v x* f) for all a, f.
        assert!((cross_motion(&v, &a).dot(&f) + a.dot(&cross_force(&v, &f))).abs() < 1e-15);
    }
}
