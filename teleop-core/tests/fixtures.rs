//! Virtual fixtures beyond the paper: the guides (line segment, circular path, plane, disc)
//! against nearest points found by sampling their sets and against the split of their spring
//! written here; the slave-side constraint in the controller: the slave's target stays in the
//! allowed region while the master goes beyond, and it never steps (a slave anchored beyond a
//! wall, a clutch, a gain change, new walls).

mod common;

use common::{home_inputs, Rng};
use teleop_core::guidance::{
    spec::PAPER_CYLINDER_JSON, GuideGains, ProxyState, Shape, Side, Wall, WallGains, WallSet, WallSetSpec, WallSpec,
};
use teleop_core::mapping::AffineMap;
use teleop_core::{Controller, Mat3, TickInputs, Vec3};

const GAINS: WallGains = WallGains { k1: 1000.0, k2: 0.0, one_sided_damping: true };
const TS: f64 = 1e-3;

fn identity_map() -> AffineMap {
    AffineMap { x_mr: Vec3::zeros(), x_sr: Vec3::zeros(), gp: Mat3::identity() }
}

fn guide(shape: Shape, along: GuideGains) -> WallSet {
    let w = Wall::new(shape, Side::Inside, GAINS, false).unwrap().with_guide(along).unwrap();
    WallSet::from_walls(&[w]).unwrap()
}

fn unit_in(rng: &mut Rng) -> Vec3 {
    loop {
        let v = Vec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
        if v.norm() > 0.2 && v.norm() < 1.0 {
            return v.normalize();
        }
    }
}

/// An orthonormal pair perpendicular to the unit `n`, built here (not the crate's).
fn plane_basis(n: &Vec3) -> (Vec3, Vec3) {
    let e = if n.x.abs() < 0.6 { Vec3::x() } else { Vec3::y() };
    let u = (e - n * n.dot(&e)).normalize();
    (u, n.cross(&u))
}

/// Points of each guide's set, sampled densely by its own parametrisation.
fn samples(shape: &Shape) -> Vec<Vec3> {
    let n = 4000;
    let s = |k: usize| k as f64 / (n - 1) as f64;
    match *shape {
        Shape::Segment { center, axis, half_length } => {
            (0..n).map(|k| center + axis * (half_length * (2.0 * s(k) - 1.0))).collect()
        }
        Shape::CirclePath { center, normal, radius } => {
            let (u, v) = plane_basis(&normal);
            (0..n)
                .map(|k| {
                    let a = std::f64::consts::TAU * s(k);
                    center + (u * a.cos() + v * a.sin()) * radius
                })
                .collect()
        }
        Shape::Disc { center, normal, radius } => {
            let (u, v) = plane_basis(&normal);
            let m = 200;
            (0..m * m)
                .map(|k| {
                    let (i, j) = (k / m, k % m);
                    let r = radius * (i as f64 / (m - 1) as f64).sqrt();
                    let a = std::f64::consts::TAU * j as f64 / m as f64;
                    center + (u * a.cos() + v * a.sin()) * r
                })
                .collect()
        }
        _ => unreachable!("only guides are sampled"),
    }
}

#[test]
fn a_guides_proxy_is_its_nearest_point_by_sampling() {
    let mut rng = Rng::new(7);
    let mut cases = 0;
    for _ in 0..40 {
        let c = Vec3::new(rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05));
        let (a, r) = (unit_in(&mut rng), rng.uniform(0.005, 0.03));
        let shapes =
            [Shape::line(c, a, r).unwrap(), Shape::circular_path(c, a, r).unwrap(), Shape::disc(c, a, r).unwrap()];
        for shape in shapes {
            let x = c + unit_in(&mut rng) * rng.uniform(0.0, 0.06);
            let out = guide(shape, GuideGains::FREE).render(&x, &Vec3::zeros(), &identity_map(), &ProxyState::RESET);
            let d = (out.proxy.position - x).norm();
            let pts = samples(&shape);
            let nearest = pts.iter().map(|y| (y - x).norm()).fold(f64::INFINITY, f64::min);
            let on_set = pts.iter().map(|y| (y - out.proxy.position).norm()).fold(f64::INFINITY, f64::min);
            // The samples are about r / 1000 apart (the disc's r / 30 at its rim): the proxy is on the set
            // to that spacing, and no sample is nearer the stick.
            assert!(on_set < r / 50.0, "{shape:?}: proxy {on_set} m off its set");
            assert!(
                d <= nearest + 1e-12,
                "{shape:?} at {x:?}: a sample is nearer ({nearest} m) than the proxy ({d} m)"
            );
            assert!(nearest - d < r / 50.0, "{shape:?}: sampled {nearest} m, proxy {d} m");
            cases += 1;
        }
        // The plane in closed form: the foot of the perpendicular.
        let plane = Shape::plane(c, a).unwrap();
        let x = c + unit_in(&mut rng) * 0.04;
        let out = guide(plane, GuideGains::FREE).render(&x, &Vec3::zeros(), &identity_map(), &ProxyState::RESET);
        assert!((out.proxy.position - (x - a * a.dot(&(x - c)))).norm() < 1e-15);
    }
    assert_eq!(cases, 120);
}

