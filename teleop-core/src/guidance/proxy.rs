//! The proxy (god object) of the walls rendered with `proxy = true`.
//!
//! The plain penalty force uses the nearest surface point, which jumps to the far side when
//! the stick passes the middle of a thin obstacle (or a rod's axis): the force flips and
//! pushes the stick *through*. The proxy is a point kept in the allowed region that follows
//! the stick without tunnelling, and the spring acts between the proxy and the stick, so the
//! force always points back to the side the stick came from.
//!
//! It lives in the slave's workspace, where the walls are (sweeps stay straight there: the
//! `G_p` map is affine), and is found in two parts:
//! - Working areas (allowed inside) are convex, so a stick beyond them has exactly one
//!   nearest allowed point and no history is needed: the goal is first put there (by
//!   nearest-point projections, alternating when there are several such walls).
//! - Obstacles (kept out) are where history matters. From its previous position the proxy
//!   sweeps straight toward the goal, stops where the sweep first enters an obstacle, and
//!   slides on the tangent planes of the obstacles it touched (at most three, solved exactly
//!   as a small projection onto their intersection). On a flat face that is exact in one
//!   round; on a curved obstacle the round is repeated from the new position, which
//!   converges to the surface point nearest the goal (for a ball or a rod each round
//!   shrinks the error by about `depth / radius`, so shallow contact converges fastest).
//!
//! Every shape is convex, so a slide on the tangent plane of an obstacle cannot enter it.
//! The proxy is kept [`SKIN`] inside the allowed region so that sliding along a face does
//! not count as hitting it.

use super::law::Side;
use super::wall::Wall;
use crate::math::{Mat3, Vec3};

/// How far inside the allowed region the proxy is kept, m.
pub const SKIN: f64 = 1e-9;
/// Tolerance (m) of the tangent-plane feasibility tests, well below [`SKIN`].
const PLANE_TOL: f64 = 1e-12;
/// Tangent planes met by one sweep before the proxy stops (a vertex is three).
const MAX_PLANES: usize = 3;
/// Passes of the alternating projections onto the working areas.
const SETTLE_PASSES: usize = 3;
/// Sweep-and-slide rounds per tick (curved obstacles converge over the rounds).
const ROUNDS: usize = 4;
/// Gram determinants below this mean (nearly) parallel planes: that combination is skipped.
const MIN_GRAM_DET: f64 = 1e-9;

/// The proxy's state between ticks: its position in the slave's workspace.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ProxyState {
    /// Proxy position, slave base frame, m (meaningful when `valid`).
    pub position: Vec3,
    /// False before the first tick (and after a reset): the proxy then starts at the
    /// allowed point nearest the stick.
    pub valid: bool,
}

impl ProxyState {
    /// No previous proxy.
    pub const RESET: ProxyState = ProxyState { position: Vec3::new(0.0, 0.0, 0.0), valid: false };

    /// A proxy at `position` (slave frame).
    pub fn at(position: Vec3) -> ProxyState {
        ProxyState { position, valid: true }
    }
}

impl Default for ProxyState {
    fn default() -> Self {
        ProxyState::RESET
    }
}

/// A tangent plane `n . (y - q) >= 0`, `n` unit and pointing into the allowed region.
#[derive(Clone, Copy, Debug)]
struct Plane {
    n: Vec3,
    q: Vec3,
}

/// The unit normal into the allowed region of `wall` at the slave-space point `x`.
pub(crate) fn allowed_normal(wall: &Wall, x: &Vec3) -> Vec3 {
    -wall.violation(x).grad
}

/// `None` if `wall` allows `x`, else the nearest surface point moved [`SKIN`] into the
/// allowed region (a guide's nearest point itself: it has no inside to move into), unless
/// that is `x` again (a projection below the last bit of `x`).
fn onto_allowed(wall: &Wall, x: &Vec3) -> Option<Vec3> {
    let l = wall.violation(x);
    if l.phi <= 0.0 {
        return None;
    }
    // The nearest surface point, `x - phi grad` (exact for the SDFs); the shapes are convex,
    // so the normal there is the gradient at `x` (outside a solid, and inside it the nearest
    // face's): one evaluation of the level.
    let mut s = x - l.grad * l.phi;
    if !wall.shape.is_guide() {
        s -= l.grad * SKIN;
    }
    (s != *x).then_some(s)
}

