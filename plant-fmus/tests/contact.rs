//! The Chula III touching its environment, against closed forms and a second integrator:
//!
//! - pressed onto a table with a known force (the arm's weight balanced by the exact holding
//!   torques), it comes to rest with the table pushing back that force, `F = k delta`;
//! - an impact at 0.2 m/s onto 10^5 N/m, integrated by ROS2 at 1 ms (the contact implicit),
//!   against RK4 at 10 us: the same peak force and rebound;
//! - the wrist sensor at rest: the payload's weight in the sensor frame, its moment about the
//!   sensor's origin.

use nalgebra::SVector;
use plant_fmus::dynamics::JointState;
use plant_fmus::models::environment::{Environment, ObjectSpec, MAX_OBJECTS};
use plant_fmus::models::{defaults, Chula3Plant, Integrator};
use teleop_core::math::Vec3;

/// A table (plane, solid below) at height `z` with stiffness `k`.
fn table(z: f64, k: f64, damping: f64) -> Environment {
    let mut specs = [ObjectSpec::default(); MAX_OBJECTS];
    specs[0] = ObjectSpec {
        shape: 1,
        center: [0.0, 0.0, z],
        axis: [0.0, 0.0, 1.0],
        stiffness: k,
        damping,
        friction: 0.3,
        ..Default::default()
    };
    Environment::from_specs(&specs).unwrap()
}

/// The nominal arm (its holding torques are then exact) with 1 kg, its gears' Coulomb
/// friction off (which would hold part of a push: the rest is then exact) and their viscous
/// friction kept.
fn arm() -> Chula3Plant {
    let mut data = defaults::chula3();
    for f in &mut data.friction {
        f.coulomb = 0.0;
    }
    Chula3Plant::new(teleop_core::params::defaults::chula3(), data, 1.0, false).unwrap()
}

/// Actuator torques that hold the arm against gravity and push the tool with `force` (base
/// frame) at the current state.
fn pushing(plant: &Chula3Plant, force: &Vec3) -> [f64; 6] {
    let theta = plant.state().q;
    let q = plant.kinematics().five_bar().joints_from_actuators(&theta);
    let j = plant.chain().kinematics().jacobian(&q).fixed_rows::<3>(0).into_owned() * plant.transmission().t;
    let push = j.transpose() * SVector::from(*force);
    let hold = plant.holding_torques(&theta);
    core::array::from_fn(|i| hold[i] + push[i])
}

#[test]
fn pressed_onto_a_table_the_tool_rests_where_k_delta_is_the_push() {
    for k in [1e3, 1e4, 1e5, 1e6] {
        let mut plant = arm();
        let z0 = plant.outputs().x[2];
        plant.set_environment(table(z0 - 0.002, k, 2.0 * (k * 5.0).sqrt()));
        let push = Vec3::new(0.0, 0.0, -20.0);
        for _ in 0..3000 {
            let tau = pushing(&plant, &push);
            plant.advance(&tau, 1e-3).unwrap();
        }
        let out = plant.outputs();
        assert!(out.contact, "k = {k}: the tool should rest on the table");
        let f = Vec3::from(out.contact_force);
        assert!((f - Vec3::new(0.0, 0.0, 20.0)).norm() < 0.2, "k = {k}: contact force {f:?}");
        let depth = z0 - 0.002 - out.x[2];
        assert!((k * depth - 20.0).abs() < 0.2, "k = {k}: k delta = {} N", k * depth);
    }
}

/// The tool's height and the contact force over an impact at `speed` onto 10^5 N/m.
fn impact(integrator: Integrator, h_internal: f64, speed: f64) -> Vec<(f64, f64)> {
    let mut plant = arm();
    plant.set_integration(integrator, h_internal).unwrap();
    let z0 = plant.outputs().x[2];
    plant.set_environment(table(z0 - 0.001, 1e5, 50.0));
    // Start moving straight down at `speed`: qd = J^+ v.
    let theta = plant.state().q;
    let q = plant.kinematics().five_bar().joints_from_actuators(&theta);
    let j = plant.chain().kinematics().jacobian(&q).fixed_rows::<3>(0).into_owned() * plant.transmission().t;
    let qd = j.transpose() * (j * j.transpose()).try_inverse().unwrap() * Vec3::new(0.0, 0.0, -speed);
    plant.set_state(JointState { q: theta, qd: qd.into() });
    let mut trace = Vec::new();
    for _ in 0..100 {
        let tau = plant.holding_torques(&plant.state().q);
        plant.advance(&tau, 1e-3).unwrap();
        let o = plant.outputs();
        trace.push((o.x[2], o.contact_force[2]));
    }
    trace
}

#[test]
fn an_impact_integrated_implicitly_at_1_ms_matches_rk4_at_10_us() {
    let ros2 = impact(Integrator::Rosenbrock2, 1e-3, 0.2);
    let rk4 = impact(Integrator::Rk4, 1e-5, 0.2);
    let peak = |t: &[(f64, f64)]| t.iter().map(|s| s.1).fold(0.0, f64::max);
    let (p_ros2, p_rk4) = (peak(&ros2), peak(&rk4));
    assert!(p_rk4 > 10.0, "the impact should be felt: peak {p_rk4} N");
    assert!((p_ros2 - p_rk4).abs() < 0.1 * p_rk4, "peak force: ROS2 {p_ros2} N, RK4 {p_rk4} N");
    let lowest = |t: &[(f64, f64)]| t.iter().map(|s| s.0).fold(f64::INFINITY, f64::min);
    assert!((lowest(&ros2) - lowest(&rk4)).abs() < 1e-4, "deepest point: {} vs {}", lowest(&ros2), lowest(&rk4));
}

#[test]
fn at_rest_the_sensor_reads_the_payloads_weight_in_its_frame() {
    let mut plant = arm();
    let hold = plant.holding_torques(&plant.state().q);
    plant.advance(&hold, 1e-3).unwrap();
    let w = plant.wrist_wrench(&hold);
    let r = teleop_core::math::Rot3::from_matrix_unchecked(teleop_core::math::Mat3::from_row_slice(&plant.outputs().r));
    let weight = r.inverse() * Vec3::new(0.0, 0.0, -9.81);
    let tip = Vec3::from(plant.data().ft_sensor.tip);
    // The payload (1 kg) at the tool point, `tip` in the sensor frame.
    let moment = tip.cross(&weight);
    for i in 0..3 {
        assert!((w[i] - weight[i]).abs() < 1e-3, "F[{i}] = {} vs {}", w[i], weight[i]);
        assert!((w[3 + i] - moment[i]).abs() < 1e-4, "M[{i}] = {} vs {}", w[3 + i], moment[i]);
    }
}
