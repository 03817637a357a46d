//! The true rig against independent references: with it off the plants are the nominal model
//! exactly; with it on the pose deviates from the nominal forward kinematics of the encoder
//! reading by the first-order effect of the calibration errors (finite differences over the
//! nominal DH constants), gravity torques are the derivative of the scaled bodies' potential
//! energy, friction is the nominal friction times the scales, and the shipped numbers are what
//! the files' notes say.

mod common;

use common::{max_diff, Rng};
use plant_fmus::dynamics::{Chain, JointState};
use plant_fmus::models::{defaults, Chula3Data, Chula3Plant, MasterArmData, MasterArmPlant};
use teleop_core::kinematics::dh::{DhChain, JointKind};
use teleop_core::kinematics::{Chula3, Chula3Params, MasterArm, MasterArmParams};
use teleop_core::math::{rot_from_row_major, rotation_angle, Pose, Vec3};

/// How far the true pose (`x`, `r` row-major) is from the pose the controller sees, `seen`
/// (the nominal geometry at the encoder reading): distance, m, and angle, rad (under 1 degree).
fn seen_off(seen: &Pose, x: &[f64; 3], r: &[f64; 9]) -> (f64, f64) {
    let turn = rotation_angle(&rot_from_row_major(r), &seen.r);
    assert!(turn < 1f64.to_radians(), "{turn} rad");
    ((Vec3::from(*x) - seen.p).norm(), turn)
}

fn master_params() -> MasterArmParams {
    teleop_core::params::defaults::master_arm()
}

fn chula3_params() -> Chula3Params {
    teleop_core::params::defaults::chula3()
}

fn master(data: MasterArmData, rig: bool) -> MasterArmPlant {
    MasterArmPlant::new(master_params(), data, rig).expect("master data")
}

fn chula3(data: Chula3Data, payload: f64, rig: bool) -> Chula3Plant {
    Chula3Plant::new(chula3_params(), data, payload, rig).expect("slave data")
}

/// Random joints inside the master's limits.
fn master_joints(rng: &mut Rng) -> [f64; 6] {
    let p = master_params();
    core::array::from_fn(|i| rng.uniform(p.joint_min[i], p.joint_max[i]))
}

/// Random actuator angles around the Chula III's home, inside its limits.
fn chula3_actuators(plant: &Chula3Plant, rng: &mut Rng) -> [f64; 6] {
    let home = plant.home_actuators();
    core::array::from_fn(|i| home[i] + rng.uniform(-0.4, 0.4))
}

/// `V(q) = -sum_i s_i m_i g . p_com_i(q)` of the bodies of `dynamics` on `chain`, mass `i`
/// scaled by `scale[i]` (frames from the DH chain alone, not from the dynamics).
fn potential(
    chain: &DhChain<6>,
    d: &teleop_core::dynamics::params::ArmDynamics,
    scale: &[f64; 6],
    q: &[f64; 6],
) -> f64 {
    let f = chain.frames(q);
    let g = Vec3::from(d.gravity);
    (0..6)
        .map(|i| -scale[i] * d.links[i].mass * g.dot(&(f.frames[i].p + f.frames[i].r * Vec3::from(d.links[i].com))))
        .sum()
}

/// `dV/dq` by central differences.
fn gradient(v: impl Fn(&[f64; 6]) -> f64, q: &[f64; 6]) -> [f64; 6] {
    let h = 1e-6;
    core::array::from_fn(|j| {
        let (mut a, mut b) = (*q, *q);
        a[j] += h;
        b[j] -= h;
        (v(&a) - v(&b)) / (2.0 * h)
    })
}

