//! Passivity of a sampled virtual wall (Colgate & Schenkel, 1997).
//!
//! A wall of stiffness `K1` and damping `K2`, sampled with a zero-order hold at period `T` on
//! a device whose physical damping is `b`, is passive if and only if
//!
//! `b > K1 T / 2 + |K2|`.
//!
//! `b` is the mechanical damping of the master at the stick (N·s/m), not damping the
//! controller adds: that is sampled too and does not count. [`stick_damping`] maps the
//! joints' net viscous damping to the stick.
//!
//! The controller's own free-space damping is a sampled virtual damper like `K2` (on the same
//! sampled velocity), so it belongs on the other side of the inequality: Colgate & Schenkel's
//! bound for a virtual spring `K` and damper `B` is `b > K T / 2 + |B|`, with `B` every
//! virtual damping acting at once. A sampled damper with a zero-order hold does not dissipate
//! at the Nyquist frequency (and with a backward-difference velocity it is active there):
//! counted as `b` it would call a wall on an undamped device passive.

use crate::math::real::{acos, cos, sqrt};
use crate::math::{Mat3, Vec3};
use nalgebra::Matrix6;

/// The passivity bound evaluated for one set of gains.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PassivityReport {
    /// The damping the wall needs, `K1 T / 2 + |K2|`, N·s/m.
    pub required: f64,
    /// The device's physical damping `b`, N·s/m.
    pub available: f64,
    /// `b - (K1 T / 2 + |K2|)`, N·s/m: positive when passive.
    pub margin: f64,
}

impl PassivityReport {
    /// The inequality holds (strictly). Non-finite inputs are never passive.
    pub fn passive(&self) -> bool {
        self.margin > 0.0
    }

    /// The inequality fails (or an input was not finite).
    pub fn violated(&self) -> bool {
        !self.passive()
    }

    /// How much damping is missing, N·s/m (0 when passive; infinite for non-finite inputs).
    pub fn shortfall(&self) -> f64 {
        if self.passive() {
            0.0
        } else if self.margin.is_nan() {
            f64::INFINITY
        } else {
            -self.margin
        }
    }
}

/// The bound for stiffness `k1` (N/m), damping `k2` (N·s/m), period `ts` (s) and physical
/// damping `b` (N·s/m).
pub fn passivity_margin(k1: f64, k2: f64, ts: f64, b: f64) -> PassivityReport {
    let required = 0.5 * k1 * ts + crate::math::real::abs(k2);
    PassivityReport { required, available: b, margin: b - required }
}

/// The largest passive stiffness for damping `k2`, period `ts` and physical damping `b`:
/// `2 (b - |K2|) / T`, N/m. It is a supremum (the inequality is strict), and 0 when
/// `|K2| >= b` (then no positive stiffness is passive).
pub fn max_passive_k1(k2: f64, ts: f64, b: f64) -> f64 {
    (2.0 * (b - crate::math::real::abs(k2)) / ts).max(0.0)
}

/// The extreme eigenvalues `(smallest, largest)` of a symmetric 3x3 matrix, in closed form
/// (the trigonometric solution of the characteristic cubic; no iteration, no allocation).
pub fn symmetric_eigen_extremes(m: &Mat3) -> (f64, f64) {
    let off = m[(0, 1)] * m[(0, 1)] + m[(0, 2)] * m[(0, 2)] + m[(1, 2)] * m[(1, 2)];
    let (a, b, c) = (m[(0, 0)], m[(1, 1)], m[(2, 2)]);
    if off == 0.0 {
        return (a.min(b).min(c), a.max(b).max(c));
    }
    let q = (a + b + c) / 3.0;
    let p = sqrt(((a - q) * (a - q) + (b - q) * (b - q) + (c - q) * (c - q) + 2.0 * off) / 6.0);
    let shifted = (m - Mat3::identity() * q) / p;
    // Rounding may put the half-determinant just outside [-1, 1].
    let phi = acos((0.5 * shifted.determinant()).clamp(-1.0, 1.0)) / 3.0;
    let largest = q + 2.0 * p * cos(phi);
    let smallest = q + 2.0 * p * cos(phi + 2.0 * core::f64::consts::FRAC_PI_3);
    (smallest.min(largest), largest.max(smallest))
}

