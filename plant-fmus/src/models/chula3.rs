//! The Chula III slave as a plant: the geometry of `teleop-core`'s [`Chula3`], assumed
//! inertias and drives ([`Chula3Data`]), and a payload at the tool point.
//!
//! The state lives in actuator coordinates `(theta, thetad)`: actuators 2 and 3 sit on the
//! turret and drive the upper arm and, through the parallelogram five-bar, the forearm's
//! absolute angle, so the DH joints are `q = T theta + c` with `T` the five-bar's constant
//! Jacobian ([`FiveBar::jacobian`](teleop_core::kinematics::FiveBar::jacobian)). The dynamics
//! are solved in actuator space through a [`Transmission`]: `(T^T M T + diag(n^2 J_m)) thetadd
//! = tau_a - T^T h(q, qd)`, with
//! `tau_a = sat(tau) - tau_f(thetad) + T^T tau_stop(q, qd)`: the commanded torques clamped at
//! the drives' link-side limits, gear friction at each actuator, and end stops on the DH
//! joints (the elbow's stop is on its relative angle).
//!
//! Outputs: `theta` as the encoders read it (quantized), `thetad` true, the tool pose and the
//! DH joints from the true state and the true geometry.
//!
//! The true rig ([`Chula3Rig`]): with it on, gear friction, link masses, the geometry's
//! lengths, the joint zeros and the payload's centre of mass are the data's `rig` applied to
//! the nominal model the controller computes with; with it off the plant is that model
//! exactly (the payload a point mass at the tool point).

use super::environment::{ContactForce, Environment};
use super::ft_sensor::FtSensorData;
use super::joint::{limit_bits, quantize, EndStop};
use super::rig::{scaled_friction, scaled_masses, Chula3Rig};
use super::{advance_checked, positive, Dynamics, Integration, Integrator, ModelError, StepFailure};
use crate::dynamics::{Chain, Energy, JointState, Linearization, Transmission};
use nalgebra::{SMatrix, SVector};
use serde::Deserialize;
use teleop_core::control::JointFriction;
use teleop_core::dynamics::Wrench;
use teleop_core::kinematics::dh::JointKind;
use teleop_core::kinematics::{Chula3, Chula3Params};
use teleop_core::math::{rot_to_row_major, Vec3};

/// One geared drive.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorData {
    /// `"brushless"` or `"dc"`: what kind of motor (documentation; its rotor inertia and gear
    /// ratio are in `chula3.json`'s `dynamics.motors`).
    pub motor: MotorKind,
    /// Largest torque at the link side, N·m.
    pub torque_limit: f64,
}

/// The kind of motor of a drive.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MotorKind {
    /// Brushless servo motor.
    Brushless,
    /// Brushed DC motor.
    Dc,
}

/// The Chula III's dynamics (`plant-fmus/data/chula3_dynamics.json`).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Chula3Data {
    /// Where the numbers come from.
    #[serde(default)]
    pub notes: serde::de::IgnoredAny,
    /// The six drives.
    pub actuators: [ActuatorData; 6],
    /// Friction at each actuator's output.
    pub friction: [JointFriction; 6],
    /// End stops beyond the DH joint limits of `chula3.json`.
    pub end_stops: [EndStop; 6],
    /// Encoder counts per revolution at the link side.
    pub encoder_counts: [f64; 6],
    /// Default payload at the tool point, kg.
    pub payload: f64,
    /// How the internal steps integrate.
    pub integration: Integration,
    /// How the true rig deviates from the nominal model.
    pub rig: Chula3Rig,
    /// The wrist force/torque sensor.
    pub ft_sensor: FtSensorData,
}

/// What the Chula III shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Chula3Outputs {
    /// Encoder readings of the actuator angles, rad.
    pub theta: [f64; 6],
    /// True actuator rates, rad/s.
    pub thetad: [f64; 6],
    /// True DH joint angles, rad.
    pub q: [f64; 6],
    /// Tool position, base frame, m.
    pub x: [f64; 3],
    /// Tool orientation, row-major.
    pub r: [f64; 9],
    /// Bit `i` set while DH joint `i + 1` is beyond a limit (in its end stop).
    pub limits: u8,
    /// The force of the environment on the tool, base frame, N.
    pub contact_force: [f64; 3],
    /// Some object of the environment pushes on the tool.
    pub contact: bool,
}

/// The Chula III: kinematics, five-bar, dynamics with payload, drives and its state.
#[derive(Clone, Debug)]
pub struct Chula3Plant {
    kin: Chula3,
    chain: Chain<6>,
    transmission: Transmission<6>,
    data: Chula3Data,
    /// The gear friction in force: the data's, times the rig's scales with the rig on.
    friction: [JointFriction; 6],
    /// The true DH joints' zeros relative to the nominal ones (zero with the rig off).
    zero_offset: [f64; 6],
    payload: f64,
    rig: bool,
    /// What the tool can touch.
    env: Environment,
    /// The payload's centre of mass in the tool frame (zero with the rig off).
    payload_com: Vec3,
    state: JointState<6>,
}

