//! Runs the controller tick N times on a moving master (default 100 000), for instruction
//! counting: `valgrind --tool=callgrind target/release/examples/tick_loop 100000`.
use std::hint::black_box;
use teleop_core::{Controller, TickInputs};

fn main() {
    let n: u32 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let mut ctl = Controller::from_defaults();
    let qm = ctl.master().params.home;
    let qs = ctl.slave().home_joints().unwrap().q;
    let theta = ctl.slave().five_bar().actuators_from_joints(&qs);
    let mut inp = TickInputs { master_q: qm, slave_theta: theta, enable: true, ..Default::default() };
    let mut acc = 0.0;
    for k in 0..n {
        let s = (k % 1000) as f64 * 1e-5;
        inp.master_q[0] = qm[0] + s;
        inp.master_q[2] = qm[2] + s;
        inp.master_qd[0] = 0.01;
        acc += black_box(ctl.step(black_box(&inp))).slave_tau[0];
    }
    println!("{n} ticks, checksum {acc:.6e}");
}
