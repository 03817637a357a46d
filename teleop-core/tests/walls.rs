//! Virtual walls (paper §5): forces against geometry written here independently, gradients
//! against finite differences, the master-side rendering through `G_p`, the proxy against
//! pop-through and against brute-force nearest points, the sampled-wall passivity bound, and
//! the shipped wall files.

mod common;

use common::Rng;
use teleop_core::guidance::{
    max_passive_k1, passivity_margin, proxy::SKIN, ProxyState, Shape, ShapeKind, Side, Wall, WallError, WallGains,
    WallSet, WallSetSpec, WallSpec,
};
use teleop_core::mapping::AffineMap;
use teleop_core::{Mat3, Rot3, Vec3};

const GAINS: WallGains = WallGains { k1: 1500.0, k2: 3.0, one_sided_damping: true };
const TWO_SIDED: WallGains = WallGains { k1: 800.0, k2: 2.0, one_sided_damping: false };
const HOME_S: [f64; 3] = [0.357, 0.0, 0.182];
const HOME_M: [f64; 3] = [0.425, 0.010, 0.0];

fn identity_map() -> AffineMap {
    AffineMap { x_mr: Vec3::zeros(), x_sr: Vec3::zeros(), gp: Mat3::identity() }
}

fn home_map(gp: Mat3) -> AffineMap {
    AffineMap { x_mr: Vec3::from(HOME_M), x_sr: Vec3::from(HOME_S), gp }
}

fn vec_in(rng: &mut Rng, lo: f64, hi: f64) -> Vec3 {
    Vec3::new(rng.uniform(lo, hi), rng.uniform(lo, hi), rng.uniform(lo, hi))
}

fn unit_in(rng: &mut Rng) -> Vec3 {
    loop {
        let v = vec_in(rng, -1.0, 1.0);
        if v.norm() > 0.2 && v.norm() < 1.0 {
            return v.normalize();
        }
    }
}

fn wall(shape: Shape, side: Side, gains: WallGains, proxy: bool) -> Wall {
    Wall::new(shape, side, gains, proxy).unwrap()
}

/// The paper's law from a penetration `dr` and inward unit normal `n` found by geometry.
fn expected_force(dr: f64, n: &Vec3, v: &Vec3, g: &WallGains) -> Vec3 {
    let mut speed_in = -v.dot(n);
    if g.one_sided_damping {
        speed_in = speed_in.max(0.0);
    }
    n * (g.k1 * dr + g.k2 * speed_in)
}

/// Compares a wall's force with the geometric reference at random points around `centre`:
/// `reference(x)` is `Some((dr, n))` beyond the wall and `None` in the allowed region.
/// Returns how many points were beyond the wall and how many inside.
fn check_against_geometry(
    w: &Wall,
    centre: &Vec3,
    spread: f64,
    reference: impl Fn(&Vec3) -> Option<(f64, Vec3)>,
) -> (usize, usize) {
    let mut rng = Rng::new(7);
    let set = WallSet::from_walls(&[*w]).unwrap();
    let (mut beyond, mut inside) = (0, 0);
    for _ in 0..2000 {
        let x = centre + vec_in(&mut rng, -spread, spread);
        let v = vec_in(&mut rng, -0.3, 0.3);
        let f = w.force_in_slave_space(&x, &v);
        let out = set.render(&x, &v, &identity_map(), &ProxyState::RESET);
        match reference(&x) {
            Some((dr, n)) => {
                beyond += 1;
                let e = expected_force(dr, &n, &v, &w.gains);
                assert!((f.force - e).norm() < 1e-9 * (1.0 + e.norm()), "x {x:?}: {f:?} vs {e:?}");
                assert!((f.dr - dr).abs() < 1e-12 && (f.normal - n).norm() < 1e-9, "{f:?} vs {dr} {n:?}");
                assert!((out.force - e).norm() < 1e-9 * (1.0 + e.norm()) && out.contact);
                assert!((out.penetration - dr).abs() < 1e-12);
            }
            None => {
                inside += 1;
                assert_eq!(f.force, Vec3::zeros(), "force in the allowed region at {x:?}");
                assert!(!f.active && !out.contact && out.force == Vec3::zeros());
            }
        }
    }
    (beyond, inside)
}

#[test]
fn tilted_cylinder_force_matches_geometry() {
    let c = Vec3::new(0.36, -0.01, 0.17);
    let a = Vec3::new(0.3, -0.2, 1.0).normalize();
    let r = 0.01;
    let w = wall(Shape::cylinder(c, a * 3.0, r).unwrap(), Side::Inside, GAINS, false);
    let (beyond, inside) = check_against_geometry(&w, &c, 0.02, |x| {
        // Distance to the axis from the cross product, the normal toward the axis.
        let d = x - c;
        let rho = d.cross(&a).norm();
        (rho > r).then(|| (rho - r, -(a.cross(&d.cross(&a))) / rho))
    });
    assert!(beyond > 500 && inside > 100);
}

