//! A set of up to [`MAX_WALLS`] walls rendered together on the master.
//!
//! The force is the sum of the walls' forces: each penalty wall contributes the paper's law
//! on its master-side surface ([`Wall::render`]); the proxy walls share one proxy
//! ([`super::proxy`]) and contribute `K1 (proxy_m - x_m) + sum_i K2_i V_i n_i`, with `K1` the
//! largest stiffness of the proxy walls the proxy touches, the damping summed over them, and
//! `proxy_m - x_m = G_p^-1 (proxy_s - x_s)` (so `K1` is per metre on the master side as for a
//! penalty wall; an exact master-side distance for `G_p = g I`).
//!
//! A guide (a line, circular path, plane or disc) splits that spring: `K1` across the fixture
//! and its `k1_along` along it (the proxy lags the stick along the fixture only at a speed
//! limit, a segment's end or a disc's rim), with `K2` on the speed away from the fixture.
//! With several guides at once, the first the proxy is on sets the along directions.
//!
//! # The slave-side constraint
//!
//! With [`WallSet::set_slave_constraint`] every wall goes through the proxy, and the output
//! carries the proxy as the slave's target ([`GuidanceOutput::slave`]): the slave is kept
//! in the allowed region (on a guide) while the master feels the spring between the stick and
//! the proxy. The target's velocity is the part of the stick's the walls let through.

use super::law::viscous;
use super::passivity::{passivity_margin, PassivityReport};
use super::proxy::{advance, in_mask, proxy_velocity, settled, ProxyState, ProxyWalls};
use super::spec::WallSpec;
use super::wall::Wall;
use super::WallError;
use crate::mapping::AffineMap;
use crate::math::real::sqrt;
use crate::math::Vec3;

/// Most walls a [`WallSet`] holds.
pub const MAX_WALLS: usize = 8;

/// A proxy this close to a wall (m) counts as touching it.
const TOUCH: f64 = 1e-6;

/// What the walls do to the master this tick.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GuidanceOutput {
    /// Total force on the master stick, master base frame, N.
    pub force: Vec3,
    /// Some wall is in contact.
    pub contact: bool,
    /// Bit `i` set: wall `i` is in contact.
    pub active: u8,
    /// Deepest penetration in the slave's workspace, m (0 without contact).
    pub penetration: f64,
    /// Deepest penetration on the master side, m (0 without contact).
    pub penetration_master: f64,
    /// The wall with the deepest slave-space penetration.
    pub deepest: Option<usize>,
    /// The proxy to pass to the next tick.
    pub proxy: ProxyState,
    /// `G_p` is singular: the proxy walls gave no force this tick.
    pub singular_map: bool,
    /// With the slave-side constraint: where the walls let the slave go.
    pub slave: Option<ConstrainedTarget>,
}

/// The slave's target under the slave-side constraint (slave base frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstrainedTarget {
    /// The proxy, m.
    pub position: Vec3,
    /// Its velocity, m/s.
    pub velocity: Vec3,
    /// The proxy is not the stick's image: a wall holds the slave back.
    pub constrained: bool,
}

impl GuidanceOutput {
    fn free(proxy: ProxyState) -> GuidanceOutput {
        GuidanceOutput {
            force: Vec3::zeros(),
            contact: false,
            active: 0,
            penetration: 0.0,
            penetration_master: 0.0,
            deepest: None,
            proxy,
            singular_map: false,
            slave: None,
        }
    }

    fn add(&mut self, wall: usize, force: &Vec3, depth_master: f64, depth_slave: f64) {
        self.force += force;
        self.contact = true;
        self.active |= 1 << wall;
        if self.deepest.is_none() || depth_slave > self.penetration {
            self.penetration = depth_slave;
            self.deepest = Some(wall);
        }
        self.penetration_master = self.penetration_master.max(depth_master);
    }
}

/// Up to [`MAX_WALLS`] walls and the proxy state of [`WallSet::evaluate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallSet {
    walls: [Option<Wall>; MAX_WALLS],
    proxy: ProxyState,
    /// Bit `i`: wall `i` asked for the proxy itself (a guide always does).
    own_proxy: u8,
    /// The slave-side constraint is on: every wall through the proxy.
    constrain: bool,
    /// The tick period, s (a guide's speed limit, the target's velocity).
    ts: f64,
    /// The proxy walls by kind (kept with `walls`).
    kinds: ProxyWalls,
}

/// The period [`WallSet::new`] assumes until [`WallSet::set_period`], s.
const DEFAULT_TS: f64 = 1e-3;

impl Default for WallSet {
    fn default() -> Self {
        WallSet::new()
    }
}

impl WallSet {
    /// No walls.
    pub const fn new() -> WallSet {
        WallSet {
            walls: [None; MAX_WALLS],
            proxy: ProxyState::RESET,
            own_proxy: 0,
            constrain: false,
            ts: DEFAULT_TS,
            kinds: ProxyWalls { all: 0, areas: 0, obstacles: 0, guides: 0, speed_limit: None },
        }
    }

