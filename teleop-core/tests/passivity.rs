//! The walls' passivity at the stick: the damping `b` the master really has there (against a
//! numerical minimisation over directions with a finite-difference Jacobian), status bit 16
//! pose by pose, and the passivity observer `wall.energy` against the closed form of a
//! sampled spring pushed in and out at constant speed.

mod common;

use common::Rng;
use nalgebra::{Matrix6, SymmetricEigen};
use teleop_core::controller::ControllerParams;
use teleop_core::guidance::passivity::symmetric_eigen_extremes;
use teleop_core::guidance::{stick_damping, stick_damping_exceeds, Side, WallSetSpec, WallSpec};
use teleop_core::kinematics::{Chula3, MasterArm};
use teleop_core::params::defaults;
use teleop_core::tick::Status;
use teleop_core::{Controller, Mat3, TickInputs, Vec3};

const TS: f64 = 0.001;

/// `d x_stick / d q_j` for the first three joints, by central differences of the forward
/// kinematics (independent of the geometric Jacobian).
fn fd_jacobian(arm: &MasterArm, q: &[f64; 6]) -> Mat3 {
    let mut j = Mat3::zeros();
    for c in 0..3 {
        let (mut a, mut b) = (*q, *q);
        let h = 1e-6;
        a[c] += h;
        b[c] -= h;
        j.set_column(c, &((arm.forward(&a).p - arm.forward(&b).p) / (2.0 * h)));
    }
    j
}

/// The smallest `v^T D v` over unit `v`, `D = J^-T B J^-1`, by a search over directions: a
/// Fibonacci grid on the sphere, then a local refinement of the best point.
fn min_over_directions(j: &Mat3, b: &[f64; 3]) -> f64 {
    let j_inv = j.try_inverse().expect("the reference poses are regular");
    let d = j_inv.transpose() * Mat3::from_diagonal(&Vec3::from(*b)) * j_inv;
    let f = |v: &Vec3| {
        let u = v.normalize();
        u.dot(&(d * u))
    };
    let n = 20_000;
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    let mut best = (f64::INFINITY, Vec3::zeros());
    for i in 0..n {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let v = Vec3::new(r * (golden * i as f64).cos(), r * (golden * i as f64).sin(), z);
        let x = f(&v);
        if x < best.0 {
            best = (x, v);
        }
    }
    // Coordinate search with a shrinking step from the best grid point.
    let (mut x, mut v) = best;
    let mut step = 0.05;
    while step > 1e-9 {
        let mut moved = false;
        for axis in 0..3 {
            for s in [step, -step] {
                let mut w = v;
                w[axis] += s;
                let y = f(&w);
                if y < x {
                    (x, v, moved) = (y, w.normalize(), true);
                }
            }
        }
        if !moved {
            step *= 0.5;
        }
    }
    x
}

fn geometric(arm: &MasterArm, q: &[f64; 6]) -> Matrix6<f64> {
    arm.jacobian(q)
}

#[test]
fn the_wrist_joints_do_not_move_the_stick_point() {
    // The premise of the stick damping: joints 4-6 intersect at the stick point, so their
    // columns of the linear Jacobian are zero and their damping does not act on the stick.
    let arm = MasterArm::new(defaults::master_arm());
    let mut rng = Rng::new(7);
    for _ in 0..200 {
        let q = rng.within(&arm.params.joint_min, &arm.params.joint_max);
        let j = geometric(&arm, &q);
        for c in 3..6 {
            for r in 0..3 {
                assert!(j[(r, c)].abs() < 1e-15, "J[{r}][{c}] = {} at {q:?}", j[(r, c)]);
            }
        }
    }
}