impl Chula3Plant {
    /// The arm of `geometry` with the dynamics of `data` and `payload` kg, at rest at home: the
    /// true rig of `data.rig` if `rig` (the payload's centre of mass at `rig.payload_com`),
    /// else the nominal model exactly (the payload at the tool point).
    pub fn new(geometry: Chula3Params, data: Chula3Data, payload: f64, rig: bool) -> Result<Self, ModelError> {
        if !(payload.is_finite() && payload >= 0.0) {
            return Err(ModelError::Data(format!("payload must be finite and >= 0 kg, got {payload}")));
        }
        let kin = Chula3::new(geometry);
        let nominal = &geometry.dynamics;
        let r = &data.rig;
        let (kinematics, inertial, friction, zero_offset, payload_com) = if rig {
            let kinematics = *kin.calibrated(&r.calibration()).chain();
            let friction = scaled_friction(&data.friction, &r.friction_scale);
            (kinematics, scaled_masses(nominal, &r.mass_scale), friction, r.zero_offset, Vec3::from(r.payload_com))
        } else {
            (*kin.chain(), *nominal, data.friction, [0.0; 6], Vec3::zeros())
        };
        // Every rotor sits behind the actuator coordinates, none on the DH joints.
        let mut chain = Chain::new(kinematics, inertial.chain_dynamics([0.0; 6])?)?;
        if payload > 0.0 {
            chain.add_payload(payload, &payload_com)?;
        }
        for (i, a) in data.actuators.iter().enumerate() {
            let what = |f: &str| format!("actuators[{}].{f}", i + 1);
            positive(&what("torque_limit"), a.torque_limit)?;
            positive(&format!("encoder_counts[{}]", i + 1), data.encoder_counts[i])?;
        }
        data.integration.checked()?;
        let transmission = Transmission { t: kin.five_bar().jacobian(), rotor: nominal.reflected_inertias() };
        let home = kin.home_joints().map_err(|e| ModelError::Data(format!("chula3.json home pose: {e:?}")))?;
        let state = JointState { q: kin.five_bar().actuators_from_joints(&home.q), qd: [0.0; 6] };
        let env = Environment::EMPTY;
        Ok(Chula3Plant { kin, chain, transmission, data, friction, zero_offset, payload, rig, env, payload_com, state })
    }

    /// The shipped arm (`teleop-core/data/chula3.json`, `plant-fmus/data/chula3_dynamics.json`)
    /// with `payload` kg, the true rig.
    pub fn from_defaults(payload: f64) -> Result<Self, ModelError> {
        Chula3Plant::new(teleop_core::params::defaults::chula3(), super::defaults::chula3(), payload, true)
    }

    /// The nominal kinematics (the controller's; home, limits, five-bar).
    pub fn kinematics(&self) -> &Chula3 {
        &self.kin
    }

    /// Whether the true rig is on.
    pub fn rig(&self) -> bool {
        self.rig
    }

    /// The gear friction in force.
    pub fn friction(&self) -> &[JointFriction; 6] {
        &self.friction
    }

    /// The rigid-body chain in DH joints (true geometry and masses), payload included; its
    /// kinematics take the joints in the encoders' coordinates (the joint zeros are in it).
    pub fn chain(&self) -> &Chain<6> {
        &self.chain
    }

    /// The five-bar and the rotors.
    pub fn transmission(&self) -> &Transmission<6> {
        &self.transmission
    }

    /// The dynamics data in force (its friction the nominal one: [`friction`](Self::friction) is
    /// what acts).
    pub fn data(&self) -> &Chula3Data {
        &self.data
    }

    /// The payload, kg.
    pub fn payload(&self) -> f64 {
        self.payload
    }

    /// The objects the tool can touch.
    pub fn environment(&self) -> &Environment {
        &self.env
    }

    /// Puts `env` in the arm's workspace.
    pub fn set_environment(&mut self, env: Environment) {
        self.env = env;
    }

    /// The true actuator state.
    pub fn state(&self) -> &JointState<6> {
        &self.state
    }

    /// Puts the arm at actuator state `state`.
    pub fn set_state(&mut self, state: JointState<6>) {
        self.state = state;
    }

    /// The home actuator angles (tool at the home pose of `chula3.json`).
    pub fn home_actuators(&self) -> [f64; 6] {
        let home = self.kin.home_joints().expect("checked in new");
        self.kin.five_bar().actuators_from_joints(&home.q)
    }

