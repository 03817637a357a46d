//! The envelope of measurements an arm can physically produce: its joint range widened by a
//! margin (end stops, compliance, encoder offsets) and a largest joint rate. A measurement
//! outside it is a broken encoder, a wiring or unit error, never the arm: the controller treats
//! it like a non-finite one.

use serde::Deserialize;

/// The `plausible` object of an arm's data file.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Plausible {
    /// How far beyond `joint_min` / `joint_max` a joint may be measured, per joint (rad; m
    /// for a prismatic joint).
    pub position_margin: [f64; 6],
    /// The largest joint rate magnitude that can be measured, per joint (rad/s; m/s).
    pub max_rate: [f64; 6],
}

impl Plausible {
    /// Whether positions `q` and rates `qd` are within the envelope of the joint range
    /// `[min, max]`. Allocation-free; NaN is outside.
    pub fn contains(&self, min: &[f64; 6], max: &[f64; 6], q: &[f64; 6], qd: &[f64; 6]) -> bool {
        let within = |i: usize| q[i] >= min[i] - self.position_margin[i] && q[i] <= max[i] + self.position_margin[i];
        (0..6).all(within) && self.rates_within(qd)
    }

    /// Whether every joint rate `qd` is within `max_rate`. NaN is not.
    pub fn rates_within(&self, qd: &[f64; 6]) -> bool {
        (0..6).all(|i| qd[i].abs() <= self.max_rate[i])
    }
}
