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
}