    /// The walls of `walls` (at most [`MAX_WALLS`]).
    pub fn from_walls(walls: &[Wall]) -> Result<WallSet, WallError> {
        let mut set = WallSet::new();
        for w in walls {
            set.push(*w)?;
        }
        Ok(set)
    }

    /// The walls described by `specs` (at most [`MAX_WALLS`]).
    pub fn from_specs(specs: &[WallSpec]) -> Result<WallSet, WallError> {
        let mut set = WallSet::new();
        for s in specs {
            set.push(s.wall()?)?;
        }
        Ok(set)
    }

    /// Adds a wall; returns its index.
    pub fn push(&mut self, wall: Wall) -> Result<usize, WallError> {
        let i = self.len();
        let slot = self.walls.get_mut(i).ok_or(WallError::TooManyWalls)?;
        *slot = Some(Wall { proxy: wall.proxy || self.constrain, ..wall });
        if wall.proxy {
            self.own_proxy |= 1 << i;
        }
        self.kinds = ProxyWalls::of(&self.walls);
        self.proxy = ProxyState::RESET;
        Ok(i)
    }

    /// Removes every wall (the constraint and the period stay).
    pub fn clear(&mut self) {
        *self = WallSet { constrain: self.constrain, ts: self.ts, ..WallSet::new() };
    }

    /// Turns the slave-side constraint on or off (see the module documentation).
    pub fn set_slave_constraint(&mut self, on: bool) {
        if on == self.constrain {
            return;
        }
        self.constrain = on;
        for (i, w) in self.walls.iter_mut().enumerate() {
            if let Some(w) = w {
                w.proxy = on || self.own_proxy & (1 << i) != 0;
            }
        }
        self.kinds = ProxyWalls::of(&self.walls);
        self.proxy = ProxyState::RESET;
    }

    /// The slave-side constraint is on.
    pub fn slave_constraint(&self) -> bool {
        self.constrain
    }

    /// The tick period `ts` (s, finite and > 0; others are ignored).
    pub fn set_period(&mut self, ts: f64) {
        if ts.is_finite() && ts > 0.0 {
            self.ts = ts;
        }
    }

    /// Number of walls.
    pub fn len(&self) -> usize {
        self.walls.iter().take_while(|w| w.is_some()).count()
    }

    /// No walls at all.
    pub fn is_empty(&self) -> bool {
        self.walls[0].is_none()
    }

    /// Wall `i`.
    pub fn get(&self, i: usize) -> Option<&Wall> {
        self.walls.get(i).and_then(|w| w.as_ref())
    }

    /// The walls in order.
    pub fn iter(&self) -> impl Iterator<Item = &Wall> {
        self.walls.iter().flatten()
    }

    /// The proxy state kept by [`WallSet::evaluate`].
    pub fn proxy_state(&self) -> ProxyState {
        self.proxy
    }

    /// Restores a proxy state (from [`WallSet::proxy_state`]).
    pub fn set_proxy_state(&mut self, proxy: ProxyState) {
        self.proxy = settled(&self.walls, proxy);
    }

    /// Forgets the proxy (after a jump of the map or of the stick that the proxy must not
    /// follow); the next evaluation starts it at the allowed point nearest the stick.
    pub fn reset_proxy(&mut self) {
        self.proxy = ProxyState::RESET;
    }

    /// The force on the master stick at `x_m` moving with `v_m` (master base frame) for the
    /// map `map`, given the previous proxy state. A pure function: the new proxy state is in
    /// the output.
    pub fn render(&self, x_m: &Vec3, v_m: &Vec3, map: &AffineMap, prev: &ProxyState) -> GuidanceOutput {
        let mut out = GuidanceOutput::free(*prev);
        for (i, w) in self.walls.iter().enumerate() {
            let Some(w) = w.as_ref().filter(|w| !w.proxy) else { continue };
            let c = w.render(x_m, v_m, map);
            if c.master.active {
                out.add(i, &c.master.force, c.master.dr, c.depth_slave);
            }
        }
        if self.kinds.all != 0 {
            self.add_proxy_force(&mut out, x_m, v_m, map, prev);
        }
        out
    }

