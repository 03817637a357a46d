//! The paper's wall force law (§5), exactly as written:
//!
//! `F = K1 dphi / |grad phi|^2 grad phi + K2 V grad phi / |grad phi|  =  (K1 dr) n + (K2 V) n`
//!
//! with `dr = dphi |grad phi| / (grad phi . grad phi)` and `n = ± grad phi / |grad phi|`.
//!
//! # Sign conventions
//!
//! - The wall is `f(x) = c`. The caller passes `level = f(x) - c` at the stick, which is the
//!   paper's `dphi = f_wall(x1, y1, z1) - const` with `(x1, y1, z1)` the stick (the paper's
//!   `f_wall(x, y, z) = const` are the points of the wall), and `grad = grad f(x)`, of any
//!   non-zero length (a distance, or the paper's quadratic forms).
//! - [`Side`] says which side is allowed: `Inside` allows `level <= 0`, `Outside` allows
//!   `level >= 0` (keep out). The penetration `dr` is the allowed side's signed `level`
//!   divided by `|grad|`: `dr > 0` beyond the wall, and the force is exactly zero for
//!   `dr <= 0`, so it is zero on the wall itself and the spring term is continuous there.
//! - `n` is the unit normal pointing back into the allowed region: `n = -grad/|grad|` for
//!   `Inside`, `+grad/|grad|` for `Outside`. This fixes the paper's `±`.
//! - `V = -(v . n)` is the stick's speed *into* the wall (positive while it moves deeper), so
//!   with `K2 > 0` the viscous force `K2 V n` opposes the normal velocity. With
//!   `one_sided_damping` the term acts only while the stick moves deeper (`V > 0`); leaving
//!   the wall is then undamped, which avoids a "sticky" wall that holds the hand back as it
//!   withdraws. The viscous term acts only in contact (`dr > 0`), as in the paper's Fig. 10,
//!   so it switches on with a step of `K2 V` as the stick crosses the wall.

use crate::math::real::sqrt;
use crate::math::Vec3;
use serde::Deserialize;

/// Which side of a wall's surface the stick may be on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// Allowed inside the solid (`level <= 0`): a working area the stick must stay in.
    Inside,
    /// Allowed outside the solid (`level >= 0`): an obstacle the stick must keep out of.
    Outside,
}

impl Side {
    /// `+1` for `Inside`, `-1` for `Outside`: `sign * level` is positive beyond the wall.
    pub fn sign(self) -> f64 {
        match self {
            Side::Inside => 1.0,
            Side::Outside => -1.0,
        }
    }
}

/// The gains of one wall, as rendered on the master.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallGains {
    /// Stiffness `K1`, N per metre of penetration (master-side when rendered on the master).
    pub k1: f64,
    /// Viscous gain `K2`, N·s/m.
    pub k2: f64,
    /// Damp only while the stick moves deeper.
    pub one_sided_damping: bool,
}

/// The force of one wall and how it was made.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallForce {
    /// `F = (K1 dr + K2 V) n`, N; zero when not in contact.
    pub force: Vec3,
    /// Penetration `dr` (m, > 0 in contact; the signed distance otherwise, negative inside
    /// the allowed region).
    pub dr: f64,
    /// Unit normal into the allowed region (zero if the gradient vanished).
    pub normal: Vec3,
    /// `V`, the normal speed into the wall after the one-sided clamp, m/s (0 off contact).
    pub v_normal: f64,
    /// In contact: `dr > 0`.
    pub active: bool,
}

impl WallForce {
    /// No contact at signed distance `dr <= 0`.
    fn free(dr: f64, normal: Vec3) -> WallForce {
        WallForce { force: Vec3::zeros(), dr, normal, v_normal: 0.0, active: false }
    }
}

/// The viscous term `(K2 V) n` for the unit normal `n` and velocity `v`: returns `(V, force)`.
/// A non-finite velocity (a bad sample) drops the term rather than the whole force.
pub(crate) fn viscous(n: &Vec3, v: &Vec3, gains: &WallGains) -> (f64, Vec3) {
    let mut speed_in = -v.dot(n);
    if !speed_in.is_finite() {
        speed_in = 0.0;
    }
    if gains.one_sided_damping {
        speed_in = speed_in.max(0.0);
    }
    (speed_in, n * (gains.k2 * speed_in))
}

/// The paper's force for a wall `f = c` at a stick where `f - c = level`, `grad f = grad`,
/// moving with velocity `v` (all in one frame). See the module documentation for the signs.
///
/// A zero or non-finite gradient or level gives no force (`normal` zero, `active` false); a
/// non-finite velocity drops the viscous term only.
pub fn wall_force(level: f64, grad: &Vec3, side: Side, v: &Vec3, gains: &WallGains) -> WallForce {
    let g2 = grad.dot(grad);
    let gn = sqrt(g2);
    if !(gn > 0.0 && gn.is_finite() && level.is_finite()) {
        return WallForce::free(0.0, Vec3::zeros());
    }
    let dphi = side.sign() * level;
    let dr = dphi * gn / g2;
    let normal = grad * (-side.sign() / gn);
    if dr <= 0.0 {
        return WallForce::free(dr, normal);
    }
    let (v_normal, damping) = viscous(&normal, v, gains);
    WallForce { force: normal * (gains.k1 * dr) + damping, dr, normal, v_normal, active: true }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAINS: WallGains = WallGains { k1: 1000.0, k2: 2.0, one_sided_damping: false };

    #[test]
    fn matches_the_papers_vector_form_for_an_unnormalised_gradient() {
        // f = |x|^2 about the origin, c = r^2: grad = 2x, not unit.
        let x = Vec3::new(0.03, -0.01, 0.02);
        let v = Vec3::new(0.1, 0.2, -0.3);
        let r = 0.02;
        let level = x.dot(&x) - r * r;
        let grad = x * 2.0;
        let f = wall_force(level, &grad, Side::Inside, &v, &GAINS);
        // F = -(K1 dphi/|g|^2 g + K2 V g/|g|), the minus being the paper's "±" for a wall
        // whose allowed side is f < c, and V = v . g/|g| the outward speed.
        let gn = grad.norm();
        let v_out = v.dot(&grad) / gn;
        let paper = -(grad * (GAINS.k1 * level / (gn * gn)) + grad * (GAINS.k2 * v_out / gn));
        assert!((f.force - paper).norm() < 1e-12 * paper.norm());
        assert!(f.active);
    }

    #[test]
    fn one_sided_damping_is_off_while_leaving() {
        let grad = Vec3::z();
        let leaving = Vec3::new(0.0, 0.0, -0.5);
        let g = WallGains { one_sided_damping: true, ..GAINS };
        let f = wall_force(0.001, &grad, Side::Inside, &leaving, &g);
        assert_eq!(f.v_normal, 0.0);
        assert!((f.force - Vec3::new(0.0, 0.0, -GAINS.k1 * 0.001)).norm() < 1e-15);
        let two = wall_force(0.001, &grad, Side::Inside, &leaving, &GAINS);
        assert!((two.force.z - (-GAINS.k1 * 0.001 + GAINS.k2 * 0.5)).abs() < 1e-12);
    }

    #[test]
    fn vanishing_gradient_gives_no_force() {
        let f = wall_force(1.0, &Vec3::zeros(), Side::Outside, &Vec3::x(), &GAINS);
        assert!(!f.active);
        assert_eq!(f.force, Vec3::zeros());
    }
}
