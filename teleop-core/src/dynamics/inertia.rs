//! The inertial data of one rigid link, validated on construction.

use super::error::InertiaError;
use super::spatial::SMat;
use crate::math::{skew, Mat3, Vec3};
use nalgebra::SymmetricEigen;

/// Relative tolerance on symmetry and on the triangle inequality: data files carry about nine
/// significant digits, so a tighter test would refuse honest rounding.
const REL_TOL: f64 = 1e-9;

/// Mass, centre of mass and inertia of one link, in the link's own (modified DH) frame.
///
/// Only physically possible bodies can be built: mass `> 0`, inertia symmetric, positive
/// definite and satisfying the triangle inequality of its principal moments.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinkInertia {
    mass: f64,
    com: Vec3,
    inertia: Mat3,
}

impl LinkInertia {
    /// Checks and builds: `mass` in kg, `com` the centre of mass in the link frame (m),
    /// `inertia` the inertia tensor about the centre of mass in link-frame axes (kg·m²).
    ///
    /// The tensor is symmetrised after the check, so rounding in a data file does not leak an
    /// antisymmetric part into the dynamics.
    pub fn new(mass: f64, com: Vec3, inertia: Mat3) -> Result<Self, InertiaError> {
        if !(mass.is_finite() && mass > 0.0) {
            return Err(InertiaError::Mass(mass));
        }
        if !(com.iter().all(|x| x.is_finite()) && inertia.iter().all(|x| x.is_finite())) {
            return Err(InertiaError::NonFinite);
        }
        let scale = inertia.amax();
        let asym = (inertia - inertia.transpose()).amax();
        if asym > REL_TOL * scale {
            return Err(InertiaError::Asymmetric(asym));
        }
        let inertia = (inertia + inertia.transpose()) * 0.5;
        let mut e: [f64; 3] = SymmetricEigen::new(inertia).eigenvalues.into();
        e.sort_unstable_by(f64::total_cmp);
        if e[0] <= 0.0 {
            return Err(InertiaError::NotPositiveDefinite(e));
        }
        if e[0] + e[1] < e[2] * (1.0 - REL_TOL) {
            return Err(InertiaError::TriangleInequality(e));
        }
        Ok(LinkInertia { mass, com, inertia })
    }

    /// Mass, kg.
    pub fn mass(&self) -> f64 {
        self.mass
    }

    /// Centre of mass in the link frame, m.
    pub fn com(&self) -> Vec3 {
        self.com
    }

    /// Inertia tensor about the centre of mass, link-frame axes, kg·m².
    pub fn inertia(&self) -> Mat3 {
        self.inertia
    }

    /// This link rigidly joined with a point mass `mass` (kg, `> 0`) at `point` (link frame, m):
    /// how a payload held by the tool enters the last link.
    pub fn with_point_mass(&self, mass: f64, point: &Vec3) -> Result<Self, InertiaError> {
        if !(mass.is_finite() && mass > 0.0) {
            return Err(InertiaError::Mass(mass));
        }
        let total = self.mass + mass;
        let com = (self.com * self.mass + point * mass) / total;
        // Parallel-axis theorem for both parts about the joint centre of mass.
        let shift = |d: Vec3| Mat3::identity() * d.dot(&d) - d * d.transpose();
        let inertia = self.inertia + shift(self.com - com) * self.mass + shift(point - com) * mass;
        LinkInertia::new(total, com, inertia)
    }

    /// The 6×6 spatial inertia about the link frame's origin, `[angular; linear]` ordering:
    /// `[I_c + m [c]x [c]x^T, m [c]x; m [c]x^T, m 1]`.
    pub(crate) fn spatial(&self) -> SMat {
        let c = skew(&self.com);
        let m = self.mass;
        let mut s = SMat::zeros();
        s.fixed_view_mut::<3, 3>(0, 0).copy_from(&(self.inertia + c * c.transpose() * m));
        s.fixed_view_mut::<3, 3>(0, 3).copy_from(&(c * m));
        s.fixed_view_mut::<3, 3>(3, 0).copy_from(&(c.transpose() * m));
        s.fixed_view_mut::<3, 3>(3, 3).copy_from(&(Mat3::identity() * m));
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn diag(a: f64, b: f64, c: f64) -> Mat3 {
        Mat3::from_diagonal(&Vec3::new(a, b, c))
    }

    #[test]
    fn refuses_impossible_bodies() {
        let c = Vec3::zeros();
        assert_eq!(LinkInertia::new(0.0, c, diag(1.0, 1.0, 1.0)), Err(InertiaError::Mass(0.0)));
        assert!(matches!(LinkInertia::new(1.0, c, diag(1.0, -1.0, 1.0)), Err(InertiaError::NotPositiveDefinite(_))));
        // 1 + 1 < 3: no mass distribution has these principal moments.
        assert!(matches!(LinkInertia::new(1.0, c, diag(1.0, 1.0, 3.0)), Err(InertiaError::TriangleInequality(_))));
        let mut skewed = diag(1.0, 1.0, 1.0);
        skewed[(0, 1)] = 0.1;
        assert!(matches!(LinkInertia::new(1.0, c, skewed), Err(InertiaError::Asymmetric(_))));
        assert_eq!(
            LinkInertia::new(1.0, Vec3::new(f64::NAN, 0.0, 0.0), diag(1.0, 1.0, 1.0)),
            Err(InertiaError::NonFinite)
        );
        // A thin flat plate sits exactly on the triangle bound and is a real body.
        assert!(LinkInertia::new(1.0, c, diag(1.0, 2.0, 3.0)).is_ok());
    }

    #[test]
    fn point_mass_merge_matches_a_sum_of_point_masses() {
        // Four unit point masses at (+-1, 0, 0) and (0, +-1, 0): merged two by two they must give
        // the closed-form tensor of the square: Ixx = Iyy = 2, Izz = 4 about the centre.
        let half = 1.0;
        let rod = LinkInertia::new(2.0, Vec3::zeros(), diag(1e-12, 2.0 * half, 2.0 * half)).expect("rod along x");
        let plus = rod.with_point_mass(1.0, &Vec3::new(0.0, 1.0, 0.0)).expect("merge");
        let square = plus.with_point_mass(1.0, &Vec3::new(0.0, -1.0, 0.0)).expect("merge");
        assert!((square.mass() - 4.0).abs() < 1e-15);
        assert!(square.com().norm() < 1e-15);
        assert!((square.inertia() - diag(2.0, 2.0, 4.0)).norm() < 1e-11);
    }
}