#[test]
fn circular_area_force_matches_the_papers_reading() {
    // Inside the cylinder over the circle of 40 mm diameter, above the floor z = 0.160 m.
    let c = Vec3::new(0.357, 0.0, 0.160);
    let r = 0.02;
    let w = wall(Shape::circular_area(c, Vec3::z(), r).unwrap(), Side::Inside, TWO_SIDED, false);
    let (beyond, inside) = check_against_geometry(&w, &c, 0.04, |x| {
        let radial = Vec3::new(x.x - c.x, x.y - c.y, 0.0);
        let rho = radial.norm();
        let below = c.z - x.z;
        match (rho > r, below > 0.0) {
            (false, false) => None,
            (true, false) => Some((rho - r, -radial / rho)),
            (false, true) => Some((below, Vec3::z())),
            (true, true) => {
                let rim = Vec3::new(c.x, c.y, c.z) + radial * (r / rho);
                let dist = (rim - x).norm();
                Some((dist, (rim - x) / dist))
            }
        }
    });
    assert!(beyond > 500 && inside > 100);
}

#[test]
fn oriented_box_sphere_and_half_space_forces_match_geometry() {
    let c = Vec3::new(0.3, 0.05, 0.2);
    let rotvec = Vec3::new(0.4, -0.3, 0.7);
    let half = Vec3::new(0.01, 0.02, 0.005);
    let w = wall(Shape::cuboid(c, half, rotvec).unwrap(), Side::Inside, GAINS, false);
    let rot = Rot3::new(rotvec);
    let (beyond, inside) = check_against_geometry(&w, &c, 0.03, |x| {
        let l = rot.inverse() * (x - c);
        let clamped = Vec3::new(l.x.clamp(-half.x, half.x), l.y.clamp(-half.y, half.y), l.z.clamp(-half.z, half.z));
        let nearest = c + rot * clamped;
        let dist = (nearest - x).norm();
        (dist > 1e-12).then(|| (dist, (nearest - x) / dist))
    });
    assert!(beyond > 500 && inside > 50);

    // A ball to keep out of: beyond the wall means inside the ball.
    let r = 0.015;
    let w = wall(Shape::sphere(c, r).unwrap(), Side::Outside, TWO_SIDED, false);
    let (beyond, inside) = check_against_geometry(&w, &c, 0.02, |x| {
        let d = (x - c).norm();
        (d < r).then(|| (r - d, (x - c) / d))
    });
    // The ball fills 4/3 pi 15^3 / 40^3 = 22 % of the sampled cube.
    assert!(beyond > 300 && inside > 1000);

    // A floor: the solid below the tilted plane is kept out.
    let n = Vec3::new(0.1, 0.2, 1.0).normalize();
    let w = wall(Shape::half_space(c, n * 0.5).unwrap(), Side::Outside, GAINS, false);
    let (beyond, inside) = check_against_geometry(&w, &c, 0.02, |x| {
        let h = n.dot(&(x - c));
        (h < 0.0).then(|| (-h, n))
    });
    assert!(beyond > 500 && inside > 500);
}

#[test]
fn force_is_zero_on_the_wall_and_grows_linearly_from_it() {
    // Approach a sphere's surface from outside (keep-in) along a random direction, at rest.
    let c = Vec3::new(0.35, 0.0, 0.2);
    let r = 0.02;
    let w = wall(Shape::sphere(c, r).unwrap(), Side::Inside, GAINS, false);
    let mut rng = Rng::new(3);
    for _ in 0..50 {
        let u = unit_in(&mut rng);
        let on = w.force_in_slave_space(&(c + u * r), &Vec3::zeros());
        assert!(on.force.norm() <= GAINS.k1 * 1e-15, "on the wall: {:?}", on.force);
        for eps in [1e-4, 1e-6, 1e-8] {
            let f = w.force_in_slave_space(&(c + u * (r + eps)), &Vec3::zeros());
            assert!((f.force.norm() - GAINS.k1 * eps).abs() < GAINS.k1 * 1e-12);
            let inside = w.force_in_slave_space(&(c + u * (r - eps)), &Vec3::x());
            assert_eq!(inside.force, Vec3::zeros());
        }
    }
}

/// A random shape of every kind around the slave's workspace.
fn random_shapes(rng: &mut Rng) -> [Shape; 5] {
    let c = Vec3::from(HOME_S) + vec_in(rng, -0.05, 0.05);
    [
        Shape::cylinder(c, unit_in(rng), rng.uniform(0.005, 0.03)).unwrap(),
        Shape::circular_area(c, unit_in(rng), rng.uniform(0.005, 0.03)).unwrap(),
        Shape::sphere(c, rng.uniform(0.005, 0.03)).unwrap(),
        Shape::half_space(c, unit_in(rng)).unwrap(),
        Shape::cuboid(c, vec_in(rng, 0.004, 0.03), vec_in(rng, -2.0, 2.0)).unwrap(),
    ]
}

/// Central difference of `f` at `x`, or `None` where the one-sided differences disagree
/// (a crease of the distance function, where no gradient exists).
fn central_difference(f: impl Fn(&Vec3) -> f64, x: &Vec3, h: f64) -> Option<Vec3> {
    let mut g = Vec3::zeros();
    for k in 0..3 {
        let mut e = Vec3::zeros();
        e[k] = h;
        let (fp, f0, fm) = (f(&(x + e)), f(x), f(&(x - e)));
        if ((fp - f0) - (f0 - fm)).abs() > 1e-3 * h {
            return None;
        }
        g[k] = (fp - fm) / (2.0 * h);
    }
    Some(g)
}