/// Which walls go through the proxy, by kind, and the guides' speed limit: what the tick asks
/// of a set every time, found once when the set changes ([`ProxyWalls::of`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct ProxyWalls {
    /// Bit `i`: wall `i` goes through the proxy.
    pub all: u8,
    /// The working areas among them (allowed inside; the guides too).
    pub areas: u8,
    /// The obstacles (kept out).
    pub obstacles: u8,
    /// The guides among the working areas.
    pub guides: u8,
    /// The smallest speed limit of the guides, m/s (`None`: no limit).
    pub speed_limit: Option<f64>,
}

impl ProxyWalls {
    /// The proxy walls of `walls`.
    pub fn of(walls: &[Option<Wall>]) -> ProxyWalls {
        ProxyWalls {
            all: proxy_mask(walls, |_| true),
            areas: proxy_mask(walls, |w| w.side == Side::Inside),
            obstacles: proxy_mask(walls, |w| w.side == Side::Outside),
            guides: proxy_mask(walls, |w| w.shape.is_guide()),
            speed_limit: speed_limit(walls),
        }
    }
}

/// The smallest speed limit of the guides among the proxy walls, m/s (`None`: no limit).
fn speed_limit(walls: &[Option<Wall>]) -> Option<f64> {
    proxy_walls(walls)
        .map(|(_, w)| w.guide.speed_limit)
        .filter(|&v| v > 0.0)
        .fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.min(v))))
}

/// `d` shortened to at most `max` long.
pub(crate) fn clamp_length(d: Vec3, max: f64) -> Vec3 {
    let n = crate::math::real::sqrt(d.norm_squared());
    if n > max {
        d * (max / n)
    } else {
        d
    }
}

/// Puts `p` on the allowed side of the proxy walls in `mask` (bit `i`: wall `i`) by
/// nearest-point projections, cycling through them until every one allows the point (at most
/// [`SETTLE_PASSES`] rounds).
fn settle(walls: &[Option<Wall>], kinds: &ProxyWalls, mask: u8, mut p: Vec3) -> Vec3 {
    let n = mask.count_ones().max(1);
    // Walls in a row that found the point allowed (the one just projected onto counts: its
    // projection is allowed by it).
    let mut allowed = 0;
    for _ in 0..SETTLE_PASSES {
        // The guides first: a solid's projection then mostly keeps the point on them (a
        // cylinder's radial one on a plane across its axis), one projection fewer.
        for (_, w) in in_mask(walls, mask & kinds.guides).chain(in_mask(walls, mask & !kinds.guides)) {
            match onto_allowed(w, &p) {
                Some(next) => (p, allowed) = (next, 1),
                None => allowed += 1,
            }
            if allowed >= n {
                return p;
            }
        }
    }
    p
}

/// The walls of `mask` (bit `i`: wall `i`) with their index, by the mask's bits: the set's
/// other slots are not visited.
pub(crate) fn in_mask(walls: &[Option<Wall>], mask: u8) -> impl Iterator<Item = (usize, &Wall)> {
    let mut bits = mask;
    core::iter::from_fn(move || {
        while bits != 0 {
            let i = bits.trailing_zeros() as usize;
            bits &= bits - 1;
            if let Some(w) = walls.get(i).and_then(Option::as_ref) {
                return Some((i, w));
            }
        }
        None
    })
}

/// The proxy walls (bit `i`: wall `i`) for which `keep` holds.
fn proxy_mask(walls: &[Option<Wall>], keep: impl Fn(&Wall) -> bool) -> u8 {
    proxy_walls(walls).filter(|(_, w)| keep(w)).fold(0, |m, (i, _)| m | 1 << i)
}

/// The walls rendered through the proxy, with their index in the set.
pub(crate) fn proxy_walls(walls: &[Option<Wall>]) -> impl Iterator<Item = (usize, &Wall)> {
    walls.iter().enumerate().filter_map(|(i, w)| w.as_ref().filter(|w| w.proxy).map(|w| (i, w)))
}