    /// Sets how the internal steps integrate and their length, s.
    pub fn set_integration(&mut self, integrator: Integrator, h_internal: f64) -> Result<(), ModelError> {
        self.data.integration = self.data.integration.with(integrator, h_internal)?;
        Ok(())
    }

    /// DH joint state of actuator state `x`.
    fn joints(&self, x: &JointState<6>) -> JointState<6> {
        let fb = self.kin.five_bar();
        JointState { q: fb.joints_from_actuators(&x.q), qd: fb.joint_rates(&x.qd) }
    }

    /// The actuator torques that hold the (true) arm still at actuator angles `theta` against
    /// gravity (payload included): `T^T g(q)`.
    pub fn holding_torques(&self, theta: &[f64; 6]) -> [f64; 6] {
        let fb = self.kin.five_bar();
        fb.actuator_torques(&self.chain.gravity_torques(&fb.joints_from_actuators(theta)))
    }

    /// Bit `i` set when `tau[i]` exceeds drive `i + 1`'s torque limit.
    pub fn saturation_bits(&self, tau: &[f64; 6]) -> u8 {
        (0..6).filter(|&i| tau[i].abs() > self.data.actuators[i].torque_limit).fold(0, |b, i| b | (1 << i))
    }

    /// The actuator torques besides gravity and inertia at actuator state `x`: clamped
    /// commands, friction, end stops.
    pub fn actuator_torques(&self, x: &JointState<6>, tau: &[f64; 6]) -> [f64; 6] {
        let joints = self.joints(x);
        let p = &self.kin.params;
        let stops: [f64; 6] = core::array::from_fn(|i| {
            self.data.end_stops[i].torque(joints.q[i], joints.qd[i], p.joint_min[i], p.joint_max[i])
        });
        let stops_a = self.kin.five_bar().actuator_torques(&stops);
        core::array::from_fn(|i| {
            let limit = self.data.actuators[i].torque_limit;
            tau[i].clamp(-limit, limit) - self.friction[i].torque(x.qd[i]) + stops_a[i]
        })
    }

    /// `d/dt (theta, thetad)` at actuator state `x` under actuator torques `tau`.
    pub fn rate(&self, x: &JointState<6>, tau: &[f64; 6]) -> JointState<6> {
        let joints = self.joints(x);
        let tau_a = self.actuator_torques(x, tau);
        let wrench = self.contact_at(&joints).map(|(c, _)| Wrench { force: c.force, moment: Vec3::zeros() });
        let add =
            self.chain.actuator_forward_dynamics(&self.transmission, &joints.q, &joints.qd, &tau_a, wrench.as_ref());
        JointState { q: x.qd, qd: add }
    }

    /// The environment's force on the tool point at DH joint state `joints` and the tool
    /// point's linear Jacobian in actuator coordinates, `None` without contact (or without
    /// objects: free motion costs nothing more).
    fn contact_at(&self, joints: &JointState<6>) -> Option<(ContactForce, SMatrix<f64, 3, 6>)> {
        if self.env.is_empty() {
            return None;
        }
        let kin = self.chain.kinematics();
        let frames = kin.frames(&joints.q);
        let linear = kin.jacobian_from_frames(&frames).fixed_rows::<3>(0).into_owned();
        let v = linear * SVector::from(joints.qd);
        let c = self.env.contact(&frames.tool.p, &v);
        let j = linear * self.transmission.t;
        c.active.then_some((c, j))
    }

    /// The actuator-space mass matrix `T^T M T + diag(rotor)` and the stiff parts over a step
    /// from actuator state `x` toward `predicted`: gear friction chords at the actuators, end stops on the DH joints seen
    /// through the five-bar (`T^T K T`, `T^T D T`).
    pub fn linearize(&self, x: &JointState<6>, predicted: &JointState<6>) -> Linearization<6> {
        let joints = self.joints(x);
        let p = &self.kin.params;
        let (mut k, mut d) = ([0.0; 6], [0.0; 6]);
        for i in 0..6 {
            (k[i], d[i]) =
                self.data.end_stops[i].linearization(joints.q[i], joints.qd[i], p.joint_min[i], p.joint_max[i]);
        }
        let t = &self.transmission.t;
        let through = |m: [f64; 6]| t.tr_mul(&(SMatrix::from_diagonal(&m.into()) * t));
        let friction: [f64; 6] = core::array::from_fn(|i| self.friction[i].chord(x.qd[i], predicted.qd[i]));
        let mut lin = Linearization {
            mass: t.tr_mul(&(self.chain.mass_matrix(&joints.q) * t))
                + SMatrix::from_diagonal(&self.transmission.rotor.into()),
            stiffness: through(k),
            damping: through(d) + SMatrix::from_diagonal(&friction.into()),
        };
        // Contact at the start, or (its chord) where the step is heading: a step that enters
        // a stiff object takes its spring implicitly from the start.
        if let Some((c, j)) = self.contact_at(&joints).or_else(|| self.contact_at(&self.joints(predicted))) {
            lin.stiffness += j.tr_mul(&(c.stiffness * j));
            lin.damping += j.tr_mul(&(c.damping * j));
        }
        lin
    }

