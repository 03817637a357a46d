//! Path generation (paper §4): Euler conversions, the two orientation modes and the
//! translational map, against closed forms and invariants.

mod common;

use common::Rng;
use teleop_core::mapping::{Mapping, OrientationMode, PositionGain};
use teleop_core::math::{rot_y, rot_z, rotation_angle, so3_exp, so3_log, EulerZyz, Mat3, Pose, Rot3, Vec3, PI};

fn random_rotation(rng: &mut Rng) -> Rot3 {
    // Uniform-enough: random axis times random angle in [0, pi).
    let axis = Vec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)).normalize();
    so3_exp(&(axis * rng.uniform(0.0, PI * 0.999)))
}

#[test]
fn zyz_round_trips_away_from_the_singularity() {
    let mut rng = Rng::new(11);
    for _ in 0..100_000 {
        let e =
            EulerZyz { alpha: rng.uniform(-PI, PI), beta: rng.uniform(0.01, PI - 0.01), gamma: rng.uniform(-PI, PI) };
        let r = e.to_rotation();
        // the matrix is Craig's RotZ RotY RotZ, and orthonormal
        let reference = rot_z(e.alpha) * rot_y(e.beta) * rot_z(e.gamma);
        assert!((r.matrix() - reference.matrix()).norm() < 1e-14);
        let (back, degenerate) = EulerZyz::from_rotation(&r, 0.0);
        assert!(!degenerate);
        assert!((back.alpha - e.alpha).abs() < 1e-12);
        assert!((back.beta - e.beta).abs() < 1e-12);
        assert!((back.gamma - e.gamma).abs() < 1e-12);
    }
}

#[test]
fn zyz_at_beta_zero_and_pi_keeps_the_hint_and_the_rotation() {
    for (beta, alpha, gamma) in [(0.0, 0.4, -1.2), (PI, -0.7, 2.0)] {
        let r = EulerZyz { alpha, beta, gamma }.to_rotation();
        for hint in [0.0, 1.0, alpha] {
            let (e, degenerate) = EulerZyz::from_rotation(&r, hint);
            assert!(degenerate);
            assert_eq!(e.alpha, hint, "alpha takes the hint");
            assert_eq!(e.beta, beta);
            // The rotation is reproduced exactly whatever the split of alpha and gamma.
            assert!(rotation_angle(&e.to_rotation(), &r) < 1e-12);
        }
        // Craig's convention with hint 0: beta = 0 gives gamma = alpha + gamma.
        let (e, _) = EulerZyz::from_rotation(&r, 0.0);
        let expect = if beta == 0.0 { alpha + gamma } else { gamma - alpha };
        assert!((e.gamma - expect).abs() < 1e-12);
    }
}

#[test]
fn the_papers_printed_zyz_matrix_is_not_a_rotation_but_ours_is() {
    // The paper prints r21 = sa cb cg - ca sg and r22 = -sa cb sg - ca cg; Craig's has +.
    let (a, b, g): (f64, f64, f64) = (0.3, 0.8, 1.1);
    let (sa, ca, sb, cb, sg, cg) = (a.sin(), a.cos(), b.sin(), b.cos(), g.sin(), g.cos());
    let printed = Mat3::new(
        ca * cb * cg - sa * sg,
        -ca * cb * sg - sa * cg,
        ca * sb,
        sa * cb * cg - ca * sg,
        -sa * cb * sg - ca * cg,
        sa * sb,
        -sb * cg,
        sb * sg,
        cb,
    );
    assert!((printed.transpose() * printed - Mat3::identity()).norm() > 0.1);
    let ours = EulerZyz { alpha: a, beta: b, gamma: g }.to_rotation();
    assert!((ours.matrix().transpose() * ours.matrix() - Mat3::identity()).norm() < 1e-15);
}

#[test]
fn so3_log_inverts_exp_up_to_pi() {
    let mut rng = Rng::new(12);
    for _ in 0..20_000 {
        let axis = Vec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)).normalize();
        let angle = rng.uniform(0.0, PI - 1e-7);
        let w = axis * angle;
        let back = so3_log(&so3_exp(&w));
        assert!((back - w).norm() < 1e-8, "{angle}: {}", (back - w).norm());
    }
    // near pi, where the antisymmetric part vanishes
    let w = Vec3::new(0.0, 0.6, 0.8) * (PI - 1e-9);
    assert!((so3_log(&so3_exp(&w)) - w).norm() < 1e-6);
}

fn anchored(gp: PositionGain, gr: f64, mode: OrientationMode, m: &Pose, s: &Pose) -> Mapping {
    let mut map = Mapping::new(gp, gr, mode);
    map.anchor(m, s);
    map
}

#[test]
fn translation_is_x_sr_plus_gp_times_master_displacement() {
    let mut rng = Rng::new(13);
    let gp = PositionGain(Mat3::new(2.0, 0.1, 0.0, -0.2, 0.5, 0.0, 0.0, 0.3, 3.0));
    let m0 = Pose { p: Vec3::new(0.425, 0.01, 0.0), r: Rot3::identity() };
    let s0 = Pose { p: Vec3::new(0.357, 0.0, 0.182), r: random_rotation(&mut rng) };
    let mut map = anchored(gp, 1.0, OrientationMode::So3, &m0, &s0);
    for _ in 0..1000 {
        let dx = Vec3::new(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1));
        let out = map.map(&Pose { p: m0.p + dx, r: random_rotation(&mut rng) });
        let expect = s0.p + gp.0 * dx;
        assert!((out.pose.p - expect).norm() < 1e-15);
    }
}