#[test]
fn stick_damping_is_the_smallest_damping_over_directions() {
    let arm = MasterArm::new(defaults::master_arm());
    let joints = defaults::controller().master_friction.joints;
    let mut rng = Rng::new(11);
    // Partly compensated, uncompensated, over-compensated (negative net damping).
    for fraction in [0.0, 0.5, 0.8, 1.3] {
        for _ in 0..12 {
            let q = rng.within(&arm.params.joint_min, &arm.params.joint_max);
            let net = joints.map(|j| (1.0 - fraction) * j.viscous);
            let got = stick_damping(&geometric(&arm, &q), &net);
            let want = min_over_directions(&fd_jacobian(&arm, &q), &[net[0], net[1], net[2]]);
            assert!((got - want).abs() <= 1e-6 * want.abs().max(1e-3), "fraction {fraction} at {q:?}: {got} vs {want}");
            assert_eq!(got.signum(), (1.0 - fraction).signum());
        }
    }
}

#[test]
fn the_ticks_passivity_test_agrees_with_the_eigenvalue() {
    // Either side of the bound, 1 % away, at random poses and for every sign of the net damping
    // (the fast test's Sylvester criterion against the closed-form eigenvalue).
    let arm = MasterArm::new(defaults::master_arm());
    let joints = defaults::controller().master_friction.joints;
    let mut rng = Rng::new(12);
    for fraction in [0.0, 0.5, 0.9, 1.0, 1.3] {
        for _ in 0..20 {
            let q = rng.within(&arm.params.joint_min, &arm.params.joint_max);
            let (j, net) = (geometric(&arm, &q), joints.map(|j| (1.0 - fraction) * j.viscous));
            let b = stick_damping(&j, &net);
            for d in [b * 0.99, b * 1.01, -b, 0.0, -1.0, 1.0, f64::NAN] {
                assert_eq!(stick_damping_exceeds(&j, &net, d), b > d, "fraction {fraction}, d {d}, b {b} at {q:?}");
            }
        }
    }
    // A zero Jacobian cannot be moved (infinitely damped); a NaN one is never passive.
    let b = [0.004, 0.005, 0.5, 7.0, 7.0, 7.0];
    assert!(stick_damping_exceeds(&Matrix6::zeros(), &b, 1e9));
    assert!(!stick_damping_exceeds(&Matrix6::from_element(f64::NAN), &b, 1.0));
}

#[test]
fn stick_damping_in_closed_form_for_orthogonal_columns() {
    // Columns along the axes with lengths r_i: D = diag(b_i / r_i^2).
    let mut j = Matrix6::zeros();
    let r = [0.4, 0.3, 1.0];
    for i in 0..3 {
        j[(i, i)] = r[i];
        j[(3 + i, 3 + i)] = 1.0; // rotation rows: ignored
    }
    let b = [0.004, 0.005, 0.5, 7.0, 7.0, 7.0];
    let want = (0..3).map(|i| b[i] / (r[i] * r[i])).fold(f64::INFINITY, f64::min);
    assert!((stick_damping(&j, &b) - want).abs() < 1e-15);
    // A joint with no net damping that moves the stick: 0, not NaN.
    assert_eq!(stick_damping(&j, &[0.004, 0.0, 0.5, 1.0, 1.0, 1.0]), 0.0);
    // ... unless its column is zero (it does not move the stick): the others decide.
    let mut still = j;
    still[(1, 1)] = 0.0;
    let b_still = [0.004, 0.0, 0.5, 1.0, 1.0, 1.0];
    assert!((stick_damping(&still, &b_still) - 0.004 / 0.16).abs() < 1e-15);
    // A singular pose (two parallel columns) with damped joints: finite, the least-dissipation
    // damping, 1 / lambda_max(sum J_i J_i^T / b_i).
    let mut parallel = j;
    parallel[(0, 1)] = 0.3;
    parallel[(1, 1)] = 0.0;
    let a = Mat3::from_diagonal(&Vec3::new(0.16 / 0.004 + 0.09 / 0.005, 0.0, 1.0 / 0.5));
    let want = 1.0 / SymmetricEigen::new(a).eigenvalues.max();
    assert!((stick_damping(&parallel, &b) - want).abs() < 1e-12 * want);
    // Over-compensated at that singular pose: unbounded below, reported as -inf (no NaN).
    assert_eq!(stick_damping(&parallel, &b.map(|x| -x)), f64::NEG_INFINITY);
    // No joint moves the stick: it cannot be moved at all.
    assert_eq!(stick_damping(&Matrix6::zeros(), &b), f64::INFINITY);
}

