//! The slave's target under the slave-side constraint: the walls' proxy, approached at a
//! bounded speed where the last target is not at it, so the target never steps.
//!
//! The proxy is the allowed point nearest the stick's image; while the target sits on it, the
//! target follows it (a nearest-point map moves no faster than the image does). Where the two
//! part — the slave was beyond a wall when the mapping anchored, the walls changed under it, a
//! circular path's projection flipped across its centre — the target moves toward the proxy
//! by at most the image's own step plus `entry_speed · T` per tick: the slave is brought in
//! at the entry speed, never thrown.

use super::proxy::clamp_length;
use crate::math::Vec3;

/// The target the slave was last given and the stick's image at that tick (slave frame, m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Approach {
    /// The last target, m.
    pub target: Vec3,
    /// The stick's image at the last target, m.
    pub image: Vec3,
}

impl Approach {
    /// At rest at `at` (anchoring: the target is the pose held).
    pub const fn at(at: Vec3) -> Approach {
        Approach { target: at, image: at }
    }

    /// The target for the proxy `proxy` and the image `image` at most `entry` (m) beyond the
    /// image's own step from the last target; `true` when it had to stop short of the proxy.
    ///
    /// # Example
    ///
    /// ```
    /// use teleop_core::guidance::Approach;
    /// use teleop_core::math::Vec3;
    ///
    /// // The slave anchored 5 mm beyond a wall; the proxy is on the wall: 0.05 mm per tick.
    /// let mut a = Approach::at(Vec3::new(0.015, 0.0, 0.0));
    /// let (t, short) = a.follow(&Vec3::new(0.010, 0.0, 0.0), &Vec3::new(0.015, 0.0, 0.0), 5e-5);
    /// assert!(short && (t.x - 0.01495).abs() < 1e-12);
    /// ```
    pub fn follow(&mut self, proxy: &Vec3, image: &Vec3, entry: f64) -> (Vec3, bool) {
        let reach = crate::math::real::sqrt((image - self.image).norm_squared()) + entry;
        let step = proxy - self.target;
        let limited = clamp_length(step, reach);
        let short = limited != step;
        self.target = if short { self.target + limited } else { *proxy };
        self.image = *image;
        (self.target, short)
    }

    /// Follows an unconstrained target: the image itself.
    pub fn track(&mut self, image: &Vec3) {
        *self = Approach::at(*image);
    }
}
