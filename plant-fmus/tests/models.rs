//! The three plant models against independent references: hand-computed gravity levers, energy
//! conservation, end stops, encoder steps, the hand's spring-damper formula.

mod common;

use common::Rng;
use plant_fmus::dynamics::JointState;
use plant_fmus::models::{
    defaults, Chula3Plant, Integrator, MasterArmData, MasterArmPlant, MasterInputs, Operator, StickState,
};
use teleop_core::control::JointFriction;
use teleop_core::kinematics::dh::JointKind;
use teleop_core::math::{rot_from_row_major, rotation_angle, so3_exp, Pose, Vec3};

const G: f64 = 9.81;

/// The master's exact model (rig off) with `edit` applied: these tests hold the model to
/// closed forms of the nominal numbers.
fn master_with(edit: impl FnOnce(&mut MasterArmData)) -> MasterArmPlant {
    let mut data = defaults::master_arm();
    edit(&mut data);
    MasterArmPlant::new(teleop_core::params::defaults::master_arm(), data, false).expect("master data")
}

/// The Chula III's exact model (rig off) with `payload` kg at the tool point.
fn chula3_exact(payload: f64) -> Chula3Plant {
    Chula3Plant::new(teleop_core::params::defaults::chula3(), defaults::chula3(), payload, false).expect("slave data")
}

fn lossless_friction() -> [JointFriction; 6] {
    [JointFriction { coulomb: 0.0, viscous: 0.0, smoothing_velocity: 0.01 }; 6]
}

/// The plant's NOMINAL friction is the controller's compensation model; the true rig deviates
/// from it by its scales, each within 30 % and none exactly nominal.
#[test]
fn master_friction_is_the_model_the_controller_compensates() {
    let controller = teleop_core::params::defaults::controller();
    let data = defaults::master_arm();
    assert_eq!(data.friction, controller.master_friction.joints);
    assert!(
        data.rig.friction_scale.iter().all(|s| (s - 1.0).abs() <= 0.3 && *s != 1.0),
        "{:?}",
        data.rig.friction_scale
    );
}

/// The integrators the tests hold the models to, with the relative energy drift each may
/// show: RK4 at 0.25 ms (fourth order, the reference) and the default ROS2 at 1 ms (second
/// order and L-stable, hence slightly dissipative).
const INTEGRATORS: [(Integrator, f64, f64); 2] =
    [(Integrator::Rk4, 0.25e-3, 1e-7), (Integrator::Rosenbrock2, 1e-3, 1e-5)];

/// With gravity, friction and end stops off and no inputs, kinetic energy is all there is and
/// must stay constant over 10 s.
#[test]
fn energy_is_conserved_without_losses() {
    for setting in INTEGRATORS {
        let mut rng = Rng::new(41);
        let mut master = master_with(|d| {
            // Counterweights carrying all of gravity leave the chain none.
            d.counterbalance = 1.0;
            d.friction = lossless_friction();
            d.end_stops.iter_mut().for_each(|s| (s.stiffness, s.damping) = (0.0, 0.0));
            (d.integration.integrator, d.integration.h_internal) = (setting.0, setting.1);
        });
        let home = master.arm().params.home;
        master.set_state(JointState { q: home, qd: [0.8, -0.6, 0.05, 1.5, -1.2, 2.0] });
        let mut slave = Chula3Plant::new(
            {
                let mut geometry = teleop_core::params::defaults::chula3();
                geometry.dynamics.gravity = [0.0; 3];
                geometry
            },
            {
                let mut d = defaults::chula3();
                d.friction = lossless_friction();
                d.end_stops.iter_mut().for_each(|s| (s.stiffness, s.damping) = (0.0, 0.0));
                (d.integration.integrator, d.integration.h_internal) = (setting.0, setting.1);
                d
            },
            2.0,
            // The exact model, as the master's (energy is conserved on the rig too).
            false,
        )
        .expect("slave data");
        let theta = slave.home_actuators();
        slave.set_state(JointState { q: theta, qd: rng.symmetric(1.5) });
        let (e_master, e_slave) = (master.energy().total(), slave.energy().total());
        let (mut drift_master, mut drift_slave) = (0.0_f64, 0.0_f64);
        for _ in 0..10_000 {
            master.advance(&MasterInputs::default(), 1e-3).expect("master step");
            slave.advance(&[0.0; 6], 1e-3).expect("slave step");
            drift_master = drift_master.max((master.energy().total() - e_master).abs() / e_master);
            drift_slave = drift_slave.max((slave.energy().total() - e_slave).abs() / e_slave);
        }
        let (name, _, bound) = setting;
        eprintln!("{name:?}: relative energy drift over 10 s: master {drift_master:e}, Chula III {drift_slave:e}");
        assert!(drift_master < bound, "{name:?} master: {drift_master:e}");
        assert!(drift_slave < bound, "{name:?} Chula III: {drift_slave:e}");
    }
}

