//! A passivity observer of the walls (Hannaford & Ryu, 2002): the energy the wall force has
//! put into the stick since the account was opened.
//!
//! The force of tick `k` is held on the stick until tick `k + 1`, so the work it does is
//! exactly `F(k) · (x(k+1) - x(k))` (stick point, master base frame): the observer credits it
//! at the next tick, `E(k+1) = E(k) + F(k) · (x(k+1) - x(k))`. (The rectangle rule
//! `F(k) · v(k) T` agrees at constant speed but misses the hold's work when the stick
//! oscillates near the sample rate, exactly where a non-passive wall goes active.)
//!
//! Sign: `E > 0` is net energy the walls have given the stick (active), `E <= 0` energy they
//! have taken. A continuous spring wall keeps `E = -K1 dr^2 / 2 <= 0` and returns to 0 when the
//! stick leaves; the sampled spring pushed in and out at constant speed `u` to depth `d` ends a
//! cycle at `E = +K1 T u d`, the hold's energy that the device's damping `b` (dissipating
//! `2 b u d` over the cycle) absorbs exactly when `b >= K1 T / 2`; a one-sided wall damping
//! `K2` takes about `K2 u d` back on the way in. The force is the one commanded (before the
//! master's torque limits).

use crate::math::Vec3;

/// The observer's state: the energy so far and the force held since the last tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallEnergy {
    /// Energy the walls have given the stick, J (> 0: active).
    pub energy: f64,
    /// The wall force held since the last tick, master base frame, N.
    pub force: Vec3,
    /// The stick point at the last tick, master base frame, m.
    pub stick: Vec3,
}

impl Default for WallEnergy {
    fn default() -> Self {
        WallEnergy::RESET
    }
}

impl WallEnergy {
    /// An empty account: no energy, no force held.
    pub const RESET: WallEnergy =
        WallEnergy { energy: 0.0, force: Vec3::new(0.0, 0.0, 0.0), stick: Vec3::new(0.0, 0.0, 0.0) };

    /// One tick with the stick at `stick`: credits the work of the force held since the last
    /// tick, then holds `force` (the walls' force of this tick); returns the energy.
    pub fn update(&mut self, stick: &Vec3, force: &Vec3) -> f64 {
        self.energy += self.force.dot(&(stick - self.stick));
        self.force = *force;
        self.stick = *stick;
        self.energy
    }

    /// A tick without a measured stick (a fault): no force is held from now on; the work of
    /// the force held over the last interval cannot be measured and is not credited.
    pub fn release(&mut self) {
        self.force = Vec3::zeros();
    }

    /// Opens a new account at the stick point `stick` (walls replaced, mapping re-anchored).
    pub fn reset(&mut self, stick: &Vec3) {
        *self = WallEnergy { stick: *stick, ..WallEnergy::RESET };
    }
}
