//! Shared by the integration tests: a deterministic PRNG (no external crate, same numbers on
//! every machine), and the tick's inputs with both arms at home.
#![allow(dead_code)]

use teleop_core::kinematics::{Chula3, MasterArm};
use teleop_core::params::defaults;
use teleop_core::TickInputs;

/// Both shipped arms at home and at rest, teleoperation `enable`d or not.
pub fn home_inputs(enable: bool) -> TickInputs {
    let master = MasterArm::new(defaults::master_arm());
    let slave = Chula3::new(defaults::chula3());
    let qs = slave.home_joints().expect("the shipped home is reachable").q;
    TickInputs {
        master_q: master.params.home,
        slave_theta: slave.five_bar().actuators_from_joints(&qs),
        enable,
        ..Default::default()
    }
}

/// SplitMix64.
pub struct Rng(u64);

impl Rng {
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        let u = (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }

    pub fn within(&mut self, lo: &[f64; 6], hi: &[f64; 6]) -> [f64; 6] {
        let mut q = [0.0; 6];
        for i in 0..6 {
            q[i] = self.uniform(lo[i], hi[i]);
        }
        q
    }
}
