//! Kinematics of both arms against independent references: hand-derived closed forms, the
//! paper's home poses, finite differences and round trips.

mod common;

use common::Rng;
use teleop_core::kinematics::{Chula3, FiveBar, IkError, MasterArm, Singularities};
use teleop_core::math::{rot_x, rot_z, rotation_angle, so3_log, Pose, Rot3, Vec3, PI};
use teleop_core::params::defaults;

const DEG: f64 = PI / 180.0;

fn master() -> MasterArm {
    MasterArm::new(defaults::master_arm())
}

fn slave() -> Chula3 {
    Chula3::new(defaults::chula3())
}

#[test]
fn master_home_is_the_papers() {
    let m = master();
    let q = [0.0, 90.0 * DEG, 0.425, 0.0, 0.0, 0.0];
    assert_eq!(m.params.home, q);
    let p = m.forward(&q).p;
    assert!((p - Vec3::new(0.425, 0.010, 0.0)).norm() < 1e-15, "{p}");
}

/// Table 1 multiplied out by hand (see the derivation in the test body).
#[test]
fn master_fk_matches_hand_derived_closed_form() {
    let m = master();
    let d2 = 0.010;
    let mut rng = Rng::new(1);
    for _ in 0..1000 {
        let q = rng.within(&m.params.joint_min, &m.params.joint_max);
        let (t1, t2, d3) = (q[0], q[1], q[2]);
        // RotZ(t1) RotX(90) RotZ(t2) ([0,0,-d2] + RotX(90) [0,0,d3]):
        let p = Vec3::new(
            t1.cos() * d3 * t2.sin() - t1.sin() * d2,
            t1.sin() * d3 * t2.sin() + t1.cos() * d2,
            -d3 * t2.cos(),
        );
        // Orientation: the product of the elementary rotations of each row.
        let r = rot_z(t1)
            * rot_x(PI / 2.0)
            * rot_z(t2)
            * rot_x(PI / 2.0)
            * rot_z(q[3])
            * rot_x(PI / 2.0)
            * rot_z(q[4])
            * rot_x(PI / 2.0)
            * rot_z(q[5]);
        let fk = m.forward(&q);
        assert!((fk.p - p).norm() < 1e-14);
        assert!((fk.r.matrix() - r.matrix()).norm() < 1e-14);
    }
}

/// `[v; w] = J qd` against central differences of the forward kinematics.
fn check_jacobian_by_finite_differences(
    fk: impl Fn(&[f64; 6]) -> Pose,
    jac: impl Fn(&[f64; 6]) -> nalgebra::Matrix6<f64>,
    q: &[f64; 6],
) {
    let h = 1e-6;
    let j = jac(q);
    for i in 0..6 {
        let (mut qp, mut qm) = (*q, *q);
        qp[i] += h;
        qm[i] -= h;
        let (fp, fm) = (fk(&qp), fk(&qm));
        let v = (fp.p - fm.p) / (2.0 * h);
        // angular velocity: log(R(q+h) R(q-h)^T) / 2h
        let w = so3_log(&(fp.r * fm.r.inverse())) / (2.0 * h);
        for k in 0..3 {
            assert!((j[(k, i)] - v[k]).abs() < 1e-8, "v col {i} row {k}: {} vs {}", j[(k, i)], v[k]);
            assert!((j[(k + 3, i)] - w[k]).abs() < 1e-8, "w col {i} row {k}: {} vs {}", j[(k + 3, i)], w[k]);
        }
    }
}

#[test]
fn master_jacobian_matches_finite_differences() {
    let m = master();
    let mut rng = Rng::new(2);
    for _ in 0..200 {
        let q = rng.within(&m.params.joint_min, &m.params.joint_max);
        check_jacobian_by_finite_differences(|q| m.forward(q), |q| m.jacobian(q), &q);
    }
}

