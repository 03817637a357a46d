//! Small typed maths shared by every part: vectors, rotations, poses, Z-Y-Z Euler angles and
//! the SO(3) exponential and logarithm.
//!
//! Scalar functions come from `libm` in every build, so the `std` and `no_std` builds (and the
//! FMU and the real-time target) compute bit-identical results.

use nalgebra::{Matrix3, Rotation3, Vector3};

/// A 3-vector in metres, newtons, rad/s... (SI, always).
pub type Vec3 = Vector3<f64>;
/// A general 3×3 matrix (e.g. a position gain).
pub type Mat3 = Matrix3<f64>;
/// A rotation matrix, element of SO(3).
pub type Rot3 = Rotation3<f64>;

/// A rigid pose: position `p` (m) and orientation `r` of a frame in its base frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    /// Origin of the frame in the base frame, m.
    pub p: Vec3,
    /// Orientation of the frame in the base frame.
    pub r: Rot3,
}

impl Pose {
    /// The identity pose.
    pub fn identity() -> Self {
        Pose { p: Vec3::zeros(), r: Rot3::identity() }
    }

    /// Composition `self * other` (other expressed in self's frame).
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose { p: self.p + self.r * other.p, r: self.r * other.r }
    }
}

/// `libm` scalar functions, named as in `std`.
pub mod real {
    /// Sine.
    #[inline]
    pub fn sin(x: f64) -> f64 {
        libm::sin(x)
    }
    /// Cosine.
    #[inline]
    pub fn cos(x: f64) -> f64 {
        libm::cos(x)
    }
    /// Square root.
    #[inline]
    pub fn sqrt(x: f64) -> f64 {
        libm::sqrt(x)
    }
    /// Four-quadrant arctangent of `y / x`.
    #[inline]
    pub fn atan2(y: f64, x: f64) -> f64 {
        libm::atan2(y, x)
    }
    /// Arcsine.
    #[inline]
    pub fn asin(x: f64) -> f64 {
        libm::asin(x)
    }
    /// Arccosine.
    #[inline]
    pub fn acos(x: f64) -> f64 {
        libm::acos(x)
    }
    /// Hyperbolic tangent.
    #[inline]
    pub fn tanh(x: f64) -> f64 {
        libm::tanh(x)
    }
    /// Exponential.
    #[inline]
    pub fn exp(x: f64) -> f64 {
        libm::exp(x)
    }
    /// Natural logarithm.
    #[inline]
    pub fn ln(x: f64) -> f64 {
        libm::log(x)
    }
    /// Absolute value.
    #[inline]
    pub fn abs(x: f64) -> f64 {
        libm::fabs(x)
    }
    /// Cube root.
    #[inline]
    pub fn cbrt(x: f64) -> f64 {
        libm::cbrt(x)
    }
    /// Smallest integer value not below `x`.
    #[inline]
    pub fn ceil(x: f64) -> f64 {
        libm::ceil(x)
    }
}

use real::{atan2, cos, sin, sqrt};

/// `pi`, for readability.
pub const PI: f64 = core::f64::consts::PI;

/// Wraps an angle into `(-pi, pi]`.
pub fn wrap_angle(a: f64) -> f64 {
    if a > -PI && a <= PI {
        // Most angles are in range already (the IK's differences to the current joints): no
        // floor, and no rounding of `a + pi` up to `2 pi` just below `pi`.
        return a;
    }
    let two_pi = 2.0 * PI;
    let mut w = a - two_pi * libm::floor((a + PI) / two_pi);
    // floor puts exactly -pi at -pi; the half-open interval wants +pi.
    if w <= -PI {
        w += two_pi;
    }
    w
}

/// The skew-symmetric matrix `[v]x` with `[v]x u = v x u`.
pub fn skew(v: &Vec3) -> Mat3 {
    Mat3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

/// Rotation about the x axis by `a` rad.
pub fn rot_x(a: f64) -> Rot3 {
    let (s, c) = (sin(a), cos(a));
    Rot3::from_matrix_unchecked(Mat3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c))
}

/// Rotation about the y axis by `a` rad.
pub fn rot_y(a: f64) -> Rot3 {
    let (s, c) = (sin(a), cos(a));
    Rot3::from_matrix_unchecked(Mat3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c))
}

/// Rotation about the z axis by `a` rad.
pub fn rot_z(a: f64) -> Rot3 {
    let (s, c) = (sin(a), cos(a));
    Rot3::from_matrix_unchecked(Mat3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0))
}

