//! The default integrator (ROS2 at 1 ms) against a converged reference (RK4 at 0.05 ms) on
//! both arms. Open-loop motion of a six-joint arm is chaotic (even RK4 at 0.25 ms and at
//! 0.05 ms part ways by radians within seconds), so the comparison is made where it means
//! something:
//!
//! - single 1 ms steps from many states (at rest, where the smooth Coulomb friction is
//!   stiffest; slow; and in the end stops as deep as the motors push them), under random
//!   torques up to the limits: within half an encoder count of the reference;
//! - whole runs of 4 s under a joint servo at 1 kHz, as the controller runs the arms, swinging
//!   every joint through rest (and the master's into its stops): the stick and the tool within
//!   1 % of the paper's error budget (5 mm, 5°) of the reference, so that the integrator takes
//!   no noticeable share of what the closed-loop tests measure.

mod common;

use common::Rng;
use plant_fmus::dynamics::JointState;
use plant_fmus::models::{Chula3Plant, Integrator, MasterArmPlant, MasterInputs};
use teleop_core::math::{rot_from_row_major, rotation_angle};
use teleop_core::Vec3;

const STEP: f64 = 1e-3;
const REFERENCE_STEP: f64 = 0.05e-3;
/// 1 % of the paper's bounds on the closed loop's errors.
const POSITION_BOUND: f64 = 0.05e-3;
const ROTATION_BOUND: f64 = 0.05 * std::f64::consts::PI / 180.0;

/// One plant as this test drives it: actuator torques in, joint state and tool pose out.
trait Plant: Clone {
    fn use_integrator(&mut self, integrator: Integrator, h: f64);
    fn step(&mut self, tau: &[f64; 6]);
    fn state(&self) -> JointState<6>;
    fn put(&mut self, state: JointState<6>);
    /// DH joint limits, the joints' end-stop stiffness, and encoder counts per revolution of
    /// the state's coordinates (per 2 pi m for the master's joint 3).
    fn limits(&self) -> ([f64; 6], [f64; 6], [f64; 6], [f64; 6]);
    /// The state's coordinates at DH joints `q`.
    fn coordinates_of(&self, q: &[f64; 6]) -> [f64; 6];
    fn torque_limit(&self) -> [f64; 6];
    /// Bits of the joints in their stops, tool position and orientation (row-major).
    fn outputs(&self) -> (u8, [f64; 3], [f64; 9]);
}

impl Plant for MasterArmPlant {
    fn use_integrator(&mut self, integrator: Integrator, h: f64) {
        self.set_integration(integrator, h).expect("valid step");
    }
    fn step(&mut self, tau: &[f64; 6]) {
        self.advance(&MasterInputs { tau: *tau, ..Default::default() }, STEP).expect("step");
    }
    fn state(&self) -> JointState<6> {
        *MasterArmPlant::state(self)
    }
    fn put(&mut self, state: JointState<6>) {
        self.set_state(state)
    }
    fn limits(&self) -> ([f64; 6], [f64; 6], [f64; 6], [f64; 6]) {
        let p = &self.arm().params;
        let counts =
            core::array::from_fn(|i| self.data().encoder_counts[i] * if i == 2 { std::f64::consts::TAU } else { 1.0 });
        (p.joint_min, p.joint_max, self.data().end_stops.map(|s| s.stiffness), counts)
    }
    fn coordinates_of(&self, q: &[f64; 6]) -> [f64; 6] {
        *q
    }
    fn torque_limit(&self) -> [f64; 6] {
        self.arm().params.torque_limit
    }
    fn outputs(&self) -> (u8, [f64; 3], [f64; 9]) {
        let o = MasterArmPlant::outputs(self);
        (o.limits, o.x, o.r)
    }
}

