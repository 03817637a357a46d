//! Passivity of a sampled virtual wall (Colgate & Schenkel, 1997).
//!
//! A wall of stiffness `K1` and damping `K2`, sampled with a zero-order hold at period `T` on
//! a device whose physical damping is `b`, is passive if and only if
//!
//! `b > K1 T / 2 + |K2|`.
//!
//! `b` is the mechanical damping of the master at the stick (N·s/m), not damping the
//! controller adds: that is sampled too and does not count.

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
