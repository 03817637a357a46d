//! Shared by the integration tests: the two 6-DOF test chains, a deterministic PRNG and
//! comparison helpers.
#![allow(dead_code)] // each test binary uses a different subset

use plant_fmus::dynamics::{Chain, Wrench};
use teleop_core::kinematics::dh::JointKind;
use teleop_core::Vec3;

/// Reads `plant-fmus/data/<name>`.
pub fn data(name: &str) -> String {
    let path = format!("{}/data/{}", env!("CARGO_MANIFEST_DIR"), name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The master arm of the paper's Table 1 (R R P R R R) with made-up inertias.
pub fn master_arm() -> Chain<6> {
    Chain::from_json(&data("test_master_arm.json")).expect("master arm test data")
}

/// A 6R anthropomorphic arm with a spherical wrist, made-up inertias.
pub fn anthropomorphic() -> Chain<6> {
    Chain::from_json(&data("test_anthropomorphic_6r.json")).expect("6R test data")
}

/// Both 6-DOF test chains, with their names for messages.
pub fn test_chains() -> [(&'static str, Chain<6>); 2] {
    [("master arm", master_arm()), ("6R", anthropomorphic())]
}

/// Runs `check(name, chain, rng)` `count` times on each 6-DOF test chain, the generator seeded
/// with `seed` afresh for each chain.
pub fn for_random_states(seed: u64, count: usize, mut check: impl FnMut(&str, &Chain<6>, &mut Rng)) {
    for (name, chain) in test_chains() {
        let mut rng = Rng::new(seed);
        for _ in 0..count {
            check(name, &chain, &mut rng);
        }
    }
}

/// SplitMix64: small, deterministic, good enough to scatter test states.
pub struct Rng(u64);

impl Rng {
    /// A generator from a seed.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }

    /// Uniform in `[0, 1)`.
    pub fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }

    /// Uniform in `[lo, hi)`.
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }

    /// `N` values uniform in `[-scale, scale)`.
    pub fn symmetric<const N: usize>(&mut self, scale: f64) -> [f64; N] {
        core::array::from_fn(|_| self.uniform(-scale, scale))
    }

    /// A 3-vector uniform in `[-scale, scale)^3`.
    pub fn vec3(&mut self, scale: f64) -> Vec3 {
        Vec3::new(self.uniform(-scale, scale), self.uniform(-scale, scale), self.uniform(-scale, scale))
    }

    /// A wrench of up to `force` N and `moment` N·m per component.
    pub fn wrench(&mut self, force: f64, moment: f64) -> Wrench {
        Wrench { force: self.vec3(force), moment: self.vec3(moment) }
    }

    /// Joint positions: any angle for revolute joints, 0.30–0.55 m for prismatic ones (the
    /// master arm's rod around its 0.425 m home).
    pub fn configuration<const N: usize>(&mut self, chain: &Chain<N>) -> [f64; N] {
        core::array::from_fn(|i| match chain.kinematics().links[i].kind {
            JointKind::Revolute => self.uniform(-core::f64::consts::PI, core::f64::consts::PI),
            JointKind::Prismatic => self.uniform(0.30, 0.55),
        })
    }

    /// Joint rates up to `scale` rad/s (revolute) or `scale / 4` m/s (prismatic).
    pub fn rates<const N: usize>(&mut self, chain: &Chain<N>, scale: f64) -> [f64; N] {
        core::array::from_fn(|i| match chain.kinematics().links[i].kind {
            JointKind::Revolute => self.uniform(-scale, scale),
            JointKind::Prismatic => self.uniform(-scale / 4.0, scale / 4.0),
        })
    }
}

/// Largest `|a_i - b_i|`.
pub fn max_diff<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

/// Largest `|a_i|`.
pub fn max_abs<const N: usize>(a: &[f64; N]) -> f64 {
    a.iter().map(|x| x.abs()).fold(0.0, f64::max)
}

/// `a . b`.
pub fn dot<const N: usize>(a: &[f64; N], b: &[f64; N]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}