#[test]
fn with_the_rig_off_the_master_is_the_nominal_model() {
    let mut data = defaults::master_arm();
    data.counterbalance = 0.0;
    let plant = master(data, false);
    let arm = master_params();
    let nominal_kin = MasterArm::new(arm);
    let nominal =
        Chain::new(*nominal_kin.chain(), arm.dynamics.chain_dynamics(arm.dynamics.reflected_inertias()).unwrap())
            .expect("nominal chain");
    let mut rng = Rng::new(70);
    for _ in 0..50 {
        let q = master_joints(&mut rng);
        let qd: [f64; 6] = rng.symmetric(0.5);
        let g = plant.chain().gravity_torques(&q);
        assert!(max_diff(&g, &nominal.gravity_torques(&q)) < 1e-12, "gravity at {q:?}");
        let mut p = plant.clone();
        p.set_state(JointState { q, qd });
        let out = p.outputs();
        let pose = nominal_kin.forward(&q);
        assert!(
            max_diff(&out.x, &pose.p.into()) < 1e-15 && rotation_angle(&rot_from_row_major(&out.r), &pose.r) < 1e-15
        );
        // Friction (the stops are off inside the limits): the data's, unscaled.
        let tau = plant.joint_torques(&JointState { q, qd }, &[0.0; 6]);
        let expect: [f64; 6] = core::array::from_fn(|i| -data.friction[i].torque(qd[i]));
        assert!(max_diff(&tau, &expect) < 1e-15);
    }
}

#[test]
fn with_the_rig_off_the_chula3_is_the_nominal_model() {
    let data = defaults::chula3();
    let plant = chula3(data, 2.0, false);
    let kin = Chula3::new(chula3_params());
    let d = chula3_params().dynamics;
    let mut nominal = Chain::new(*kin.chain(), d.chain_dynamics([0.0; 6]).unwrap()).expect("nominal chain");
    nominal.add_payload(2.0, &Vec3::zeros()).expect("payload at the tool point");
    let mut rng = Rng::new(71);
    for _ in 0..50 {
        let theta = chula3_actuators(&plant, &mut rng);
        let q = kin.five_bar().joints_from_actuators(&theta);
        assert!(max_diff(&plant.chain().gravity_torques(&q), &nominal.gravity_torques(&q)) < 1e-12);
        let thetad: [f64; 6] = rng.symmetric(0.5);
        let mut p = plant.clone();
        p.set_state(JointState { q: theta, qd: thetad });
        let out = p.outputs();
        let pose = kin.forward(&q);
        assert!(
            max_diff(&out.x, &pose.p.into()) < 1e-15 && rotation_angle(&rot_from_row_major(&out.r), &pose.r) < 1e-15
        );
        assert_eq!(out.q, q);
        let tau = plant.actuator_torques(&JointState { q: theta, qd: thetad }, &[0.0; 6]);
        let expect: [f64; 6] = core::array::from_fn(|i| -data.friction[i].torque(thetad[i]));
        assert!(max_diff(&tau, &expect) < 1e-15);
    }
}

/// The master's stick pose minus the nominal pose at the same joints, to first order the sum
/// over the DH constants of (d FK / d constant) times its error: central differences over the
/// nominal table.
fn master_first_order(q: &[f64; 6]) -> Vec3 {
    let arm = master_params();
    let rig = defaults::master_arm().rig;
    let fk = |edit: &dyn Fn(&mut MasterArmParams)| {
        let mut p = arm;
        edit(&mut p);
        MasterArm::new(p).forward(q).p
    };
    let h = 1e-5;
    let mut dx = Vec3::zeros();
    for i in 0..6 {
        let dd = (fk(&|p| p.links[i].d += h) - fk(&|p| p.links[i].d -= h)) / (2.0 * h);
        let dt = (fk(&|p| p.links[i].theta += h) - fk(&|p| p.links[i].theta -= h)) / (2.0 * h);
        dx += dd * rig.d_error[i] + dt * rig.zero_offset[i];
    }
    dx
}

#[test]
fn the_masters_pose_is_off_the_nominal_by_its_calibration_errors() {
    let plant = MasterArmPlant::from_defaults();
    let nominal = MasterArm::new(master_params());
    let mut rng = Rng::new(72);
    let mut qs = vec![master_params().home];
    qs.extend((0..30).map(|_| master_joints(&mut rng)));
    for (k, q) in qs.iter().enumerate() {
        let mut p = plant.clone();
        p.set_state(JointState { q: *q, qd: [0.0; 6] });
        let out = p.outputs();
        let actual = Vec3::from(out.x) - nominal.forward(q).p;
        let predicted = master_first_order(q);
        // Second order: errors of 0.5 mm and 0.3 degrees on levers under 0.6 m leave < 10 um.
        assert!((actual - predicted).norm() < 1e-5, "at {q:?}: {actual:?} vs first order {predicted:?}");
        assert!(actual.norm() > 0.1 * predicted.norm(), "the deviation is the calibration's");
        // What the controller sees: the nominal pose of the encoder reading.
        let (off, turn) = seen_off(&nominal.forward(&out.q), &out.x, &out.r);
        assert!(off > 0.05e-3 && off < 2e-3, "at {q:?}: {off} m");
        if k == 0 {
            eprintln!(
                "master at home: stick {:.3} mm, {:.3} deg off the nominal pose of the encoders",
                off * 1e3,
                turn.to_degrees()
            );
        }
    }
}