/// The first parameter `s` in `[0, 1]` at which the sweep `p + s d` enters the solid of the
/// obstacle `wall`, if it does.
fn first_entry(wall: &Wall, p: &Vec3, d: &Vec3) -> Option<f64> {
    let i = wall.shape.line_interval(p, d);
    if i.is_empty() || i.hi <= 0.0 || i.lo >= 1.0 {
        None
    } else {
        Some(i.lo.max(0.0))
    }
}

/// The point of `{ y : n_i . (y - q_i) >= 0 for all planes }` nearest `goal` (`fallback` if
/// no combination of planes can be solved). Up to three planes: every subset is tried as the
/// active set and the feasible candidate nearest the goal wins, which is the exact
/// projection onto the convex intersection.
fn nearest_on_planes(goal: &Vec3, planes: &[Plane], fallback: &Vec3) -> Vec3 {
    if planes.is_empty() {
        return *goal;
    }
    let mut best: Option<(f64, Vec3)> = None;
    for mask in 0u8..(1 << planes.len()) {
        let Some(y) = project_on_subset(goal, planes, mask) else { continue };
        if planes.iter().any(|pl| pl.n.dot(&(y - pl.q)) < -PLANE_TOL) {
            continue;
        }
        let d2 = (y - goal).norm_squared();
        if best.is_none_or(|(b, _)| d2 < b) {
            best = Some((d2, y));
        }
    }
    best.map_or(*fallback, |(_, y)| y)
}

/// The projection of `goal` onto the intersection of the planes selected by `mask` (as
/// equalities): `y = goal + sum lambda_j n_j` with the Gram system `G lambda = r`, padded
/// with the identity for the unselected slots.
fn project_on_subset(goal: &Vec3, planes: &[Plane], mask: u8) -> Option<Vec3> {
    let on = |j: usize| j < planes.len() && mask & (1 << j) != 0;
    let mut g = Mat3::identity();
    let mut r = Vec3::zeros();
    for j in (0..3).filter(|&j| on(j)) {
        r[j] = planes[j].n.dot(&(planes[j].q - goal));
        for k in (0..3).filter(|&k| on(k)) {
            g[(j, k)] = planes[j].n.dot(&planes[k].n);
        }
    }
    if crate::math::real::abs(g.determinant()) < MIN_GRAM_DET {
        return None;
    }
    let lambda = g.try_inverse()? * r;
    let mut y = *goal;
    for j in (0..3).filter(|&j| on(j)) {
        y += planes[j].n * lambda[j];
    }
    Some(y)
}

/// One sweep-and-slide round among the obstacles `obstacles` (bit `i`: wall `i`, kept-out
/// proxy walls) from `p` toward `goal`.
fn sweep(walls: &[Option<Wall>], obstacles: u8, mut p: Vec3, goal: &Vec3) -> Vec3 {
    let mut planes = [Plane { n: Vec3::zeros(), q: Vec3::zeros() }; MAX_PLANES];
    let mut touched = 0u8;
    // Each round that does not reach its target adds the plane of the obstacle it hit.
    for n_planes in 0..=MAX_PLANES {
        let target = nearest_on_planes(goal, &planes[..n_planes], &p);
        let d = target - p;
        if d.norm_squared() == 0.0 {
            break;
        }
        let mut hit: Option<(f64, usize)> = None;
        for (i, w) in in_mask(walls, obstacles & !touched) {
            if let Some(s) = first_entry(w, &p, &d) {
                if hit.is_none_or(|(best, _)| s < best) {
                    hit = Some((s, i));
                }
            }
        }
        let Some((s, i)) = hit else { return target };
        let Some(wall) = walls[i].as_ref() else { break };
        let h = p + d * s;
        let n = allowed_normal(wall, &h);
        p = h + n * SKIN;
        touched |= 1 << i;
        let Some(slot) = planes.get_mut(n_planes) else { break };
        *slot = Plane { n, q: p };
    }
    p
}

