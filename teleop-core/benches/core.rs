//! Criterion benchmarks of the controller core: the whole tick, and its kinematic parts.
//!
//! `cargo bench -p teleop-core --bench core`

use criterion::{criterion_group, criterion_main, Criterion};
use std::hint::black_box;
use teleop_core::controller::SlaveFeedForward;
use teleop_core::kinematics::{Chula3, MasterArm};
use teleop_core::params::defaults;
use teleop_core::{Controller, TickInputs};

fn kinematics(c: &mut Criterion) {
    let master = MasterArm::new(defaults::master_arm());
    let slave = Chula3::new(defaults::chula3());
    let qm = master.params.home;
    let qs = slave.home_joints().unwrap().q;
    let target = slave.forward(&[0.1, -0.6, 0.1, 0.2, 0.7, -0.1]);
    c.bench_function("master_fk", |b| b.iter(|| master.forward(black_box(&qm))));
    c.bench_function("master_jacobian", |b| b.iter(|| master.jacobian(black_box(&qm))));
    c.bench_function("master_state_fk_jacobian_twist", |b| {
        b.iter(|| master.state(black_box(&qm), black_box(&[0.1; 6])))
    });
    c.bench_function("chula3_fk", |b| b.iter(|| slave.forward(black_box(&qs))));
    c.bench_function("chula3_ik_nearest", |b| b.iter(|| slave.inverse(black_box(&target), black_box(&qs))));
}

/// The tick with the arms' dynamics as `name` says: none (no master gravity compensation, no
/// slave feed-forward), the defaults (master gravity compensation, slave gravity), or the
/// slave's inverse dynamics.
fn tick(c: &mut Criterion) {
    let cases = [
        ("controller_tick_no_dynamics", false, SlaveFeedForward::None),
        ("controller_tick", true, SlaveFeedForward::Gravity),
        ("controller_tick_inverse_dynamics", true, SlaveFeedForward::InverseDynamics),
    ];
    for (name, gravity_compensation, feedforward) in cases {
        let mut ctl = Controller::from_defaults();
        let mut p = *ctl.params();
        (p.master_gravity_compensation, p.master_counterbalance, p.slave_feedforward) =
            (gravity_compensation, 0.0, feedforward);
        ctl.set_params(p).unwrap();
        let qm = ctl.master().params.home;
        let qs = ctl.slave().home_joints().unwrap().q;
        let theta = ctl.slave().five_bar().actuators_from_joints(&qs);
        let mut inp = TickInputs { master_q: qm, slave_theta: theta, enable: true, ..Default::default() };
        ctl.step(&inp);
        // A moving master, so every tick maps, solves IK and runs the PIDs on a fresh target.
        let mut k = 0u32;
        c.bench_function(name, |b| {
            b.iter(|| {
                k = k.wrapping_add(1);
                let s = (k % 1000) as f64 * 1e-5;
                inp.master_q[0] = qm[0] + s;
                inp.master_q[2] = qm[2] + s;
                inp.master_qd[0] = 0.01;
                black_box(ctl.step(black_box(&inp)))
            })
        });
    }
}

/// The tick with the paper's cylinder in force and the stick pressed into it: the walls, their
/// passivity check at the current pose and the energy observer run every tick.
fn tick_in_contact(c: &mut Criterion) {
    use teleop_core::guidance::spec::{WallSetSpec, PAPER_CYLINDER_JSON};
    let cylinder = WallSetSpec::from_json(PAPER_CYLINDER_JSON).unwrap();
    contact(c, "controller_tick_wall_contact", cylinder.walls.as_slice());
    contact(c, "controller_tick_four_fixtures", &four_fixtures());
}

/// Four fixtures at once, all through the proxy (the slave-side constraint): the paper's
/// cylinder, a 50 mm ball about home, a floor 30 mm under home kept out, a horizontal plane
/// guide through home.
fn four_fixtures() -> Vec<teleop_core::guidance::WallSpec> {
    use teleop_core::guidance::WallSpec;
    let home = [0.357, 0.0, 0.182];
    let spec = |code: i32, center: [f64; 3], radius: f64| {
        WallSpec::from_fmu(code, center, [0.0, 0.0, 1.0], radius, 1000.0, 1.0).unwrap().unwrap()
    };
    vec![spec(1, home, 0.010), spec(3, home, 0.050), spec(4, [0.357, 0.0, 0.152], 0.0), spec(8, home, 0.0)]
}

fn contact(c: &mut Criterion, name: &str, walls: &[teleop_core::guidance::WallSpec]) {
    let mut ctl = Controller::from_defaults();
    ctl.set_walls(walls).unwrap();
    let qm = ctl.master().params.home;
    let qs = ctl.slave().home_joints().unwrap().q;
    let theta = ctl.slave().five_bar().actuators_from_joints(&qs);
    let mut inp = TickInputs { master_q: qm, slave_theta: theta, enable: true, ..Default::default() };
    ctl.step(&inp);
    let mut k = 0u32;
    c.bench_function(name, |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let s = (k % 1000) as f64 * 1e-5;
            // d3 along x: 12-22 mm out, 2-12 mm beyond the 10 mm cylinder.
            inp.master_q[2] = qm[2] + 0.012 + s;
            inp.master_qd[2] = 0.01;
            black_box(ctl.step(black_box(&inp)))
        })
    });
}

/// The tick with force feedback through the passivity controller (mode 2), the sensor
/// reading the 2 kg payload and a 5 N contact: the estimate, the reflection and the observer
/// every tick, the stick moving so the controller's damping acts.
fn tick_with_force_feedback(c: &mut Criterion) {
    let mut ctl = Controller::from_defaults();
    let mut p = *ctl.params();
    p.force_feedback.mode = teleop_core::force::FeedbackMode::Passive;
    ctl.set_params(p).unwrap();
    let qm = ctl.master().params.home;
    let qs = ctl.slave().home_joints().unwrap().q;
    let theta = ctl.slave().five_bar().actuators_from_joints(&qs);
    let weight = [0.0, 0.0, -2.0 * 9.81, 0.0, 0.0, 0.0];
    let mut inp = TickInputs { master_q: qm, slave_theta: theta, enable: true, slave_ft: weight, ..Default::default() };
    ctl.step(&inp);
    inp.slave_ft[2] += 5.0;
    let mut k = 0u32;
    c.bench_function("controller_tick_force_feedback", |b| {
        b.iter(|| {
            k = k.wrapping_add(1);
            let s = (k % 1000) as f64 * 1e-5;
            inp.master_q[2] = qm[2] + s;
            inp.master_qd[2] = 0.01;
            inp.slave_thetad[1] = 0.01 * (k % 2) as f64;
            black_box(ctl.step(black_box(&inp)))
        })
    });
}

criterion_group!(benches, kinematics, tick, tick_in_contact, tick_with_force_feedback);
criterion_main!(benches);