impl Plant for Chula3Plant {
    fn use_integrator(&mut self, integrator: Integrator, h: f64) {
        self.set_integration(integrator, h).expect("valid step");
    }
    fn step(&mut self, tau: &[f64; 6]) {
        self.advance(tau, STEP).expect("step");
    }
    fn state(&self) -> JointState<6> {
        *Chula3Plant::state(self)
    }
    fn put(&mut self, state: JointState<6>) {
        self.set_state(state)
    }
    fn limits(&self) -> ([f64; 6], [f64; 6], [f64; 6], [f64; 6]) {
        let p = &self.kinematics().params;
        (p.joint_min, p.joint_max, self.data().end_stops.map(|s| s.stiffness), self.data().encoder_counts)
    }
    fn coordinates_of(&self, q: &[f64; 6]) -> [f64; 6] {
        self.kinematics().five_bar().actuators_from_joints(q)
    }
    fn torque_limit(&self) -> [f64; 6] {
        self.data().actuators.map(|a| a.torque_limit)
    }
    fn outputs(&self) -> (u8, [f64; 3], [f64; 9]) {
        let o = Chula3Plant::outputs(self);
        (o.limits, o.x, o.r)
    }
}

fn pair<P: Plant>(plant: &P) -> (P, P) {
    let (mut fast, mut reference) = (plant.clone(), plant.clone());
    fast.use_integrator(Integrator::Rosenbrock2, STEP);
    reference.use_integrator(Integrator::Rk4, REFERENCE_STEP);
    (fast, reference)
}

/// Single 1 ms steps from random states: a third at rest, a third slow, a third in the upper
/// end stops (as deep as the largest motor torque pushes them); random torques up to the
/// limits. Returns the worst position error per joint in encoder counts.
fn single_step_errors<P: Plant>(plant: &P, seed: u64) -> [f64; 6] {
    let (mut fast, mut reference) = pair(plant);
    let (lo, hi, stiffness, counts) = plant.limits();
    let tau_max = plant.torque_limit();
    let mut rng = Rng::new(seed);
    let mut worst = [0.0_f64; 6];
    for n in 0..600 {
        let joints: [f64; 6] = core::array::from_fn(|i| match n % 3 {
            2 => hi[i] + rng.uniform(0.0, tau_max[i] / stiffness[i]),
            _ => rng.uniform(lo[i], hi[i]),
        });
        let q = plant.coordinates_of(&joints);
        let qd: [f64; 6] = match n % 3 {
            0 => [0.0; 6],
            1 => rng.symmetric(0.05),
            _ => rng.symmetric(0.5),
        };
        let tau: [f64; 6] = core::array::from_fn(|i| rng.uniform(-1.0, 1.0) * tau_max[i]);
        for p in [&mut fast, &mut reference] {
            p.put(JointState { q, qd });
            p.step(&tau);
        }
        for i in 0..6 {
            let error = (fast.state().q[i] - reference.state().q[i]).abs() * counts[i] / std::f64::consts::TAU;
            worst[i] = worst[i].max(error);
        }
    }
    worst
}

/// What a servoed run showed.
struct Servoed {
    /// Worst tool position (m) and orientation (rad) difference from the reference run.
    position: f64,
    rotation: f64,
    /// Joints that entered a stop, and direction reversals per joint, in the reference run.
    stopped: u8,
    reversals: [usize; 6],
}

