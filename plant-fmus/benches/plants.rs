//! One 1 ms communication step of each plant model, directly on the model structs (what a
//! plant FMU's `fmi2DoStep` and the real-time target's virtual rig run per tick): the master
//! arm (one ROS2 step: two ABA evaluations, CRBA and a Cholesky factorisation; and pressed into
//! a stop, ten 0.1 ms sub-steps), the Chula III (one ROS2 step, each rate evaluation CRBA + RNEA
//! + Cholesky in actuator space; and pressed onto a stiff table) and the operator's hand (reference and wrench).
//!
//! `cargo bench -p plant-fmus --bench plants -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
use plant_fmus::models::{defaults, environment, Chula3Plant, MasterArmPlant, MasterInputs, Operator, StickState};
use std::hint::black_box;
use teleop_core::math::rot_from_row_major;
use teleop_core::{Pose, Vec3};

fn bench(c: &mut Criterion) {
    let mut master = MasterArmPlant::from_defaults();
    let inputs = MasterInputs { tau: [0.1, -0.2, 0.5, 0.01, -0.01, 0.02], force: [1.0, -0.5, 2.0], moment: [0.01; 3] };
    let start = *master.state();
    c.bench_function("master_arm/do_step_1ms", |b| {
        b.iter(|| {
            master.set_state(start);
            master.advance(black_box(&inputs), 1e-3).expect("step");
            black_box(master.outputs())
        })
    });
    // The wrist pressed into its stops: the integrator takes h_contact sub-steps.
    let mut pressed = start;
    pressed.q[3] = master.arm().params.joint_max[3] + 0.01;
    pressed.q[5] = master.arm().params.joint_max[5] + 0.01;
    c.bench_function("master_arm/do_step_1ms_in_a_stop", |b| {
        b.iter(|| {
            master.set_state(pressed);
            master.advance(black_box(&inputs), 1e-3).expect("step");
            black_box(master.outputs())
        })
    });
    let mut slave = Chula3Plant::from_defaults(2.0).expect("slave");
    let tau = slave.holding_torques(&slave.home_actuators()).map(|t| t + 0.5);
    let start = *slave.state();
    c.bench_function("chula3/do_step_1ms", |b| {
        b.iter(|| {
            slave.set_state(start);
            slave.advance(black_box(&tau), 1e-3).expect("step");
            black_box(slave.outputs())
        })
    });
    // The tool pressed 0.1 mm into a 10^5 N/m table (10 N): the contact's stiffness and
    // damping in ROS2's Jacobian, the wrench in every rate evaluation.
    let below = slave.outputs().x[2] + 1e-4;
    let table = environment::ObjectSpec {
        shape: 1,
        center: [0.0, 0.0, below],
        axis: [0.0, 0.0, 1.0],
        stiffness: 1e5,
        damping: 50.0,
        friction: 0.3,
        ..Default::default()
    };
    let mut specs = [environment::ObjectSpec::default(); environment::MAX_OBJECTS];
    specs[0] = table;
    slave.set_environment(environment::Environment::from_specs(&specs).expect("a table"));
    assert!(slave.contact().active, "the bench's tool is not on its table");
    c.bench_function("chula3/do_step_1ms_in_contact", |b| {
        b.iter(|| {
            slave.set_state(start);
            slave.advance(black_box(&tau), 1e-3).expect("step");
            black_box(slave.outputs())
        })
    });
    let m = MasterArmPlant::from_defaults().outputs();
    let pose = Pose { p: Vec3::from(m.x), r: rot_from_row_major(&m.r) };
    let hand = Operator::new(defaults::operator(), pose).expect("operator");
    let stick = StickState { x: pose.p, v: Vec3::new(0.01, 0.0, 0.0), r: pose.r, w: Vec3::zeros() };
    c.bench_function("operator/do_step_1ms", |b| {
        b.iter(|| hand.wrench(2.345, &hand.reference(black_box(2.345)), black_box(&stick)))
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
