//! The controller tick: modes, anchoring, faults, walls and a closed loop, each checked
//! against an independent computation (the arms' own FK, the mapping's formula, a simple
//! plant integrated in the test).

mod common;

use teleop_core::controller::{Mode, SlaveFeedForward, StateVisitor, Status};
use teleop_core::dynamics::Chain;
use teleop_core::guidance::WallSetSpec;
use teleop_core::kinematics::{Chula3, MasterArm};
use teleop_core::mapping::PositionGain;
use teleop_core::params::defaults;
use teleop_core::{Controller, TickInputs, TickOutputs, Vec3};

struct Rig {
    ctl: Controller,
    master: MasterArm,
    slave: Chula3,
    inp: TickInputs,
}

impl Rig {
    /// Both arms at home, teleoperation enabled.
    fn at_home() -> Rig {
        let ctl = Controller::from_defaults();
        let master = MasterArm::new(defaults::master_arm());
        let slave = Chula3::new(defaults::chula3());
        Rig { ctl, master, slave, inp: common::home_inputs(true) }
    }

    fn tick(&mut self) -> TickOutputs {
        self.ctl.step(&self.inp)
    }

    fn master_pos(&self) -> Vec3 {
        self.master.forward(&self.inp.master_q).p
    }
}

fn v3(a: &[f64; 3]) -> Vec3 {
    Vec3::new(a[0], a[1], a[2])
}

/// `dV/dq` by central differences of the potential energy (a sum of heights, not the RNEA
/// the controller runs) of `chain`.
fn gradient_of_potential(chain: &Chain<6>, q: &[f64; 6]) -> [f64; 6] {
    let h = 1e-6;
    core::array::from_fn(|i| {
        let (mut a, mut b) = (*q, *q);
        a[i] += h;
        b[i] -= h;
        (chain.potential_energy(&a) - chain.potential_energy(&b)) / (2.0 * h)
    })
}

/// The slave's actuator torques against gravity with `payload` kg at the tool point, at
/// actuator angles `theta`: `T^T dV/dq`.
fn slave_gravity_reference(slave: &Chula3, theta: &[f64; 6], payload: f64) -> [f64; 6] {
    let d = &slave.params.dynamics;
    let mut chain = Chain::new(*slave.chain(), d.chain_dynamics([0.0; 6]).unwrap()).unwrap();
    if payload > 0.0 {
        chain.add_payload(payload, &Vec3::zeros()).unwrap();
    }
    let q = slave.five_bar().joints_from_actuators(theta);
    slave.five_bar().actuator_torques(&gradient_of_potential(&chain, &q))
}

/// The master's joint torques against gravity at `q`: `dV/dq`.
fn master_gravity_reference(master: &MasterArm, q: &[f64; 6]) -> [f64; 6] {
    let d = &master.params.dynamics;
    let chain = Chain::new(*master.chain(), d.chain_dynamics([0.0; 6]).unwrap()).unwrap();
    gradient_of_potential(&chain, q)
}

fn close(a: &[f64; 6], b: &[f64; 6], tol: f64) -> bool {
    (0..6).all(|i| (a[i] - b[i]).abs() <= tol)
}

#[test]
fn enabling_at_rest_moves_nothing() {
    let mut rig = Rig::at_home();
    let out = rig.tick();
    assert_eq!(out.mode, Mode::Enabled);
    assert_eq!(out.status, Status::empty(), "{:?}", out.status);
    assert!((v3(&out.x_sd) - Vec3::new(0.357, 0.0, 0.182)).norm() < 1e-12);
    assert!(out.err_pos < 1e-12 && out.err_rot < 1e-9);
    // The PIDs add nothing: the slave's torques are its gravity (arm and the 2 kg payload).
    let payload = rig.ctl.params().slave_payload;
    let gravity = slave_gravity_reference(&rig.slave, &rig.inp.slave_theta, payload);
    assert!(gravity[1].abs() > 5.0, "the payload's weight is felt: {gravity:?}");
    assert!(close(&out.slave_tau, &gravity, 1e-5), "{:?} vs {gravity:?}", out.slave_tau);
    // The shipped settings say the counterweights carry all of the master's gravity.
    assert!(out.master_tau.iter().all(|t| t.abs() < 1e-12));
    assert!((v3(&out.x_m) - Vec3::new(0.425, 0.010, 0.0)).norm() < 1e-12);
}