#[test]
fn so3_mode_with_unit_gain_reproduces_the_masters_relative_rotation() {
    let mut rng = Rng::new(14);
    for _ in 0..10_000 {
        let (rm0, rs0, rm) = (random_rotation(&mut rng), random_rotation(&mut rng), random_rotation(&mut rng));
        let mut map = anchored(
            PositionGain::scalar(1.0),
            1.0,
            OrientationMode::So3,
            &Pose { p: Vec3::zeros(), r: rm0 },
            &Pose { p: Vec3::zeros(), r: rs0 },
        );
        let out = map.map(&Pose { p: Vec3::zeros(), r: rm });
        // R_sd R_sr^T = R_m R_mr^T
        let lhs = out.pose.r * rs0.inverse();
        let rhs = rm * rm0.inverse();
        assert!(rotation_angle(&lhs, &rhs) < 1e-9);
    }
}

#[test]
fn so3_mode_at_unit_gain_is_the_general_formula_at_its_limit() {
    // G_r = 1 takes a direct form; G_r a hair off it takes exp, log and the left Jacobians.
    let mut rng = Rng::new(18);
    for _ in 0..2000 {
        let (rm0, rs0, rm) = (random_rotation(&mut rng), random_rotation(&mut rng), random_rotation(&mut rng));
        if rotation_angle(&rm, &rm0) > 3.0 {
            continue; // near a half turn the logarithm's axis is ill-conditioned
        }
        let map_at = |gr: f64| {
            let (m0, s0) = (Pose { p: Vec3::zeros(), r: rm0 }, Pose { p: Vec3::zeros(), r: rs0 });
            anchored(PositionGain::scalar(1.0), gr, OrientationMode::So3, &m0, &s0)
                .map(&Pose { p: Vec3::zeros(), r: rm })
        };
        let (direct, general) = (map_at(1.0), map_at(1.0 + 1e-12));
        assert!(rotation_angle(&direct.pose.r, &general.pose.r) < 1e-9);
        assert!((direct.angular_rate - general.angular_rate).norm() < 1e-9);
        assert_eq!(direct.angular_rate, Mat3::identity());
    }
}

#[test]
fn so3_mode_scales_the_rotation_angle_by_gr() {
    let axis = Vec3::new(0.0, 0.6, 0.8);
    for gr in [0.5, 2.0, 3.0] {
        let mut map =
            anchored(PositionGain::scalar(gr), gr, OrientationMode::So3, &Pose::identity(), &Pose::identity());
        let out = map.map(&Pose { p: Vec3::zeros(), r: so3_exp(&(axis * 0.2)) });
        assert!((so3_log(&out.pose.r) - axis * 0.2 * gr).norm() < 1e-12);
    }
}

#[test]
fn paper_zyz_mode_adds_scaled_euler_differences() {
    let mut rng = Rng::new(15);
    for _ in 0..10_000 {
        let em0 =
            EulerZyz { alpha: rng.uniform(-1.0, 1.0), beta: rng.uniform(0.3, 2.8), gamma: rng.uniform(-1.0, 1.0) };
        let es0 =
            EulerZyz { alpha: rng.uniform(-1.0, 1.0), beta: rng.uniform(0.3, 2.8), gamma: rng.uniform(-1.0, 1.0) };
        let d = Vec3::new(rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1));
        let gr = rng.uniform(0.5, 3.0);
        let em = EulerZyz { alpha: em0.alpha + d.x, beta: em0.beta + d.y, gamma: em0.gamma + d.z };
        let mut map = anchored(
            PositionGain::scalar(1.0),
            gr,
            OrientationMode::PaperZyz,
            &Pose { p: Vec3::zeros(), r: em0.to_rotation() },
            &Pose { p: Vec3::zeros(), r: es0.to_rotation() },
        );
        let out = map.map(&Pose { p: Vec3::zeros(), r: em.to_rotation() });
        let expect = EulerZyz { alpha: es0.alpha + gr * d.x, beta: es0.beta + gr * d.y, gamma: es0.gamma + gr * d.z };
        assert!(rotation_angle(&out.pose.r, &expect.to_rotation()) < 1e-9);
        assert!(!out.euler_degenerate);
    }
}

#[test]
fn re_anchoring_at_the_current_target_does_not_move_it() {
    let mut rng = Rng::new(16);
    for mode in [OrientationMode::So3, OrientationMode::PaperZyz] {
        let m0 = Pose { p: Vec3::new(0.425, 0.01, 0.0), r: random_rotation(&mut rng) };
        let s0 = Pose { p: Vec3::new(0.357, 0.0, 0.182), r: random_rotation(&mut rng) };
        let mut map = anchored(PositionGain::scalar(1.0), 1.0, mode, &m0, &s0);
        let m1 = Pose { p: m0.p + Vec3::new(0.02, -0.01, 0.03), r: random_rotation(&mut rng) };
        let before = map.map(&m1).pose;
        // a gain change: re-anchor at (master now, target now)
        map.set_gains(PositionGain::scalar(3.0), 3.0);
        map.anchor(&m1, &before);
        let after = map.map(&m1).pose;
        assert!((after.p - before.p).norm() < 1e-15);
        assert!(rotation_angle(&after.r, &before.r) < 1e-9);
        // and from there it moves with the new gain
        let m2 = Pose { p: m1.p + Vec3::new(0.001, 0.0, 0.0), r: m1.r };
        assert!((map.map(&m2).pose.p - (before.p + Vec3::new(0.003, 0.0, 0.0))).norm() < 1e-15);
    }
}
