//! The Z-Y-Z mode's rates and mapping frames: the Euler-rate matrix and the SO(3) Jacobian
//! against finite differences of the rotations they differentiate, the mapping's angular rate
//! against the finite difference of its target, and the shipped frames at both arms' homes.

mod common;

use common::Rng;
use teleop_core::controller::Status;
use teleop_core::kinematics::{Chula3, MasterArm};
use teleop_core::mapping::{Mapping, MappingFrame, MappingFrames, OrientationMode, PositionGain};
use teleop_core::math::{
    rotation_angle, so3_exp, so3_left_jacobian, so3_left_jacobian_inverse, so3_log, EulerZyz, Mat3, Pose, Rot3, Vec3,
    PI, ZYZ_RATE_MIN_SIN,
};
use teleop_core::params::{self, defaults};
use teleop_core::{Controller, TickInputs};

fn random_rotation(rng: &mut Rng) -> Rot3 {
    let axis = Vec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)).normalize();
    so3_exp(&(axis * rng.uniform(0.0, PI * 0.999)))
}

fn unit(i: usize) -> Vec3 {
    Vec3::from_fn(|k, _| if k == i { 1.0 } else { 0.0 })
}

/// The angular velocity (base frame) taking `a` to `b` in `dt`, by the logarithm.
fn rate_between(a: &Rot3, b: &Rot3, dt: f64) -> Vec3 {
    so3_log(&(b * a.inverse())) / dt
}

/// The shipped arms' home poses.
fn homes() -> (Pose, Pose) {
    let master = MasterArm::new(defaults::master_arm());
    let slave = Chula3::new(defaults::chula3());
    (master.forward(&defaults::master_arm().home), slave.forward(&slave.home_joints().unwrap().q))
}

fn shipped_mapping(gr: f64) -> Mapping {
    let (m, s) = homes();
    let mut map = Mapping::new(PositionGain::scalar(1.0), gr, OrientationMode::PaperZyz);
    map.set_frames(&defaults::controller().mapping);
    map.anchor(&m, &s);
    map
}

#[test]
fn the_euler_rate_matrix_is_the_derivative_of_the_rotation() {
    let mut rng = Rng::new(31);
    let h = 1e-6;
    for _ in 0..2000 {
        let e = EulerZyz { alpha: rng.uniform(-PI, PI), beta: rng.uniform(-PI, PI), gamma: rng.uniform(-PI, PI) };
        let ed = Vec3::new(rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0));
        let at = |s: f64| {
            EulerZyz { alpha: e.alpha + s * ed.x, beta: e.beta + s * ed.y, gamma: e.gamma + s * ed.z }.to_rotation()
        };
        let fd = rate_between(&at(-h), &at(h), 2.0 * h);
        assert!((e.rate_matrix() * ed - fd).norm() < 1e-7, "{e:?}");
    }
}

#[test]
fn the_euler_rate_inverse_is_exact_away_from_the_singularity_and_bounded_near_it() {
    let mut rng = Rng::new(32);
    for _ in 0..2000 {
        let beta = rng.uniform(ZYZ_RATE_MIN_SIN.asin() + 1e-9, PI - ZYZ_RATE_MIN_SIN.asin() - 1e-9);
        let e = EulerZyz { alpha: rng.uniform(-PI, PI), beta, gamma: rng.uniform(-PI, PI) };
        let product = e.rate_inverse(ZYZ_RATE_MIN_SIN) * e.rate_matrix();
        assert!((product - Mat3::identity()).amax() < 1e-12, "{e:?}");
    }
    // Near and at sin(beta) = 0 the exact inverse grows without bound; this one does not.
    let bound = 1.0 / ZYZ_RATE_MIN_SIN + 1.0;
    for beta in [0.0, 1e-12, 1e-6, 0.01, 0.05, 0.0999, PI - 0.05, PI - 1e-9, PI] {
        let e = EulerZyz { alpha: 0.7, beta, gamma: -0.2 };
        let inv = e.rate_inverse(ZYZ_RATE_MIN_SIN);
        assert!(inv.iter().all(|x| x.is_finite() && x.abs() <= bound), "beta {beta}: {inv}");
    }
}

