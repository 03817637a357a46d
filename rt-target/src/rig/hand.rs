//! The scripted operator's hand: a spring-damper in joint space pulling the master toward a
//! sinusoidal reference, as a hand holding the stick would (the design's operator FMU does it in
//! Cartesian space; this one only needs to make the master move).

use serde::Deserialize;

use super::plant::ArmPlant;

/// The hand, per joint (the `virtual_rig.hand` section of `data/teleop.json`).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HandParams {
    /// Spring, N·m/rad (N/m for the prismatic joint).
    pub stiffness: [f64; 6],
    /// Damper, N·m·s/rad (N·s/m).
    pub damping: [f64; 6],
    /// Reference amplitude around the start position, rad (m).
    pub amplitude: [f64; 6],
    /// Reference period, s.
    pub period_s: [f64; 6],
    /// Hand torque limit, N·m (N): a hand is not a vice.
    pub torque_max: [f64; 6],
}

/// A plant with the operator's hand on it: `tau = drive + clamp(K (q_ref(t) - q) - B qd)`.
pub struct OperatedArm<P> {
    plant: P,
    hand: HandParams,
    q0: [f64; 6],
    t: f64,
    last_hand: [f64; 6],
}

impl<P: ArmPlant> OperatedArm<P> {
    /// The hand on `plant`, its reference centred on the plant's current position.
    pub fn new(plant: P, hand: HandParams) -> OperatedArm<P> {
        let q0 = plant.q();
        OperatedArm { plant, hand, q0, t: 0.0, last_hand: [0.0; 6] }
    }

    /// The hand's reference at time `t`.
    pub fn reference(&self, t: f64) -> [f64; 6] {
        let h = &self.hand;
        core::array::from_fn(|j| {
            let w = if h.period_s[j] > 0.0 { std::f64::consts::TAU / h.period_s[j] } else { 0.0 };
            self.q0[j] + h.amplitude[j] * (w * t).sin()
        })
    }

    /// The hand's torques of the last step.
    pub fn hand_torque(&self) -> [f64; 6] {
        self.last_hand
    }
}

impl<P: ArmPlant> ArmPlant for OperatedArm<P> {
    fn step(&mut self, drive: &[f64; 6], dt: f64) {
        let (q, qd, r) = (self.plant.q(), self.plant.qd(), self.reference(self.t));
        let h = &self.hand;
        let mut tau = [0.0; 6];
        for j in 0..6 {
            let hand = (h.stiffness[j] * (r[j] - q[j]) - h.damping[j] * qd[j]).clamp(-h.torque_max[j], h.torque_max[j]);
            self.last_hand[j] = hand;
            tau[j] = drive[j] + hand;
        }
        self.plant.step(&tau, dt);
        self.t += dt;
    }
    fn q(&self) -> [f64; 6] {
        self.plant.q()
    }
    fn qd(&self) -> [f64; 6] {
        self.plant.qd()
    }
}
