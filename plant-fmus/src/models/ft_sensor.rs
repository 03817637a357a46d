//! The wrist force/torque sensor of the Chula III, as a real one reports: the wrench the tool
//! side applies to the sensor (the payload's weight and inertia with the contact), in the
//! sensor's frame, through a first-order low-pass, with a bias, white noise, saturation at its
//! range and quantization to its resolution.
//!
//! The sensor frame has the tool frame's axes; its origin is behind the tool point, which sits
//! at `tip` in it. The default numbers (`ft_sensor` in `chula3_dynamics.json`) are those of a
//! common small 6-axis sensor, the ATI Mini45 with calibration SI-145-5 (range ±145 N in x and
//! y, ±290 N in z taken as ±145 N on every axis, ±5 N·m; resolution 1/16 N and 1/752 N·m with
//! a 16-bit acquisition); noise, bandwidth, bias and mounting are assumptions.

use serde::Deserialize;
use teleop_core::math::real::{cos, exp, ln, sqrt};

/// A sensor's data (`ft_sensor` of `chula3_dynamics.json`).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FtSensorData {
    /// Where the numbers come from.
    #[serde(default)]
    pub notes: serde::de::IgnoredAny,
    /// Largest reading of each force (N) and moment (N·m) axis: `[force, moment]`.
    pub range: [f64; 2],
    /// One count of the force (N) and moment (N·m) readings.
    pub resolution: [f64; 2],
    /// Standard deviation of the white noise on each force (N) and moment (N·m) reading.
    pub noise: [f64; 2],
    /// Cut-off of the first-order low-pass, Hz.
    pub bandwidth: f64,
    /// Offsets of the unloaded sensor, `[Fx, Fy, Fz]` N then `[Mx, My, Mz]` N·m.
    pub bias: [f64; 6],
    /// The tool point in the sensor frame, m.
    pub tip: [f64; 3],
}

/// What the sensor reports at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FtReading {
    /// `[Fx, Fy, Fz, Mx, My, Mz]`, sensor frame, N and N·m.
    pub wrench: [f64; 6],
    /// Some axis is at its range (the reading is clipped).
    pub saturated: bool,
}

/// The sensor's state: its filter and its noise generator.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FtSensor {
    data: FtSensorData,
    /// The filter's output; `None` before the first sample (it then starts at the input).
    filtered: Option<[f64; 6]>,
    /// The noise generator's state (splitmix64).
    rng: u64,
}

impl FtSensor {
    /// A sensor of `data` whose noise is the sequence of `seed`.
    pub fn new(data: FtSensorData, seed: u64) -> FtSensor {
        FtSensor { data, filtered: None, rng: seed }
    }

    /// The data in force.
    pub fn data(&self) -> &FtSensorData {
        &self.data
    }

    /// The filter's output and the generator's state (for saving the FMU state).
    pub fn state(&self) -> (Option<[f64; 6]>, u64) {
        (self.filtered, self.rng)
    }

    /// Restores [`FtSensor::state`].
    pub fn set_state(&mut self, filtered: Option<[f64; 6]>, rng: u64) {
        (self.filtered, self.rng) = (filtered, rng);
    }

    fn next_u64(&mut self) -> u64 {
        self.rng = self.rng.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.rng;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// A standard normal sample (Box–Muller on two uniforms in (0, 1]).
    fn gauss(&mut self) -> f64 {
        let uniform = |bits: u64| ((bits >> 11) as f64 + 1.0) / (1u64 << 53) as f64;
        let (u1, u2) = (uniform(self.next_u64()), uniform(self.next_u64()));
        sqrt(-2.0 * ln(u1)) * cos(core::f64::consts::TAU * u2)
    }

    /// The reading after `h` seconds of the true wrench `truth` (sensor frame, held over the
    /// step): the filter advanced exactly for a held input, then bias, noise, range and counts.
    pub fn sample(&mut self, truth: &[f64; 6], h: f64) -> FtReading {
        let d = self.data;
        let y = match self.filtered {
            None => *truth,
            Some(prev) => {
                let a = 1.0 - exp(-core::f64::consts::TAU * d.bandwidth * h.max(0.0));
                core::array::from_fn(|i| prev[i] + a * (truth[i] - prev[i]))
            }
        };
        self.filtered = Some(y);
        let mut saturated = false;
        let wrench = core::array::from_fn(|i| {
            let j = i / 3;
            let v = y[i] + d.bias[i] + d.noise[j] * self.gauss();
            let clipped = v.clamp(-d.range[j], d.range[j]);
            saturated |= clipped != v;
            (clipped / d.resolution[j]).round() * d.resolution[j]
        });
        FtReading { wrench, saturated }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quiet() -> FtSensorData {
        FtSensorData {
            notes: serde::de::IgnoredAny,
            range: [100.0, 5.0],
            resolution: [1e-9, 1e-9],
            noise: [0.0, 0.0],
            bandwidth: 100.0,
            bias: [0.0; 6],
            tip: [0.0, 0.0, 0.05],
        }
    }

    #[test]
    fn the_filter_is_first_order_with_its_cutoff() {
        let mut s = FtSensor::new(quiet(), 1);
        s.sample(&[0.0; 6], 1e-3);
        // A step of 10 N: after one time constant 1 - 1/e of it, sampled in steps of 0.1 ms.
        let tau = 1.0 / (core::f64::consts::TAU * 100.0);
        let mut t = 0.0;
        let mut r = s.sample(&[10.0, 0.0, 0.0, 0.0, 0.0, 0.0], 0.0);
        while t < tau - 1e-12 {
            r = s.sample(&[10.0, 0.0, 0.0, 0.0, 0.0, 0.0], tau / 20.0);
            t += tau / 20.0;
        }
        assert!((r.wrench[0] - 10.0 * (1.0 - (-1.0f64).exp())).abs() < 1e-6, "{}", r.wrench[0]);
    }

    #[test]
    fn noise_has_its_standard_deviation_and_bias_its_mean() {
        let data = FtSensorData { noise: [0.05, 0.001], bias: [0.5, 0.0, 0.0, 0.0, 0.0, 0.01], ..quiet() };
        let mut s = FtSensor::new(data, 7);
        let n = 20_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for _ in 0..n {
            let f = s.sample(&[1.0, 0.0, 0.0, 0.0, 0.0, 0.0], 1e-3).wrench[0];
            sum += f;
            sq += f * f;
        }
        let mean = sum / n as f64;
        let sd = (sq / n as f64 - mean * mean).sqrt();
        assert!((mean - 1.5).abs() < 0.003, "mean {mean}");
        assert!((sd - 0.05).abs() < 0.002, "sd {sd}");
    }

    #[test]
    fn readings_are_whole_counts_and_clip_at_the_range() {
        let data = FtSensorData { resolution: [0.0625, 1.0 / 752.0], ..quiet() };
        let mut s = FtSensor::new(data, 3);
        let r = s.sample(&[1.03, -250.0, 0.0, 0.002, 0.0, 0.0], 1e-3);
        assert_eq!(r.wrench[0], 1.0);
        assert_eq!(r.wrench[1], -100.0);
        assert!(r.saturated);
        assert!((r.wrench[3] - 2.0 / 752.0).abs() < 1e-15);
    }
}