#[test]
fn gradients_match_finite_differences_for_every_shape() {
    let mut rng = Rng::new(11);
    let mut checked = [0usize; 5];
    let mut creases = 0;
    for _ in 0..60 {
        let shapes = random_shapes(&mut rng);
        for (k, s) in shapes.iter().enumerate() {
            for _ in 0..20 {
                let x = Vec3::from(HOME_S) + vec_in(&mut rng, -0.1, 0.1);
                let l = s.level(&x);
                assert!((l.grad.norm() - 1.0).abs() < 1e-12, "SDF gradient not unit");
                let surface = s.closest_surface_point(&x);
                assert!(s.level(&surface).phi.abs() < 1e-12);
                assert!(((x - surface).norm() - l.phi.abs()).abs() < 1e-12);
                let Some(fd) = central_difference(|y| s.level(y).phi, &x, 1e-6) else {
                    creases += 1;
                    continue;
                };
                assert!((fd - l.grad).norm() < 1e-6, "{:?} at {x:?}: {fd:?} vs {:?}", s.kind(), l.grad);
                checked[k] += 1;
            }
        }
    }
    assert!(checked.iter().all(|&n| n > 900), "{checked:?}");
    assert!(creases < 60, "{creases} points on creases");
}

#[test]
fn master_side_gradient_is_gp_transpose_of_the_slave_gradient() {
    let mut rng = Rng::new(5);
    for _ in 0..40 {
        let gp = Mat3::from_fn(|_, _| rng.uniform(-0.6, 0.6)) + Mat3::identity() * 1.5;
        let map = AffineMap { x_mr: vec_in(&mut rng, -0.5, 0.5), x_sr: Vec3::from(HOME_S), gp };
        for s in random_shapes(&mut rng) {
            let w = wall(s, Side::Inside, GAINS, false);
            let x_m = map.x_mr + vec_in(&mut rng, -0.05, 0.05);
            let l = w.master_level(&x_m, &map);
            let grad_s = s.level(&map.to_slave(&x_m)).grad;
            assert!((l.grad - gp.transpose() * grad_s).norm() < 1e-14);
            if let Some(fd) = central_difference(|y| s.level(&map.to_slave(y)).phi, &x_m, 1e-7) {
                assert!((fd - l.grad).norm() < 1e-5, "{fd:?} vs {:?}", l.grad);
            }
        }
    }
}

#[test]
fn with_unit_gain_the_master_feels_the_slave_space_force() {
    let mut rng = Rng::new(9);
    let map = home_map(Mat3::identity());
    for _ in 0..30 {
        for s in random_shapes(&mut rng) {
            for side in [Side::Inside, Side::Outside] {
                let w = wall(s, side, TWO_SIDED, false);
                let x_m = map.x_mr + vec_in(&mut rng, -0.06, 0.06);
                let v = vec_in(&mut rng, -0.2, 0.2);
                let master = w.render(&x_m, &v, &map);
                let slave = w.force_in_slave_space(&map.to_slave(&x_m), &v);
                assert!((master.master.force - slave.force).norm() < 1e-9);
                assert_eq!(master.master.active, slave.active);
                if slave.active {
                    assert!((master.depth_slave - slave.dr).abs() < 1e-12);
                }
            }
        }
    }
}

#[test]
fn with_gain_two_the_master_penetration_is_half_the_slave_one() {
    // A floor at z = 0.160 m (slave); the master is 6 mm too low on the slave side, which is
    // 3 mm of master travel at G_p = 2.
    let floor = Shape::half_space(Vec3::new(0.0, 0.0, 0.160), Vec3::z()).unwrap();
    let set = WallSet::from_walls(&[wall(floor, Side::Outside, GAINS, false)]).unwrap();
    let map = home_map(Mat3::identity() * 2.0);
    let x_m = Vec3::from(HOME_M) + Vec3::new(0.004, -0.002, -(0.022 + 0.006) / 2.0);
    let out = set.render(&x_m, &Vec3::zeros(), &map, &ProxyState::RESET);
    assert!((out.penetration - 0.006).abs() < 1e-12);
    assert!((out.penetration_master - 0.003).abs() < 1e-12);
    assert!((out.force - Vec3::new(0.0, 0.0, GAINS.k1 * 0.003)).norm() < 1e-9);
    // Moving down at 0.1 m/s on the master is the normal speed V = 0.1 m/s there.
    let down = set.render(&x_m, &Vec3::new(0.0, 0.0, -0.1), &map, &ProxyState::RESET);
    assert!((down.force.z - (GAINS.k1 * 0.003 + GAINS.k2 * 0.1)).abs() < 1e-9);
}

