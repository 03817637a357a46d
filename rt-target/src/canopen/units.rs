//! Joint SI units ↔ drive units.
//!
//! The motor turns `k` radians per joint unit: `k = gear_ratio` for a revolute joint (motor
//! revolutions per joint revolution), `k = 2π · gear_ratio` for a prismatic one (gear ratio in
//! motor revolutions per metre). Then, with `c` encoder increments per motor revolution and the
//! motor rated torque `T_r` (the unit of CiA 402 torque objects, in per mille):
//!
//! - position: `counts = q · k · c / 2π`, velocity likewise in counts/s;
//! - torque: the transmission is taken as lossless, so `τ_motor = τ_joint / k` (power
//!   `τ_joint · q̇ = τ_motor · k q̇`) and `per mille = 1000 · τ_joint / (k · T_r)`.

use core::f64::consts::TAU;

use crate::bus::description::{JointKind, NodeConfig};

/// Conversion factors of one axis.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scaling {
    /// Encoder counts per joint unit (rad or m).
    pub counts_per_unit: f64,
    /// Joint torque (force) per per-mille of rated motor torque.
    pub torque_per_permille: f64,
}

impl Scaling {
    /// The scaling of a described node.
    pub fn of(node: &NodeConfig) -> Scaling {
        let motor_rad_per_unit = match node.kind {
            JointKind::Revolute => node.gear_ratio,
            JointKind::Prismatic => TAU * node.gear_ratio,
        };
        Scaling {
            counts_per_unit: motor_rad_per_unit * f64::from(node.counts_per_rev) / TAU,
            torque_per_permille: motor_rad_per_unit * node.rated_torque / 1000.0,
        }
    }

    /// Joint position → encoder counts (rounded, saturated to i32).
    pub fn position_to_counts(&self, q: f64) -> i32 {
        saturate_i32(q * self.counts_per_unit)
    }
    /// Encoder counts → joint position.
    pub fn counts_to_position(&self, counts: i32) -> f64 {
        f64::from(counts) / self.counts_per_unit
    }
    /// Joint velocity → counts/s (rounded, saturated to i32).
    pub fn velocity_to_counts(&self, qd: f64) -> i32 {
        saturate_i32(qd * self.counts_per_unit)
    }
    /// Counts/s → joint velocity.
    pub fn counts_to_velocity(&self, counts_per_s: i32) -> f64 {
        f64::from(counts_per_s) / self.counts_per_unit
    }
    /// Joint torque → per mille of rated motor torque (rounded, saturated to i16).
    pub fn torque_to_permille(&self, tau: f64) -> i16 {
        let v = (tau / self.torque_per_permille).round();
        if v.is_nan() {
            0
        } else {
            v.clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
        }
    }
    /// Per mille of rated motor torque → joint torque.
    pub fn permille_to_torque(&self, permille: i16) -> f64 {
        f64::from(permille) * self.torque_per_permille
    }
}

fn saturate_i32(x: f64) -> i32 {
    let v = x.round();
    if v.is_nan() {
        0
    } else {
        v.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32
    }
}
