//! Runs the controller tick N times on a moving master (default 100 000), for instruction
//! counting: `valgrind --tool=callgrind target/release/examples/tick_loop 100000`; with a
//! second argument `wall`, the paper's cylinder is in force and the stick pressed 2-12 mm into
//! it (the walls, their passivity check and the energy observer every tick); with `bare`, the
//! master's gravity compensation and the slave's feed-forward are off (the tick without the
//! arms' dynamics, for the ratio); with `fixtures`, four fixtures through the proxy (the
//! cylinder, a 50 mm ball about home, a floor kept out, a plane guide) and the stick pressed out;
//! with `ff`, force feedback through the passivity controller (mode 2), the wrist sensor reading
//! the 2 kg payload and a 5 N contact, the slave's rates moving.
use std::hint::black_box;
use teleop_core::{Controller, TickInputs};

fn main() {
    let n: u32 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let wall = std::env::args().nth(2).is_some_and(|a| a == "wall");
    let bare = std::env::args().nth(2).is_some_and(|a| a == "bare");
    let fixtures = std::env::args().nth(2).is_some_and(|a| a == "fixtures");
    let ff = std::env::args().nth(2).is_some_and(|a| a == "ff");
    let mut ctl = Controller::from_defaults();
    if bare {
        let mut p = *ctl.params();
        p.master_gravity_compensation = false;
        p.slave_feedforward = teleop_core::controller::SlaveFeedForward::None;
        ctl.set_params(p).expect("the shipped settings without dynamics are valid");
    }
    if wall {
        use teleop_core::guidance::spec::{WallSetSpec, PAPER_CYLINDER_JSON};
        let walls = WallSetSpec::from_json(PAPER_CYLINDER_JSON).expect("the shipped wall file parses");
        ctl.set_walls(walls.walls.as_slice()).expect("the paper's wall is valid");
    }
    if fixtures {
        use teleop_core::guidance::WallSpec;
        let home = [0.357, 0.0, 0.182];
        let spec = |code: i32, center: [f64; 3], radius: f64| {
            WallSpec::from_fmu(code, center, [0.0, 0.0, 1.0], radius, 1000.0, 1.0).unwrap().unwrap()
        };
        let four = [spec(1, home, 0.010), spec(3, home, 0.050), spec(4, [0.357, 0.0, 0.152], 0.0), spec(8, home, 0.0)];
        ctl.set_walls(&four).expect("the four fixtures are valid");
    }
    if ff {
        let mut p = *ctl.params();
        p.force_feedback.mode = teleop_core::force::FeedbackMode::Passive;
        ctl.set_params(p).expect("the shipped settings with force feedback are valid");
    }
    let qm = ctl.master().params.home;
    let qs = ctl.slave().home_joints().unwrap().q;
    let theta = ctl.slave().five_bar().actuators_from_joints(&qs);
    let mut inp = TickInputs { master_q: qm, slave_theta: theta, enable: true, ..Default::default() };
    if ff {
        // The payload's weight while the bias is taken, then 5 N of contact on top.
        inp.slave_ft[2] = -2.0 * 9.81;
        ctl.step(&inp);
        inp.slave_ft[2] += 5.0;
    }
    let mut acc = 0.0;
    for k in 0..n {
        let s = (k % 1000) as f64 * 1e-5;
        inp.master_q[0] = qm[0] + s;
        // d3 along x: with the wall, 12-22 mm out, 2-12 mm beyond the 10 mm cylinder.
        inp.master_q[2] = qm[2] + s + if wall || fixtures { 0.012 } else { 0.0 };
        inp.master_qd[0] = 0.01;
        if ff {
            inp.slave_thetad[1] = 0.01 * (k % 2) as f64;
        }
        acc += black_box(ctl.step(black_box(&inp))).slave_tau[0];
    }
    println!("{n} ticks, checksum {acc:.6e}");
}
