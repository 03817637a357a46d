//! Against textbook closed forms: a one-link pendulum and Spong's two-link planar arm.
//!
//! Both swing in the base x-y plane about base z (modified DH with every `alpha = 0`), with
//! gravity along base -y, angles measured from +x: the textbook set-up.

mod common;

use common::{max_diff, Rng};
use nalgebra::{Matrix2, Vector2};
use plant_fmus::dynamics::{Chain, ChainDynamics, LinkInertia};
use teleop_core::kinematics::dh::{DhChain, DhLink, JointKind};
use teleop_core::{Mat3, Pose, Vec3};

const G: f64 = 9.81;

fn planar_link(a: f64) -> DhLink {
    DhLink { alpha: 0.0, a, d: 0.0, theta: 0.0, kind: JointKind::Revolute }
}

/// A link whose centre of mass is `lc` along its own x axis, with `izz` about the centre of mass
/// and deliberately non-zero products of inertia, which must not reach a z-axis joint.
fn rod(mass: f64, lc: f64, izz: f64) -> LinkInertia {
    let inertia =
        Mat3::new(0.4 * izz, 0.1 * izz, -0.05 * izz, 0.1 * izz, izz, 0.08 * izz, -0.05 * izz, 0.08 * izz, izz);
    LinkInertia::new(mass, Vec3::new(lc, 0.0, 0.0), inertia).expect("valid rod")
}

/// `(m lc^2 + Izz + armature) qdd = -m g lc cos(q) + tau`: the link at angle `q` from +x has its
/// centre of mass at height `lc sin(q)`, so gravity's torque about z is `-m g lc cos(q)`.
#[test]
fn one_link_pendulum_matches_its_closed_form() {
    let (m, lc, izz, armature) = (1.3, 0.27, 0.021, 0.004);
    let kinematics = DhChain { links: [planar_link(0.0)], tool: Pose::identity() };
    let dynamics = ChainDynamics { links: [rod(m, lc, izz)], armature: [armature], gravity: Vec3::new(0.0, -G, 0.0) };
    let chain = Chain::new(kinematics, dynamics).expect("pendulum");
    let mut rng = Rng::new(10);
    for _ in 0..100 {
        let (q, qd, tau) = (rng.uniform(-3.2, 3.2), rng.uniform(-5.0, 5.0), rng.uniform(-4.0, 4.0));
        let inertia = m * lc * lc + izz + armature;
        let expected = (-m * G * lc * q.cos() + tau) / inertia;
        let qdd = chain.forward_dynamics(&[q], &[qd], &[tau], None)[0];
        assert!((qdd - expected).abs() < 1e-12 * (1.0 + expected.abs()), "{qdd} vs {expected}");
        assert!((chain.mass_matrix(&[q])[(0, 0)] - inertia).abs() < 1e-15);
        let e = chain.energy(&[q], &[qd]);
        assert!((e.kinetic - 0.5 * inertia * qd * qd).abs() < 1e-13);
        assert!((e.potential - m * G * lc * q.sin()).abs() < 1e-13);
    }
}

/// Spong, Hutchinson & Vidyasagar, *Robot Modeling and Control*, the two-link planar arm:
/// `d11 = m1 lc1^2 + m2 (l1^2 + lc2^2 + 2 l1 lc2 cos q2) + I1 + I2`,
/// `d12 = d21 = m2 (lc2^2 + l1 lc2 cos q2) + I2`, `d22 = m2 lc2^2 + I2`;
/// with `h = -m2 l1 lc2 sin q2`: `C = [[h qd2, h (qd1 + qd2)], [-h qd1, 0]]`;
/// `g1 = (m1 lc1 + m2 l1) g cos q1 + m2 lc2 g cos(q1 + q2)`, `g2 = m2 lc2 g cos(q1 + q2)`.
#[test]
fn two_link_planar_arm_matches_spong() {
    let (m1, m2, l1, lc1, lc2, i1, i2) = (1.7, 0.9, 0.45, 0.21, 0.17, 0.035, 0.012);
    let kinematics = DhChain { links: [planar_link(0.0), planar_link(l1)], tool: Pose::identity() };
    let dynamics = ChainDynamics {
        links: [rod(m1, lc1, i1), rod(m2, lc2, i2)],
        armature: [0.0; 2],
        gravity: Vec3::new(0.0, -G, 0.0),
    };
    let chain = Chain::new(kinematics, dynamics).expect("two-link arm");
    let mut rng = Rng::new(11);
    for _ in 0..100 {
        let q = rng.symmetric::<2>(3.2);
        let qd = rng.symmetric::<2>(4.0);
        let qdd = rng.symmetric::<2>(10.0);
        let (c2, s2) = (q[1].cos(), q[1].sin());
        let d11 = m1 * lc1 * lc1 + m2 * (l1 * l1 + lc2 * lc2 + 2.0 * l1 * lc2 * c2) + i1 + i2;
        let d12 = m2 * (lc2 * lc2 + l1 * lc2 * c2) + i2;
        let d22 = m2 * lc2 * lc2 + i2;
        let mass = Matrix2::new(d11, d12, d12, d22);
        let h = -m2 * l1 * lc2 * s2;
        let coriolis = Matrix2::new(h * qd[1], h * (qd[0] + qd[1]), -h * qd[0], 0.0);
        let c12 = (q[0] + q[1]).cos();
        let gravity = Vector2::new((m1 * lc1 + m2 * l1) * G * q[0].cos() + m2 * lc2 * G * c12, m2 * lc2 * G * c12);

        let m = chain.mass_matrix(&q);
        assert!((m - mass).amax() < 1e-14, "M {m} vs {mass}");
        let expected: [f64; 2] = (mass * Vector2::from(qdd) + coriolis * Vector2::from(qd) + gravity).into();
        let tau = chain.rnea(&q, &qd, &qdd, None);
        assert!(max_diff(&tau, &expected) < 1e-12, "tau {tau:?} vs {expected:?}");
        let g: [f64; 2] = gravity.into();
        assert!(max_diff(&chain.gravity_torques(&q), &g) < 1e-13);

        // Forward dynamics against the closed form solved by hand: qdd = M^-1 (tau - C qd - g).
        let applied = rng.symmetric::<2>(5.0);
        let rhs = Vector2::from(applied) - coriolis * Vector2::from(qd) - gravity;
        let det = d11 * d22 - d12 * d12;
        let expected_qdd = [(d22 * rhs[0] - d12 * rhs[1]) / det, (d11 * rhs[1] - d12 * rhs[0]) / det];
        let qdd_aba = chain.forward_dynamics(&q, &qd, &applied, None);
        assert!(max_diff(&qdd_aba, &expected_qdd) < 1e-11, "{qdd_aba:?} vs {expected_qdd:?}");
    }
}