/// `stick_damping(jacobian, joint_damping) > d`, without the eigenvalue where it can: with
/// every joint damped (`b_i > 0`, the usual case), `1 / lambda_max(A) > d` for `d > 0` is
/// `I - d A` positive definite (Sylvester's leading minors), a dozen products against the
/// closed-form eigenvalue's `acos` and `cos`; the tick asks it every period. Other cases (a free
/// or over-compensated joint, `d <= 0`, a non-finite input) take [`stick_damping`] itself.
pub fn stick_damping_exceeds(jacobian: &Matrix6<f64>, joint_damping: &[f64; 6], d: f64) -> bool {
    if !(d > 0.0 && joint_damping.iter().all(|&b| b > 0.0)) {
        return stick_damping(jacobian, joint_damping) > d;
    }
    let column = |i: usize| Vec3::new(jacobian[(0, i)], jacobian[(1, i)], jacobian[(2, i)]);
    let scale = (0..6).map(|i| column(i).norm_squared()).fold(0.0, f64::max);
    let mut m = Mat3::identity();
    for (i, &b) in joint_damping.iter().enumerate() {
        let c = column(i);
        // (A NaN column is kept: it fails the test below.)
        let still = c.norm_squared() <= STILL_COLUMN * scale;
        if !still {
            m -= c * c.transpose() * (d / b);
        }
    }
    let minor2 = m[(0, 0)] * m[(1, 1)] - m[(0, 1)] * m[(1, 0)];
    // NaN anywhere fails a comparison: never passive.
    m[(0, 0)] > 0.0 && minor2 > 0.0 && m.determinant() > 0.0
}

/// A joint whose stick column is this small, relative to the largest, does not move the stick
/// (the wrist joints of a wrist centred on the stick point give exact zeros).
const STILL_COLUMN: f64 = 1e-20;

/// The smallest translational damping at the stick over all directions, N·s/m: the least
/// power `v^T D v` the joints' viscous damping `joint_damping` (N·m·s/rad; N·s/m for a
/// prismatic joint; net of what the controller cancels) takes per `|v|^2` when the stick point
/// moves with velocity `v`. `jacobian` is the stick's geometric Jacobian (its first three rows,
/// the linear velocity, are used).
///
/// Over directions, not along a wall's normal: the check must hold for any wall the stick may
/// press, before contact and with several walls at once, and the smallest damping bounds the
/// damping along every normal (`1 / (n^T A n) >= 1 / lambda_max(A)` below).
///
/// With every joint that moves the stick damped (`b_i > 0`), the least-dissipation damping for
/// a stick velocity is `D = A^-1`, `A = J B^-1 J^T = sum_i J_i J_i^T / b_i` (the mobility; for
/// three joints `D = J^-T B J^-1`), and its smallest eigenvalue is `1 / lambda_max(A)`, finite
/// also at a singular pose. A joint with no net damping (`b_i = 0`) that moves the stick lets
/// it move along `J_i` for free: 0. A negative net damping (friction over-compensated) gives
/// the smallest eigenvalue of `J^-T B J^-1` when exactly three joints move the stick through
/// an invertible Jacobian, and minus infinity otherwise (an active joint nothing bounds).
/// Joints whose column is zero do not move the stick and count for nothing. No joint moving
/// the stick: infinity (it cannot be moved at all).
pub fn stick_damping(jacobian: &Matrix6<f64>, joint_damping: &[f64; 6]) -> f64 {
    let column = |i: usize| Vec3::new(jacobian[(0, i)], jacobian[(1, i)], jacobian[(2, i)]);
    let scale = (0..6).map(|i| column(i).norm_squared()).fold(0.0, f64::max);
    let (mut mobility, mut free, mut active) = (Mat3::zeros(), false, false);
    let (mut moving, mut moving_count) = ([0usize; 3], 0usize);
    for (i, &b) in joint_damping.iter().enumerate() {
        let c = column(i);
        // (A zero Jacobian gives scale 0: no joint moves the stick.)
        if c.norm_squared() <= STILL_COLUMN * scale {
            continue;
        }
        if let Some(slot) = moving.get_mut(moving_count) {
            *slot = i;
        }
        moving_count += 1;
        if b > 0.0 {
            mobility += c * c.transpose() / b;
        } else if b == 0.0 {
            free = true;
        } else {
            active = true;
        }
    }
    if active {
        if moving_count != 3 {
            return f64::NEG_INFINITY;
        }
        let j = Mat3::from_columns(&[column(moving[0]), column(moving[1]), column(moving[2])]);
        let Some(j_inv) = j.try_inverse() else { return f64::NEG_INFINITY };
        let b = Mat3::from_diagonal(&Vec3::new(
            joint_damping[moving[0]],
            joint_damping[moving[1]],
            joint_damping[moving[2]],
        ));
        let d = j_inv.transpose() * b * j_inv;
        let smallest = symmetric_eigen_extremes(&(0.5 * (d + d.transpose()))).0;
        return if smallest.is_finite() { smallest } else { f64::NEG_INFINITY };
    }
    if free {
        return 0.0;
    }
    let largest = symmetric_eigen_extremes(&mobility).1;
    if largest > 0.0 {
        1.0 / largest
    } else {
        f64::INFINITY
    }
}
