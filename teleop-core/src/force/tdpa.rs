//! The time-domain passivity observer and controller (Hannaford & Ryu, *IEEE Trans. Robot.
//! Autom.* 18 (2002) 1–10) on the master port of the force-feedback channel.
//!
//! The channel takes the environment's port (force `F_e` on the tool, tool velocity `v_s`) to
//! the master's (force `F_m` on the stick, stick velocity `v_m`), with the power scalings the
//! operator chose (`Kf`, `G_p`). The observer counts the energy it has put out, in master-side
//! units: per tick `ts (F_env . G_p^-1 v_s - F_m . v_m)`, `F_env` the contact force as it is
//! reflected but before the estimate's low-pass (so that the low-pass's delay is inside the
//! observed channel: observed after it, the energy its lag makes on a stiff contact goes
//! unseen and the contact bounces), `F_m` the force on the stick. With ideal tracking
//! (`v_s = G_p v_m`), no delay and `F_m = F_env` that is zero: the slave's lag, the filter's
//! delay and the sampling make energy. When the sum goes
//! negative the controller adds the damping `alpha = -E / (ts |v_m|^2)` on the stick (at most
//! `max_damping`), which dissipates exactly that much: the channel stays passive.
//!
//! # Example
//!
//! A reflected force that pushes the stick along while the slave stands still makes energy:
//! the controller takes it back.
//!
//! ```
//! use teleop_core::force::{EnvPort, PassivityController};
//! use teleop_core::math::Vec3;
//!
//! let mut pc = PassivityController::default();
//! let (f_ref, v_m) = (Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.1, 0.0, 0.0));
//! let env = EnvPort { force: f_ref, velocity: Vec3::zeros() };
//! let f_m = pc.update(&f_ref, &env, &v_m, 1e-3, 1e3);
//! assert!(pc.energy().abs() < 1e-15);
//! assert!((f_m.x - 0.0).abs() < 1e-12); // 2 N less 20 N.s/m times 0.1 m/s
//! ```

use crate::math::Vec3;

/// The environment's port of the channel as the master sees it: the contact force scaled as
/// the reflected force is (unfiltered) and the slave's velocity mapped back (`G_p^-1 v_s`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EnvPort {
    /// Force, N (master units).
    pub force: Vec3,
    /// Velocity, m/s (master units).
    pub velocity: Vec3,
}

/// The observed energy of the channel, J.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PassivityController {
    energy: f64,
}

impl PassivityController {
    /// The energy the channel holds (>= 0 while passive), J.
    pub fn energy(&self) -> f64 {
        self.energy
    }

    /// Restores [`energy`](Self::energy).
    pub fn set_energy(&mut self, energy: f64) {
        self.energy = energy;
    }

    /// Starts a new account (at enable).
    pub fn reset(&mut self) {
        self.energy = 0.0;
    }

    /// The force on the stick for the reflected force `f_ref`, given the environment's port
    /// `env` and the stick's velocity `v_m`, over a tick of `ts`, with at most `max_damping`
    /// N·s/m of added damping.
    pub fn update(&mut self, f_ref: &Vec3, env: &EnvPort, v_m: &Vec3, ts: f64, max_damping: f64) -> Vec3 {
        self.energy += ts * (env.force.dot(&env.velocity) - f_ref.dot(v_m));
        let v2 = v_m.norm_squared();
        if self.energy < 0.0 && v2 > 0.0 {
            let alpha = (-self.energy / (ts * v2)).min(max_damping);
            self.energy += ts * alpha * v2;
            return f_ref - v_m * alpha;
        }
        *f_ref
    }
}