#[test]
fn the_target_moves_by_gp_times_the_master_displacement() {
    for gp in [0.5, 1.0, 2.0, 3.0] {
        let mut rig = Rig::at_home();
        rig.ctl.set_gains(PositionGain::scalar(gp), gp).unwrap();
        let x_mr = rig.master_pos();
        let x_sr = v3(&rig.tick().x_sd);
        for k in 1..50 {
            rig.inp.master_q[0] += 0.002;
            rig.inp.master_q[2] += 0.0005 * (k as f64 * 0.3).sin();
            rig.inp.master_q[1] -= 0.001;
            let out = rig.tick();
            let expect = x_sr + (rig.master_pos() - x_mr) * gp;
            assert!((v3(&out.x_sd) - expect).norm() < 1e-12, "Gp {gp}");
            assert_eq!(out.status - Status::SLAVE_SATURATED, Status::empty());
        }
    }
}

/// Gains given by `set_gains` (here an anisotropic matrix) survive `set_params` with other
/// settings changed; a new `gp` in the settings replaces them.
#[test]
fn set_params_keeps_the_gains_it_does_not_change() {
    let mut rig = Rig::at_home();
    let gp = PositionGain(teleop_core::Mat3::from_diagonal(&Vec3::new(2.0, 1.0, 0.5)));
    rig.ctl.set_gains(gp, 1.0).unwrap();
    let mut p = *rig.ctl.params();
    p.slave_pid[0].kp *= 1.1;
    rig.ctl.set_params(p).unwrap();
    assert_eq!(*rig.ctl.mapping().gp(), gp);
    let x_mr = rig.master_pos();
    let x_sr = v3(&rig.tick().x_sd);
    rig.inp.master_q[0] += 0.01;
    rig.inp.master_q[2] += 0.01;
    let expect = x_sr + gp.0 * (rig.master_pos() - x_mr);
    assert!((v3(&rig.tick().x_sd) - expect).norm() < 1e-12);
    p.gp = 3.0;
    rig.ctl.set_params(p).unwrap();
    assert_eq!(*rig.ctl.mapping().gp(), PositionGain::scalar(3.0));
}

#[test]
fn clutch_holds_the_target_and_release_re_anchors_without_a_jump() {
    let mut rig = Rig::at_home();
    rig.tick();
    rig.inp.master_q[0] += 0.05;
    let before = v3(&rig.tick().x_sd);
    rig.inp.clutch = true;
    for _ in 0..20 {
        rig.inp.master_q[2] += 0.002;
        let out = rig.tick();
        assert_eq!(out.mode, Mode::Clutched);
        assert!((v3(&out.x_sd) - before).norm() < 1e-12, "held while clutched");
        assert!(!out.wall_contact);
    }
    rig.inp.clutch = false;
    let x_mr = rig.master_pos();
    let released = v3(&rig.tick().x_sd);
    assert!((released - before).norm() < 1e-9, "no jump at release");
    rig.inp.master_q[2] += 0.01;
    let out = rig.tick();
    assert!((v3(&out.x_sd) - (before + (rig.master_pos() - x_mr))).norm() < 1e-9);
}

#[test]
fn a_gain_change_mid_run_does_not_jump() {
    let mut rig = Rig::at_home();
    rig.tick();
    rig.inp.master_q[0] += 0.03;
    let before = v3(&rig.tick().x_sd);
    rig.ctl.set_gains(PositionGain::scalar(3.0), 3.0).unwrap();
    let x_mr = rig.master_pos();
    let out = rig.tick();
    assert!((v3(&out.x_sd) - before).norm() < 1e-9);
    rig.inp.master_q[0] += 0.001;
    let out = rig.tick();
    assert!((v3(&out.x_sd) - (before + (rig.master_pos() - x_mr) * 3.0)).norm() < 1e-9);
    assert!(rig.ctl.set_gains(PositionGain::scalar(0.0), 1.0).is_err(), "singular G_p refused");
    assert!(rig.ctl.set_gains(PositionGain::scalar(f64::NAN), 1.0).is_err());
}

