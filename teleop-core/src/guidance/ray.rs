//! Parameter intervals of a line `p + t d` inside a convex solid, for the proxy's sweep test.
//!
//! Every solid of [`super::shape`] is convex, so the set of `t` at which the line is inside it
//! is one closed interval (possibly empty, possibly unbounded). The solids are built from two
//! pieces: linear constraints `a + t b <= 0` (half-spaces, box slabs, the circle's floor) and
//! balls `|m + t e| <= r` (spheres, and cylinders after removing the axial component).

use crate::math::real::sqrt;
use crate::math::Vec3;

/// A closed interval `[lo, hi]` of line parameters; `lo > hi` is the empty interval.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end (may be `-inf`).
    pub lo: f64,
    /// Upper end (may be `+inf`).
    pub hi: f64,
}

impl Interval {
    /// The whole line.
    pub const ALL: Interval = Interval { lo: f64::NEG_INFINITY, hi: f64::INFINITY };
    /// No point of the line.
    pub const EMPTY: Interval = Interval { lo: f64::INFINITY, hi: f64::NEG_INFINITY };

    /// True when no parameter is in the interval.
    pub fn is_empty(&self) -> bool {
        // A NaN end also counts as empty.
        self.lo.partial_cmp(&self.hi).is_none_or(|o| o == core::cmp::Ordering::Greater)
    }

    /// The common part of two intervals.
    pub fn intersect(&self, other: &Interval) -> Interval {
        Interval { lo: self.lo.max(other.lo), hi: self.hi.min(other.hi) }
    }

    /// `{ t : a + t b <= 0 }`.
    pub fn linear(a: f64, b: f64) -> Interval {
        if b > 0.0 {
            Interval { lo: f64::NEG_INFINITY, hi: -a / b }
        } else if b < 0.0 {
            Interval { lo: -a / b, hi: f64::INFINITY }
        } else if a <= 0.0 {
            Interval::ALL
        } else {
            Interval::EMPTY
        }
    }

    /// `{ t : |m + t e| <= r }`.
    pub fn ball(m: &Vec3, e: &Vec3, r: f64) -> Interval {
        let a = e.dot(e);
        let b = m.dot(e);
        let c = m.dot(m) - r * r;
        if a <= 0.0 {
            return if c <= 0.0 { Interval::ALL } else { Interval::EMPTY };
        }
        let disc = b * b - a * c;
        if disc < 0.0 {
            return Interval::EMPTY;
        }
        // The cancellation-free pair of roots: q = -(b + sign(b) sqrt(disc)), t = q/a, c/q.
        let q = -(b + sqrt(disc).copysign(b));
        if q == 0.0 {
            // b = 0 and disc = 0, so c = 0: the line only touches at t = 0.
            return Interval { lo: 0.0, hi: 0.0 };
        }
        let (t1, t2) = (q / a, c / q);
        Interval { lo: t1.min(t2), hi: t1.max(t2) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ball_roots_lie_on_the_sphere() {
        let m = Vec3::new(-2.0, 0.3, 0.1);
        let e = Vec3::new(1.0, 0.05, -0.02);
        let i = Interval::ball(&m, &e, 0.5);
        assert!(!i.is_empty());
        for t in [i.lo, i.hi] {
            let p = m + e * t;
            assert!((sqrt(p.dot(&p)) - 0.5).abs() < 1e-12);
        }
        let mid = m + e * (0.5 * (i.lo + i.hi));
        assert!(mid.dot(&mid) < 0.25);
    }

    #[test]
    fn linear_and_empty_cases() {
        assert_eq!(Interval::linear(1.0, -2.0), Interval { lo: 0.5, hi: f64::INFINITY });
        assert_eq!(Interval::linear(-1.0, 0.0), Interval::ALL);
        assert!(Interval::linear(1.0, 0.0).is_empty());
        assert!(Interval::ball(&Vec3::new(0.0, 2.0, 0.0), &Vec3::x(), 1.0).is_empty());
        assert!(Interval::linear(0.0, 1.0).intersect(&Interval::linear(1.0, -1.0)).is_empty());
        let both = Interval::linear(0.0, 1.0).intersect(&Interval::linear(-1.0, -1.0));
        assert_eq!(both, Interval { lo: -1.0, hi: 0.0 });
    }
}