#[test]
fn master_torques_do_the_work_of_the_wrench() {
    // Virtual work: tau . qd = f . v + m . w for every qd.
    let m = master();
    let mut rng = Rng::new(3);
    for _ in 0..200 {
        let q = rng.within(&m.params.joint_min, &m.params.joint_max);
        let qd = rng.within(&[-1.0; 6], &[1.0; 6]);
        let f = Vec3::new(rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0));
        let mo = Vec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
        let s = m.state(&q, &qd);
        let tau = m.joint_torques(&s.jacobian, &f, &mo);
        let power_joint: f64 = (0..6).map(|i| tau[i] * qd[i]).sum();
        // v and w by finite differences along qd, independent of J.
        let h = 1e-6;
        let qp: [f64; 6] = core::array::from_fn(|i| q[i] + h * qd[i]);
        let qm: [f64; 6] = core::array::from_fn(|i| q[i] - h * qd[i]);
        let (fp, fm) = (m.forward(&qp), m.forward(&qm));
        let v = (fp.p - fm.p) / (2.0 * h);
        let w = so3_log(&(fp.r * fm.r.inverse())) / (2.0 * h);
        assert!((power_joint - (f.dot(&v) + mo.dot(&w))).abs() < 1e-7);
    }
}

#[test]
fn chula3_home_is_the_papers_and_inside_the_limits() {
    let s = slave();
    let home = s.home_joints().expect("home reachable");
    let p = s.forward(&home.q);
    assert!((p.p - Vec3::new(0.357, 0.0, 0.182)).norm() < 1e-12);
    // pointing down
    assert!((p.r.matrix().column(2) - Vec3::new(0.0, 0.0, -1.0)).norm() < 1e-12);
    assert!(s.within_limits(&home.q));
    assert!(home.near.is_empty(), "home must be away from singularities: {:?}", home.near);
    // near the middle: at least 25 % of each range from either limit
    for i in 0..6 {
        let (lo, hi) = (s.params.joint_min[i], s.params.joint_max[i]);
        let frac = (home.q[i] - lo) / (hi - lo);
        assert!((0.25..=0.75).contains(&frac), "joint {} at {:.2} of its range", i + 1, frac);
    }
}

/// Chula III position from the arm-plane geometry, written independently of the DH code:
/// the upper arm leaves the shoulder at elevation `-theta2`, the forearm at right angles below
/// it when `theta3 = 0`.
#[test]
fn chula3_fk_matches_planar_closed_form() {
    let s = slave();
    let (h, l2, l3, lt) = (s.params.shoulder_height, s.params.upper_arm, s.params.forearm, s.params.tool);
    let mut rng = Rng::new(4);
    for _ in 0..1000 {
        let q = rng.within(&s.params.joint_min, &s.params.joint_max);
        let t23 = q[1] + q[2];
        let r = l2 * q[1].cos() - l3 * t23.sin();
        let z = h - l2 * q[1].sin() - l3 * t23.cos();
        let wc = Vec3::new(r * q[0].cos(), r * q[0].sin(), z);
        let fk = s.forward(&q);
        let wc_fk = fk.p - fk.r.matrix().column(2) * lt;
        assert!((wc - wc_fk).norm() < 1e-14);
    }
}

#[test]
fn chula3_jacobian_matches_finite_differences() {
    let s = slave();
    let mut rng = Rng::new(5);
    for _ in 0..200 {
        let q = rng.within(&s.params.joint_min, &s.params.joint_max);
        check_jacobian_by_finite_differences(|q| s.forward(q), |q| s.jacobian(q), &q);
    }
}

#[test]
fn five_bar_round_trips_and_its_jacobian_is_right() {
    let fb = FiveBar { phi3_offset: 0.3 };
    let mut rng = Rng::new(6);
    for _ in 0..1000 {
        let a = rng.within(&[-3.0; 6], &[3.0; 6]);
        let q = fb.joints_from_actuators(&a);
        let back = fb.actuators_from_joints(&q);
        for i in 0..6 {
            assert!((a[i] - back[i]).abs() < 1e-15);
        }
        // the parallelogram: phi3 is the forearm's absolute angle
        assert!((a[2] - (q[1] + q[2] + 0.3)).abs() < 1e-15);
        // rates and Jacobian against differences
        let ad = rng.within(&[-1.0; 6], &[1.0; 6]);
        let h = 1e-7;
        let ap: [f64; 6] = core::array::from_fn(|i| a[i] + h * ad[i]);
        let qp = fb.joints_from_actuators(&ap);
        let qd = fb.joint_rates(&ad);
        let jad = fb.jacobian() * nalgebra::Vector6::from_column_slice(&ad);
        for i in 0..6 {
            let fd = (qp[i] - q[i]) / h;
            assert!((qd[i] - fd).abs() < 1e-7 && (jad[i] - fd).abs() < 1e-7);
        }
        let back_rates = fb.actuator_rates(&qd);
        // torques: virtual work tau_a . ad = tau_q . qd, and the two maps are inverse
        let tau_q = rng.within(&[-10.0; 6], &[10.0; 6]);
        let tau_a = fb.actuator_torques(&tau_q);
        let wa: f64 = (0..6).map(|i| tau_a[i] * ad[i]).sum();
        let wq: f64 = (0..6).map(|i| tau_q[i] * qd[i]).sum();
        assert!((wa - wq).abs() < 1e-12);
        let tq = fb.joint_torques(&tau_a);
        for i in 0..6 {
            assert!((tq[i] - tau_q[i]).abs() < 1e-12);
            assert!((back_rates[i] - ad[i]).abs() < 1e-15);
        }
    }
}