/// Builds a rotation from 9 numbers in row-major order (the FMU layout of `R[1..9]`).
pub fn rot_from_row_major(r: &[f64; 9]) -> Rot3 {
    Rot3::from_matrix_unchecked(Mat3::new(r[0], r[1], r[2], r[3], r[4], r[5], r[6], r[7], r[8]))
}

/// The 9 entries of a rotation in row-major order.
pub fn rot_to_row_major(r: &Rot3) -> [f64; 9] {
    let m = r.matrix();
    [m[(0, 0)], m[(0, 1)], m[(0, 2)], m[(1, 0)], m[(1, 1)], m[(1, 2)], m[(2, 0)], m[(2, 1)], m[(2, 2)]]
}

/// The SO(3) exponential: the rotation by `|w|` rad about `w / |w|`.
pub fn so3_exp(w: &Vec3) -> Rot3 {
    let theta = sqrt(w.dot(w));
    if theta < 1e-12 {
        // First-order Rodrigues; the second-order term is below f64 resolution here.
        return Rot3::from_matrix_unchecked(Mat3::identity() + skew(w));
    }
    let a = w / theta;
    let (s, c) = libm::sincos(theta);
    // Rodrigues, R = c I + s [a]x + (1 - c) a a^T, written without the matrix product K K.
    let m = Mat3::identity() * c + skew(&a) * s + (a * a.transpose()) * (1.0 - c);
    Rot3::from_matrix_unchecked(m)
}

/// The SO(3) logarithm: the rotation vector `w` with `so3_exp(w) = r`, `|w|` in `[0, pi]`.
///
/// Near `pi` the axis is taken from the symmetric part of `r`, where the antisymmetric part
/// has lost its precision.
pub fn so3_log(r: &Rot3) -> Vec3 {
    let m = r.matrix();
    let vee = Vec3::new(m[(2, 1)] - m[(1, 2)], m[(0, 2)] - m[(2, 0)], m[(1, 0)] - m[(0, 1)]);
    let sin_theta = 0.5 * sqrt(vee.dot(&vee));
    let cos_theta = 0.5 * (m.trace() - 1.0);
    // atan2 keeps full precision at both ends, where acos or asin alone would not.
    let theta = atan2(sin_theta, cos_theta);
    if theta < 1e-6 {
        // theta / sin(theta) = 1 + theta^2/6 to better than 1e-13 here.
        return vee * (0.5 * (1.0 + theta * theta / 6.0));
    }
    if PI - theta > 1e-3 {
        return vee * (theta / (2.0 * sin_theta));
    }
    // Near pi the antisymmetric part vanishes; the symmetric part (R + R^T)/2 = c I + (1-c) a a^T
    // gives the axis up to sign, and the small antisymmetric part picks the sign.
    let aat = ((m + m.transpose()) * 0.5 - Mat3::identity() * cos_theta) / (1.0 - cos_theta);
    let i = if aat[(0, 0)] >= aat[(1, 1)] && aat[(0, 0)] >= aat[(2, 2)] {
        0
    } else if aat[(1, 1)] >= aat[(2, 2)] {
        1
    } else {
        2
    };
    let mut axis = Vec3::new(aat[(0, i)], aat[(1, i)], aat[(2, i)]) / sqrt(aat[(i, i)]);
    if axis.dot(&vee) < 0.0 {
        axis = -axis;
    }
    axis.normalize() * theta
}

/// The left Jacobian of SO(3), `J(w)`: `d/dt so3_exp(w) = [J(w) w']x so3_exp(w)`, the
/// angular velocity (base frame) of `so3_exp(w(t))`. `J = I + (1 - cos t)/t^2 W +
/// (t - sin t)/t^3 W^2`, `W = [w]x`, `t = |w|`.
pub fn so3_left_jacobian(w: &Vec3) -> Mat3 {
    let t = sqrt(w.dot(w));
    let (a, b) = if t < 1e-4 {
        // Taylor series; the next terms are below 1e-18.
        (0.5 - t * t / 24.0, 1.0 / 6.0 - t * t / 120.0)
    } else {
        ((1.0 - cos(t)) / (t * t), (t - sin(t)) / (t * t * t))
    };
    let k = skew(w);
    Mat3::identity() + k * a + k * k * b
}