#[test]
fn the_papers_quadratic_form_gives_the_first_order_distance() {
    // f = |x_perp|^2 with const r^2 (the paper's general form, grad = 2 x_perp) against the
    // distance form f = |x_perp|: same direction, dr = (rho^2 - r^2) / (2 rho).
    let r = 0.01;
    let w = wall(Shape::cylinder(Vec3::zeros(), Vec3::z(), r).unwrap(), Side::Inside, GAINS, false);
    for rho in [0.0101, 0.011, 0.015] {
        let x = Vec3::new(rho * 0.6, rho * 0.8, 0.3);
        let perp = Vec3::new(x.x, x.y, 0.0);
        let v = Vec3::new(0.05, 0.1, 0.0);
        let quad =
            teleop_core::guidance::wall_force(perp.norm_squared() - r * r, &(perp * 2.0), Side::Inside, &v, &GAINS);
        let dist = w.force_in_slave_space(&x, &v);
        assert!((quad.dr - (rho * rho - r * r) / (2.0 * rho)).abs() < 1e-15);
        assert!((quad.normal - dist.normal).norm() < 1e-12);
        // First order: the two distances agree up to a relative (rho - r) / (2 rho).
        assert!((quad.dr - dist.dr).abs() <= dist.dr * (rho - r) / (2.0 * rho) * 1.0001);
    }
}

/// Presses a stick along `path` (slave = master frame), one tick per point; returns the
/// z-forces of the plain penalty wall and of the same wall through the proxy.
fn press_through(shape: Shape, path: &[Vec3]) -> (Vec<f64>, Vec<f64>) {
    let gains = WallGains { k1: 1000.0, k2: 0.0, one_sided_damping: true };
    let plain = WallSet::from_walls(&[wall(shape, Side::Outside, gains, false)]).unwrap();
    let mut proxied = WallSet::from_walls(&[wall(shape, Side::Outside, gains, true)]).unwrap();
    let mut fz = (Vec::new(), Vec::new());
    for x in path {
        fz.0.push(plain.render(x, &Vec3::zeros(), &identity_map(), &ProxyState::RESET).force.z);
        fz.1.push(proxied.evaluate(x, &Vec3::zeros(), &identity_map()).force.z);
    }
    fz
}

#[test]
fn proxy_does_not_pop_through_a_thin_slab() {
    // A 2 mm thick slab to keep out of, pressed from above and pushed through to below.
    let top = 0.001;
    let slab = Shape::cuboid(Vec3::zeros(), Vec3::new(0.1, 0.1, top), Vec3::zeros()).unwrap();
    let path: Vec<Vec3> = (0..=50).map(|k| Vec3::new(0.01, 0.02, 0.005 - 0.0002 * k as f64)).collect();
    let (plain, proxy) = press_through(slab, &path);
    for (x, (fp, fx)) in path.iter().zip(plain.iter().zip(&proxy)) {
        if x.z < top - 1e-9 {
            // The proxy stays on the top face: always up, K1 times the depth below it.
            assert!((fx - 1000.0 * (top - x.z)).abs() < 1e-5, "proxy at z {}: {fx}", x.z);
        } else {
            assert_eq!(*fx, 0.0);
        }
        if x.z < -1e-9 && x.z > -top {
            assert!(*fp < 0.0, "penalty past the midplane should push through: z {}", x.z);
        }
        if x.z < -top - 1e-9 {
            assert_eq!(*fp, 0.0, "penalty below the slab lets go");
        }
    }
    // One tick from above to below: the proxy's sweep is stopped by the top face.
    let (plain, proxy) = press_through(slab, &[Vec3::new(0.0, 0.0, 0.005), Vec3::new(0.0, 0.0, -0.005)]);
    assert_eq!(plain[1], 0.0);
    assert!((proxy[1] - 1000.0 * (top + 0.005)).abs() < 1e-5);
}

#[test]
fn proxy_slides_on_a_curved_working_area_at_the_nearest_point() {
    // Keep-in cylinder of r = 10 mm; the stick circles at 12 mm and climbs. A convex allowed
    // region: the proxy must sit at the nearest surface point, so its force equals the
    // penalty spring, K1 * 2 mm toward the axis.
    let c = Vec3::new(0.357, 0.0, 0.0);
    let shape = Shape::cylinder(c, Vec3::z(), 0.01).unwrap();
    let gains = WallGains { k1: 1000.0, k2: 0.0, one_sided_damping: true };
    let mut set = WallSet::from_walls(&[wall(shape, Side::Inside, gains, true)]).unwrap();
    for k in 0..400 {
        let a = 0.01 * k as f64;
        let radial = Vec3::new(a.cos(), a.sin(), 0.0);
        let x = c + radial * 0.012 + Vec3::new(0.0, 0.0, 0.18 + 0.0001 * k as f64);
        let out = set.evaluate(&x, &Vec3::zeros(), &identity_map());
        let expected_proxy = c + radial * 0.010 + Vec3::new(0.0, 0.0, x.z);
        assert!(
            (out.proxy.position - expected_proxy).norm() < 10.0 * SKIN,
            "tick {k}: {:?} vs {expected_proxy:?}",
            out.proxy.position
        );
        assert!((out.force + radial * (1000.0 * 0.002)).norm() < 1e-4);
        assert!((out.penetration - 0.002).abs() < 1e-8 && out.contact);
    }
}