fn pose_error(a: &Pose, b: &Pose) -> (f64, f64) {
    ((a.p - b.p).norm(), rotation_angle(&a.r, &b.r))
}

/// IK ∘ FK at 10^5 random reachable poses: the pose comes back to 1e-9 m and 1e-9 rad, and
/// with the current configuration near the sampled one, the sampled branch comes back.
#[test]
fn chula3_ik_round_trips_at_100k_random_poses() {
    let s = slave();
    let mut rng = Rng::new(7);
    let (mut worst_p, mut worst_r) = (0.0f64, 0.0f64);
    let mut same_branch = 0;
    let n = 100_000;
    for _ in 0..n {
        let q = rng.within(&s.params.joint_min, &s.params.joint_max);
        let pose = s.forward(&q);
        let current: [f64; 6] = core::array::from_fn(|i| q[i] + rng.uniform(-0.01, 0.01));
        let sol = s.inverse(&pose, &current).expect("a pose made by FK within the limits is reachable");
        assert!(s.within_limits(&sol.q));
        let (ep, er) = pose_error(&s.forward(&sol.q), &pose);
        worst_p = worst_p.max(ep);
        worst_r = worst_r.max(er);
        let dq: f64 = (0..6).map(|i| (sol.q[i] - q[i]).abs()).fold(0.0, f64::max);
        if dq < 1e-6 {
            same_branch += 1;
        }
    }
    assert!(worst_p <= 1e-9 && worst_r <= 1e-9, "worst {worst_p:e} m, {worst_r:e} rad");
    // Only wrist-singular samples (theta5 ~ 0, where theta4/theta6 split freely) may differ.
    assert!(same_branch as f64 >= 0.999 * n as f64, "{same_branch} of {n} on the sampled branch");
}

#[test]
fn chula3_ik_finds_all_eight_branches() {
    let s = slave();
    let q = [0.4, -0.5, 0.3, 0.7, 0.9, -0.4];
    let pose = s.forward(&q);
    let all = s.inverse_all(&pose, &q).unwrap();
    assert_eq!(all.count, 8);
    for cand in &all.q[..all.count] {
        let (ep, er) = pose_error(&s.forward(cand), &pose);
        assert!(ep < 1e-12 && er < 1e-12);
    }
    // eight distinct configurations
    for i in 0..8 {
        for j in 0..i {
            let d: f64 = (0..6).map(|k| (all.q[i][k] - all.q[j][k]).abs()).sum();
            assert!(d > 1e-3);
        }
    }
}

#[test]
fn chula3_ik_refuses_unreachable_and_limit_violating_poses() {
    let s = slave();
    let far = Pose { p: Vec3::new(1.5, 0.0, 0.3), r: Rot3::identity() };
    match s.inverse(&far, &[0.0; 6]) {
        Err(IkError::Unreachable { excess }) => assert!(excess > 0.5),
        other => panic!("{other:?}"),
    }
    let nan = Pose { p: Vec3::new(f64::NAN, 0.0, 0.3), r: Rot3::identity() };
    assert_eq!(s.inverse(&nan, &[0.0; 6]), Err(IkError::NonFinite));
    // Reachable, but every branch needs a joint beyond its limits: narrow the limits to
    // +-0.05 rad around home and ask for joint 5 moved by 0.2 rad.
    let mut p = defaults::chula3();
    let home = s.home_joints().unwrap().q;
    for i in 0..6 {
        p.joint_min[i] = home[i] - 0.05;
        p.joint_max[i] = home[i] + 0.05;
    }
    let narrow = Chula3::new(p);
    let mut q = home;
    q[4] += 0.2;
    assert!(matches!(narrow.inverse(&s.forward(&q), &home), Err(IkError::JointLimits)));
    assert!(narrow.inverse(&s.forward(&home), &home).is_ok());
}

