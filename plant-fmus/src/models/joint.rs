//! What happens at one joint besides the rigid-body dynamics (and the motors' reflected inertia,
//! [`MotorData`](teleop_core::dynamics::params::MotorData)): end stops and encoder quantization. (Friction is `teleop-core`'s
//! [`JointFriction`](teleop_core::control::JointFriction), the very model the controller
//! compensates.)

use serde::Deserialize;
use teleop_core::kinematics::dh::JointKind;

/// A one-sided spring-damper that acts only beyond a joint limit.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EndStop {
    /// N·m/rad (N/m for a prismatic joint).
    pub stiffness: f64,
    /// N·m·s/rad (N·s/m).
    pub damping: f64,
}

impl EndStop {
    /// The stop's torque on the joint at `(q, qd)` for limits `[lo, hi]`: zero inside;
    /// beyond a limit `k * depth + b * (rate into the stop)`, pushing back, and never pulling
    /// (the damper lets go when the joint leaves faster than the spring returns it).
    pub fn torque(&self, q: f64, qd: f64, lo: f64, hi: f64) -> f64 {
        if q > hi {
            -(self.stiffness * (q - hi) + self.damping * qd).max(0.0)
        } else if q < lo {
            (self.stiffness * (lo - q) - self.damping * qd).max(0.0)
        } else {
            0.0
        }
    }

    /// `(K, D) = (-d tau / dq, -d tau / dqd)` of [`torque`](Self::torque) at `(q, qd)`: the
    /// spring and damper while the stop pushes, zero inside the limits or once it lets go.
    pub fn linearization(&self, q: f64, qd: f64, lo: f64, hi: f64) -> (f64, f64) {
        if self.torque(q, qd, lo, hi) != 0.0 {
            (self.stiffness, self.damping)
        } else {
            (0.0, 0.0)
        }
    }
}

/// The encoder reading of joint position `q`: `q` rounded to the nearest count, with
/// `counts` counts per revolution (revolute) or per metre (prismatic), zero at `q = 0`.
pub fn quantize(q: f64, counts: f64, kind: JointKind) -> f64 {
    let step = match kind {
        JointKind::Revolute => core::f64::consts::TAU / counts,
        JointKind::Prismatic => 1.0 / counts,
    };
    (q / step).round() * step
}

/// Bit `i` set when joint `i + 1` is beyond its limits.
pub(crate) fn limit_bits(q: &[f64; 6], lo: &[f64; 6], hi: &[f64; 6]) -> u8 {
    (0..6).filter(|&i| q[i] < lo[i] || q[i] > hi[i]).fold(0, |bits, i| bits | (1 << i))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn end_stop_pushes_back_only_beyond_the_limit_and_never_pulls() {
        let stop = EndStop { stiffness: 100.0, damping: 2.0 };
        assert_eq!(stop.torque(0.5, 3.0, 0.0, 1.0), 0.0);
        // 0.01 beyond the upper limit, moving in at 0.5: -(1 + 1).
        assert!((stop.torque(1.01, 0.5, 0.0, 1.0) + 2.0).abs() < 1e-12);
        // Leaving fast: the damper would pull, so nothing.
        assert_eq!(stop.torque(1.01, -5.0, 0.0, 1.0), 0.0);
        assert!((stop.torque(-0.02, 0.0, 0.0, 1.0) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn end_stop_linearization_is_the_torque_derivative() {
        let stop = EndStop { stiffness: 100.0, damping: 2.0 };
        for (q, qd) in [(1.01, 0.5), (-0.02, -0.3), (0.5, 1.0), (1.01, -5.0)] {
            let e = 1e-8;
            let k = -(stop.torque(q + e, qd, 0.0, 1.0) - stop.torque(q - e, qd, 0.0, 1.0)) / (2.0 * e);
            let d = -(stop.torque(q, qd + e, 0.0, 1.0) - stop.torque(q, qd - e, 0.0, 1.0)) / (2.0 * e);
            let (kl, dl) = stop.linearization(q, qd, 0.0, 1.0);
            assert!((k - kl).abs() < 1e-5 && (d - dl).abs() < 1e-5, "at ({q}, {qd}): ({kl}, {dl}) vs ({k}, {d})");
        }
    }

    #[test]
    fn quantization_rounds_to_whole_counts() {
        let step = core::f64::consts::TAU / 1000.0;
        assert_eq!(quantize(0.4 * step, 1000.0, JointKind::Revolute), 0.0);
        assert!((quantize(2.6 * step, 1000.0, JointKind::Revolute) - 3.0 * step).abs() < 1e-15);
        assert!((quantize(0.01234, 1000.0, JointKind::Prismatic) - 0.012).abs() < 1e-15);
    }
}