#[test]
fn the_so3_left_jacobian_is_the_derivative_of_exp_and_its_inverse_inverts_it() {
    let mut rng = Rng::new(33);
    let h = 1e-6;
    for k in 0..2000 {
        // Angles from 0 to pi, with some below the series threshold.
        let axis = Vec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)).normalize();
        let angle = if k % 10 == 0 { rng.uniform(0.0, 2e-4) } else { rng.uniform(0.0, PI) };
        let w = axis * angle;
        let wd = Vec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
        let fd = rate_between(&so3_exp(&(w - wd * h)), &so3_exp(&(w + wd * h)), 2.0 * h);
        assert!((so3_left_jacobian(&w) * wd - fd).norm() < 1e-7, "{w}");
        let product = so3_left_jacobian_inverse(&w) * so3_left_jacobian(&w);
        assert!((product - Mat3::identity()).amax() < 1e-12, "{w}");
    }
}

#[test]
fn the_mapped_angular_rate_is_the_targets_derivative() {
    let mut rng = Rng::new(34);
    let h = 1e-7;
    let shipped = defaults::controller().mapping;
    for mode in [OrientationMode::PaperZyz, OrientationMode::So3] {
        for frames in [MappingFrames::default(), shipped] {
            let mut checked = 0;
            while checked < 500 {
                let gr = rng.uniform(0.3, 3.0);
                let (m0, s0, m) = (random_rotation(&mut rng), random_rotation(&mut rng), random_rotation(&mut rng));
                let mut map = Mapping::new(PositionGain::scalar(1.0), gr, mode);
                map.set_frames(&frames);
                map.anchor(&Pose { p: Vec3::zeros(), r: m0 }, &Pose { p: Vec3::zeros(), r: s0 });
                let beta_m = EulerZyz::from_rotation(&(m * frames.frame_m.rotation()), 0.0).0.beta;
                // Away from the singularity (where the rate is damped) and from the SO(3)
                // logarithm's branch cut at pi (where the target jumps).
                if beta_m.sin() < 0.2 || so3_log(&(m * m0.inverse())).norm() > 3.0 {
                    continue;
                }
                checked += 1;
                let w = Vec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0));
                let at =
                    |s: f64, map: &mut Mapping| map.map(&Pose { p: Vec3::zeros(), r: so3_exp(&(w * s)) * m }).pose.r;
                let (before, after) = (at(-h, &mut map), at(h, &mut map));
                let fd = rate_between(&before, &after, 2.0 * h);
                let mapped = map.map(&Pose { p: Vec3::zeros(), r: m });
                let err = (mapped.angular_rate * w - fd).norm();
                assert!(err < 1e-5 * (1.0 + fd.norm()), "{mode:?} G_r {gr}: {err} of {}", fd.norm());
            }
        }
    }
}

#[test]
fn the_shipped_frames_put_both_homes_at_beta_90_degrees() {
    let (m, s) = homes();
    let frames = defaults::controller().mapping;
    for (r, f) in [(m.r, frames.frame_m), (s.r, frames.frame_s)] {
        // Without the frame the tool pointing down sits on the singularity (beta = 180°).
        let (e, degenerate) = EulerZyz::from_rotation(&(r * f.rotation()), 0.0);
        assert!(!degenerate);
        assert!((e.beta - PI / 2.0).abs() < 1e-12, "{e:?}");
        // Both homes have the same angles: alpha = gamma = 0.
        assert!(e.alpha.abs() < 1e-12 && e.gamma.abs() < 1e-12, "{e:?}");
    }
    assert!(EulerZyz::from_rotation(&s.r, 0.0).1, "the tool's own angles are degenerate at home");
}

#[test]
fn a_rotation_about_each_axis_from_home_maps_without_degeneracy() {
    let (m, s) = homes();
    for gr in [0.5, 1.0, 2.0, 3.0] {
        let mut map = shipped_mapping(gr);
        for i in 0..3 {
            for angle in [-1.0, -0.3, -0.01, 0.01, 0.3, 1.0] {
                let turned = Pose { p: m.p, r: so3_exp(&(unit(i) * angle)) * m.r };
                let out = map.map(&turned);
                assert!(!out.euler_degenerate, "axis {i}, {angle} rad, G_r {gr}");
                // The target turns (a lost direction would leave it at the anchor).
                assert!(rotation_angle(&out.pose.r, &s.r) > 0.9 * (gr * angle).abs().min(0.5), "axis {i}");
            }
        }
    }
}