#[test]
fn proxy_follows_the_nearest_point_of_a_ball_it_is_pressed_into() {
    // An obstacle ball of r = 15 mm; the stick moves around inside it 2 mm deep, on the side
    // it entered from: the proxy tracks the nearest surface point.
    let c = Vec3::new(0.35, 0.0, 0.2);
    let shape = Shape::sphere(c, 0.015).unwrap();
    let gains = WallGains { k1: 1000.0, k2: 0.0, one_sided_damping: true };
    let mut set = WallSet::from_walls(&[wall(shape, Side::Outside, gains, true)]).unwrap();
    let dir = |a: f64| Vec3::new(a.cos(), 0.6 * a.sin(), 0.8).normalize();
    set.evaluate(&(c + dir(0.0) * 0.02), &Vec3::zeros(), &identity_map());
    for k in 0..=300 {
        let depth = 0.002 * (k.min(20) as f64 / 20.0);
        let u = dir(0.01 * k as f64);
        let out = set.evaluate(&(c + u * (0.015 - depth)), &Vec3::zeros(), &identity_map());
        if k >= 20 {
            assert!((out.proxy.position - (c + u * 0.015)).norm() < 1e-6, "tick {k}");
            assert!((out.force - u * (1000.0 * 0.002)).norm() < 1e-3);
        }
    }
}

#[test]
fn proxy_in_a_box_corner_is_the_clamped_point() {
    // Keep-in box; the stick jumps in one tick from the middle to beyond a corner: the sweep
    // meets one face, slides, meets the others, and ends at the projection onto the box.
    let half = Vec3::new(0.02, 0.01, 0.015);
    let shape = Shape::cuboid(Vec3::zeros(), half, Vec3::zeros()).unwrap();
    let set = WallSet::from_walls(&[wall(shape, Side::Inside, GAINS, true)]).unwrap();
    let mut rng = Rng::new(21);
    for _ in 0..200 {
        let goal = vec_in(&mut rng, -0.05, 0.05);
        let start = ProxyState::at(vec_in(&mut rng, -0.009, 0.009));
        let out = set.render(&goal, &Vec3::zeros(), &identity_map(), &start);
        let clamped =
            Vec3::new(goal.x.clamp(-half.x, half.x), goal.y.clamp(-half.y, half.y), goal.z.clamp(-half.z, half.z));
        assert!((out.proxy.position - clamped).norm() < 10.0 * SKIN, "{goal:?}");
    }
}

#[test]
fn degenerate_points_give_finite_forces() {
    let c = Vec3::new(0.357, 0.0, 0.16);
    let r = 0.01;
    let cases = [
        (Shape::cylinder(c, Vec3::z(), r).unwrap(), c, r),
        (Shape::sphere(c, r).unwrap(), c, r),
        (Shape::cuboid(c, Vec3::new(r, 2.0 * r, 3.0 * r), Vec3::zeros()).unwrap(), c, r),
        // On the circular area's axis, higher above the floor than the radius.
        (Shape::circular_area(c, Vec3::z(), r).unwrap(), c + Vec3::z() * (3.0 * r), r),
    ];
    for (s, x, depth) in cases {
        for proxy in [false, true] {
            let set = WallSet::from_walls(&[wall(s, Side::Outside, GAINS, proxy)]).unwrap();
            let out = set.render(&x, &Vec3::new(0.0, 0.0, -0.1), &identity_map(), &ProxyState::RESET);
            assert!(out.force.iter().all(|f| f.is_finite()), "{:?}", s.kind());
            assert!((out.penetration - depth).abs() < 10.0 * SKIN, "{:?}: {}", s.kind(), out.penetration);
        }
        // Allowed inside: the centre is deep in the allowed region.
        let inside = wall(s, Side::Inside, GAINS, false).force_in_slave_space(&x, &Vec3::x());
        assert_eq!(inside.force, Vec3::zeros());
        assert!(inside.normal.iter().all(|n| n.is_finite()));
    }
}

#[test]
fn a_non_finite_sample_gives_no_force_and_keeps_the_proxy() {
    let slab = Shape::cuboid(Vec3::zeros(), Vec3::new(0.1, 0.1, 0.001), Vec3::zeros()).unwrap();
    for proxy in [false, true] {
        let mut set = WallSet::from_walls(&[wall(slab, Side::Outside, GAINS, proxy)]).unwrap();
        let pressed = Vec3::new(0.0, 0.0, 0.0005);
        set.evaluate(&Vec3::new(0.0, 0.0, 0.01), &Vec3::zeros(), &identity_map());
        let before = set.evaluate(&pressed, &Vec3::zeros(), &identity_map());
        for bad in [f64::NAN, f64::INFINITY] {
            let out = set.evaluate(&Vec3::new(0.0, bad, 0.0), &Vec3::zeros(), &identity_map());
            assert!(!out.contact && out.force == Vec3::zeros());
            // A bad velocity drops only the viscous term.
            let out = set.evaluate(&pressed, &Vec3::new(0.0, 0.0, -bad), &identity_map());
            assert_eq!(out.force, before.force);
        }
        // Back to good samples: the same force as before the bad ones.
        let after = set.evaluate(&pressed, &Vec3::zeros(), &identity_map());
        assert_eq!(after.force, before.force);
        assert!(after.force.z > 0.0);
    }
}