    /// Advances the state over `h` seconds with `tau` held, in `ceil(h / h_internal)` equal
    /// steps of the data's integrator. A non-finite result is refused and the state kept.
    pub fn advance(&mut self, tau: &[f64; 6], h: f64) -> Result<(), StepFailure> {
        let mut state = self.state;
        let model = Held { plant: self, tau };
        let result = advance_checked(&mut state, h, self.data.integration, &model);
        self.state = state;
        result
    }

    /// The outputs at the current state.
    pub fn outputs(&self) -> Chula3Outputs {
        let joints = self.joints(&self.state);
        let contact = self.contact();
        let pose = self.chain.kinematics().forward(&joints.q);
        let p = &self.kin.params;
        Chula3Outputs {
            theta: core::array::from_fn(|i| {
                quantize(self.state.q[i], self.data.encoder_counts[i], JointKind::Revolute)
            }),
            thetad: self.state.qd,
            q: core::array::from_fn(|i| joints.q[i] + self.zero_offset[i]),
            x: pose.p.into(),
            r: rot_to_row_major(&pose.r),
            limits: limit_bits(&joints.q, &p.joint_min, &p.joint_max),
            contact_force: contact.force.into(),
            contact: contact.active,
        }
    }

    /// The environment's force on the tool at the current state.
    pub fn contact(&self) -> ContactForce {
        self.contact_at(&self.joints(&self.state)).map_or(ContactForce::none(), |(c, _)| c)
    }

    /// The wrench the tool side applies to the wrist sensor at the current state under
    /// actuator torques `tau` (held), sensor frame (`[F; M]`, N and N·m, moment about the
    /// sensor's origin): the contact force at the tool point and the payload's weight less its
    /// mass times its acceleration, `F = F_c + m (g - a_c)`. What a perfect sensor reads.
    pub fn wrist_wrench(&self, tau: &[f64; 6]) -> [f64; 6] {
        let joints = self.joints(&self.state);
        let qdd = self.transmission.t * SVector::from(self.rate(&self.state, tau).qd);
        let kin = self.chain.kinematics();
        let tool = kin.forward(&joints.q);
        let com_at = |s: f64| {
            let q: [f64; 6] = core::array::from_fn(|i| joints.q[i] + joints.qd[i] * s + 0.5 * qdd[i] * s * s);
            let pose = kin.forward(&q);
            pose.p + pose.r * self.payload_com
        };
        // Second difference along the path q(s) = q + qd s + qdd s^2 / 2: exact to O(s^2).
        const S: f64 = 1e-3;
        let com = com_at(0.0);
        let a_com = (com_at(S) - com * 2.0 + com_at(-S)) / (S * S);
        let inertial = (self.chain.dynamics().gravity - a_com) * self.payload;
        let contact = self.contact().force;
        let sensor = tool.p - tool.r * Vec3::from(self.data.ft_sensor.tip);
        let force = contact + inertial;
        let moment = (tool.p - sensor).cross(&contact) + (com - sensor).cross(&inertial);
        let (f, m) = (tool.r.inverse() * force, tool.r.inverse() * moment);
        [f.x, f.y, f.z, m.x, m.y, m.z]
    }

    /// Kinetic energy (links and rotors) and potential energy in gravity, J.
    pub fn energy(&self) -> Energy {
        let joints = self.joints(&self.state);
        let e = self.chain.energy(&joints.q, &joints.qd);
        let rotors: f64 = (0..6).map(|i| self.transmission.rotor[i] * self.state.qd[i] * self.state.qd[i]).sum();
        Energy { kinetic: e.kinetic + 0.5 * rotors, potential: e.potential }
    }
}

/// The arm under actuator torques held over a step.
struct Held<'a> {
    plant: &'a Chula3Plant,
    tau: &'a [f64; 6],
}

impl Dynamics for Held<'_> {
    fn rate(&self, x: &JointState<6>) -> JointState<6> {
        self.plant.rate(x, self.tau)
    }
    fn linearize(&self, x: &JointState<6>, predicted: &JointState<6>) -> Linearization<6> {
        self.plant.linearize(x, predicted)
    }
    fn in_stop(&self, theta: &[f64; 6]) -> bool {
        let p = &self.plant.kin.params;
        limit_bits(&self.plant.kin.five_bar().joints_from_actuators(theta), &p.joint_min, &p.joint_max) != 0
    }
}
