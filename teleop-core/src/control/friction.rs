//! Master-side joint friction compensation and viscous damping.
//!
//! Friction model per joint: `tau_f = Fc s(qd) + Fv qd`, with the smooth sign
//! `s(qd) = tanh(qd / v_s)` so the compensation does not chatter at rest. The controller adds
//! `fraction * tau_f` in the direction of motion (a fraction below 1 keeps the arm passive:
//! over-compensated friction would inject energy).

use crate::math::real::tanh;
use serde::Deserialize;

/// Friction of one joint of the master, as identified (or assumed).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointFriction {
    /// Coulomb level, N·m (N for the prismatic joint).
    pub coulomb: f64,
    /// Viscous coefficient, N·m·s/rad (N·s/m).
    pub viscous: f64,
    /// Velocity at which the smooth sign reaches tanh(1) ≈ 0.76 of full, rad/s (m/s).
    pub smoothing_velocity: f64,
}

impl JointFriction {
    /// The friction torque the joint feels at rate `qd` (opposing motion: the model is
    /// `+tau_f` resisting, so compensation adds `+tau_f`).
    pub fn torque(&self, qd: f64) -> f64 {
        let s = if self.smoothing_velocity > 0.0 {
            tanh(qd / self.smoothing_velocity)
        } else if qd > 0.0 {
            1.0
        } else if qd < 0.0 {
            -1.0
        } else {
            0.0
        };
        self.coulomb * s + self.viscous * qd
    }

    /// `d tau_f / d qd` at rate `qd`: the damping the friction adds about that rate (a plant's
    /// implicit integrator needs it; near rest the smooth sign's slope `coulomb /
    /// smoothing_velocity` dominates). Zero-width smoothing has no slope but the viscous one.
    pub fn slope(&self, qd: f64) -> f64 {
        let sign_slope = if self.smoothing_velocity > 0.0 {
            let t = tanh(qd / self.smoothing_velocity);
            (1.0 - t * t) / self.smoothing_velocity
        } else {
            0.0
        };
        self.coulomb * sign_slope + self.viscous
    }

    /// The chord slope `(tau_f(b) - tau_f(a)) / (b - a)` between two rates, and the
    /// [`slope`](Self::slope) where they (nearly) coincide: never negative, never above the
    /// steepest slope. An implicit integrator that linearises the friction over a step whose
    /// rate runs from `a` to about `b` wants this rather than the slope at `a`: leaving rest
    /// under a large torque crosses the smooth sign's steep band in microseconds, and the
    /// slope at rest would act as a damper for the whole step.
    pub fn chord(&self, a: f64, b: f64) -> f64 {
        let span = b - a;
        if span.abs() <= 1e-9 * (1.0 + self.smoothing_velocity) {
            self.slope(0.5 * (a + b))
        } else {
            (self.torque(b) - self.torque(a)) / span
        }
    }
}

/// Compensation of all six master joints.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrictionCompensation {
    /// Per-joint friction.
    pub joints: [JointFriction; 6],
    /// Share of the modelled friction to cancel (0..1).
    pub fraction: f64,
}

impl FrictionCompensation {
    /// Torques that cancel `fraction` of the friction at rates `qd`.
    pub fn torques(&self, qd: &[f64; 6]) -> [f64; 6] {
        let mut t = [0.0; 6];
        for i in 0..6 {
            t[i] = self.fraction * self.joints[i].torque(qd[i]);
        }
        t
    }

    /// The viscous damping left at each joint, N·m·s/rad (N·s/m for joint 3): the model's,
    /// less the share [`torques`](Self::torques) cancels, `(1 - fraction) viscous` (negative
    /// when over-compensated). The Coulomb part left, `(1 - fraction) coulomb`, dissipates too
    /// but is no viscous damping and is not counted.
    pub fn net_viscous(&self) -> [f64; 6] {
        self.joints.map(|j| (1.0 - self.fraction) * j.viscous)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn smooth_sign_reaches_coulomb_level_and_is_odd() {
        let f = JointFriction { coulomb: 0.2, viscous: 0.01, smoothing_velocity: 0.01 };
        assert!((f.torque(1.0) - (0.2 + 0.01)).abs() < 1e-12);
        assert_eq!(f.torque(0.0), 0.0);
        assert_eq!(f.torque(-0.3), -f.torque(0.3));
        // at the smoothing velocity: tanh(1)
        assert!((f.torque(0.01) - (0.2 * 1f64.tanh() + 0.0001)).abs() < 1e-15);
    }

    #[test]
    fn slope_is_the_derivative_of_the_torque() {
        let f = JointFriction { coulomb: 0.2, viscous: 0.01, smoothing_velocity: 0.01 };
        for qd in [-0.05, -0.004, 0.0, 0.003, 0.02, 0.3] {
            let e = 1e-7;
            let fd = (f.torque(qd + e) - f.torque(qd - e)) / (2.0 * e);
            assert!((f.slope(qd) - fd).abs() < 1e-6 * f.slope(qd).abs().max(1.0), "at {qd}: {} vs {fd}", f.slope(qd));
        }
        assert!((f.slope(0.0) - (0.2 / 0.01 + 0.01)).abs() < 1e-12);
    }

    #[test]
    fn chord_lies_between_zero_and_the_steepest_slope_and_tends_to_the_slope() {
        let f = JointFriction { coulomb: 0.2, viscous: 0.01, smoothing_velocity: 0.01 };
        let steepest = f.slope(0.0);
        for (a, b) in [(0.0, 5.0), (-0.02, 0.03), (0.3, -0.3), (0.004, 0.0041), (1.0, 2.0)] {
            let c = f.chord(a, b);
            assert!(c > 0.0 && c <= steepest, "chord({a}, {b}) = {c}");
            assert!((c - f.chord(b, a)).abs() < 1e-12);
        }
        // From rest to 5 rad/s the friction rises by about its Coulomb level only.
        assert!((f.chord(0.0, 5.0) - (0.2 + 0.05) / 5.0).abs() < 1e-9);
        assert!((f.chord(0.003, 0.003) - f.slope(0.003)).abs() < 1e-12);
    }
}
