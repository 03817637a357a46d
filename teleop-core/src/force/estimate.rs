//! The environment's force on the slave's tool from its wrist sensor.
//!
//! The sensor reports, in its frame (the tool frame's axes), the wrench the tool side applies
//! to it plus its bias: `f = R^T (F_e + m (g - a)) + b` for the contact force `F_e`, the
//! payload's mass `m` and the acceleration `a` of its centre of mass (base frame), the tool's
//! orientation `R`. So
//!
//! `F_e = R (f - b) - m g + m a`,
//!
//! with `b` taken at enable from a free tool at rest (`b = f - R^T m g`; the moment's likewise,
//! `c x R^T m g` for the centre of mass `c`), and `a` the tool point's acceleration (the
//! difference of its measured velocity), both through the estimate's low-pass.
//!
//! # Example
//!
//! A 2 kg payload hanging from a level sensor reads -19.62 N in z; once the bias is taken, a
//! table pushing with 5 N reads 5 N.
//!
//! ```
//! use teleop_core::force::{ContactEstimate, PayloadModel};
//! use teleop_core::math::{Rot3, Vec3};
//!
//! let payload = PayloadModel { mass: 2.0, com: Vec3::new(0.0, 0.0, 0.05), gravity: Vec3::new(0.0, 0.0, -9.81) };
//! let level = Rot3::identity();
//! let mut est = ContactEstimate::default();
//! let hanging = [0.3, 0.0, -19.62 + 0.2, 0.0, 0.0, 0.0]; // with a bias of (0.3, 0, 0.2) N
//! est.take_bias(&hanging, &level, &payload);
//! let pressed = [0.3, 0.0, -19.62 + 0.2 + 5.0, 0.0, 0.0, 0.0];
//! let f = est.update(&pressed, &level, &Vec3::zeros(), &payload, 1.0, 1e-3);
//! assert!((f.filtered - Vec3::new(0.0, 0.0, 5.0)).norm() < 1e-12);
//! ```

use crate::math::{Rot3, Vec3};

/// The payload as the controller assumes it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PayloadModel {
    /// Mass, kg.
    pub mass: f64,
    /// Centre of mass in the sensor frame, m.
    pub com: Vec3,
    /// Gravity, base frame, m/s².
    pub gravity: Vec3,
}

impl PayloadModel {
    /// What an unbiased sensor reads with the tool free and at rest at orientation `r`:
    /// the payload's weight and its moment about the sensor's origin, sensor frame.
    pub fn at_rest(&self, r: &Rot3) -> [f64; 6] {
        let f = r.inverse() * (self.gravity * self.mass);
        let m = self.com.cross(&f);
        [f.x, f.y, f.z, m.x, m.y, m.z]
    }
}

/// One update's contact force, base frame, N.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactForce {
    /// From this reading alone (the sensor's own low-pass is its only delay).
    pub raw: Vec3,
    /// Through the estimate's low-pass: what is reflected.
    pub filtered: Vec3,
}

/// The contact force estimate's state: the bias, the low-passes, the last velocity.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct ContactEstimate {
    /// The sensor's bias, sensor frame, N and N·m.
    pub bias: [f64; 6],
    /// The filtered contact force, base frame, N.
    pub force: Vec3,
    /// The filtered acceleration of the tool point, base frame, m/s².
    pub accel: Vec3,
    /// The tool point's velocity at the last update (`None`: no update since a reset).
    pub velocity: Option<Vec3>,
    /// Readings still to average into the bias (0: the bias is taken).
    pub bias_left: u32,
    /// Readings averaged into the bias so far.
    pub bias_count: u32,
}

impl ContactEstimate {
    /// Takes the bias from a reading `reading` of a free tool at rest at orientation `r`.
    pub fn take_bias(&mut self, reading: &[f64; 6], r: &Rot3, payload: &PayloadModel) {
        let rest = payload.at_rest(r);
        self.bias = core::array::from_fn(|i| reading[i] - rest[i]);
    }

    /// Starts taking the bias as the mean of the next `readings` readings of a free tool at
    /// rest ([`ContactEstimate::bias_sample`]).
    pub fn start_bias(&mut self, readings: u32) {
        (self.bias_left, self.bias_count) = (readings, 0);
    }

    /// Whether the bias is still being taken.
    pub fn bias_pending(&self) -> bool {
        self.bias_left > 0
    }

    /// One reading towards the bias, the tool at orientation `r`; `at_rest` false starts the
    /// mean again (a moving tool reads its payload's inertia, not the bias).
    pub fn bias_sample(&mut self, reading: &[f64; 6], r: &Rot3, payload: &PayloadModel, at_rest: bool) {
        if !at_rest {
            self.bias_left += self.bias_count;
            self.bias_count = 0;
            return;
        }
        let rest = payload.at_rest(r);
        self.bias_count += 1;
        let k = f64::from(self.bias_count);
        for i in 0..6 {
            let b = reading[i] - rest[i];
            self.bias[i] = if self.bias_count == 1 { b } else { self.bias[i] + (b - self.bias[i]) / k };
        }
        self.bias_left -= 1;
    }

    /// Restarts the low-passes at the next update (the bias stays).
    pub fn restart(&mut self) {
        self.velocity = None;
    }

    /// The contact force after the reading `reading` at orientation `r`, the tool
    /// point moving with `v` (base frame), with low-pass coefficient `alpha` (`1 - exp(-2 pi
    /// f_c ts)`; 1 filters nothing) and period `ts`.
    pub fn update(
        &mut self,
        reading: &[f64; 6],
        r: &Rot3,
        v: &Vec3,
        payload: &PayloadModel,
        alpha: f64,
        ts: f64,
    ) -> ContactForce {
        let f_sensor = Vec3::new(reading[0] - self.bias[0], reading[1] - self.bias[1], reading[2] - self.bias[2]);
        let first = self.velocity.is_none();
        let a = match self.velocity {
            Some(prev) => (v - prev) / ts,
            None => Vec3::zeros(),
        };
        self.velocity = Some(*v);
        self.accel = if first { a } else { self.accel + (a - self.accel) * alpha };
        let raw = r * f_sensor - payload.gravity * payload.mass + self.accel * payload.mass;
        self.force = if first { raw } else { self.force + (raw - self.force) * alpha };
        ContactForce { raw, filtered: self.force }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bias_is_the_mean_of_readings_at_rest_and_motion_starts_it_again() {
        let payload = PayloadModel { mass: 2.0, com: Vec3::new(0.0, 0.0, 0.05), gravity: Vec3::new(0.0, 0.0, -9.81) };
        let level = Rot3::identity();
        let weight = payload.at_rest(&level);
        let reading = |fz: f64| core::array::from_fn(|i| weight[i] + if i == 2 { fz } else { 0.0 });
        let mut est = ContactEstimate::default();
        est.start_bias(3);
        est.bias_sample(&reading(9.0), &level, &payload, true);
        est.bias_sample(&reading(9.0), &level, &payload, true);
        // Moving: the payload's inertia is in the reading; the mean starts again.
        est.bias_sample(&reading(9.0), &level, &payload, false);
        assert_eq!((est.bias_left, est.bias_count), (3, 0));
        for fz in [0.1, 0.2, 0.6] {
            assert!(est.bias_pending());
            est.bias_sample(&reading(fz), &level, &payload, true);
        }
        assert!(!est.bias_pending());
        assert!((est.bias[2] - 0.3).abs() < 1e-12 && est.bias[0].abs() < 1e-12, "{:?}", est.bias);
    }
}
