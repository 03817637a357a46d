//! The virtual rig's plants per tick (one 1 ms step each, as the drives' SYNC steps them):
//! the master arm with the operator's hand on its stick, the Chula III with its payload, both
//! through their `ArmPlant` adapters, with torques like the controller's (the slave's holding
//! torques, a small master torque), from states along the script.

use criterion::{criterion_group, criterion_main, Criterion};
use rt_target::rig::{model_plants, ArmPlant};
use rt_target::teleop::TeleopConfig;

const DT: f64 = 1e-3;

fn plants(c: &mut Criterion) {
    let cfg = TeleopConfig::defaults();
    let (mut master, mut slave) = model_plants(&cfg.virtual_rig).unwrap();
    let hold = slave.model().holding_torques(&slave.q());
    let tau_m = [0.05, -0.05, 0.2, 0.01, 0.01, -0.01];
    // Each benched step starts from where the last left the arm: the states sweep the script.
    c.bench_function("master arm + operator's hand: one 1 ms step", |b| {
        b.iter(|| master.step(std::hint::black_box(&tau_m), DT))
    });
    // The holding torques of home keep the slave near it; should it drift off, it is put back.
    let home = slave.q();
    c.bench_function("Chula III (2 kg): one 1 ms step", |b| {
        b.iter(|| {
            slave.step(std::hint::black_box(&hold), DT);
            if slave.qd().iter().any(|v| v.abs() > 1.0) {
                slave.set_state(&home, &[0.0; 6]);
            }
        })
    });
    let (mut master, mut slave) = model_plants(&cfg.virtual_rig).unwrap();
    c.bench_function("both arms: one tick", |b| {
        b.iter(|| {
            master.step(std::hint::black_box(&tau_m), DT);
            slave.step(std::hint::black_box(&hold), DT);
            if slave.qd().iter().any(|v| v.abs() > 1.0) {
                slave.set_state(&home, &[0.0; 6]);
            }
        })
    });
}

criterion_group!(benches, plants);
criterion_main!(benches);