/// Gravity on, half balanced, friction and stops off: the arm falls, and kinetic plus the
/// unbalanced potential energy `(1 - c) V` is conserved (the counterweight torque is
/// `c g(q) = c dV/dq`).
#[test]
fn partly_counterbalanced_master_conserves_energy_with_gravity() {
    for setting in INTEGRATORS {
        let mut master = master_with(|d| {
            d.friction = lossless_friction();
            d.end_stops.iter_mut().for_each(|s| (s.stiffness, s.damping) = (0.0, 0.0));
            d.counterbalance = 0.5;
            (d.integration.integrator, d.integration.h_internal) = (setting.0, setting.1);
        });
        let q = [0.2, 1.4, 0.43, 0.3, 0.4, -0.2];
        master.set_state(JointState { q, qd: [0.0; 6] });
        let e0 = master.energy().total();
        let mut worst = 0.0_f64;
        let mut kinetic_max = 0.0_f64;
        for _ in 0..2_000 {
            master.advance(&MasterInputs::default(), 1e-3).expect("step");
            let e = master.energy();
            worst = worst.max((e.total() - e0).abs());
            kinetic_max = kinetic_max.max(e.kinetic);
        }
        let (name, _, bound) = setting;
        assert!(kinetic_max > 1e-3, "the arm should fall: {kinetic_max}");
        // A tenth of the 10 s test's bound: 2 s of motion.
        assert!(worst / kinetic_max < 0.1 * bound, "{name:?}: drift {:e}", worst / kinetic_max);
    }
}

/// Without counterweights, joint 2 must hold the weight of the rod and wrist: each body's mass
/// times g times its horizontal distance from the (horizontal) joint 2 axis, which at home is
/// its distance along the horizontal rod (centres of mass along z3 = z4, z5 on the stick
/// point, z6 = -z4 at theta5 = 0).
#[test]
fn master_gravity_torque_at_home_is_the_weight_times_the_lever() {
    let master = master_with(|d| d.counterbalance = 0.0);
    let d = master.arm().params.dynamics;
    let rod = master.arm().params.home[2];
    let levers = [rod + d.links[2].com[2], rod + d.links[3].com[2], rod, rod - d.links[5].com[2]];
    let expected: f64 = (2..6).map(|i| d.links[i].mass * G * levers[i - 2]).sum();
    let g = master.chain().gravity_torques(&master.arm().params.home);
    assert!((g[1].abs() - expected).abs() < 1e-12, "{} vs {expected}", g[1]);
}

#[test]
fn counterbalanced_master_stays_put_under_zero_inputs() {
    // The true rig, fully balanced (the shipped counterweights balance 0.9 of it).
    let mut data = defaults::master_arm();
    data.counterbalance = 1.0;
    let mut master = MasterArmPlant::new(teleop_core::params::defaults::master_arm(), data, true).expect("master");
    let q0 = [0.3, 1.2, 0.45, 0.5, -0.4, 0.7];
    master.set_state(JointState { q: q0, qd: [0.0; 6] });
    for _ in 0..10_000 {
        master.advance(&MasterInputs::default(), 1e-3).expect("step");
    }
    let moved = (0..6).map(|i| (master.state().q[i] - q0[i]).abs()).fold(0.0, f64::max);
    assert!(moved < 1e-9, "moved {moved:e}");
}