/// The inverse of [`so3_left_jacobian`]: `I - W/2 + (1/t^2 - cot(t/2)/(2 t)) W^2`. Finite for
/// `|w| < 2 pi`, so for every rotation vector [`so3_log`] returns (`|w| <= pi`).
pub fn so3_left_jacobian_inverse(w: &Vec3) -> Mat3 {
    let t = sqrt(w.dot(w));
    let c = if t < 1e-4 {
        1.0 / 12.0 + t * t / 720.0
    } else {
        let half = 0.5 * t;
        1.0 / (t * t) - cos(half) / (sin(half) * 2.0 * t)
    };
    let k = skew(w);
    Mat3::identity() - k * 0.5 + k * k * c
}

/// The rotation angle between two orientations, rad in `[0, pi]`.
pub fn rotation_angle(a: &Rot3, b: &Rot3) -> f64 {
    // The angle of `a b^T` as `so3_log` finds it, `atan2(|vee| / 2, (tr - 1) / 2)`, without
    // the axis: the trace is the Frobenius product of `a` and `b`, `vee` three differences of
    // row products.
    let (a, b) = (a.matrix(), b.matrix());
    let row = |i: usize, j: usize| a.row(i).dot(&b.row(j));
    let vee = Vec3::new(row(2, 1) - row(1, 2), row(0, 2) - row(2, 0), row(1, 0) - row(0, 1));
    let trace = a.dot(b);
    atan2(0.5 * sqrt(vee.dot(&vee)), 0.5 * (trace - 1.0))
}

/// Z-Y-Z Euler angles `(alpha, beta, gamma)`, `R = RotZ(alpha) RotY(beta) RotZ(gamma)` (Craig).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EulerZyz {
    /// First rotation, about z, rad.
    pub alpha: f64,
    /// Second rotation, about the new y, rad, in `[0, pi]`.
    pub beta: f64,
    /// Third rotation, about the new z, rad.
    pub gamma: f64,
}

/// Below this `sin(beta)` the Z-Y-Z decomposition is treated as degenerate.
pub const ZYZ_DEGENERATE_SIN: f64 = 1e-9;

/// Below this `|sin(beta)|` the Z-Y-Z angle rates of an angular velocity are damped
/// ([`EulerZyz::rate_inverse`]): within about 5.7° of the singularity, where the exact rates
/// exceed 10 rad/s per rad/s and the angles themselves are ill-defined.
pub const ZYZ_RATE_MIN_SIN: f64 = 0.1;

impl EulerZyz {
    /// The Z-Y-Z angles of `r` as the paper (after Craig) gives them, with `atan2`:
    /// `beta = atan2(sqrt(r31^2 + r32^2), r33)`, `alpha = atan2(r23, r13)`,
    /// `gamma = atan2(r32, -r31)`.
    ///
    /// The paper prints `sqrt(r13^2 + r32^2)`; that is a typo for Craig's `r31`: only
    /// `r31^2 + r32^2` (or `r13^2 + r23^2`) equals `sin^2(beta)` for every rotation.
    /// Dividing by `sin(beta) > 0` does not change an `atan2`, so it is left out.
    ///
    /// At `sin(beta) = 0` only `alpha + gamma` (beta = 0) or `gamma - alpha` (beta = pi) is
    /// defined. We keep `alpha = alpha_hint` (the caller passes the previous alpha, so the
    /// angles stay continuous through the singularity; 0 reproduces Craig's choice) and put
    /// the rest into gamma: `gamma = atan2(-r12, r11) - alpha` or `atan2(r12, -r11) + alpha`.
    pub fn from_rotation(r: &Rot3, alpha_hint: f64) -> (EulerZyz, bool) {
        let m = r.matrix();
        let sb = sqrt(m[(2, 0)] * m[(2, 0)] + m[(2, 1)] * m[(2, 1)]);
        let beta = atan2(sb, m[(2, 2)]);
        if sb > ZYZ_DEGENERATE_SIN {
            let alpha = atan2(m[(1, 2)], m[(0, 2)]);
            let gamma = atan2(m[(2, 1)], -m[(2, 0)]);
            (EulerZyz { alpha, beta, gamma }, false)
        } else if m[(2, 2)] > 0.0 {
            let alpha = alpha_hint;
            let gamma = wrap_angle(atan2(-m[(0, 1)], m[(0, 0)]) - alpha);
            (EulerZyz { alpha, beta: 0.0, gamma }, true)
        } else {
            let alpha = alpha_hint;
            let gamma = wrap_angle(atan2(m[(0, 1)], -m[(0, 0)]) + alpha);
            (EulerZyz { alpha, beta: PI, gamma }, true)
        }
    }

