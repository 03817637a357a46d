//! Per-call cost of the dynamics the plant models run every internal step: forward dynamics
//! (ABA, and CRBA + Cholesky for comparison), RNEA and the mass matrix for both 6-DOF test
//! chains, and one RK4 step of the master arm's state.
//!
//! `cargo bench -p plant-fmus --bench dynamics -- --warm-up-time 1 --measurement-time 3`

use criterion::{criterion_group, criterion_main, Criterion};
use plant_fmus::dynamics::{rk4_step, Chain, JointState, Wrench};
use std::hint::black_box;
use teleop_core::Vec3;

fn chain(file: &str) -> Chain<6> {
    let path = format!("{}/data/{file}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"));
    Chain::from_json(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn bench(c: &mut Criterion) {
    // A general state: no zero joint, rod near its home length.
    let q = [0.3, 1.2, 0.425, -0.7, 0.5, 0.9];
    let qd = [0.4, -0.3, 0.05, 0.8, -0.6, 0.2];
    let qdd = [1.0, -2.0, 0.3, 0.5, 1.5, -1.0];
    let tau = [0.5, -0.2, 1.0, 0.05, -0.03, 0.02];
    let wrench = Wrench { force: Vec3::new(2.0, -1.0, 3.0), moment: Vec3::new(0.1, 0.0, -0.05) };
    for (name, file) in [("master_arm", "test_master_arm.json"), ("6r", "test_anthropomorphic_6r.json")] {
        let chain = chain(file);
        c.bench_function(&format!("{name}/forward_dynamics_aba"), |b| {
            b.iter(|| chain.forward_dynamics(black_box(&q), black_box(&qd), black_box(&tau), Some(&wrench)))
        });
        c.bench_function(&format!("{name}/forward_dynamics_crba"), |b| {
            b.iter(|| chain.forward_dynamics_crba(black_box(&q), black_box(&qd), black_box(&tau), Some(&wrench)))
        });
        c.bench_function(&format!("{name}/rnea"), |b| {
            b.iter(|| chain.rnea(black_box(&q), black_box(&qd), black_box(&qdd), Some(&wrench)))
        });
        c.bench_function(&format!("{name}/mass_matrix"), |b| b.iter(|| chain.mass_matrix(black_box(&q))));
    }
    let master = chain("test_master_arm.json");
    let x = JointState { q, qd };
    c.bench_function("master_arm/rk4_step_0.25ms", |b| {
        b.iter(|| {
            let rate = |_t: f64, s: &JointState<6>| master.state_rate(s, &tau, Some(&wrench));
            rk4_step(rate, 0.0, black_box(&x), 0.25e-3)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
