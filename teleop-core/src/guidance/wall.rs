//! One virtual wall: a shape in the slave's workspace, its allowed side and gains, and its
//! rendering on the master through the inverse of the `G_p` map.
//!
//! With `x_s = x_sr + G_p (x_m - x_mr)` the master-side surface is
//! `phi_m(x_m) = phi_s(x_s(x_m))`, whose gradient is, by the chain rule,
//! `grad_m phi_m = G_p^T grad_s phi_s`. The paper's law is applied to `phi_m` with the master's
//! velocity, so `dr = phi / |G_p^T grad_s phi|` is the first-order master-side distance to the
//! wall (exact for a plane; `dr_s / g` for `G_p = g I`), and `K1` is in N per metre of
//! master-side penetration. The slave-side distance `phi_s` (exact: the shapes are SDFs) is
//! reported alongside.

use super::law::{wall_force, Side, WallForce, WallGains};
use super::passivity::{passivity_margin, PassivityReport};
use super::shape::{Level, Shape};
use super::WallError;
use crate::mapping::AffineMap;
use crate::math::Vec3;

/// A virtual wall, specified in the slave's workspace (slave base frame, m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall {
    /// The surface and its solid.
    pub shape: Shape,
    /// Which side of the surface the stick may be on.
    pub side: Side,
    /// `K1`, `K2` and the damping option, master-side.
    pub gains: WallGains,
    /// Render through the proxy (god object) instead of the plain penalty force (always, for
    /// a guide).
    pub proxy: bool,
    /// A guide's stiffness along it and speed limit (unused by the solids).
    pub guide: GuideGains,
}

/// What a guidance fixture adds to `K1` (across it) and `K2`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuideGains {
    /// Stiffness along the fixture, N/m: it acts where the proxy lags the stick along the
    /// fixture (the speed limit, a segment's ends, a disc's rim).
    pub k1_along: f64,
    /// Largest speed of the proxy along the fixture, m/s (0: none).
    pub speed_limit: f64,
}

impl GuideGains {
    /// Free along the fixture, no speed limit.
    pub const FREE: GuideGains = GuideGains { k1_along: 0.0, speed_limit: 0.0 };
}

/// One wall's contact as rendered on the master.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallContact {
    /// The paper's law applied to `phi_m`: force (master frame, N), master-side `dr`,
    /// master-frame normal, `V` from the master's velocity.
    pub master: WallForce,
    /// Signed slave-space distance beyond the wall, m (> 0 in contact).
    pub depth_slave: f64,
}

impl Wall {
    /// A wall; the gains must be finite and non-negative (a negative `K1` or `K2` would push
    /// the stick through the wall, or feed it energy).
    ///
    /// A guide (shape codes 6 to 9) attracts: its side must be `Inside` (on the set), and it is
    /// always rendered through the proxy.
    pub fn new(shape: Shape, side: Side, gains: WallGains, proxy: bool) -> Result<Wall, WallError> {
        if !(non_negative(gains.k1) && non_negative(gains.k2)) {
            return Err(WallError::BadGain);
        }
        let guide = shape.is_guide();
        if guide && side == Side::Outside {
            return Err(WallError::GuideKeptOut);
        }
        Ok(Wall { shape, side, gains, proxy: proxy || guide, guide: GuideGains::FREE })
    }

    /// The wall with a guide's along-stiffness and speed limit (each finite and >= 0).
    pub fn with_guide(mut self, guide: GuideGains) -> Result<Wall, WallError> {
        if !(non_negative(guide.k1_along) && non_negative(guide.speed_limit)) {
            return Err(WallError::BadGain);
        }
        self.guide = guide;
        Ok(self)
    }

    /// The largest stiffness the wall renders, N/m (a guide's across or along).
    pub fn k1_max(&self) -> f64 {
        self.gains.k1.max(self.guide.k1_along)
    }

    /// The signed distance beyond the wall at a slave-space point (positive in the forbidden
    /// region) and its gradient (unit, pointing away from the allowed region).
    pub fn violation(&self, x_s: &Vec3) -> Level {
        let l = self.shape.level(x_s);
        let s = self.side.sign();
        Level { phi: s * l.phi, grad: l.grad * s }
    }

    /// True when a slave-space point is on the allowed side (or on the wall).
    pub fn allows(&self, x_s: &Vec3) -> bool {
        self.violation(x_s).phi <= 0.0
    }

    /// The paper's force in the slave's workspace, for a stick at `x_s` moving with `v_s`.
    pub fn force_in_slave_space(&self, x_s: &Vec3, v_s: &Vec3) -> WallForce {
        let l = self.shape.level(x_s);
        wall_force(l.phi, &l.grad, self.side, v_s, &self.gains)
    }

    /// The master-side surface at a master point: `phi_m(x_m) = phi_s(map(x_m))` and
    /// `grad_m phi_m = G_p^T grad_s phi_s` (the shape's level, not yet signed by the side).
    pub fn master_level(&self, x_m: &Vec3, map: &AffineMap) -> Level {
        let l = self.shape.level(&map.to_slave(x_m));
        Level { phi: l.phi, grad: map.gp.transpose() * l.grad }
    }

    /// The penalty force on the master stick at `x_m` (master base frame) moving with `v_m`,
    /// for the map `map`. A `G_p` that annihilates the gradient gives no force.
    pub fn render(&self, x_m: &Vec3, v_m: &Vec3, map: &AffineMap) -> WallContact {
        let l = self.master_level(x_m, map);
        WallContact {
            master: wall_force(l.phi, &l.grad, self.side, v_m, &self.gains),
            depth_slave: self.side.sign() * l.phi,
        }
    }

    /// The sampled-wall passivity bound for this wall's gains.
    pub fn passivity(&self, ts: f64, b: f64) -> PassivityReport {
        passivity_margin(self.k1_max(), self.gains.k2, ts, b)
    }
}

fn non_negative(k: f64) -> bool {
    k.is_finite() && k >= 0.0
}