#[test]
fn chula3_ik_flags_singularities_and_still_solves_them() {
    let s = slave();
    let mut q = s.home_joints().unwrap().q;
    q[4] = 0.0; // wrist singular: joints 4 and 6 aligned
    q[3] = 0.3;
    let pose = s.forward(&q);
    let sol = s.inverse(&pose, &q).unwrap();
    assert!(sol.near.contains(Singularities::WRIST));
    let (ep, er) = pose_error(&s.forward(&sol.q), &pose);
    assert!(ep < 1e-12 && er < 1e-12);
    // joint 4 held at the current value through the singularity
    assert!((sol.q[3] - 0.3).abs() < 1e-12);

    // Elbow stretched: theta3 = -90°.
    let mut q = s.home_joints().unwrap().q;
    q[2] = -PI / 2.0 + 1e-4;
    let sol = s.inverse(&s.forward(&q), &q).unwrap();
    assert!(sol.near.contains(Singularities::ELBOW));
}

/// The branch-and-bound `inverse` against brute force over `inverse_all` (the limits of the
/// data file lie within (-pi, pi), so each candidate has one representative to compare).
#[test]
fn chula3_nearest_solution_equals_brute_force() {
    let s = slave();
    let w = s.params.ik_weights;
    let mut rng = Rng::new(8);
    for _ in 0..20_000 {
        let q = rng.within(&s.params.joint_min, &s.params.joint_max);
        let pose = s.forward(&q);
        // anywhere, not only near q: exercises every branch
        let current = rng.within(&s.params.joint_min, &s.params.joint_max);
        let all = s.inverse_all(&pose, &current).unwrap();
        let brute = all.q[..all.count]
            .iter()
            .filter(|c| s.within_limits(c))
            .map(|c| (c, (0..6).map(|i| w[i] * (c[i] - current[i]).powi(2)).sum::<f64>()))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(c, _)| *c);
        match (s.inverse(&pose, &current), brute) {
            (Ok(sol), Some(b)) => {
                let d: f64 = (0..6).map(|i| (sol.q[i] - b[i]).abs()).fold(0.0, f64::max);
                assert!(d < 1e-9, "{:?} vs {:?}", sol.q, b);
            }
            (Err(IkError::JointLimits), None) => {}
            (got, want) => panic!("{got:?} vs {want:?}"),
        }
    }
}

/// The two-block joint rates reproduce the twist through the full 6×6 Jacobian (λ = 0,
/// away from singularities), and stay bounded at one with λ > 0.
#[test]
fn chula3_block_joint_rates_invert_the_jacobian() {
    let s = slave();
    let mut rng = Rng::new(9);
    let mut checked = 0;
    for _ in 0..5000 {
        let q = rng.within(&s.params.joint_min, &s.params.joint_max);
        let frames = s.chain().frames(&q);
        let j = s.jacobian(&q);
        if j.determinant().abs() < 1e-4 {
            continue;
        }
        let qd = rng.within(&[-1.0; 6], &[1.0; 6]);
        let twist = j * nalgebra::Vector6::from_column_slice(&qd);
        let v = Vec3::new(twist[0], twist[1], twist[2]);
        let w = Vec3::new(twist[3], twist[4], twist[5]);
        let back = s.joint_rates(&frames, &v, &w, 0.0);
        for i in 0..6 {
            assert!((back[i] - qd[i]).abs() < 1e-8, "joint {i}: {} vs {}", back[i], qd[i]);
        }
        checked += 1;
    }
    assert!(checked > 4000);
    let mut q = s.home_joints().unwrap().q;
    q[4] = 0.0; // wrist singular
    let frames = s.chain().frames(&q);
    let r = s.joint_rates(&frames, &Vec3::new(0.0, 0.1, 0.0), &Vec3::new(0.3, 0.0, 0.0), 0.01);
    assert!(r.iter().all(|x| x.is_finite() && x.abs() < 100.0), "{r:?}");
}