#[test]
fn non_finite_inputs_give_zero_torques_then_a_clean_restart() {
    let mut rig = Rig::at_home();
    rig.tick();
    rig.inp.master_q[0] += 0.02;
    let good = rig.tick();
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut inp = rig.inp;
        inp.slave_thetad[3] = bad;
        let out = rig.ctl.step(&inp);
        assert!(out.status.contains(Status::NON_FINITE_INPUT));
        assert!(out.master_tau.iter().chain(out.slave_tau.iter()).all(|t| *t == 0.0));
        assert!(out.x_sd.iter().all(|v| v.is_finite()));
    }
    // Back to good inputs: a bumpless restart from where the slave is (it did not follow the
    // master here, so that is its home), then following the master again.
    let out = rig.tick();
    assert!(!out.status.contains(Status::NON_FINITE_INPUT));
    assert!((v3(&out.x_sd) - v3(&out.x_s)).norm() < 1e-12);
    let gravity = slave_gravity_reference(&rig.slave, &rig.inp.slave_theta, rig.ctl.params().slave_payload);
    assert!(close(&out.slave_tau, &gravity, 1e-5), "only gravity: {:?}", out.slave_tau);
    assert!((v3(&good.x_sd) - v3(&out.x_s)).norm() > 5e-3, "the test did move the master");
    let x_mr = rig.master_pos();
    rig.inp.master_q[2] += 0.01;
    let out = rig.tick();
    assert!((v3(&out.x_sd) - (v3(&out.x_s) + (rig.master_pos() - x_mr))).norm() < 1e-12);
}

#[test]
fn an_unreachable_target_holds_the_last_valid_one() {
    let mut rig = Rig::at_home();
    rig.ctl.set_gains(PositionGain::scalar(3.0), 1.0).unwrap();
    rig.tick();
    let mut last_ok = None;
    let mut held = None;
    for _ in 0..400 {
        rig.inp.master_q[2] += 0.001; // stretch the slider: 3 mm of slave reach a tick
        let out = rig.tick();
        if out.status.contains(Status::UNREACHABLE) {
            held = Some(out);
            break;
        }
        last_ok = Some(out);
    }
    let (ok, held) = (last_ok.unwrap(), held.expect("the target leaves the workspace"));
    assert_eq!(held.slave_theta_des, ok.slave_theta_des);
    let reach = rig.slave.params.upper_arm + rig.slave.params.forearm;
    let wc = v3(&held.x_sd) - Vec3::new(0.0, 0.0, rig.slave.params.shoulder_height);
    assert!(wc.norm() > reach - rig.slave.params.tool, "really out of reach");
    // torques stay finite and bounded
    assert!(held.slave_tau.iter().all(|t| t.is_finite()));
}

/// Disabled, the slave holds the pose measured when it was disabled (PID plus gravity on that
/// target), and the master gets its gravity compensation and damping only (no friction
/// compensation, no walls).
#[test]
fn disabled_holds_the_slave_where_it_was_and_the_master_against_gravity() {
    let mut rig = Rig::at_home();
    let mut p = *rig.ctl.params();
    p.master_counterbalance = 0.25;
    // The static friction's hold is checked on its own (control::stiction, plant-fmus holding).
    p.master_stiction.enabled = false;
    rig.ctl.set_params(p).unwrap();
    rig.inp.enable = false;
    rig.inp.master_qd = [0.3; 6];
    rig.inp.slave_theta[1] += 0.1;
    let out = rig.tick();
    assert_eq!(out.mode, Mode::Disabled);
    assert_eq!(out.slave_theta_des, rig.inp.slave_theta, "the hold is where the slave was measured");
    let gravity = slave_gravity_reference(&rig.slave, &rig.inp.slave_theta, p.slave_payload);
    assert!(close(&out.slave_tau, &gravity, 1e-5), "{:?} vs {gravity:?}", out.slave_tau);
    // The master: 75 % of its gravity torque and J^T (-b v, -b_r w).
    let s = rig.master.state(&rig.inp.master_q, &rig.inp.master_qd);
    let damping = rig.master.joint_torques(
        &s.jacobian,
        &(-s.v * p.master_damping.translational),
        &(-s.w * p.master_damping.rotational),
    );
    let g = master_gravity_reference(&rig.master, &rig.inp.master_q);
    let want: [f64; 6] = core::array::from_fn(|i| 0.75 * g[i] + damping[i]);
    assert!(g[1].abs() > 0.5, "the master's own weight is felt: {g:?}");
    assert!(close(&out.master_tau, &want, 1e-5), "{:?} vs {want:?}", out.master_tau);
    // Still disabled a tick later with the slave pushed off: the PID pulls it back to the hold.
    let held = out.slave_theta_des;
    rig.inp.slave_theta[1] += 0.01;
    let out = rig.tick();
    assert_eq!(out.slave_theta_des, held);
    assert!(out.slave_tau[1] < gravity[1] - 10.0, "a restoring torque: {:?}", out.slave_tau);
    // Gravity compensation off: the master gets the damping alone.
    p.master_gravity_compensation = false;
    rig.ctl.set_params(p).unwrap();
    let out = rig.tick();
    let s = rig.master.state(&rig.inp.master_q, &rig.inp.master_qd);
    let damping = rig.master.joint_torques(
        &s.jacobian,
        &(-s.v * p.master_damping.translational),
        &(-s.w * p.master_damping.rotational),
    );
    assert!(close(&out.master_tau, &damping.into(), 1e-9));
}