#[test]
fn with_unit_gain_small_rotations_from_home_map_as_in_so3_mode() {
    let (m, s) = homes();
    let mut so3 = Mapping::new(PositionGain::scalar(1.0), 1.0, OrientationMode::So3);
    so3.anchor(&m, &s);
    let mut zyz = shipped_mapping(1.0);
    let mut rng = Rng::new(35);
    for _ in 0..1000 {
        let eps = rng.uniform(1e-5, 1e-3);
        let axis = Vec3::new(rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0), rng.uniform(-1.0, 1.0)).normalize();
        let turned = Pose { p: m.p, r: so3_exp(&(axis * eps)) * m.r };
        let (a, b) = (zyz.map(&turned).pose.r, so3.map(&turned).pose.r);
        // Equal to first order: the difference is second order in the angle.
        assert!(rotation_angle(&a, &b) < 2.0 * eps * eps, "{eps}: {}", rotation_angle(&a, &b));
        assert!(rotation_angle(&a, &s.r) > 0.99 * eps);
    }
    // Without frames, at the tool's degenerate home, one direction is lost: a rotation about
    // the tool's axis and its mirror image about the base z cancel.
    let mut paper = Mapping::new(PositionGain::scalar(1.0), 1.0, OrientationMode::PaperZyz);
    paper.anchor(&m, &s);
    let rate = paper.map(&m).angular_rate;
    assert!(rate.determinant().abs() < 1e-12, "{rate}");
    assert!((zyz.map(&m).angular_rate - Mat3::identity()).amax() < 1e-12);
}

#[test]
fn the_controller_in_zyz_mode_turns_the_target_from_home_without_degeneracy() {
    let master = MasterArm::new(defaults::master_arm());
    let slave = Chula3::new(defaults::chula3());
    let mut p = defaults::controller();
    p.orientation_mode = OrientationMode::PaperZyz;
    // Without mapping frames the target starts on the singularity, and says so.
    let mut paper = p;
    paper.mapping = MappingFrames::default();
    let mut ctl = Controller::new(master, slave, paper).unwrap();
    let home = TickInputs {
        master_q: master.params.home,
        slave_theta: slave.five_bar().actuators_from_joints(&slave.home_joints().unwrap().q),
        enable: true,
        ..Default::default()
    };
    assert!(ctl.step(&home).status.contains(Status::EULER_DEGENERATE));
    for axis in 3..6 {
        let mut ctl = Controller::new(master, slave, p).unwrap();
        let mut inp = TickInputs {
            master_q: master.params.home,
            slave_theta: slave.five_bar().actuators_from_joints(&slave.home_joints().unwrap().q),
            enable: true,
            ..Default::default()
        };
        for _ in 0..200 {
            let out = ctl.step(&inp);
            assert!(!out.status.contains(Status::EULER_DEGENERATE), "joint {axis}: {:?}", out.status);
            inp.master_q[axis] += 0.002;
        }
    }
}

#[test]
fn a_mapping_frame_that_is_not_a_rotation_is_refused() {
    let id = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0];
    assert_eq!(MappingFrame::from_row_major(&id).unwrap(), MappingFrame::identity());
    let mut within = id;
    within[1] = 4e-7;
    assert!(MappingFrame::from_row_major(&within).is_ok(), "rounding of typed numbers is accepted");
    let mirror = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0];
    let scaled = id.map(|x| x * 1.01);
    let mut nan = id;
    nan[4] = f64::NAN;
    for bad in [mirror, scaled, nan, [0.0; 9]] {
        assert!(MappingFrame::from_row_major(&bad).is_err(), "{bad:?}");
    }
    // In controller.json: the error says why.
    let text = params::CONTROLLER_JSON.replace(
        "[[0.0, 0.0, 1.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0]]",
        "[[0.0, 0.0, 1.0], [0.0, 1.0, 0.0], [1.0, 0.0, 0.0]]",
    );
    assert_ne!(text, params::CONTROLLER_JSON);
    let err = params::parse::<teleop_core::controller::ControllerParams>("controller.json", &text).unwrap_err();
    assert!(err.to_string().contains("must be a rotation"), "{err}");
    // A file without the field loads, with the paper's own angles (identity frames).
    let mut value: serde_json::Value = serde_json::from_str(params::CONTROLLER_JSON).unwrap();
    value.as_object_mut().unwrap().remove("mapping");
    let old = params::parse::<teleop_core::controller::ControllerParams>("old.json", &value.to_string()).unwrap();
    assert!(old.mapping.same_as(&MappingFrames::default()));
}
