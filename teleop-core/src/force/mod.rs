//! Force feedback from the slave's wrist sensor to the master.
//!
//! - [`estimate`]: the environment's force on the tool from the sensor's reading, with the
//!   sensor's bias (estimated at enable), the payload's weight and its inertia removed, through
//!   a first-order low-pass.
//! - [`tdpa`]: the time-domain passivity observer and controller (Hannaford & Ryu, 2002) on
//!   the master port.
//! - [`damping`]: damping on the stick along the reflected force, in proportion to it: the
//!   dissipation that stops a stiff contact's bouncing (a passive element beside the
//!   channel, as a wall's `K2` is).
//!
//! The reflected force is `F_ref = Kf s G_p^-1 F_e` (master base frame): `Kf` times the
//! contact force `F_e`, its direction mapped as positions are (`G_p^-1` takes a slave-side
//! displacement to the master's), with `s = |det G_p|^(1/3)` so a scalar `G_p` scales no
//! force: with `G_p = g I`, `F_ref = Kf F_e`. A hand pressing with `F_h` holds the tool on a
//! surface with `F_h / Kf`.
//!
//! # Delay budget
//!
//! At the defaults: the sensor's own low-pass (the ATI Mini45 model of the Chula III plant:
//! 500 Hz, 0.3 ms), one tick of sample and hold (1 ms), this low-pass (`cutoff` 100 Hz,
//! `1 / (2 pi cutoff)` = 1.6 ms at low frequencies), the slave's tracking lag (its PIDs): about
//! 3 ms from a contact to the force on the stick, besides the slave's own lag. The passivity
//! controller is what keeps that delay from destabilising stiff contact.

pub mod damping;
pub mod estimate;
pub mod tdpa;

pub use damping::contact_damping;
pub use estimate::{ContactEstimate, ContactForce, PayloadModel};
pub use tdpa::{EnvPort, PassivityController};

use serde::Deserialize;

crate::coded! {
    /// What the master feels of the slave's contact (FMU parameter `force_feedback`,
    /// `controller.json`'s `force_feedback.mode`: read as its code).
    #[derive(Default, serde::Deserialize)]
    #[serde(try_from = "i32")]
    pub enum FeedbackMode {
        #[default]
        Off = 0, "off", "no force feedback (the paper: the master feels the walls only)";
        Direct = 1, "direct", "direct force reflection, Kf times the estimated contact force";
        Passive = 2, "passive",
            "direct force reflection with a time-domain passivity observer and controller on the master port";
    }
}

/// Force-feedback settings (`force_feedback` of `controller.json`).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ForceFeedback {
    /// What the master feels.
    pub mode: FeedbackMode,
    /// Force scale `Kf`: the operator feels `Kf` times the contact force.
    pub kf: f64,
    /// Take the sensor's bias from its reading at each enable (the tool must then be free and
    /// at rest); off, the bias stays as last estimated (zero at start).
    pub bias_estimate: bool,
    /// The payload's centre of mass in the sensor frame, m (its mass is `slave_payload`).
    pub payload_com: [f64; 3],
    /// Cut-off of the estimate's low-pass, Hz.
    pub cutoff: f64,
    /// Largest damping the passivity controller adds on the stick, N·s/m (also the most
    /// the contact damping gives).
    pub max_damping: f64,
    /// Contact damping on the stick along the reflected force, per newton of it, s/m
    /// ([`contact_damping`]).
    pub contact_damping: f64,
}

impl Default for ForceFeedback {
    fn default() -> Self {
        ForceFeedback {
            mode: FeedbackMode::Off,
            kf: 1.0,
            bias_estimate: true,
            payload_com: [0.0, 0.0, 0.05],
            cutoff: 100.0,
            max_damping: 300.0,
            contact_damping: 40.0,
        }
    }
}
