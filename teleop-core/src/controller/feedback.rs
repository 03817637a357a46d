//! The tick's force feedback ([`crate::force`]): the contact force estimated from the wrist
//! sensor, reflected to the master, through the passivity controller in mode 2.

use super::{Controller, Mode, TickInputs, TickOutputs};
use crate::force::{contact_damping, EnvPort, FeedbackMode, PayloadModel};
use crate::kinematics::dh::ChainFrames;
use crate::kinematics::MasterState;
use crate::math::{real, Mat3, Vec3};

/// How long the bias is averaged over, s: many readings (the noise of one is a third of a
/// count), short against an operator's pause at enable.
pub const BIAS_WINDOW: f64 = 0.05;

/// The tool is at rest for the bias below these speeds (m/s, rad/s): held, not sagging or
/// moving off (a slave on its PIDs trembles at these speeds; that averages out over the window).
const REST_SPEED: f64 = 1e-2;
const REST_RATE: f64 = 1e-1;

/// What the reflection takes from the settings and the position gain: the low-pass
/// coefficient and the map of a contact force to the stick's. Kept with the values it came
/// from and found again when any of them differs (a gain or settings change, a snapshot
/// restored): the tick spares an `exp`, a `cbrt` and an inverse.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(super) struct ReflectionGains {
    /// `(G_p, Kf, cutoff, ts)` these are for (`None`: nothing found yet).
    from: Option<(Mat3, f64, f64, f64)>,
    /// `1 - exp(-2 pi cutoff ts)`.
    alpha: f64,
    /// `Kf |det G_p|^(1/3) G_p^-1` and `G_p^-1` (`None`: a singular `G_p`).
    to_master: Option<(Mat3, Mat3)>,
}

impl ReflectionGains {
    /// These gains for `gp`, `kf`, `cutoff` and `ts`, found again only when one changed.
    fn update(&mut self, gp: &Mat3, kf: f64, cutoff: f64, ts: f64) -> &ReflectionGains {
        let from = (*gp, kf, cutoff, ts);
        if self.from != Some(from) {
            let alpha = 1.0 - real::exp(-core::f64::consts::TAU * cutoff * ts);
            let scale = real::cbrt(real::abs(gp.determinant()));
            let to_master = gp.try_inverse().map(|gp_inv| (gp_inv * (kf * scale), gp_inv));
            *self = ReflectionGains { from: Some(from), alpha, to_master };
        }
        self
    }
}

impl Controller {
    /// The payload as the estimate assumes it: `slave_payload` at `force_feedback.payload_com`.
    fn payload_model(&self) -> PayloadModel {
        PayloadModel {
            mass: self.params.slave_payload,
            com: Vec3::from(self.params.force_feedback.payload_com),
            gravity: self.models.slave_gravity_vector(),
        }
    }

    /// At enable, with force feedback on and `bias_estimate`: the sensor's bias is the mean
    /// of its readings over the next [`BIAS_WINDOW`] with the tool at rest (free, as the
    /// operator enables), nothing reflected meanwhile.
    pub(super) fn take_sensor_bias(&mut self) {
        let ff = &self.params.force_feedback;
        if ff.mode != FeedbackMode::Off && ff.bias_estimate {
            self.contact.start_bias((real::ceil(BIAS_WINDOW / self.params.ts) as u32).max(1));
        }
    }

    /// The force on the stick from the slave's contact (master base frame: the reflected
    /// force, through the passivity controller in mode 2, and the contact damping), filling the
    /// outputs `force.estimate`, `force.reflected` and `passivity.energy`. Nothing (and no
    /// cost) with force feedback off; nothing but the estimate unless enabled.
    pub(super) fn reflect(
        &mut self,
        inp: &TickInputs,
        slave_frames: &ChainFrames<6>,
        ms: &MasterState,
        mode: Mode,
        out: &mut TickOutputs,
    ) -> Vec3 {
        let ff = self.params.force_feedback;
        if ff.mode == FeedbackMode::Off {
            return Vec3::zeros();
        }
        let ts = self.params.ts;
        let qd_s = self.slave.five_bar().joint_rates(&inp.slave_thetad);
        let j = self.slave.chain().jacobian_from_frames(slave_frames);
        let qd = nalgebra::Vector6::from(qd_s);
        let v_s = j.fixed_rows::<3>(0) * qd;
        let payload = self.payload_model();
        if self.contact.bias_pending() {
            let at_rest = v_s.norm() < REST_SPEED && (j.fixed_rows::<3>(3) * qd).norm() < REST_RATE;
            self.contact.bias_sample(&inp.slave_ft, &slave_frames.tool.r, &payload, at_rest);
            self.passivity.reset();
            return Vec3::zeros();
        }
        let gains = *self.reflection.update(&self.mapping.gp().0, ff.kf, ff.cutoff, ts);
        let alpha = gains.alpha;
        let estimate = self.contact.update(&inp.slave_ft, &slave_frames.tool.r, &v_s, &payload, alpha, ts);
        out.force_estimate = [estimate.filtered.x, estimate.filtered.y, estimate.filtered.z];
        if mode != Mode::Enabled {
            self.passivity.reset();
            out.passivity_energy = 0.0;
            return Vec3::zeros();
        }
        let Some((to_master, gp_inv)) = gains.to_master else { return Vec3::zeros() };
        let f_ref = to_master * estimate.filtered;
        let f_m = match ff.mode {
            // The environment's port sees the unfiltered force: the low-pass's delay is inside
            // the observed channel, so the energy it makes is counted.
            FeedbackMode::Passive => {
                let env = EnvPort { force: to_master * estimate.raw, velocity: gp_inv * v_s };
                self.passivity.update(&f_ref, &env, &ms.v, ts, ff.max_damping)
            }
            _ => f_ref,
        };
        // Beside the channel: its energy account is the channel's alone.
        let f_m = f_m + contact_damping(&f_ref, &ms.v, ff.contact_damping, ff.max_damping);
        out.force_reflected = [f_m.x, f_m.y, f_m.z];
        out.passivity_energy = self.passivity.energy();
        f_m
    }
}