/// The slave's feed-forward modes: none leaves the PID alone (zero torque at rest on target);
/// inverse dynamics at rest is gravity; the payload scales the payload's share.
#[test]
fn slave_feedforward_is_none_gravity_or_inverse_dynamics() {
    let mut rig = Rig::at_home();
    let theta = rig.inp.slave_theta;
    for (ff, payload) in [
        (SlaveFeedForward::None, 2.0),
        (SlaveFeedForward::Gravity, 0.0),
        (SlaveFeedForward::Gravity, 5.0),
        (SlaveFeedForward::InverseDynamics, 2.0),
    ] {
        let mut p = *rig.ctl.params();
        (p.slave_feedforward, p.slave_payload) = (ff, payload);
        rig.ctl.set_params(p).unwrap();
        let out = rig.tick();
        let want = match ff {
            SlaveFeedForward::None => [0.0; 6],
            _ => slave_gravity_reference(&rig.slave, &theta, payload),
        };
        assert!(close(&out.slave_tau, &want, 1e-5), "{ff:?} {payload} kg: {:?} vs {want:?}", out.slave_tau);
    }
    let mut p = *rig.ctl.params();
    p.slave_payload = -1.0;
    assert!(rig.ctl.set_params(p).is_err(), "a negative payload is refused");
    p.slave_payload = 2.0;
    p.master_counterbalance = 1.5;
    assert!(rig.ctl.set_params(p).is_err(), "counterweights carry at most all of gravity");
}

/// Master torques = J^T (F_wall - b v) + friction compensation, with J, v from the master's
/// own kinematics and F checked to push back toward the cylinder's axis.
#[test]
fn beyond_a_wall_the_master_feels_j_transpose_f() {
    let mut rig = Rig::at_home();
    // The wall law alone: no static-friction hold on top (it has tests of its own).
    let mut p = *rig.ctl.params();
    p.master_stiction.enabled = false;
    rig.ctl.set_params(p).unwrap();
    let spec = WallSetSpec::from_json(include_str!("../data/walls/paper_cylinder.json")).unwrap();
    rig.ctl.set_walls(spec.walls.as_slice()).unwrap();
    rig.tick();
    // move the stick sideways (+y) beyond the 10 mm radius
    rig.inp.master_q[0] += 0.04; // about 17 mm at 425 mm
    rig.inp.master_qd = [0.05, 0.0, 0.0, 0.0, 0.0, 0.0];
    let out = rig.tick();
    assert!(out.wall_contact);
    let f = v3(&out.wall_f);
    let x_s = v3(&out.x_sd);
    let radial = Vec3::new(x_s.x - 0.357, x_s.y, 0.0);
    assert!(f.dot(&radial) < 0.0, "pushes back toward the axis");
    let ms = rig.master.state(&rig.inp.master_q, &rig.inp.master_qd);
    let p = rig.ctl.params();
    let total = f - ms.v * p.master_damping.translational;
    let moment = -ms.w * p.master_damping.rotational;
    let tau = ms.jacobian.transpose() * nalgebra::Vector6::new(total.x, total.y, total.z, moment.x, moment.y, moment.z);
    let fc = p.master_friction.torques(&rig.inp.master_qd);
    for i in 0..6 {
        let lim = rig.master.params.torque_limit[i];
        assert!((out.master_tau[i] - (tau[i] + fc[i]).clamp(-lim, lim)).abs() < 1e-12, "joint {i}");
    }
}