/// One of the Chula III's lengths, in its geometry.
type Length = fn(&mut Chula3Params) -> &mut f64;

/// The Chula III's tool pose minus the nominal at the same joints, to first order: central
/// differences over the nominal lengths and joint zeros.
fn chula3_first_order(q: &[f64; 6]) -> Vec3 {
    let base = chula3_params();
    let rig = defaults::chula3().rig;
    let fk = |edit: &dyn Fn(&mut Chula3Params), dq: &[f64; 6]| {
        let mut p = base;
        edit(&mut p);
        let q: [f64; 6] = core::array::from_fn(|i| q[i] + dq[i]);
        Chula3::new(p).forward(&q).p
    };
    let h = 1e-5;
    let e = rig.length_error;
    let lengths: [(f64, Length); 4] = [
        (e.shoulder_height, |p| &mut p.shoulder_height),
        (e.upper_arm, |p| &mut p.upper_arm),
        (e.forearm, |p| &mut p.forearm),
        (e.tool, |p| &mut p.tool),
    ];
    let mut dx = Vec3::zeros();
    for (err, field) in lengths {
        dx += (fk(&|p| *field(p) += h, &[0.0; 6]) - fk(&|p| *field(p) -= h, &[0.0; 6])) / (2.0 * h) * err;
    }
    for i in 0..6 {
        let mut up = [0.0; 6];
        up[i] = h;
        let down = up.map(|x| -x);
        dx += (fk(&|_| (), &up) - fk(&|_| (), &down)) / (2.0 * h) * rig.zero_offset[i];
    }
    dx
}

#[test]
fn the_chula3_pose_is_off_the_nominal_by_its_calibration_errors() {
    let plant = Chula3Plant::from_defaults(2.0).expect("slave");
    let nominal = Chula3::new(chula3_params());
    let offset = defaults::chula3().rig.zero_offset;
    let mut rng = Rng::new(73);
    let mut thetas = vec![plant.home_actuators()];
    thetas.extend((0..30).map(|_| chula3_actuators(&plant, &mut rng)));
    for (k, theta) in thetas.iter().enumerate() {
        let mut p = plant.clone();
        p.set_state(JointState { q: *theta, qd: [0.0; 6] });
        let out = p.outputs();
        let q = nominal.five_bar().joints_from_actuators(theta);
        // The true DH joints: the encoders' plus the zero offsets.
        let true_q: [f64; 6] = core::array::from_fn(|i| q[i] + offset[i]);
        assert!(max_diff(&out.q, &true_q) < 1e-15);
        let actual = Vec3::from(out.x) - nominal.forward(&q).p;
        let predicted = chula3_first_order(&q);
        assert!((actual - predicted).norm() < 1e-5, "at {q:?}: {actual:?} vs first order {predicted:?}");
        let (off, turn) = seen_off(&nominal.forward_actuators(&out.theta), &out.x, &out.r);
        assert!(off > 0.05e-3 && off < 2e-3, "at {q:?}: {off} m");
        if k == 0 {
            eprintln!(
                "Chula III at home: tool {:.3} mm, {:.3} deg off the nominal pose of the encoders",
                off * 1e3,
                turn.to_degrees()
            );
        }
    }
}

/// The master's data with the calibration errors zeroed (masses and friction as shipped).
fn master_without_calibration_errors() -> MasterArmData {
    let mut data = defaults::master_arm();
    (data.rig.d_error, data.rig.zero_offset) = ([0.0; 6], [0.0; 6]);
    data.counterbalance = 0.0;
    data
}