#[test]
fn closed_form_eigenvalues_match_nalgebra() {
    let mut rng = Rng::new(3);
    for k in 0..2000 {
        let a = Mat3::from_fn(|_, _| rng.uniform(-2.0, 2.0));
        let mut m = a + a.transpose();
        if k % 10 == 0 {
            m = a * a.transpose() * 1e-4; // positive semi-definite, small
        }
        let e = SymmetricEigen::new(m).eigenvalues;
        let (lo, hi) = symmetric_eigen_extremes(&m);
        let scale = m.norm().max(1e-300);
        assert!((lo - e.min()).abs() < 1e-12 * scale && (hi - e.max()).abs() < 1e-12 * scale, "{m}: {lo} {hi} vs {e}");
    }
    // Diagonal and repeated eigenvalues.
    assert_eq!(symmetric_eigen_extremes(&Mat3::from_diagonal(&Vec3::new(3.0, -1.0, 2.0))), (-1.0, 3.0));
    let (lo, hi) = symmetric_eigen_extremes(&(Mat3::identity() * 2.0 + Mat3::from_element(1e-300)));
    assert!((lo - 2.0).abs() < 1e-12 && (hi - 2.0).abs() < 1e-12);
}

fn paper_cylinder() -> WallSetSpec {
    WallSetSpec::from_json(teleop_core::guidance::spec::PAPER_CYLINDER_JSON).unwrap()
}

/// The controller on the shipped data with `edit` applied to its settings.
fn controller(edit: impl FnOnce(&mut ControllerParams)) -> Controller {
    let mut p = defaults::controller();
    edit(&mut p);
    Controller::new(MasterArm::new(defaults::master_arm()), Chula3::new(defaults::chula3()), p).unwrap()
}

fn inputs_at_home(ctl: &Controller) -> TickInputs {
    let qs = ctl.slave().home_joints().unwrap().q;
    TickInputs {
        master_q: ctl.master().params.home,
        slave_theta: ctl.slave().five_bar().actuators_from_joints(&qs),
        enable: true,
        ..TickInputs::default()
    }
}

#[test]
fn the_papers_walls_are_not_passive_on_the_modelled_master() {
    // K1 T / 2 + K2 = 1.5 N.s/m, plus the 2 N.s/m free-space damper: 3.5 N.s/m needed. The
    // model's joints leave (1 - 0.8) of their viscous damping: about 0.0055 N.s/m at the stick
    // at home (joint 1's 0.005 N.m.s/rad on a 0.425 m lever). The old check compared with a
    // constant device_damping of 3 N.s/m and called the walls passive.
    let mut ctl = Controller::from_defaults();
    ctl.set_walls(paper_cylinder().walls.as_slice()).unwrap();
    let inp = inputs_at_home(&ctl);
    let out = ctl.step(&inp);
    assert!(out.status.contains(Status::WALL_NOT_PASSIVE), "{:?}", out.status);
    let report = ctl.wall_passivity(&ctl.master().jacobian(&inp.master_q));
    assert!((report.required - 3.5).abs() < 1e-12, "{report:?}");
    let lever = 0.425f64.hypot(0.010);
    let want = 0.2 * 0.005 / (lever * lever);
    assert!((report.available - want).abs() < 0.02 * want, "{report:?} vs {want}");
    // The free-space damper is no physical damping: more of it never clears the bit.
    let mut damped = controller(|p| p.master_damping.translational = 50.0);
    damped.set_walls(paper_cylinder().walls.as_slice()).unwrap();
    assert!(damped.step(&inp).status.contains(Status::WALL_NOT_PASSIVE));
    // Physical damping the joint model does not hold does count.
    let mut handle = controller(|p| p.device_damping = 3.6);
    handle.set_walls(paper_cylinder().walls.as_slice()).unwrap();
    assert!(!handle.step(&inp).status.contains(Status::WALL_NOT_PASSIVE));
    // No walls: nothing to flag, whatever the damping.
    let mut bare = controller(|p| p.master_friction.fraction = 1.5);
    assert!(!bare.step(&inp).status.contains(Status::WALL_NOT_PASSIVE));
}