/// A decoupled plant (one inertia per actuator, integrated here) follows a moving master to
/// well under the paper's 5 mm once the start transient is over.
#[test]
fn closed_loop_with_a_simple_plant_tracks_the_master() {
    let mut rig = Rig::at_home();
    let inertia = [0.8, 0.8, 0.5, 0.02, 0.02, 0.01];
    let dt = rig.ctl.params().ts;
    let q0 = rig.inp.master_q;
    let mut worst: f64 = 0.0;
    for k in 0..3000 {
        let t = k as f64 * dt;
        let w = 2.0 * std::f64::consts::PI * 0.5;
        rig.inp.master_q[0] = q0[0] + 0.05 * (w * t).sin();
        rig.inp.master_qd[0] = 0.05 * w * (w * t).cos();
        rig.inp.master_q[2] = q0[2] + 0.02 * (w * t).sin();
        rig.inp.master_qd[2] = 0.02 * w * (w * t).cos();
        let out = rig.tick();
        for i in 0..6 {
            let acc = out.slave_tau[i] / inertia[i];
            rig.inp.slave_thetad[i] += acc * dt;
            rig.inp.slave_theta[i] += rig.inp.slave_thetad[i] * dt;
        }
        if t > 0.5 {
            worst = worst.max(out.err_pos);
        }
    }
    assert!(worst < 1e-3, "worst tracking error {:.3} mm", worst * 1e3);
}

/// A snapshot taken mid-run and restored into a fresh controller continues bit for bit.
#[test]
fn snapshot_and_restore_continue_identically() {
    let mut rig = Rig::at_home();
    let spec = WallSetSpec::from_json(include_str!("../data/walls/paper_cylinder.json")).unwrap();
    rig.ctl.set_walls(spec.walls.as_slice()).unwrap();
    let drive = |rig: &mut Rig, k: usize| {
        rig.inp.master_q[0] = rig.master.params.home[0] + 0.03 * (k as f64 * 0.01).sin();
        rig.inp.master_qd[0] = 0.003 * (k as f64 * 0.01).cos();
        rig.inp.slave_theta[1] += 1e-5;
        rig.inp.clutch = (200..260).contains(&k);
        rig.tick()
    };
    for k in 0..300 {
        drive(&mut rig, k);
    }
    let snap = rig.ctl.snapshot();
    let mut twin = Rig::at_home();
    twin.ctl.set_walls(spec.walls.as_slice()).unwrap();
    twin.ctl.restore(&snap).unwrap();
    twin.inp = rig.inp;
    for k in 300..600 {
        let a = drive(&mut rig, k);
        let b = drive(&mut twin, k);
        assert_eq!(a, b, "tick {k}");
    }
    let mut bad = snap;
    bad.q_des[0] = f64::NAN;
    assert!(twin.ctl.restore(&bad).is_err());
    let mut bad = snap;
    bad.pids[0].integral = f64::NAN;
    assert!(twin.ctl.restore(&bad).is_err());
}

/// Sets value `index` of the snapshot values named `name` (the mapping's are private).
struct Edit {
    name: &'static str,
    index: usize,
    value: f64,
}

