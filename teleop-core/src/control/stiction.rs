//! Virtual static friction on the master's joints: what holds the stick where the hand left it
//! when the gravity model is not the rig (a mass off by a few per cent leaves a torque that the
//! smooth, rate-dependent friction of a real joint cannot hold: it only slows the fall).
//!
//! Per joint, an anchor and a spring-damper `tau = -k (q - q_a) - d qd`, capped at the breakaway
//! torque (the anchor stays within `breakaway / k` of the joint): below it the joint is held; a hand that pushes harder drags the
//! anchor along, and feels the cap as a Coulomb-like drag. (A hold that let go above some rate
//! could not catch a stick that the released hand leaves to the model's error: that fall is as
//! fast as a hand's slow motion, and the controller has no force sensor to tell them apart.) So
//! the breakaway is the price of holding: set it just above what the gravity model may miss. A
//! hold starts where the joint is ([`Stiction::release`] after a fault), never at a remembered
//! pose.
//!
//! The spring is stiff enough that the residual torque it holds deflects it a fraction of a
//! millimetre, and soft enough to stay passive at the sample period with the joint's damping
//! (`k T / 2` below the joint's viscous damping and the controller's free-space damping).
//!
//! # Example
//!
//! ```
//! use teleop_core::control::{JointStiction, Stiction};
//!
//! let gains = [JointStiction { stiffness: 100.0, damping: 0.5, breakaway: 0.2 }; 6];
//! let mut hold = Stiction::default();
//! // Near rest, 1 mrad from where the joint stopped: the spring pulls it back.
//! hold.torques(&gains, &[0.0; 6], &[0.0; 6]);
//! let tau = hold.torques(&gains, &[0.001, 0.0, 0.0, 0.0, 0.0, 0.0], &[0.0; 6]);
//! assert!((tau[0] + 0.1).abs() < 1e-12);
//! // Pushed 5 mrad away the spring caps at the breakaway torque and the anchor follows.
//! let tau = hold.torques(&gains, &[0.005, 0.0, 0.0, 0.0, 0.0, 0.0], &[0.0; 6]);
//! assert!((tau[0] + 0.2).abs() < 1e-12);
//! ```

use serde::Deserialize;

/// The static-friction hold of one joint.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointStiction {
    /// Spring from the joint to its anchor, N·m/rad (N/m for the prismatic joint).
    pub stiffness: f64,
    /// Damper of the hold, N·m·s/rad (N·s/m): it settles the spring when it catches a joint.
    pub damping: f64,
    /// Largest torque the hold gives, N·m (N).
    pub breakaway: f64,
}

/// The master's static-friction holds (`controller.json`'s `master_stiction`).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StictionSettings {
    /// Whether the holds act (FMU parameter `master.stiction`).
    pub enabled: bool,
    /// Per joint.
    pub joints: [JointStiction; 6],
}

impl StictionSettings {
    /// Whether every number is finite and >= 0.
    pub fn valid(&self) -> bool {
        self.joints.iter().all(|j| [j.stiffness, j.damping, j.breakaway].iter().all(|v| v.is_finite() && *v >= 0.0))
    }
}

/// The anchors of the six joints' holds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stiction {
    /// Where each joint is held, rad (m).
    pub anchor: [f64; 6],
    /// Whether `anchor` holds positions (false: the next call anchors where the joints are).
    pub engaged: bool,
}

impl Stiction {
    /// Lets go: the next call anchors where the joints are then.
    pub fn release(&mut self) {
        self.engaged = false;
    }

    /// The hold's torques at joint positions `q` and rates `qd`, moving the anchors as the
    /// joints drag them.
    pub fn torques(&mut self, gains: &[JointStiction; 6], q: &[f64; 6], qd: &[f64; 6]) -> [f64; 6] {
        if !self.engaged {
            self.anchor = *q;
            self.engaged = true;
        }
        let mut tau = [0.0; 6];
        for i in 0..6 {
            let g = &gains[i];
            if g.stiffness <= 0.0 {
                self.anchor[i] = q[i];
                continue;
            }
            let reach = g.breakaway / g.stiffness;
            self.anchor[i] = self.anchor[i].clamp(q[i] - reach, q[i] + reach);
            // The damper settles a caught joint; the cap keeps it from dragging a moving one.
            tau[i] = (-g.stiffness * (q[i] - self.anchor[i]) - g.damping * qd[i]).clamp(-g.breakaway, g.breakaway);
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GAINS: [JointStiction; 6] = [JointStiction { stiffness: 150.0, damping: 1.0, breakaway: 0.3 }; 6];

    /// A unit inertia with viscous friction under a constant load below the breakaway torque
    /// settles at the load's deflection `load / k` from where it was let go, and stays.
    #[test]
    fn a_load_below_breakaway_is_held_at_its_deflection() {
        let (inertia, viscous, load, dt) = (0.05, 0.4, 0.18, 1e-4);
        let mut hold = Stiction::default();
        let (mut q, mut qd) = ([0.0; 6], [0.0; 6]);
        for _ in 0..100_000 {
            let tau = hold.torques(&GAINS, &q, &qd);
            let acc = (tau[0] - load - viscous * qd[0]) / inertia;
            qd[0] += acc * dt;
            q[0] += qd[0] * dt;
        }
        assert!((q[0] + load / GAINS[0].stiffness).abs() < 1e-6, "held at {}", q[0]);
        assert!(qd[0].abs() < 1e-9);
    }

    /// A load above breakaway drags the joint away against the breakaway torque; a released
    /// hold starts where the joint is.
    #[test]
    fn above_breakaway_it_drags_and_a_released_hold_starts_afresh() {
        let mut hold = Stiction::default();
        hold.torques(&GAINS, &[0.0; 6], &[0.0; 6]);
        let tau = hold.torques(&GAINS, &[0.1; 6], &[0.01; 6]);
        assert!(tau.iter().all(|t| (t + 0.3).abs() < 1e-12), "capped: {tau:?}");
        assert!(hold.anchor.iter().all(|a| (a - (0.1 - 0.3 / 150.0)).abs() < 1e-15), "dragged: {:?}", hold.anchor);
        hold.release();
        let tau = hold.torques(&GAINS, &[-1.0; 6], &[0.0; 6]);
        assert_eq!((tau, hold.anchor), ([0.0; 6], [-1.0; 6]));
    }
}
