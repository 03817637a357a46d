//! Per-step code must not allocate: every dynamics call a plant model makes per internal step is
//! run under an allocator that counts this thread's allocations.

mod common;

use plant_fmus::dynamics::{rk4_advance, JointState, Transmission, Wrench};
use teleop_core::Vec3;
use test_support::allocations_in;

#[global_allocator]
static GLOBAL: test_support::CountingAllocator = test_support::CountingAllocator;

#[test]
fn dynamics_calls_do_not_allocate() {
    // The counter sees this thread's allocations at all.
    assert_eq!(allocations_in(|| drop(std::hint::black_box(Vec::<u8>::with_capacity(8)))), 1);
    for (name, chain) in common::test_chains() {
        let (q, qd) = ([0.3, 1.2, 0.425, -0.7, 0.5, 0.9], [0.4, -0.3, 0.05, 0.8, -0.6, 0.2]);
        let tau = [0.5, -0.2, 1.0, 0.05, -0.03, 0.02];
        let wrench = Wrench { force: Vec3::new(2.0, -1.0, 3.0), moment: Vec3::new(0.1, 0.0, -0.05) };
        let mut sink = 0.0;
        let n = allocations_in(|| {
            sink += chain.forward_dynamics(&q, &qd, &tau, Some(&wrench))[0];
            sink += chain.forward_dynamics_crba(&q, &qd, &tau, Some(&wrench))[0];
            sink += chain.rnea(&q, &qd, &tau, Some(&wrench))[0];
            sink += chain.gravity_torques(&q)[0] + chain.bias_torques(&q, &qd)[0];
            sink += chain.mass_matrix(&q)[(0, 0)];
            sink += chain.energy(&q, &qd).total();
            let five_bar = Transmission {
                t: teleop_core::kinematics::five_bar::FiveBar { phi3_offset: 0.0 }.jacobian(),
                rotor: [0.01; 6],
            };
            sink += chain.actuator_forward_dynamics(&five_bar, &q, &qd, &tau, Some(&wrench))[0];
            let rate = |_t: f64, x: &JointState<6>| chain.state_rate(x, &tau, Some(&wrench));
            sink += rk4_advance(rate, 0.0, &JointState { q, qd }, 1e-3, 0.25e-3).q[0];
        });
        assert!(sink.is_finite());
        assert_eq!(n, 0, "{name}: {n} allocations in the per-step calls");
    }
}

#[test]
fn plant_model_steps_do_not_allocate() {
    use plant_fmus::models::{Chula3Plant, MasterArmPlant, MasterInputs, Operator, StickState};
    let mut master = MasterArmPlant::from_defaults();
    let mut slave = Chula3Plant::from_defaults(2.0).expect("slave");
    let out = master.outputs();
    let start = teleop_core::Pose { p: Vec3::from(out.x), r: teleop_core::math::rot_from_row_major(&out.r) };
    let hand = Operator::new(plant_fmus::models::defaults::operator(), start).expect("operator");
    let inputs = MasterInputs { tau: [0.5, -0.2, 1.0, 0.05, -0.03, 0.02], force: [1.0, 2.0, -1.0], moment: [0.01; 3] };
    let mut sink = 0.0;
    let n = allocations_in(|| {
        for k in 0..10 {
            master.advance(&inputs, 1e-3).expect("master step");
            slave.advance(&[5.0, -3.0, 2.0, 0.1, 0.2, -0.1], 1e-3).expect("slave step");
            let m = master.outputs();
            let stick = StickState {
                x: m.x.into(),
                v: m.v.into(),
                r: teleop_core::math::rot_from_row_major(&m.r),
                w: m.w.into(),
            };
            sink +=
                hand.wrench(k as f64 * 1e-3, &hand.reference(k as f64 * 1e-3), &stick).force.x + slave.outputs().x[0];
        }
    });
    assert!(sink.is_finite());
    assert_eq!(n, 0, "{n} allocations in the plant models' per-step calls");
    // The other paths: ROS2 in a stop (sub-steps sharing one factorisation), and RK4.
    let mut pressed = *master.state();
    pressed.q[5] = master.arm().params.joint_max[5] + 0.01;
    master.set_state(pressed);
    assert_ne!(master.outputs().limits, 0, "the wrist starts in its stop");
    let mut rk4 = slave.clone();
    rk4.set_integration(plant_fmus::models::Integrator::Rk4, 0.25e-3).expect("valid step");
    let n = allocations_in(|| {
        for _ in 0..10 {
            master.advance(&inputs, 1e-3).expect("master step in a stop");
            rk4.advance(&[5.0, -3.0, 2.0, 0.1, 0.2, -0.1], 1e-3).expect("slave RK4 step");
        }
    });
    assert_eq!(n, 0, "{n} allocations in the stop and RK4 paths");
}