    fn add_proxy_force(&self, out: &mut GuidanceOutput, x_m: &Vec3, v_m: &Vec3, map: &AffineMap, prev: &ProxyState) {
        let x_s = map.to_slave(x_m);
        if !x_s.iter().all(|c| c.is_finite()) {
            // A bad sample must not poison the proxy: keep the previous one, no force.
            return;
        }
        let p = advance(&self.walls, &self.kinds, prev, &x_s, self.ts);
        out.proxy = ProxyState::at(p);
        let d_s = p - x_s;
        let free = d_s.norm_squared() == 0.0;
        // The walls the proxy is on: the largest stiffness and the dampers along the normals
        // of the obstacles and areas among them, the first guide apart.
        let gpt = map.gp.transpose();
        let (mut touched, mut guide) = (0u8, None::<&Wall>);
        let (mut k1, mut damping) = (0.0f64, Vec3::zeros());
        for (i, w) in in_mask(&self.walls, if free { 0 } else { self.kinds.all }) {
            let level = w.violation(&p);
            if level.phi < -TOUCH {
                continue;
            }
            touched |= 1 << i;
            if w.shape.is_guide() {
                guide = guide.or(Some(w));
            } else {
                k1 = k1.max(w.gains.k1);
                damping += damper(&(gpt * -level.grad), v_m, w);
            }
        }
        if self.constrain {
            let v_s = map.velocity_to_slave(v_m);
            let velocity =
                if free { v_s } else { proxy_velocity(&self.walls, &self.kinds, touched, &p, &x_s, &v_s, self.ts) };
            out.slave = Some(ConstrainedTarget { position: p, velocity, constrained: !free });
        }
        if touched == 0 {
            return;
        }
        let Some(gp_inv) = map.gp.try_inverse() else {
            out.singular_map = true;
            return;
        };
        let d_m = gp_inv * d_s;
        let spring = match guide {
            None => d_m * k1,
            Some(g) => {
                let along = g.shape.tangential(&p, &d_s);
                let across = d_s - along;
                damping += damper(&(gpt * across), v_m, g);
                gp_inv * (across * k1.max(g.gains.k1) + along * k1.max(g.guide.k1_along))
            }
        };
        out.force += spring + damping;
        let (depth_m, depth_s) = (sqrt(d_m.norm_squared()), sqrt(d_s.norm_squared()));
        for i in (0..MAX_WALLS).filter(|i| touched & (1 << i) != 0) {
            out.add(i, &Vec3::zeros(), depth_m, depth_s);
        }
    }

    /// [`WallSet::render`] with the proxy state kept in the set.
    ///
    /// # Example
    ///
    /// The slave-side constraint on a 10 mm cylinder: a stick 4 mm beyond the wall feels
    /// `K1` times 4 mm, and the slave's target is the wall point nearest the stick.
    ///
    /// ```
    /// use teleop_core::guidance::{Shape, Side, Wall, WallGains, WallSet};
    /// use teleop_core::mapping::AffineMap;
    /// use teleop_core::math::{Mat3, Vec3};
    ///
    /// let shape = Shape::cylinder(Vec3::zeros(), Vec3::z(), 0.010).unwrap();
    /// let gains = WallGains { k1: 1000.0, k2: 0.0, one_sided_damping: true };
    /// let mut set = WallSet::from_walls(&[Wall::new(shape, Side::Inside, gains, false).unwrap()]).unwrap();
    /// set.set_slave_constraint(true);
    /// let map = AffineMap { x_mr: Vec3::zeros(), x_sr: Vec3::zeros(), gp: Mat3::identity() };
    /// let out = set.evaluate(&Vec3::new(0.014, 0.0, 0.0), &Vec3::zeros(), &map);
    /// assert!((out.force.x + 4.0).abs() < 1e-5);
    /// let slave = out.slave.expect("the constraint gives the slave a target");
    /// assert!(slave.constrained && (slave.position.x - 0.010).abs() < 1e-8);
    /// ```
    pub fn evaluate(&mut self, x_m: &Vec3, v_m: &Vec3, map: &AffineMap) -> GuidanceOutput {
        let out = self.render(x_m, v_m, map, &self.proxy);
        self.proxy = out.proxy;
        out
    }

    /// The passivity bound for the set, conservatively: every penalty wall pressed along the
    /// same direction at once (their `K1` and `|K2|` add), the proxy walls with the largest
    /// proxy `K1` and their `|K2|` added.
    pub fn passivity(&self, ts: f64, b: f64) -> PassivityReport {
        let (mut k1_sum, mut k1_proxy, mut k2) = (0.0f64, 0.0f64, 0.0f64);
        for w in self.iter() {
            if w.proxy {
                k1_proxy = k1_proxy.max(w.k1_max());
            } else {
                k1_sum += w.gains.k1;
            }
            k2 += crate::math::real::abs(w.gains.k2);
        }
        passivity_margin(k1_sum + k1_proxy, k2, ts, b)
    }
}

/// The viscous term of `wall` along the master-side direction `g` (normalised here; none for
/// a zero `g`).
fn damper(g: &Vec3, v_m: &Vec3, wall: &Wall) -> Vec3 {
    let n = g.norm_squared();
    if n.is_nan() || n <= 0.0 {
        return Vec3::zeros();
    }
    viscous(&(g / sqrt(n)), v_m, &wall.gains).1
}