impl StateVisitor for Edit {
    fn reals(&mut self, name: &'static str, values: &mut [f64]) {
        if name == self.name {
            values[self.index] = self.value;
        }
    }
    fn flag(&mut self, _: &'static str, _: &mut bool) {}
    fn choice<T: teleop_core::codes::Coded>(&mut self, _: &'static str, _: &mut T) {}
}

#[test]
fn impossible_measurements_give_zero_torques_and_a_status_bit_then_a_clean_restart() {
    let mut rig = Rig::at_home();
    rig.tick();
    rig.inp.master_q[0] += 0.02;
    let good = rig.tick();
    assert!(!good.status.contains(Status::IMPLAUSIBLE_INPUT));
    let p = rig.master.params;
    let margin = p.plausible.position_margin;
    // Each measurement just beyond its envelope (joint range plus margin, largest rate), and
    // far beyond (+10 rad on joint 2, whose range is 90 degrees; 1e300).
    let mut cases: Vec<TickInputs> = Vec::new();
    for i in 0..6 {
        for q in [p.joint_max[i] + margin[i] + 1e-6, p.joint_min[i] - margin[i] - 1e-6, 1e300] {
            cases.push(TickInputs {
                master_q: {
                    let mut m = rig.inp.master_q;
                    m[i] = q;
                    m
                },
                ..rig.inp
            });
        }
        let fast = p.plausible.max_rate[i] * 1.001;
        cases.push(TickInputs {
            master_qd: {
                let mut m = rig.inp.master_qd;
                m[i] = -fast;
                m
            },
            ..rig.inp
        });
        let slave_fast = rig.slave.params.plausible.max_rate[i] * 1.001;
        cases.push(TickInputs {
            slave_thetad: {
                let mut m = rig.inp.slave_thetad;
                m[i] = slave_fast;
                m
            },
            ..rig.inp
        });
        let mut far = rig.inp;
        far.slave_theta[i] = 1e300;
        cases.push(far);
    }
    let mut ten = rig.inp;
    ten.master_q[1] += 10.0;
    cases.push(ten);
    for inp in &cases {
        let out = rig.ctl.step(inp);
        assert!(out.status.contains(Status::IMPLAUSIBLE_INPUT), "{inp:?}: {:?}", out.status);
        assert!(!out.status.contains(Status::NON_FINITE_INPUT));
        assert!(out.master_tau.iter().chain(out.slave_tau.iter()).all(|t| *t == 0.0), "{inp:?}");
        assert_eq!(out.mode, Mode::Disabled);
    }
    // Back to plausible: a bumpless restart where the slave is, then following the master.
    let out = rig.tick();
    assert!(!out.status.intersects(Status::IMPLAUSIBLE_INPUT | Status::NON_FINITE_INPUT));
    assert!((v3(&out.x_sd) - v3(&out.x_s)).norm() < 1e-12);
    let gravity = slave_gravity_reference(&rig.slave, &rig.inp.slave_theta, rig.ctl.params().slave_payload);
    assert!(close(&out.slave_tau, &gravity, 1e-5), "only gravity: {:?}", out.slave_tau);
    let x_mr = rig.master_pos();
    rig.inp.master_q[2] += 0.01;
    let out = rig.tick();
    assert!((v3(&out.x_sd) - (v3(&out.x_s) + (rig.master_pos() - x_mr))).norm() < 1e-12);
    // Within the envelope (the margin's edge) is a measurement like any other.
    let mut edge = rig.inp;
    edge.master_q[4] = p.joint_max[4] + margin[4] * 0.5;
    assert!(!rig.ctl.step(&edge).status.contains(Status::IMPLAUSIBLE_INPUT));
}

#[test]
fn restore_refuses_snapshots_no_controller_of_these_settings_reaches() {
    let mut rig = Rig::at_home();
    for k in 0..50 {
        rig.inp.master_q[0] = rig.master.params.home[0] + 0.01 * k as f64 / 50.0;
        rig.tick();
    }
    let snap = rig.ctl.snapshot();
    let mut twin = Rig::at_home();
    twin.ctl.restore(&snap).expect("a real snapshot");
    // q_des, PID integral and rate, gain, anchor position, proxy (a mode or flag that is not
    // one is the FMU's decoder's to refuse: the typed snapshot cannot hold it).
    for (name, index, value) in [
        ("q_des", 1, 1e300),
        ("q_des", 1, 10.0),
        ("pid.integral", 1, 1e6),
        ("pid.rate", 1, 1e300),
        ("mapping.gp", 0, 1e300),
        ("mapping.master_ref.p", 0, 1e300),
        ("proxy.position", 0, 1e300),
    ] {
        let mut bad = snap;
        bad.visit(&mut Edit { name, index, value });
        assert_ne!(bad, snap, "{name}[{index}] was edited");
        let before = twin.ctl.snapshot();
        assert!(twin.ctl.restore(&bad).is_err(), "{name}[{index}] = {value} accepted");
        assert_eq!(twin.ctl.snapshot(), before, "a refused snapshot changed nothing");
    }
}