#[test]
fn wall_set_sums_walls_and_reports_the_deepest() {
    let c = Vec3::new(0.357, 0.0, 0.160);
    let walls = [
        wall(Shape::cylinder(c, Vec3::z(), 0.01).unwrap(), Side::Inside, GAINS, false),
        wall(Shape::half_space(c, Vec3::z()).unwrap(), Side::Outside, TWO_SIDED, false),
        wall(Shape::sphere(c + Vec3::x(), 0.01).unwrap(), Side::Outside, GAINS, false),
    ];
    let set = WallSet::from_walls(&walls).unwrap();
    assert_eq!(set.len(), 3);
    // 4 mm beyond the cylinder and 1 mm under the floor, far from the ball.
    let x = c + Vec3::new(0.014, 0.0, -0.001);
    let v = Vec3::new(0.02, 0.01, -0.05);
    let out = set.render(&x, &v, &identity_map(), &ProxyState::RESET);
    let sum = walls[0].force_in_slave_space(&x, &v).force + walls[1].force_in_slave_space(&x, &v).force;
    assert!((out.force - sum).norm() < 1e-12);
    assert_eq!(out.active, 0b011);
    assert_eq!(out.deepest, Some(0));
    assert!((out.penetration - 0.004).abs() < 1e-12);
    let mut too_many = WallSet::from_walls(&[walls[0]; 8]).unwrap();
    assert_eq!(too_many.push(walls[1]), Err(WallError::TooManyWalls));
}

#[test]
fn passivity_bound_is_the_colgate_schenkel_inequality() {
    let (ts, b) = (0.001, 3.0);
    for (k1, k2) in [(1000.0, 1.0), (4000.0, 1.0), (4000.0, 0.999), (0.0, 3.5), (2000.0, -1.5)] {
        let r = passivity_margin(k1, k2, ts, b);
        let holds = b > k1 * ts / 2.0 + f64::abs(k2);
        assert_eq!(r.passive(), holds, "k1 {k1} k2 {k2}");
        assert_eq!(r.violated(), !holds);
        assert!((r.margin - (b - k1 * ts / 2.0 - f64::abs(k2))).abs() < 1e-12);
        assert_eq!(r.shortfall(), if holds { 0.0 } else { -r.margin });
    }
    let k2 = 1.2;
    let k_max = max_passive_k1(k2, ts, b);
    assert!((k_max - 2.0 * (b - k2) / ts).abs() < 1e-9);
    assert!(passivity_margin(k_max * 0.999, k2, ts, b).passive());
    assert!(passivity_margin(k_max * 1.001, k2, ts, b).violated());
    assert_eq!(max_passive_k1(3.5, ts, b), 0.0);
    assert!(passivity_margin(f64::NAN, 1.0, ts, b).violated());
}

/// A 1-DOF stick of mass `m` and physical damping `b`, pushed by a steady hand into a floor
/// sampled every `ts`: the largest deviation from the resting depth during the first and the
/// last of `seconds`.
fn pressed_oscillation(k1: f64, b: f64, ts: f64, seconds: f64) -> (f64, f64) {
    let (m, hand) = (1.0, -2.0);
    let floor = Shape::half_space(Vec3::zeros(), Vec3::z()).unwrap();
    let gains = WallGains { k1, k2: 0.0, one_sided_damping: false };
    let set = WallSet::from_walls(&[wall(floor, Side::Outside, gains, false)]).unwrap();
    let rest = hand / k1;
    let (mut z, mut v) = (0.0f64, 0.0f64);
    let steps = (seconds / ts) as usize;
    let (mut first, mut last) = (0.0f64, 0.0f64);
    for k in 0..steps {
        let f_wall = set.render(&Vec3::new(0.0, 0.0, z), &Vec3::new(0.0, 0.0, v), &identity_map(), &ProxyState::RESET);
        // Exact motion of m v' = F - b v over one period with the sampled force held.
        let f = f_wall.force.z + hand;
        let decay = (-b * ts / m).exp();
        z += f / b * ts + (v - f / b) * (m / b) * (1.0 - decay);
        v = f / b + (v - f / b) * decay;
        let dev = (z - rest).abs();
        if (k as f64) * ts < 1.0 {
            first = first.max(dev);
        } else if (k as f64) * ts > seconds - 1.0 {
            last = last.max(dev);
        }
    }
    (first, last)
}

#[test]
fn a_wall_beyond_the_bound_rings_up_and_one_within_it_settles() {
    // Without K2 the bound is K1 < 2 b / T: the sampled spring's energy leak K1 T / 2 against
    // the device's damping b.
    let (b, ts) = (2.0, 0.001);
    let k_max = max_passive_k1(0.0, ts, b);
    let (first, last) = pressed_oscillation(0.5 * k_max, b, ts, 8.0);
    assert!(last < 0.1 * first, "passive wall: {first} -> {last}");
    let (first, last) = pressed_oscillation(2.0 * k_max, b, ts, 8.0);
    assert!(last > 2.0 * first, "non-passive wall: {first} -> {last}");
}

