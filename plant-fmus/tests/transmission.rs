//! Dynamics through the Chula III's five-bar (`q = T a + c`, `T` from teleop-core), rotors on
//! the actuators: inverse and forward agree, and the energy rate in actuator coordinates equals
//! the actuators' power.

mod common;

use common::{anthropomorphic, dot, max_abs, max_diff, Rng};
use nalgebra::SVector;
use plant_fmus::dynamics::{Chain, Transmission};
use teleop_core::kinematics::five_bar::FiveBar;

fn five_bar() -> (FiveBar, Transmission<6>) {
    let bar = FiveBar { phi3_offset: 0.1 };
    (bar, Transmission { t: bar.jacobian(), rotor: [0.02, 0.03, 0.025, 0.004, 0.003, 0.002] })
}

#[test]
fn actuator_inverse_dynamics_inverts_forward_dynamics() {
    let chain = anthropomorphic();
    let (bar, tr) = five_bar();
    let mut rng = Rng::new(40);
    for _ in 0..100 {
        let a = rng.symmetric::<6>(3.0);
        let ad = rng.symmetric::<6>(2.0);
        let (q, qd) = (bar.joints_from_actuators(&a), bar.joint_rates(&ad));
        let tau_a = rng.symmetric::<6>(5.0);
        let wrench = rng.wrench(10.0, 1.0);
        let add = chain.actuator_forward_dynamics(&tr, &q, &qd, &tau_a, Some(&wrench));
        let back = chain.actuator_inverse_dynamics(&tr, &q, &qd, &add, Some(&wrench));
        assert!(max_diff(&back, &tau_a) < 1e-12 * (1.0 + max_abs(&tau_a)), "{back:?} vs {tau_a:?}");
    }
}

#[test]
fn identity_transmission_with_rotors_as_armature_is_the_plain_chain() {
    let chain = anthropomorphic();
    let tr = Transmission { t: nalgebra::SMatrix::identity(), rotor: chain.dynamics().armature };
    let mut bare = *chain.dynamics();
    bare.armature = [0.0; 6];
    let bare = Chain::new(*chain.kinematics(), bare).expect("same chain without armature");
    let mut rng = Rng::new(41);
    for _ in 0..50 {
        let (q, qd, tau) = (rng.configuration(&chain), rng.rates(&chain, 2.0), rng.symmetric::<6>(5.0));
        let plain = chain.forward_dynamics(&q, &qd, &tau, None);
        let through = bare.actuator_forward_dynamics(&tr, &q, &qd, &tau, None);
        assert!(max_diff(&plain, &through) < 1e-12 * (1.0 + max_abs(&plain)));
    }
}

/// `E = 0.5 qd^T M qd + 0.5 sum rotor_i ad_i^2 + V(q)`; along the motion its rate, by central
/// differences in actuator coordinates, must equal `ad . tau_a` (no wrench here).
#[test]
fn actuator_energy_rate_equals_actuator_power() {
    let chain = anthropomorphic();
    let (bar, tr) = five_bar();
    let energy = |a: &[f64; 6], ad: &[f64; 6]| {
        let (q, qd) = (bar.joints_from_actuators(a), bar.joint_rates(ad));
        let rotors: f64 = (0..6).map(|i| 0.5 * tr.rotor[i] * ad[i] * ad[i]).sum();
        chain.energy(&q, &qd).total() + rotors
    };
    let mut rng = Rng::new(42);
    for _ in 0..50 {
        let a = rng.symmetric::<6>(3.0);
        let ad = rng.symmetric::<6>(2.0);
        let tau_a = rng.symmetric::<6>(5.0);
        let (q, qd) = (bar.joints_from_actuators(&a), bar.joint_rates(&ad));
        let add = chain.actuator_forward_dynamics(&tr, &q, &qd, &tau_a, None);
        let eps = 1e-6;
        let at = |s: f64| {
            let a_s: [f64; 6] = core::array::from_fn(|i| a[i] + s * ad[i]);
            let ad_s: [f64; 6] = core::array::from_fn(|i| ad[i] + s * add[i]);
            energy(&a_s, &ad_s)
        };
        let de_dt = (at(eps) - at(-eps)) / (2.0 * eps);
        let power = dot(&ad, &tau_a);
        assert!((de_dt - power).abs() < 1e-6 * (1.0 + power.abs()), "{de_dt} vs {power}");
        // Joint torques by virtual work through teleop-core's own map agree with T^-T.
        let tau_q = bar.joint_torques(&tau_a);
        let by_t: [f64; 6] = (tr.t.transpose().try_inverse().expect("invertible") * SVector::from(tau_a)).into();
        assert!(max_diff(&tau_q, &by_t) < 1e-14);
    }
}