#[test]
fn the_rigs_gravity_torques_are_those_of_the_scaled_masses() {
    let arm = master_params();
    let data = master_without_calibration_errors();
    let plant = master(data, true);
    let nominal = master(data, false);
    let chain = *MasterArm::new(arm).chain();
    let mut rng = Rng::new(74);
    for _ in 0..30 {
        let q = master_joints(&mut rng);
        let expect = gradient(|q| potential(&chain, &arm.dynamics, &data.rig.mass_scale, q), &q);
        let g = plant.chain().gravity_torques(&q);
        assert!(max_diff(&g, &expect) < 1e-7, "at {q:?}: {g:?} vs {expect:?}");
        assert!(max_diff(&g, &nominal.chain().gravity_torques(&q)) > 1e-4, "the masses deviate");
    }
    // One scale for every link: the gravity torque at home is the nominal one times it.
    let mut uniform = data;
    uniform.rig.mass_scale = [1.07; 6];
    let home = arm.home;
    let (g, g0) = (master(uniform, true).chain().gravity_torques(&home), nominal.chain().gravity_torques(&home));
    for i in 0..6 {
        assert!((g[i] - 1.07 * g0[i]).abs() < 1e-12, "joint {}: {} vs 1.07 x {}", i + 1, g[i], g0[i]);
    }
    assert!(g0[1].abs() > 0.1, "joint 2 carries the rod");

    let mut slave = defaults::chula3();
    slave.rig.length_error =
        plant_fmus::models::Chula3Lengths { shoulder_height: 0.0, upper_arm: 0.0, forearm: 0.0, tool: 0.0 };
    slave.rig.zero_offset = [0.0; 6];
    slave.rig.mass_scale = [0.93; 6];
    let theta = chula3(slave, 0.0, true).home_actuators();
    let (g, g0) = (chula3(slave, 0.0, true).holding_torques(&theta), chula3(slave, 0.0, false).holding_torques(&theta));
    for i in 0..6 {
        assert!((g[i] - 0.93 * g0[i]).abs() < 1e-12, "actuator {}: {} vs 0.93 x {}", i + 1, g[i], g0[i]);
    }
}

/// The payload's centre of mass 30 mm beyond the tool point: the holding torques change by the
/// derivative of the payload's potential energy between there and the tool point (zero at
/// home, where the tool points straight down, but not once it tilts).
#[test]
fn the_rigs_payload_hangs_beyond_the_tool_point() {
    let mut data = defaults::chula3();
    data.rig.length_error =
        plant_fmus::models::Chula3Lengths { shoulder_height: 0.0, upper_arm: 0.0, forearm: 0.0, tool: 0.0 };
    data.rig.zero_offset = [0.0; 6];
    data.rig.mass_scale = [1.0; 6];
    let com = Vec3::from(data.rig.payload_com);
    assert!((0.02..=0.04).contains(&com.z) && com.x == 0.0 && com.y == 0.0, "along the tool axis, beyond the point");
    let (mass, g) = (2.0, 9.81);
    let (rig, exact) = (chula3(data, mass, true), chula3(data, mass, false));
    let kin = Chula3::new(chula3_params());
    let extra = |q: &[f64; 6]| {
        let pose: Pose = kin.forward(q);
        mass * g * (pose.r * com).z
    };
    let mut rng = Rng::new(75);
    let mut tilted = 0.0_f64;
    for _ in 0..30 {
        let theta = chula3_actuators(&rig, &mut rng);
        let q = kin.five_bar().joints_from_actuators(&theta);
        let added: [f64; 6] =
            core::array::from_fn(|i| rig.chain().gravity_torques(&q)[i] - exact.chain().gravity_torques(&q)[i]);
        let expect = gradient(extra, &q);
        assert!(max_diff(&added, &expect) < 1e-7, "at {q:?}: {added:?} vs {expect:?}");
        tilted = tilted.max(common::max_abs(&added));
    }
    assert!(tilted > 0.05, "a tilted tool feels the offset: {tilted} N m");
}