/// The proxy for this tick: from the previous state toward the stick's slave-space position
/// `goal`, through the allowed region of the proxy walls of `walls`, at most a guide's speed
/// limit times `dt` from the previous proxy.
pub(crate) fn advance(walls: &[Option<Wall>], kinds: &ProxyWalls, prev: &ProxyState, goal: &Vec3, dt: f64) -> Vec3 {
    let areas = kinds.areas;
    let mut goal = settle(walls, kinds, areas, *goal);
    if let (true, Some(v)) = (prev.valid, kinds.speed_limit) {
        let step = goal - prev.position;
        let limited = clamp_length(step, v * dt);
        if limited != step {
            // Along the guide: back onto it where a chord leaves it (a circular path).
            goal = settle(walls, kinds, areas, prev.position + limited);
        }
    }
    if kinds.obstacles == 0 {
        // No obstacle: nothing to sweep through, the goal is the proxy.
        return goal;
    }
    // A proxy kept from the last tick is allowed (a restored one was settled when it was set,
    // [`settled`]); a fresh one starts at the goal's nearest allowed point.
    let mut p = if prev.valid { prev.position } else { settle(walls, kinds, kinds.all, goal) };
    for _ in 0..ROUNDS {
        let swept = sweep(walls, kinds.obstacles, p, &goal);
        if swept == goal {
            // The way to the goal enters no obstacle: it is allowed, and the proxy.
            return goal;
        }
        let next = settle(walls, kinds, kinds.all, swept);
        let moved = (next - p).norm_squared();
        p = next;
        if moved == 0.0 {
            break;
        }
    }
    p
}

/// A proxy state put on the allowed side of the proxy walls (for a state restored from
/// outside: a snapshot, walls set again).
pub(crate) fn settled(walls: &[Option<Wall>], state: ProxyState) -> ProxyState {
    match state.valid {
        true => {
            let kinds = ProxyWalls::of(walls);
            ProxyState::at(settle(walls, &kinds, kinds.all, state.position))
        }
        false => state,
    }
}

/// The velocity of a proxy at `p` for a stick image at `x` moving with `v` (slave frame):
/// the nearest-point map's derivative along `v`, `(P(x + v dt) - p) / dt` with `P` the
/// nearest point allowed by the walls in `touched` (those the proxy is on: the others do not
/// bind within a tick; on a surface or a guide the tangential part, scaled by the curvature as
/// the proxy slides; all of `v` in free space), at most a guide's speed limit.
pub(crate) fn proxy_velocity(
    walls: &[Option<Wall>],
    kinds: &ProxyWalls,
    touched: u8,
    p: &Vec3,
    x: &Vec3,
    v: &Vec3,
    dt: f64,
) -> Vec3 {
    let moved = (settle(walls, kinds, touched, x + v * dt) - p) / dt;
    match kinds.speed_limit {
        Some(limit) => clamp_length(moved, limit),
        None => moved,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plane(n: Vec3, q: Vec3) -> Plane {
        Plane { n: n.normalize(), q }
    }

    #[test]
    fn nearest_point_of_a_wedge_is_its_edge_or_a_face() {
        // Allowed: x >= 0 and y >= 0. A goal in the opposite quadrant projects onto the edge,
        // one beyond only x = 0 onto that face.
        let planes = [plane(Vec3::x(), Vec3::zeros()), plane(Vec3::y(), Vec3::zeros())];
        let y = nearest_on_planes(&Vec3::new(-1.0, -2.0, 3.0), &planes, &Vec3::zeros());
        assert!((y - Vec3::new(0.0, 0.0, 3.0)).norm() < 1e-15);
        let y = nearest_on_planes(&Vec3::new(-1.0, 2.0, 3.0), &planes, &Vec3::zeros());
        assert!((y - Vec3::new(0.0, 2.0, 3.0)).norm() < 1e-15);
        // An oblique pair: the answer satisfies both and is no farther than any sampled
        // feasible point.
        let planes = [plane(Vec3::new(1.0, 1.0, 0.0), Vec3::zeros()), plane(Vec3::y(), Vec3::zeros())];
        let goal = Vec3::new(-0.3, -1.0, 0.2);
        let y = nearest_on_planes(&goal, &planes, &Vec3::zeros());
        for pl in &planes {
            assert!(pl.n.dot(&(y - pl.q)) > -1e-12);
        }
        for k in 0..200 {
            let t = k as f64 * 0.05;
            let cand = Vec3::new(t - 5.0, 0.01 * k as f64, 0.2);
            if planes.iter().all(|pl| pl.n.dot(&(cand - pl.q)) >= 0.0) {
                assert!((cand - goal).norm() >= (y - goal).norm() - 1e-12);
            }
        }
    }
}