/// 4 s under `tau = hold + kp (q_ref - q) - kd qd` at 1 kHz (the state sampled each step,
/// the torque held, as a controller does), `q_ref` swinging each joint over `reach` of its
/// range either side of the middle.
fn servoed<P: Plant>(
    plant: &P,
    reach: f64,
    (kp, kd): ([f64; 6], [f64; 6]),
    hold: impl Fn(&JointState<6>) -> [f64; 6],
) -> Servoed {
    let (mut fast, mut reference) = pair(plant);
    let (lo, hi, _, _) = plant.limits();
    let start = plant.state().q;
    let tau_max = plant.torque_limit();
    let mut run = Servoed { position: 0.0, rotation: 0.0, stopped: 0, reversals: [0; 6] };
    let mut last_qd = [0.0; 6];
    for k in 0..4_000 {
        let t = k as f64 * STEP;
        let joints: [f64; 6] = core::array::from_fn(|i| {
            let (centre, half) = (0.5 * (lo[i] + hi[i]), reach * (hi[i] - lo[i]));
            centre + half * (std::f64::consts::TAU * (0.4 + 0.1 * i as f64) * t).sin()
        });
        let swing = plant.coordinates_of(&joints);
        // Start where the arm is, then swing.
        let blend = (t / 0.5).min(1.0);
        let q_ref: [f64; 6] = core::array::from_fn(|i| (1.0 - blend) * start[i] + blend * swing[i]);
        for p in [&mut fast, &mut reference] {
            let x = p.state();
            let h = hold(&x);
            let tau: [f64; 6] = core::array::from_fn(|i| {
                (h[i] + kp[i] * (q_ref[i] - x.q[i]) - kd[i] * x.qd[i]).clamp(-tau_max[i], tau_max[i])
            });
            p.step(&tau);
        }
        let ((_, xf, rf), (limits, xr, rr)) = (fast.outputs(), reference.outputs());
        run.position = run.position.max((Vec3::from(xf) - Vec3::from(xr)).norm());
        run.rotation = run.rotation.max(rotation_angle(&rot_from_row_major(&rf), &rot_from_row_major(&rr)));
        run.stopped |= limits;
        let qd = reference.state().qd;
        for i in 0..6 {
            if qd[i] * last_qd[i] < 0.0 {
                run.reversals[i] += 1;
            }
        }
        last_qd = qd;
    }
    run
}

#[test]
fn single_steps_stay_within_half_an_encoder_count() {
    let master = single_step_errors(&MasterArmPlant::from_defaults(), 7);
    let slave = single_step_errors(&Chula3Plant::from_defaults(2.0).expect("slave"), 8);
    eprintln!("worst single-step error in encoder counts: master {master:.3?}, Chula III {slave:.3?}");
    for (arm, errors) in [("master", master), ("Chula III", slave)] {
        for (i, e) in errors.iter().enumerate() {
            assert!(*e < 0.5, "{arm} joint {}: {e:.3} counts from the reference", i + 1);
        }
    }
}

fn assert_servoed(arm: &str, run: &Servoed) {
    eprintln!(
        "{arm}: stops {:06b}, reversals {:?}; worst difference from the reference {:.2e} mm, {:.2e} deg",
        run.stopped,
        run.reversals,
        run.position * 1e3,
        run.rotation.to_degrees()
    );
    assert!(run.reversals.iter().all(|&r| r >= 3), "{arm}: every joint should pass through rest: {:?}", run.reversals);
    assert!(run.position < POSITION_BOUND, "{arm}: {:.3} mm from the reference", run.position * 1e3);
    assert!(run.rotation < ROTATION_BOUND, "{arm}: {:.3} deg from the reference", run.rotation.to_degrees());
}

#[test]
fn servoed_runs_stay_within_a_percent_of_the_papers_bounds() {
    let master = MasterArmPlant::from_defaults();
    let gains = ([20.0, 20.0, 400.0, 0.5, 0.5, 0.5], [0.5, 0.5, 10.0, 0.01, 0.01, 0.01]);
    let run = servoed(&master, 0.53, gains, |_| [0.0; 6]);
    assert_servoed("master", &run);
    assert_eq!(run.stopped, 0b11_1111, "every master joint should reach its stops");

    let slave = Chula3Plant::from_defaults(2.0).expect("slave");
    let gains = ([3000.0, 3000.0, 3000.0, 100.0, 100.0, 50.0], [60.0, 60.0, 60.0, 2.0, 2.0, 1.0]);
    assert_servoed("Chula III", &servoed(&slave, 0.45, gains, |x| slave.holding_torques(&x.q)));
}