    /// The rotation `RotZ(alpha) RotY(beta) RotZ(gamma)`.
    ///
    /// The paper's printed matrix has two sign typos (`r21` and `r22`: it would not be
    /// orthonormal); this is Craig's matrix, which is.
    pub fn to_rotation(&self) -> Rot3 {
        let (sa, ca) = (sin(self.alpha), cos(self.alpha));
        let (sb, cb) = (sin(self.beta), cos(self.beta));
        let (sg, cg) = (sin(self.gamma), cos(self.gamma));
        Rot3::from_matrix_unchecked(Mat3::new(
            ca * cb * cg - sa * sg,
            -ca * cb * sg - sa * cg,
            ca * sb,
            sa * cb * cg + ca * sg,
            -sa * cb * sg + ca * cg,
            sa * sb,
            -sb * cg,
            sb * sg,
            cb,
        ))
    }

    /// The matrix `E` with `w = E [alpha_dot, beta_dot, gamma_dot]`: the angular velocity of
    /// [`to_rotation`](Self::to_rotation) in the frame the rotation is expressed in (its
    /// columns are the three rotation axes, `z`, `RotZ(alpha) y`, `RotZ(alpha) RotY(beta) z`).
    /// It depends on `alpha` and `beta` only; `det E = -sin(beta)`.
    pub fn rate_matrix(&self) -> Mat3 {
        let (sa, ca) = (sin(self.alpha), cos(self.alpha));
        let (sb, cb) = (sin(self.beta), cos(self.beta));
        Mat3::new(0.0, -sa, ca * sb, 0.0, ca, sa * sb, 1.0, 0.0, cb)
    }

    /// A bounded inverse of [`rate_matrix`](Self::rate_matrix): the angle rates of an angular
    /// velocity. It is the exact inverse while `|sin(beta)| >= min_sin`; below, where the
    /// exact one grows as `1 / sin(beta)` and is infinite at the singularity, `1 / sin(beta)`
    /// is replaced by `sin(beta) / min_sin^2`, so every entry stays below `1 / min_sin` (plus
    /// one) and the rate about the lost axis fades to zero at `sin(beta) = 0`.
    pub fn rate_inverse(&self, min_sin: f64) -> Mat3 {
        let (sa, ca) = (sin(self.alpha), cos(self.alpha));
        let (sb, cb) = (sin(self.beta), cos(self.beta));
        let floor = min_sin * min_sin;
        let k = sb / if sb * sb > floor { sb * sb } else { floor };
        // N(beta)^-1 RotZ(-alpha), with E = RotZ(alpha) N(beta),
        // N = [[0, 0, sb], [0, 1, 0], [1, 0, cb]].
        let n_inv = Mat3::new(-cb * k, 0.0, 1.0, 0.0, 1.0, 0.0, k, 0.0, 0.0);
        let rz_t = Mat3::new(ca, sa, 0.0, -sa, ca, 0.0, 0.0, 0.0, 1.0);
        n_inv * rz_t
    }

    /// As `[alpha, beta, gamma]`.
    pub fn to_array(&self) -> [f64; 3] {
        [self.alpha, self.beta, self.gamma]
    }

    /// As a vector `[alpha, beta, gamma]`.
    pub fn to_vec(&self) -> Vec3 {
        Vec3::new(self.alpha, self.beta, self.gamma)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_is_half_open() {
        assert_eq!(wrap_angle(PI), PI);
        assert_eq!(wrap_angle(-PI), PI);
        assert!((wrap_angle(3.0 * PI + 0.1) - (-PI + 0.1)).abs() < 1e-12);
        assert!((wrap_angle(-0.3) + 0.3).abs() < 1e-15);
    }

    #[test]
    fn zyz_matrix_is_the_product_of_elementary_rotations() {
        let e = EulerZyz { alpha: 0.3, beta: 1.1, gamma: -2.0 };
        let reference = rot_z(0.3) * rot_y(1.1) * rot_z(-2.0);
        assert!((e.to_rotation().matrix() - reference.matrix()).norm() < 1e-15);
    }

    #[test]
    fn so3_exp_matches_nalgebra_axis_angle() {
        for w in [Vec3::new(0.1, -0.4, 0.7), Vec3::new(3.0, 0.1, 0.0), Vec3::new(0.0, 0.0, 1e-14)] {
            let ours = so3_exp(&w);
            let theirs = Rot3::new(w);
            assert!((ours.matrix() - theirs.matrix()).norm() < 1e-14);
        }
    }
}