fn shipped(name: &str) -> WallSetSpec {
    let path = format!("{}/data/walls/{name}", env!("CARGO_MANIFEST_DIR"));
    WallSetSpec::from_json(&std::fs::read_to_string(&path).unwrap()).unwrap()
}

#[test]
fn shipped_wall_files_are_the_papers_experiments_with_passive_gains() {
    let cyl = shipped("paper_cylinder.json");
    let circle = shipped("paper_circle.json");
    for spec in [&cyl, &circle] {
        assert_eq!(spec.gp, Some(1.0));
        let design = spec.design.unwrap();
        assert_eq!(design.ts, 0.001);
        let set = spec.build().unwrap();
        for w in spec.walls.as_slice() {
            // The inequality itself, over the light tendon arm's range b = 2..5 N s/m.
            for b in [design.b, 2.0, 3.5, 5.0] {
                assert!(b > w.k1 * design.ts / 2.0 + w.k2.abs(), "{w:?} at b {b}");
            }
        }
        assert!(set.passivity(design.ts, design.b).passive());
        // Home is inside both working areas.
        let out = set.render(&Vec3::from(HOME_M), &Vec3::zeros(), &home_map(Mat3::identity()), &ProxyState::RESET);
        assert!(!out.contact && out.force == Vec3::zeros());
    }
    let home = Vec3::from(HOME_S);
    let cyl_wall = cyl.build().unwrap();
    let w = cyl_wall.get(0).unwrap();
    assert_eq!(w.shape.kind(), ShapeKind::Cylinder);
    // 20 mm diameter about the vertical through home: 9.9 mm off allowed, 10.1 mm not,
    // at any height.
    for z in [0.0, 0.182, 0.4] {
        assert!(w.allows(&Vec3::new(home.x + 0.0099, home.y, z)));
        assert!(!w.allows(&Vec3::new(home.x, home.y - 0.0101, z)));
    }
    let circle_wall = circle.build().unwrap();
    let w = circle_wall.get(0).unwrap();
    assert_eq!(w.shape.kind().code(), 2);
    // 40 mm diameter, floor at z = 160 mm, under home.
    assert!(w.allows(&Vec3::new(home.x + 0.0199, home.y, 0.1601)));
    assert!(!w.allows(&Vec3::new(home.x + 0.0201, home.y, 0.170)));
    assert!(!w.allows(&Vec3::new(home.x, home.y, 0.1599)));
    assert!(w.allows(&Vec3::new(home.x, home.y + 0.015, 0.3)));
    // The compiled-in copies are the files.
    let compiled = WallSetSpec::from_json(teleop_core::guidance::spec::PAPER_CYLINDER_JSON).unwrap();
    assert_eq!(compiled, cyl);
}

#[test]
fn the_papers_cylinder_pulls_a_stick_that_starts_outside_back_in() {
    // As in the paper's Fig. 12: the stick starts beyond the boundary and the wall brings it
    // inside. Stick mass 1 kg, b = 2 N s/m, no hand, sampled at 1 ms.
    let spec = shipped("paper_cylinder.json");
    let mut set = spec.build().unwrap();
    let map = home_map(Mat3::identity());
    let (m, b, ts) = (1.0, spec.design.unwrap().b, spec.design.unwrap().ts);
    let mut x = Vec3::from(HOME_M) + Vec3::new(0.015, 0.0, 0.0);
    let mut v = Vec3::zeros();
    for _ in 0..5000 {
        let f = set.evaluate(&x, &v, &map).force;
        let decay = (-b * ts / m).exp();
        x += f / b * ts + (v - f / b) * (m / b) * (1.0 - decay);
        v = f / b + (v - f / b) * decay;
    }
    let radial = (map.to_slave(&x) - Vec3::from(HOME_S)).xy().norm();
    assert!(radial <= 0.010 + 1e-6, "ended {radial} m off the axis");
}