#[test]
fn bit_16_is_set_exactly_where_the_check_fails_at_the_pose() {
    // The stick damping grows as the slider shortens the levers of joints 1 and 2. A wall
    // needing just over the damping at mid-travel is passive near the base, not beyond.
    let mid = {
        let ctl = Controller::from_defaults();
        let mut q = ctl.master().params.home;
        q[2] = 0.425;
        stick_damping(&ctl.master().jacobian(&q), &ctl.params().master_friction.net_viscous())
    };
    let extra = 1.0;
    let mut ctl = controller(|p| {
        p.master_damping.translational = 0.0;
        p.device_damping = extra;
    });
    let mut spec = paper_cylinder().walls.as_slice()[0];
    spec.k2 = 0.0;
    spec.k1 = 2.0 * (extra + mid) / TS;
    ctl.set_walls(&[spec]).unwrap();
    let arm = MasterArm::new(defaults::master_arm());
    let net = ctl.params().master_friction.net_viscous();
    let mut inp = inputs_at_home(&ctl);
    let (mut flagged, mut clear) = (0, 0);
    for k in 0..=40 {
        inp.master_q[2] = 0.325 + 0.2 * k as f64 / 40.0;
        let out = ctl.step(&inp);
        let q = inp.master_q;
        let b = extra + min_over_directions(&fd_jacobian(&arm, &q), &[net[0], net[1], net[2]]);
        let fails = b <= spec.k1 * TS / 2.0;
        if (b - spec.k1 * TS / 2.0).abs() < 1e-9 {
            continue; // on the bound, within the reference's precision
        }
        assert_eq!(out.status.contains(Status::WALL_NOT_PASSIVE), fails, "d3 = {}: b = {b}", q[2]);
        if fails {
            flagged += 1;
        } else {
            clear += 1;
        }
    }
    assert!(flagged > 5 && clear > 5, "{flagged} flagged, {clear} clear");
}

/// A plane wall at the slave's home x, kept out beyond it (+x), `G_p = 1`: the master's slider
/// (along x at home) pushes the stick into it.
fn plane_wall(k1: f64, k2: f64) -> WallSpec {
    let mut spec = WallSpec::from_fmu(4, [0.357, 0.0, 0.182], [-1.0, 0.0, 0.0], 0.0, k1, k2).unwrap().unwrap();
    spec.allowed = Side::Outside;
    spec
}

/// Pushes the stick into `wall` at speed `u` for `n` ticks and pulls it out for `n` ticks,
/// from the wall's surface; the observer's energy at every tick.
fn push_in_and_out(wall: WallSpec, u: f64, n: usize) -> Vec<f64> {
    // The penalty force exactly (the slave-side constraint's proxy sits 1 nm off the wall).
    let mut ctl = controller(|p| p.slave_constraint.enabled = false);
    ctl.set_walls(&[wall]).unwrap();
    let mut inp = inputs_at_home(&ctl);
    let d0 = inp.master_q[2];
    ctl.step(&inp); // anchors at home: the stick on the wall
    let mut energy = Vec::new();
    for k in 0..=2 * n {
        let depth = if k <= n { k } else { 2 * n - k } as f64 * u * TS;
        inp.master_q[2] = d0 + depth;
        inp.master_qd[2] = if k < n { u } else { -u };
        let out = ctl.step(&inp);
        energy.push(out.wall_energy);
    }
    energy
}