/// The payload's weight adds `m g r` to the holding torques, `r` the horizontal distance from
/// each axis to the tool point, found here from `chula3.json`'s numbers alone: the wrist
/// centre is `tool` above the (downward-pointing) tool point, the elbow is where the two
/// arm circles meet (elbow up). Actuator 3 holds the forearm's absolute angle, so it carries
/// the payload's moment about the elbow; actuator 2 carries the rest, the moment of the weight
/// (transmitted at the elbow) about the shoulder. theta2 > 0 lowers the arm, so a load in front
/// needs negative torque.
#[test]
fn holding_torque_grows_with_the_payload_by_its_weight_times_the_lever() {
    let p = teleop_core::params::defaults::chula3();
    let tool = Vec3::from(p.home_position);
    let wrist = tool + Vec3::new(0.0, 0.0, p.tool);
    let (dx, dz) = (wrist.x, wrist.z - p.shoulder_height);
    let d = (dx * dx + dz * dz).sqrt();
    // Law of cosines: angle between the shoulder-wrist line and the upper arm.
    let a = ((p.upper_arm.powi(2) + d * d - p.forearm.powi(2)) / (2.0 * p.upper_arm * d)).acos();
    let elbow_x = p.upper_arm * (dz.atan2(dx) + a).cos();
    // The exact model: the levers are the nominal geometry's, the payload at the tool point.
    let empty = chula3_exact(0.0);
    let home = empty.home_actuators();
    let base = empty.holding_torques(&home);
    for mass in [0.5, 2.0, 5.0] {
        let loaded = chula3_exact(mass).holding_torques(&home);
        let added: [f64; 6] = core::array::from_fn(|i| loaded[i] - base[i]);
        let expect = [0.0, -mass * G * elbow_x, -mass * G * (tool.x - elbow_x), 0.0, 0.0, 0.0];
        for i in 0..6 {
            assert!(
                (added[i] - expect[i]).abs() < 1e-9,
                "{mass} kg, actuator {}: {} vs {}",
                i + 1,
                added[i],
                expect[i]
            );
        }
        // Together: the whole moment about the shoulder, m g x_tool.
        assert!((added[1] + added[2] + mass * G * tool.x).abs() < 1e-9);
    }
}

/// Full motor torque into the stops (the master at its torque limits, the Chula III at its
/// drives' limits, which the five-bar doubles on DH joint 2): every joint comes to rest beyond
/// its limit by about torque / stiffness, and nothing blows up.
#[test]
fn end_stops_hold_full_torque_stably() {
    let mut master = MasterArmPlant::from_defaults();
    let limit = master.arm().params.torque_limit;
    let inputs = MasterInputs { tau: limit, ..Default::default() };
    for _ in 0..3_000 {
        master.advance(&inputs, 1e-3).expect("master step");
    }
    let (q, qd) = (master.state().q, master.state().qd);
    let stops = defaults::master_arm().end_stops;
    let max = master.arm().params.joint_max;
    for i in 0..6 {
        let depth = q[i] - max[i];
        assert!(depth > 0.0 && depth < 2.0 * limit[i] / stops[i].stiffness, "master joint {}: depth {depth}", i + 1);
        assert!(qd[i].abs() < 1e-4, "master joint {} still moving at {}", i + 1, qd[i]);
    }
    assert_eq!(master.outputs().limits, 0b11_1111);

    let mut slave = Chula3Plant::from_defaults(2.0).expect("slave");
    let limits = slave.data().actuators.map(|a| a.torque_limit);
    for _ in 0..3_000 {
        slave.advance(&limits.map(|t| 10.0 * t), 1e-3).expect("slave step");
    }
    let out = slave.outputs();
    let p = slave.kinematics().params;
    let stops = slave.data().end_stops;
    let joint_torque = slave.kinematics().five_bar().joint_torques(&limits);
    for i in 0..6 {
        let depth = out.q[i] - p.joint_max[i];
        let bound = 2.0 * joint_torque[i].abs() / stops[i].stiffness;
        assert!(depth > 0.0 && depth < bound, "Chula III joint {}: depth {depth}, bound {bound}", i + 1);
        assert!(out.thetad[i].abs() < 1e-3, "Chula III actuator {} still moving at {}", i + 1, out.thetad[i]);
    }
}

#[test]
fn falling_chula3_comes_to_rest_on_its_shoulder_stop() {
    let mut slave = Chula3Plant::from_defaults(2.0).expect("slave");
    let z0 = slave.outputs().x[2];
    for _ in 0..5_000 {
        slave.advance(&[0.0; 6], 1e-3).expect("step");
    }
    let out = slave.outputs();
    let max2 = slave.kinematics().params.joint_max[1];
    assert!(out.x[2] < z0 - 0.1, "the tool should fall: z {} from {z0}", out.x[2]);
    assert!(out.limits & 0b10 != 0 && (out.q[1] - max2) < 0.01, "joint 2 at {} (limit {max2})", out.q[1]);
    assert!(out.thetad[1].abs() < 1e-3);
}