#[test]
fn specs_are_checked_and_fmu_codes_map_to_shapes() {
    let bad_field = r#"{"walls":[{"shape":"sphere","center":[0,0,0],"radius":0.01,
        "allowed":"inside","k1":1,"k2":0,"colour":"red"}]}"#;
    assert!(WallSetSpec::from_json(bad_field).is_err());
    let one = r#"{"shape":"sphere","center":[0,0,0],"radius":0.01,"allowed":"inside","k1":1,"k2":0}"#;
    let nine = format!("{{\"walls\":[{}]}}", [one; 9].join(","));
    assert!(WallSetSpec::from_json(&nine).is_err());
    let eight = format!("{{\"walls\":[{}]}}", [one; 8].join(","));
    assert_eq!(WallSetSpec::from_json(&eight).unwrap().build().unwrap().len(), 8);
    let negative = r#"{"walls":[{"shape":"sphere","center":[0,0,0],"radius":-0.01,
        "allowed":"inside","k1":1,"k2":0}]}"#;
    assert_eq!(WallSetSpec::from_json(negative).unwrap().build(), Err(WallError::BadSize));

    let center = [0.357, 0.0, 0.182];
    assert_eq!(WallSpec::from_fmu(0, center, [0.0, 0.0, 1.0], 0.01, 1000.0, 1.0), Ok(None));
    assert_eq!(
        WallSpec::from_fmu(10, center, [0.0, 0.0, 1.0], 0.01, 1000.0, 1.0),
        Err(WallError::UnknownShapeCode(10))
    );
    assert_eq!(WallSpec::from_fmu(1, center, [0.0, 0.0, 0.0], 0.01, 1000.0, 1.0), Err(WallError::BadAxis));
    assert_eq!(WallSpec::from_fmu(1, center, [0.0, 0.0, 1.0], 0.01, -5.0, 1.0), Err(WallError::BadGain));
    // Shape 1 with the paper's numbers is the shipped cylinder wall.
    let fmu = WallSpec::from_fmu(1, center, [0.0, 0.0, 1.0], 0.010, 1000.0, 1.0).unwrap().unwrap();
    assert_eq!(fmu.wall(), Ok(*shipped("paper_cylinder.json").build().unwrap().get(0).unwrap()));
    for code in 1..=9 {
        let s = WallSpec::from_fmu(code, center, [0.0, 1.0, 1.0], 0.02, 1000.0, 1.0).unwrap().unwrap();
        assert_eq!(s.shape.code(), code);
        assert_eq!(ShapeKind::from_fmu_code(code), Ok(Some(s.shape)));
        let w = s.wall().unwrap();
        // Shapes 1, 2, 3, 5 allow their centre region; the half-space allows the normal's side;
        // the guides are on the centre (6, 8, 9), the circular path (7) a radius from it.
        let probe = match code {
            7 => Vec3::from(center) + Vec3::x() * 0.02,
            6..=9 => Vec3::from(center),
            _ => Vec3::from(center) + Vec3::new(0.0, 1.0, 1.0).normalize() * 0.001,
        };
        assert!(w.allows(&probe), "code {code}");
        assert_eq!(w.proxy, code >= 6, "code {code}: only the guides always use the proxy");
    }
    // The box's local z follows the axis: a cube of half-size 20 mm, so 19 mm along the
    // axis is allowed, 19 mm along both other box axes and the axis (a corner) is not.
    let bx = WallSpec::from_fmu(5, center, [0.0, 1.0, 1.0], 0.02, 1000.0, 1.0).unwrap().unwrap();
    let w = bx.wall().unwrap();
    let a = Vec3::new(0.0, 1.0, 1.0).normalize();
    assert!(w.allows(&(Vec3::from(center) + a * 0.019)));
    let Shape::Box { axes, .. } = w.shape else { panic!("not a box") };
    assert!((axes.column(2) - a).norm() < 1e-12);
}

/// Points uniformly in the ball of `radius` about `centre`.
fn in_ball(rng: &mut Rng, centre: &Vec3, radius: f64) -> Vec3 {
    loop {
        let v = vec_in(rng, -1.0, 1.0);
        if v.norm() <= 1.0 {
            return centre + v * radius;
        }
    }
}

#[test]
fn a_fresh_proxy_is_the_nearest_allowed_point_by_brute_force() {
    // For every shape, as a working area and as an obstacle: the stick beyond the wall, the
    // proxy started afresh. Brute force: thousands of random points near the stick and near
    // the proxy, of which the allowed ones (by the shape's level alone) must all be at least
    // as far from the stick as the proxy, and the nearest of them hardly farther.
    let mut rng = Rng::new(99);
    let (mut cases, mut samples) = (0, 0);
    for _ in 0..30 {
        for shape in random_shapes(&mut rng) {
            for side in [Side::Inside, Side::Outside] {
                let w = wall(shape, side, GAINS, true);
                let allowed = |y: &Vec3| w.violation(y).phi <= 0.0;
                let x = in_ball(&mut rng, &Vec3::from(HOME_S), 0.06);
                if allowed(&x) {
                    continue;
                }
                let set = WallSet::from_walls(&[w]).unwrap();
                let out = set.render(&x, &Vec3::zeros(), &identity_map(), &ProxyState::RESET);
                let p = out.proxy.position;
                let d = (p - x).norm();
                assert!(allowed(&p), "{shape:?} {side:?}: the proxy {p:?} is beyond the wall");
                let mut nearest = f64::INFINITY;
                for k in 0..6000 {
                    // Half about the stick (everything the proxy could have missed), half
                    // within 1 um to 1 mm of the proxy (to resolve its neighbourhood, a box's
                    // corner too, where little of a ball is allowed).
                    let y = if k % 2 == 0 {
                        in_ball(&mut rng, &x, 1.5 * d)
                    } else {
                        let r = 10f64.powf(rng.uniform(-6.0, -3.0));
                        in_ball(&mut rng, &p, r)
                    };
                    if allowed(&y) {
                        samples += 1;
                        let dy = (y - x).norm();
                        assert!(
                            dy >= d - 1e-9,
                            "{shape:?} {side:?} at {x:?}: {y:?} is nearer ({dy} m) than the proxy ({d} m)"
                        );
                        nearest = nearest.min(dy);
                    }
                }
                assert!(nearest - d < 1e-5, "{shape:?} {side:?}: brute force {nearest} m, proxy {d} m");
                cases += 1;
            }
        }
    }
    assert!(cases > 100 && samples > 100_000, "{cases} cases, {samples} allowed samples");
}