#[test]
fn the_observer_of_a_sampled_spring_in_closed_form() {
    let (k1, u, n) = (1000.0, 0.05, 200); // 10 mm deep at 50 mm/s
    let depth = u * n as f64 * TS;
    let e = push_in_and_out(plane_wall(k1, 0.0), u, n);
    // Deepest: the held forces -K1 x_k over x_k = k u T did -K1 (u T)^2 n (n - 1) / 2, the
    // continuous spring's -K1 d^2 / 2 plus the hold's K1 T u d / 2.
    let deepest = -k1 * (u * TS).powi(2) * (n * (n - 1)) as f64 / 2.0;
    assert!((e[n] - deepest).abs() < 1e-12, "{} vs {deepest}", e[n]);
    assert!((e[n] - (-0.5 * k1 * depth * depth + 0.5 * k1 * TS * u * depth)).abs() < 1e-12);
    // Out again: the continuous spring's energy returns to 0; the sampled one ends active by
    // exactly K1 T u d (what the device's damping must take: b >= K1 T / 2).
    let cycle = k1 * TS * u * depth;
    assert!((e[2 * n] - cycle).abs() < 1e-12 * cycle.max(1.0), "{} vs {cycle}", e[2 * n]);
    assert!(e[2 * n] > 0.0);
    // A one-sided wall damping K2 takes K2 u^2 T per tick of the way in while in contact.
    let k2 = 1.0;
    let damped = push_in_and_out(plane_wall(k1, k2), u, n);
    let taken = k2 * u * u * TS * (n - 1) as f64; // ticks 1..n-1 are in contact moving in
    assert!((damped[2 * n] - (cycle - taken)).abs() < 1e-12, "{} vs {}", damped[2 * n], cycle - taken);
    // A wall damping above K1 T / 2 makes the whole cycle passive.
    let heavy = push_in_and_out(plane_wall(k1, 2.0 * k1 * TS), u, n);
    assert!(heavy[2 * n] < 0.0);
}

#[test]
fn the_observer_restarts_with_new_walls_and_a_new_anchor_and_survives_a_snapshot() {
    let wall = plane_wall(2000.0, 0.0);
    let mut ctl = controller(|_| {});
    ctl.set_walls(&[wall]).unwrap();
    let mut inp = inputs_at_home(&ctl);
    let d0 = inp.master_q[2];
    ctl.step(&inp);
    let run = |ctl: &mut Controller, inp: &mut TickInputs, ticks: std::ops::Range<usize>| -> f64 {
        let mut e = 0.0;
        for k in ticks {
            inp.master_q[2] = d0 + 0.004 * (k as f64 * 0.01).sin().abs();
            inp.master_qd[2] = 0.0;
            e = ctl.step(inp).wall_energy;
        }
        e
    };
    let e1 = run(&mut ctl, &mut inp, 0..300);
    assert!(e1 != 0.0);
    // Save, go on, restore, go on again: bit for bit.
    let snap = ctl.snapshot();
    let ahead = run(&mut ctl, &mut inp, 300..400);
    ctl.restore(&snap).unwrap();
    assert_eq!(run(&mut ctl, &mut inp, 300..400), ahead);
    // Restored states the walls cannot have produced are refused, changing nothing.
    let before = ctl.snapshot();
    let mut far = snap;
    far.wall_energy.stick = Vec3::new(5.0, 0.0, 0.0);
    assert!(ctl.restore(&far).is_err());
    let mut huge = snap;
    huge.wall_energy.force = Vec3::new(1e300, 0.0, 0.0);
    assert!(ctl.restore(&huge).is_err());
    let mut nan = snap;
    nan.wall_energy.energy = f64::NAN;
    assert!(ctl.restore(&nan).is_err());
    assert_eq!(ctl.snapshot(), before);
    // The same walls again (as the FMU sets them with any tunable change): the account goes on.
    let kept = ctl.snapshot().wall_energy;
    ctl.set_walls(&[wall]).unwrap();
    assert_eq!(ctl.snapshot().wall_energy, kept);
    // Other walls: a new account.
    ctl.set_walls(&[plane_wall(2000.0, 1.0)]).unwrap();
    inp.master_q[2] = d0;
    assert_eq!(ctl.step(&inp).wall_energy, 0.0);
    run(&mut ctl, &mut inp, 0..150);
    // A re-anchor (clutch pressed and released): a new account from the release.
    inp.clutch = true;
    ctl.step(&inp);
    inp.clutch = false;
    assert_eq!(ctl.step(&inp).wall_energy, 0.0);
}