#[test]
fn a_guides_spring_is_k1_across_and_k1_along_along() {
    let along = GuideGains { k1_along: 200.0, speed_limit: 0.0 };
    // A 60 mm line along x: 3 mm off it and 4 mm beyond its end.
    let line = guide(Shape::line(Vec3::zeros(), Vec3::x(), 0.03).unwrap(), along);
    let out = line.render(&Vec3::new(0.034, 0.003, 0.0), &Vec3::zeros(), &identity_map(), &ProxyState::RESET);
    assert!((out.force - Vec3::new(-200.0 * 0.004, -1000.0 * 0.003, 0.0)).norm() < 1e-9, "{:?}", out.force);
    assert!(out.contact && (out.penetration - 0.005).abs() < 1e-12);
    // A plane: 2 mm above it, all across.
    let plane = guide(Shape::plane(Vec3::zeros(), Vec3::z()).unwrap(), along);
    let out = plane.render(&Vec3::new(0.01, -0.02, 0.002), &Vec3::zeros(), &identity_map(), &ProxyState::RESET);
    assert!((out.force - Vec3::new(0.0, 0.0, -2.0)).norm() < 1e-12);
    // A disc of 20 mm: 5 mm beyond the rim in its plane is along, 1 mm above it across.
    let disc = guide(Shape::disc(Vec3::zeros(), Vec3::z(), 0.02).unwrap(), along);
    let out = disc.render(&Vec3::new(0.0, 0.025, 0.001), &Vec3::zeros(), &identity_map(), &ProxyState::RESET);
    assert!((out.force - Vec3::new(0.0, -200.0 * 0.005, -1.0)).norm() < 1e-9, "{:?}", out.force);
    // A circular path: any offset from it is across (radial or axial).
    let circle = guide(Shape::circular_path(Vec3::zeros(), Vec3::z(), 0.02).unwrap(), along);
    let out = circle.render(&Vec3::new(0.015, 0.0, 0.002), &Vec3::zeros(), &identity_map(), &ProxyState::RESET);
    assert!((out.force - Vec3::new(5.0, 0.0, -2.0)).norm() < 1e-9, "{:?}", out.force);
    // With G_p = 2 the master-side spring is K1 per master-side metre: half the slave's offset.
    let map = AffineMap { gp: Mat3::identity() * 2.0, ..identity_map() };
    let out = plane.render(&Vec3::new(0.0, 0.0, 0.001), &Vec3::zeros(), &map, &ProxyState::RESET);
    assert!((out.force - Vec3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
}

#[test]
fn a_speed_limit_holds_the_proxy_back_along_the_guide_and_the_master_feels_the_lag() {
    let along = GuideGains { k1_along: 300.0, speed_limit: 0.01 };
    let mut line = guide(Shape::line(Vec3::zeros(), Vec3::x(), 0.05).unwrap(), along);
    line.set_period(TS);
    line.set_slave_constraint(true);
    let map = identity_map();
    let v = Vec3::new(0.05, 0.0, 0.0);
    let mut out = line.evaluate(&Vec3::zeros(), &v, &map);
    for k in 1..=100 {
        out = line.evaluate(&(v * (k as f64 * TS)), &v, &map);
    }
    // The hand went 5 mm at 50 mm/s; the proxy 1 mm at its 10 mm/s; the lag is felt along.
    assert!((out.proxy.position.x - 0.001).abs() < 1e-12, "{:?}", out.proxy.position);
    assert!((out.force.x + 300.0 * 0.004).abs() < 1e-9);
    let slave = out.slave.unwrap();
    assert!((slave.velocity - Vec3::new(0.01, 0.0, 0.0)).norm() < 1e-9, "{:?}", slave.velocity);
}

#[test]
fn the_target_moves_with_the_part_of_the_stick_velocity_the_walls_let_through() {
    // Against a 10 mm cylinder, the stick beyond it and moving out and around: the proxy's
    // velocity is the tangential part, by the proxy's own motion over one tick.
    let wall = Wall::new(Shape::cylinder(Vec3::zeros(), Vec3::z(), 0.01).unwrap(), Side::Inside, GAINS, false).unwrap();
    let mut set = WallSet::from_walls(&[wall]).unwrap();
    set.set_slave_constraint(true);
    let x = Vec3::new(0.012, 0.0, 0.0);
    let v = Vec3::new(0.02, 0.03, -0.01);
    let out = set.evaluate(&x, &v, &identity_map());
    let slave = out.slave.unwrap();
    // The nearest-point map's derivative at (12 mm, 0, 0): (0, v_y r / |x|, v_z).
    assert!((slave.velocity - Vec3::new(0.0, 0.03 * 0.010 / 0.012, -0.01)).norm() < 1e-4, "{:?}", slave.velocity);
    let next = set.evaluate(&(x + v * TS), &v, &identity_map());
    let moved = (next.proxy.position - out.proxy.position) / TS;
    assert!((moved - slave.velocity).norm() < 1e-3, "{moved:?} vs {:?}", slave.velocity);
    // In free space it is the stick's own.
    let free = set.evaluate(&Vec3::new(0.001, 0.0, 0.0), &v, &identity_map()).slave.unwrap();
    assert!(!free.constrained && free.velocity == v);
}

fn cylinder_controller() -> Controller {
    let mut ctl = Controller::from_defaults();
    ctl.set_walls(WallSetSpec::from_json(PAPER_CYLINDER_JSON).unwrap().walls.as_slice()).unwrap();
    ctl
}

/// The distance of `x` outside the paper's cylinder (radius 10 mm about x, y = 0.357, 0).
fn outside_cylinder(x: &[f64; 3]) -> f64 {
    ((x[0] - 0.357).hypot(x[1]) - 0.010).max(0.0)
}

#[test]
fn the_slave_target_stays_on_the_wall_while_the_stick_goes_beyond() {
    let mut ctl = cylinder_controller();
    let mut inp = home_inputs(true);
    ctl.step(&inp);
    // d3 (along x at home) out by 30 mm: the stick's image 20 mm beyond the 10 mm wall.
    for k in 1..=600 {
        inp.master_q[2] = home_inputs(true).master_q[2] + 0.030 * (k as f64 / 600.0);
        let out = ctl.step(&inp);
        assert!(outside_cylinder(&out.x_sd) < 1e-8, "tick {k}: target {:?} beyond the wall", out.x_sd);
    }
    let out = ctl.step(&inp);
    assert!((outside_cylinder(&out.x_mapped) - 0.020).abs() < 1e-9);
    assert!((out.wall_f[0] + 20.0).abs() < 1e-4, "{:?}", out.wall_f);
    assert_eq!(out.x_sd, out.wall_proxy);
    // Without the constraint the target is the image, as in the paper.
    let mut p = *ctl.params();
    p.slave_constraint.enabled = false;
    ctl.set_params(p).unwrap();
    let free = ctl.step(&inp);
    assert_eq!(free.x_sd, free.x_mapped);
    assert!((free.wall_f[0] + 20.0).abs() < 1e-6);
}

/// The largest step of `x_sd` over `ticks` ticks of `drive`, m.
fn largest_step(
    ctl: &mut Controller,
    inp: &mut TickInputs,
    ticks: usize,
    mut drive: impl FnMut(usize, &mut TickInputs),
) -> f64 {
    let mut last = ctl.step(inp).x_sd;
    let mut largest = 0.0f64;
    for k in 0..ticks {
        drive(k, inp);
        let x = ctl.step(inp).x_sd;
        largest = largest.max((Vec3::from(x) - Vec3::from(last)).norm());
        last = x;
    }
    largest
}

#[test]
fn a_slave_anchored_beyond_the_wall_comes_in_at_the_entry_speed() {
    let mut ctl = cylinder_controller();
    let mut inp = home_inputs(true);
    inp.slave_theta[0] += 0.042020; // the tool 5 mm beyond the wall, as in the paper's Fig. 12 run
    let start = ctl.step(&inp);
    assert!((outside_cylinder(&start.x_sd) - 0.005).abs() < 1e-4, "{:?}", start.x_sd);
    let entry = ctl.params().slave_constraint.entry_speed;
    let mut at = None;
    let mut last = Vec3::from(start.x_sd);
    for k in 1..=300 {
        let out = ctl.step(&inp);
        let step = (Vec3::from(out.x_sd) - last).norm();
        assert!(step <= entry * TS + 1e-12, "tick {k}: the target stepped {step} m");
        last = Vec3::from(out.x_sd);
        if at.is_none() && outside_cylinder(&out.x_sd) < 1e-8 {
            at = Some(k);
        }
    }
    // 5 mm at 0.05 m/s: 100 ticks.
    assert!(at.is_some_and(|k| (99..=101).contains(&k)), "reached the wall at tick {at:?}");
}

#[test]
fn clutch_gain_change_and_new_walls_never_make_the_target_step() {
    let mut ctl = cylinder_controller();
    let home = home_inputs(true);
    let mut inp = home;
    let entry = ctl.params().slave_constraint.entry_speed * TS;
    // Pressed 15 mm beyond the wall.
    let pressed =
        largest_step(&mut ctl, &mut inp, 500, |k, i| i.master_q[2] = home.master_q[2] + 0.025 * (k as f64 / 499.0));
    assert!(pressed <= 0.025 / 499.0 + 1e-9, "{pressed}");
    // Clutch, move the stick back 20 mm, release: the target holds, then follows without a step.
    let clutched = largest_step(&mut ctl, &mut inp, 400, |k, i| {
        i.clutch = k < 200;
        if k < 200 {
            i.master_q[2] = home.master_q[2] + 0.025 - 0.020 * (k as f64 / 199.0);
        }
    });
    assert!(clutched < 1e-9, "after the clutch the target stepped {clutched} m");
    // Pressed out again; then G_p = 2 (re-anchors at the target held).
    largest_step(&mut ctl, &mut inp, 300, |k, i| i.master_q[2] = home.master_q[2] + 0.005 + 0.015 * (k as f64 / 299.0));
    let mut p = *ctl.params();
    p.gp = 2.0;
    ctl.set_params(p).unwrap();
    let regained = largest_step(&mut ctl, &mut inp, 100, |_, _| {});
    assert!(regained < 1e-9, "after the gain change the target stepped {regained} m");
    // New walls: the cylinder moved 8 mm along +y; the target comes in at the entry speed.
    let mut moved = *WallSetSpec::from_json(PAPER_CYLINDER_JSON).unwrap().walls.as_slice().first().unwrap();
    moved.center[1] += 0.008;
    ctl.set_walls(&[moved]).unwrap();
    let swapped = largest_step(&mut ctl, &mut inp, 400, |_, _| {});
    assert!(swapped <= entry + 1e-12, "after new walls the target stepped {swapped} m");
    let out = ctl.step(&inp);
    let r = (out.x_sd[0] - 0.357).hypot(out.x_sd[1] - 0.008);
    assert!(r <= 0.010 + 1e-8, "the target {:?} is not inside the moved wall", out.x_sd);
}

#[test]
fn the_disc_brings_the_slave_down_onto_its_plane_and_keeps_it_inside() {
    let mut ctl = Controller::from_defaults();
    let disc = WallSpec::from_fmu(9, [0.357, 0.0, 0.160], [0.0, 0.0, 1.0], 0.020, 1000.0, 1.0).unwrap().unwrap();
    ctl.set_walls(&[disc]).unwrap();
    let mut inp = home_inputs(true);
    let mut reached = None;
    for k in 0..1000 {
        // The hand wanders 30 mm sideways: the target stays within the 20 mm disc.
        inp.master_q[0] = home_inputs(true).master_q[0] + 0.1 * (k as f64 * 0.006).sin();
        let out = ctl.step(&inp);
        if reached.is_none() && (out.x_sd[2] - 0.160).abs() < 1e-9 {
            reached = Some(k);
        }
        if reached.is_some() {
            assert!((out.x_sd[2] - 0.160).abs() < 1e-9 && (out.x_sd[0] - 0.357).hypot(out.x_sd[1]) <= 0.020 + 1e-9);
        }
    }
    // 22 mm at 0.05 m/s: 0.44 s.
    assert!(reached.is_some_and(|k| k < 460), "reached the plane at tick {reached:?}");
}

#[test]
fn the_shipped_guides_build_and_their_bound_counts_the_stiffer_direction() {
    let dir = format!("{}/data/walls", env!("CARGO_MANIFEST_DIR"));
    for name in ["paper_circle_disc.json", "line_60mm.json"] {
        let spec = WallSetSpec::from_json(&std::fs::read_to_string(format!("{dir}/{name}")).unwrap()).unwrap();
        let set = spec.build().unwrap();
        let w = *set.get(0).unwrap();
        assert!(w.shape.is_guide() && w.proxy, "{name}");
        let design = spec.design.unwrap();
        assert!(set.passivity(design.ts, design.b).passive(), "{name}");
        // The bound takes the larger of K1 across and k1_along.
        let stiff = w.with_guide(GuideGains { k1_along: 10.0 * w.gains.k1, ..w.guide }).unwrap();
        let report = WallSet::from_walls(&[stiff]).unwrap().passivity(design.ts, 0.0);
        assert!((report.required - (10.0 * w.gains.k1 * design.ts / 2.0 + w.gains.k2)).abs() < 1e-12, "{name}");
    }
    // A guide cannot be an obstacle.
    let kept_out = r#"{"walls": [{"shape": "plane", "center": [0, 0, 0], "allowed": "outside", "k1": 1, "k2": 0}]}"#;
    assert!(WallSetSpec::from_json(kept_out).unwrap().build().is_err());
}