#[test]
fn encoders_read_whole_counts() {
    let mut master = MasterArmPlant::from_defaults();
    let counts = defaults::master_arm().encoder_counts;
    let kinds = master.arm().params.links.map(|l| l.kind);
    let mut rng = Rng::new(43);
    for _ in 0..200 {
        let q: [f64; 6] = core::array::from_fn(|i| 0.4 + rng.uniform(-0.05, 0.05) + i as f64 * 0.1);
        master.set_state(JointState { q, qd: [0.0; 6] });
        let read = master.outputs().q;
        for i in 0..6 {
            let step = match kinds[i] {
                JointKind::Revolute => core::f64::consts::TAU / counts[i],
                JointKind::Prismatic => 1.0 / counts[i],
            };
            let n = read[i] / step;
            assert!((n - n.round()).abs() < 1e-6, "joint {} reads {} counts", i + 1, n);
            assert!((read[i] - q[i]).abs() <= 0.5 * step * (1.0 + 1e-9), "joint {}", i + 1);
        }
    }
    // Sliding the rod by one count's length changes the reading by exactly one count.
    let step = 1.0 / counts[2];
    let mut q = master.arm().params.home;
    q[2] = 0.4 + 0.3 * step;
    master.set_state(JointState { q, qd: [0.0; 6] });
    let before = master.outputs().q[2];
    q[2] += step;
    master.set_state(JointState { q, qd: [0.0; 6] });
    assert!((master.outputs().q[2] - before - step).abs() < 1e-12);
}

fn random_stick(rng: &mut Rng) -> StickState {
    StickState { x: rng.vec3(0.5), v: rng.vec3(0.3), r: so3_exp(&rng.vec3(1.5)), w: rng.vec3(2.0) }
}

/// `F = K (x_ref - x) - B v`, and the moment is the rotational spring's: turning the stick by
/// `(M + B_rot w) / K_rot` (as a rotation vector) brings it onto the reference.
#[test]
fn hand_wrench_is_the_spring_damper_formula() {
    let mut rng = Rng::new(44);
    let data = defaults::operator();
    for task in 0..4 {
        let mut d = data;
        d.task = task;
        let start = Pose { p: rng.vec3(0.5), r: so3_exp(&rng.vec3(1.0)) };
        let hand = Operator::new(d, start).expect("operator");
        for k in 0..20 {
            let reference = hand.reference(0.37 * k as f64);
            let stick = random_stick(&mut rng);
            let wrench = hand.wrench(0.37 * k as f64, &reference, &stick);
            let force = (reference.p - stick.x) * d.k - stick.v * d.b;
            assert_eq!(wrench.force, force);
            let turn = (wrench.moment + stick.w * d.b_rot) / d.k_rot;
            assert!(rotation_angle(&(so3_exp(&turn) * stick.r), &reference.r) < 1e-9);
        }
    }
}

#[test]
fn scripts_start_smoothly_and_do_what_they_say() {
    let start = MasterArmPlant::from_defaults().outputs();
    let start = Pose { p: Vec3::from(start.x), r: rot_from_row_major(&start.r) };
    let data = defaults::operator();
    let period = data.period;
    let dt = 1e-4;
    for task in 0..4 {
        let hand = Operator::new(plant_fmus::models::OperatorData { task, ..data }, start).expect("operator");
        let at = |t: f64| hand.reference(t);
        // No step in pose, speed or acceleration at the start.
        assert!((at(0.0).p - start.p).norm() < 1e-15 && rotation_angle(&at(0.0).r, &start.r) < 1e-15);
        let speed = (at(dt).p - at(0.0).p).norm() / dt;
        assert!(speed < 1e-6, "task {task}: speed {speed} at the start");
    }
    let with = |task| Operator::new(plant_fmus::models::OperatorData { task, ..data }, start).expect("operator");
    // Push: after the ramp, at amplitude / period m/s along the unit direction.
    let push = with(2);
    let dir = Vec3::from(data.direction).normalize();
    let t = data.ramp + 1.0;
    let velocity = (push.reference(t + 0.5).p - push.reference(t).p) / 0.5;
    assert!((velocity - dir * (data.amplitude / period)).norm() < 1e-12);
    // Circle: on the circle of radius amplitude through the start, in the plane normal to axis.
    let circle = with(3);
    let axis = Vec3::from(data.axis).normalize();
    let pts: Vec<Vec3> = (0..40).map(|k| circle.reference(data.ramp + period * k as f64 / 40.0).p).collect();
    let centre = pts.iter().fold(Vec3::zeros(), |a, p| a + p) / pts.len() as f64;
    for p in &pts {
        assert!(((p - centre).norm() - data.amplitude).abs() < 1e-9);
        assert!((p - start.p).dot(&axis).abs() < 1e-12);
    }
    // General motion: stays within the amplitude per axis and the rotation amplitude.
    let general = with(1);
    for k in 0..400 {
        let r = general.reference(k as f64 * 0.05);
        assert!((r.p - start.p).amax() <= data.amplitude + 1e-12);
        assert!(rotation_angle(&r.r, &start.r) <= data.amplitude_rot * 3f64.sqrt() + 1e-12);
    }
}
