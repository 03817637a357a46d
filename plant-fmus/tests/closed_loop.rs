//! The closed loop without FMI: `teleop-core`'s controller at 1 kHz against the master arm,
//! the scripted operator (general motion, the paper's Fig. 11 experiment) and the Chula III
//! carrying 2 kg, for 10 s at `G_p` = 0.5, 1, 2, 3. After the first second (the PIDs' integrals
//! settle the payload) the paper's bounds must hold: translation error < 5 mm, orientation
//! error < 5°, and no status bit but torque saturation.

use plant_fmus::models::{Chula3Plant, MasterArmPlant, MasterInputs, Operator, StickState};
use teleop_core::controller::Status;
use teleop_core::mapping::PositionGain;
use teleop_core::math::{rot_from_row_major, Pose, Vec3};
use teleop_core::{Controller, TickInputs};

const TS: f64 = 1e-3;
const DURATION: f64 = 10.0;
const SETTLE: f64 = 1.0;

/// What one run measured.
struct Run {
    /// Worst `err_pos` after the first second, m.
    pos: f64,
    /// Worst `err_rot` after the first second, rad.
    rot: f64,
    /// Status bits seen after the first second.
    bits: Status,
    /// Farthest the stick got from its start, m, and the largest rotation from it, rad.
    travel: (f64, f64),
}

fn run(gp: f64) -> Run {
    let mut ctl = Controller::from_defaults();
    ctl.set_gains(PositionGain::scalar(gp), gp).expect("valid gain");
    let mut master = MasterArmPlant::from_defaults();
    let mut slave = Chula3Plant::from_defaults(2.0).expect("slave data");
    let m0 = master.outputs();
    let start = Pose { p: Vec3::from(m0.x), r: rot_from_row_major(&m0.r) };
    let mut data = plant_fmus::models::defaults::operator();
    data.task = 1;
    let hand = Operator::new(data, start).expect("operator data");
    let (mut worst_pos, mut worst_rot, mut bits) = (0.0_f64, 0.0_f64, Status::empty());
    let mut travel = (0.0_f64, 0.0_f64);
    let steps = (DURATION / TS).round() as usize;
    for k in 0..steps {
        let t = k as f64 * TS;
        let m = master.outputs();
        let s = slave.outputs();
        let stick = StickState { x: m.x.into(), v: m.v.into(), r: rot_from_row_major(&m.r), w: m.w.into() };
        let wrench = hand.wrench(t, &hand.reference(t), &stick);
        travel.0 = travel.0.max((stick.x - start.p).norm());
        travel.1 = travel.1.max(teleop_core::math::rotation_angle(&stick.r, &start.r));
        let out = ctl.step(&TickInputs {
            master_q: m.q,
            master_qd: m.qd,
            slave_theta: s.theta,
            slave_thetad: s.thetad,
            enable: true,
            clutch: false,
            slave_ft: [0.0; 6],
        });
        if t >= SETTLE {
            worst_pos = worst_pos.max(out.err_pos);
            worst_rot = worst_rot.max(out.err_rot);
            bits |= out.status;
        }
        let inputs = MasterInputs { tau: out.master_tau, force: wrench.force.into(), moment: wrench.moment.into() };
        master.advance(&inputs, TS).expect("master step");
        slave.advance(&out.slave_tau, TS).expect("slave step");
    }
    Run { pos: worst_pos, rot: worst_rot, bits, travel }
}

#[test]
fn slave_tracks_the_master_within_the_papers_bounds_for_every_gain() {
    let allowed = Status::MASTER_SATURATED | Status::SLAVE_SATURATED;
    let mut failures = Vec::new();
    for gp in [0.5, 1.0, 2.0, 3.0] {
        let Run { pos, rot, bits, travel } = run(gp);
        eprintln!(
            "G_p = {gp}: max err_pos {:.3} mm, max err_rot {:.3} deg, status bits {:#x}; \
             stick travel {:.1} mm, {:.1} deg",
            pos * 1e3,
            rot.to_degrees(),
            bits.bits(),
            travel.0 * 1e3,
            travel.1.to_degrees()
        );
        // The master must really have moved through the script (a still arm tracks trivially).
        let script = plant_fmus::models::defaults::operator();
        assert!(travel.0 > script.amplitude && travel.1 > script.amplitude_rot, "G_p = {gp}: the stick hardly moved");
        if pos >= 5e-3 || rot.to_degrees() >= 5.0 || !(bits - allowed).is_empty() {
            failures.push(gp);
        }
    }
    assert!(failures.is_empty(), "bounds broken at G_p = {failures:?}");
}
