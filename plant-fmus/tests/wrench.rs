//! The tool wrench and the payload against teleop-core's kinematics: `J^T` from its Jacobian, and
//! the power identity with the tool twist from finite differences of its forward kinematics.

mod common;

use common::{dot, for_random_states, max_abs, max_diff, test_chains, Rng};
use nalgebra::SMatrix;
use plant_fmus::dynamics::{Chain, Wrench};
use teleop_core::math::{skew, so3_log};
use teleop_core::Vec3;

/// The joint torques a wrench produces, read off RNEA: with the wrench, the same motion needs
/// `J^T [F; M]` less torque.
fn wrench_torques(chain: &Chain<6>, rng: &mut Rng) -> ([f64; 6], [f64; 6], Wrench, [f64; 6]) {
    let q = rng.configuration(chain);
    let qd = rng.rates(chain, 2.0);
    let qdd = rng.symmetric::<6>(5.0);
    let wrench = rng.wrench(20.0, 2.0);
    let free = chain.rnea(&q, &qd, &qdd, None);
    let pushed = chain.rnea(&q, &qd, &qdd, Some(&wrench));
    (q, qd, wrench, core::array::from_fn(|i| free[i] - pushed[i]))
}

#[test]
fn wrench_enters_as_jacobian_transpose() {
    for_random_states(30, 100, |name, chain, rng| {
        let (q, _qd, w, tau_w) = wrench_torques(chain, rng);
        let jt: [f64; 6] = chain.kinematics().joint_torques(&q, &w.force, &w.moment).into();
        assert!(max_diff(&tau_w, &jt) < 1e-12 * (1.0 + max_abs(&jt)), "{name}: {tau_w:?} vs {jt:?}");
        // The same wrench in forward dynamics equals adding J^T w to the joint torques.
        let tau = rng.symmetric::<6>(3.0);
        let tau_plus: [f64; 6] = core::array::from_fn(|i| tau[i] + jt[i]);
        let qd = rng.rates(chain, 1.0);
        let a = chain.forward_dynamics(&q, &qd, &tau, Some(&w));
        let b = chain.forward_dynamics(&q, &qd, &tau_plus, None);
        assert!(max_diff(&a, &b) < 1e-12 * (1.0 + max_abs(&b)), "{name}");
    });
}

/// `qd . tau_w = F . v + M . w`, with `v` and `w` of the tool from central differences of the
/// forward kinematics along `qd`: independent of both the Jacobian and the dynamics.
#[test]
fn wrench_power_equals_joint_power() {
    for_random_states(31, 100, |name, chain, rng| {
        let (q, qd, w, tau_w) = wrench_torques(chain, rng);
        let eps = 1e-6;
        let at = |s: f64| chain.kinematics().forward(&core::array::from_fn(|i| q[i] + s * qd[i]));
        let (plus, minus) = (at(eps), at(-eps));
        let v = (plus.p - minus.p) / (2.0 * eps);
        let omega = so3_log(&(plus.r * minus.r.inverse())) / (2.0 * eps);
        let power = w.force.dot(&v) + w.moment.dot(&omega);
        let joint_power = dot(&qd, &tau_w);
        assert!((joint_power - power).abs() < 1e-7 * (1.0 + power.abs()), "{name}: {joint_power} vs {power}");
    });
}

/// A payload point mass `m` at a point of the tool frame adds `-J_p^T m g` to the gravity
/// torques and `m J_p^T J_p` to the mass matrix, `J_p = J_v - [r]x J_w` the linear-velocity
/// Jacobian of that point (`r` its offset from the tool point, base axes), from teleop-core's
/// tool Jacobian.
#[test]
fn payload_adds_a_point_mass_in_the_tool_frame() {
    for (name, chain) in test_chains() {
        for offset in [Vec3::zeros(), Vec3::new(0.02, -0.01, 0.05)] {
            let mut loaded = chain.clone();
            let mass = 2.0;
            loaded.add_payload(mass, &offset).expect("payload");
            let mut rng = Rng::new(32);
            for _ in 0..50 {
                let q = rng.configuration(&chain);
                let j = chain.kinematics().jacobian(&q);
                let r = chain.kinematics().forward(&q).r * offset;
                let jp: SMatrix<f64, 3, 6> = j.fixed_rows::<3>(0) - skew(&r) * j.fixed_rows::<3>(3);
                let weight = chain.dynamics().gravity * mass;
                let extra_g: [f64; 6] = (-(jp.transpose() * weight)).into();
                let (g0, g1) = (chain.gravity_torques(&q), loaded.gravity_torques(&q));
                let added: [f64; 6] = core::array::from_fn(|i| g1[i] - g0[i]);
                assert!(max_diff(&added, &extra_g) < 1e-12, "{name}: {added:?} vs {extra_g:?}");
                let added_m = loaded.mass_matrix(&q) - chain.mass_matrix(&q);
                assert!((added_m - jp.transpose() * jp * mass).amax() < 1e-12, "{name}");
            }
        }
    }
}
