//! Contact damping: on a stiff surface the stick is a mass between the hand's push and the
//! reflected contact force, and the passivity controller only keeps the channel from making
//! energy; nothing takes away the energy of an impact, so the tool bounces on a lossless table
//! as a ball does. Real contact dissipates in proportion to its force (Hunt & Crossley,
//! *J. Appl. Mech.* 42 (1975) 440–445): this damper on the stick is `beta |F|` along the
//! reflected force `F` and nothing across it, so stroking along a surface is not slowed and
//! free motion feels none.
//!
//! `F_d = -beta (F . v) F / |F|`, with `beta |F|` at most `max_damping`. Its power `F_d . v =
//! -beta (F . v)^2 / |F|` is never positive: it is passive by itself and outside the observed
//! channel.
//!
//! # Example
//!
//! Pressing with 5 N at 40 s/m: 200 N·s/m along the force, none across it.
//!
//! ```
//! use teleop_core::force::contact_damping;
//! use teleop_core::math::Vec3;
//!
//! let f = Vec3::new(0.0, 0.0, 5.0);
//! let into = contact_damping(&f, &Vec3::new(0.0, 0.0, -0.01), 40.0, 300.0);
//! assert!((into - Vec3::new(0.0, 0.0, 2.0)).norm() < 1e-12);
//! let along = contact_damping(&f, &Vec3::new(0.01, 0.0, 0.0), 40.0, 300.0);
//! assert_eq!(along, Vec3::zeros());
//! ```

use crate::math::Vec3;

/// The contact damper's force on the stick for the reflected force `f` and the stick's
/// velocity `v`, at `beta` s/m (N·s/m per N), at most `max_damping` N·s/m.
pub fn contact_damping(f: &Vec3, v: &Vec3, beta: f64, max_damping: f64) -> Vec3 {
    let norm = f.norm();
    if norm == 0.0 {
        return Vec3::zeros();
    }
    let b = (beta * norm).min(max_damping);
    let n = f / norm;
    n * (-b * n.dot(v))
}