#[test]
fn the_rigs_friction_is_the_nominal_times_its_scales() {
    let data = defaults::master_arm();
    let plant = MasterArmPlant::from_defaults();
    let mut rng = Rng::new(76);
    for _ in 0..50 {
        let x = JointState { q: master_params().home, qd: rng.symmetric(0.3) };
        let tau = plant.joint_torques(&x, &[0.0; 6]);
        let expect: [f64; 6] = core::array::from_fn(|i| -data.rig.friction_scale[i] * data.friction[i].torque(x.qd[i]));
        assert!(max_diff(&tau, &expect) < 1e-15, "{tau:?} vs {expect:?}");
    }
    let data = defaults::chula3();
    let plant = Chula3Plant::from_defaults(2.0).expect("slave");
    for _ in 0..50 {
        let x = JointState { q: plant.home_actuators(), qd: rng.symmetric(0.3) };
        let tau = plant.actuator_torques(&x, &[0.0; 6]);
        let expect: [f64; 6] = core::array::from_fn(|i| -data.rig.friction_scale[i] * data.friction[i].torque(x.qd[i]));
        assert!(max_diff(&tau, &expect) < 1e-15, "{tau:?} vs {expect:?}");
    }
}

/// The shipped deviations are what the files' notes say: friction within 30 % (some up, some
/// down, none exactly nominal), masses within 10 %, lengths within 0.5 mm, zeros within 0.3
/// degrees, and only the master's non-zero DH length (d2) and the slider's zero miscalibrated.
#[test]
fn the_shipped_rigs_deviate_as_documented() {
    let (m, s) = (defaults::master_arm().rig, defaults::chula3().rig);
    for (what, scale) in [("master", m.friction_scale), ("Chula III", s.friction_scale)] {
        assert!(scale.iter().all(|x| (x - 1.0).abs() <= 0.3 && *x != 1.0), "{what}: {scale:?}");
        assert!(scale.iter().any(|x| *x > 1.0) && scale.iter().any(|x| *x < 1.0), "{what}: {scale:?}");
    }
    for scale in [m.mass_scale, s.mass_scale] {
        assert!(scale.iter().all(|x| (x - 1.0).abs() <= 0.1), "{scale:?}");
    }
    let kinds = master_params().links.map(|l| l.kind);
    for i in 0..6 {
        let length = master_params().links[i].d != 0.0 || kinds[i] == JointKind::Prismatic;
        assert_eq!(m.d_error[i] != 0.0, length, "master row {}: d2 and the slider's zero only", i + 1);
        assert!(m.d_error[i].abs() <= 0.5e-3);
    }
    let e = s.length_error;
    assert!([e.shoulder_height, e.upper_arm, e.forearm, e.tool].iter().all(|x| x.abs() <= 0.5e-3 && *x != 0.0));
    let limit = 0.3f64.to_radians();
    assert!(m.zero_offset.iter().chain(&s.zero_offset).all(|x| x.abs() <= limit * (1.0 + 1e-12)));
    assert_eq!(defaults::master_arm().counterbalance, 0.9);
}

/// A rig number outside its range is refused when the file is read, naming the field.
#[test]
fn rig_numbers_outside_their_ranges_are_refused() {
    let edit = |json: &str, pointer: &str, value: f64| {
        let mut v: serde_json::Value = serde_json::from_str(json).unwrap();
        *v.pointer_mut(pointer).expect("field") = value.into();
        v.to_string()
    };
    let master = defaults::MASTER_ARM_DYNAMICS_JSON;
    for (pointer, value, field) in [
        ("/rig/friction_scale/1", 1.4, "rig.friction_scale[1]"),
        ("/rig/mass_scale/0", 0.85, "rig.mass_scale[0]"),
        ("/rig/d_error/1", 1e-3, "rig.d_error[1]"),
        ("/rig/zero_offset/4", 0.01, "rig.zero_offset[4]"),
    ] {
        let err = defaults::parse::<MasterArmData>("master", &edit(master, pointer, value)).unwrap_err().to_string();
        assert!(err.contains(field), "{err}");
    }
    let slave = defaults::CHULA3_DYNAMICS_JSON;
    for (pointer, value, field) in [
        ("/rig/length_error/forearm", -0.6e-3, "rig.length_error.forearm"),
        ("/rig/payload_com/2", 0.5, "rig.payload_com[2]"),
    ] {
        let err = defaults::parse::<Chula3Data>("slave", &edit(slave, pointer, value)).unwrap_err().to_string();
        assert!(err.contains(field), "{err}");
    }
}
