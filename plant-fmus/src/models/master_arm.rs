//! The tendon-pulley master arm as a plant: Table 1 kinematics and the assumed inertias and
//! motors of `teleop-core`'s [`MasterArm`] (`master_arm.json`, the file the controller's
//! gravity compensation reads), with the joint effects of [`MasterArmData`].
//!
//! Joint torques on the arm: `tau_motor` (clamped at the motors' `torque_limit`) `- tau_f(qd)`
//! (friction) `+ tau_stop(q, qd)` (end stops), and the operator's hand wrench at the stick
//! through `J^T`. Counterweights balance a fraction `c` of the arm's own gravity torque; as
//! `g(q)` is linear in the gravity vector, the chain carries gravity `(1 - c) g` instead of
//! adding `c g(q)` (the same torques, without a second recursion per evaluation). The motors'
//! rotors add `n^2 J_m` to the mass matrix's diagonal.
//!
//! Outputs: `q` as the encoders read it (quantized); `qd` the true rates (what a drive's
//! velocity estimate gives at 1 kHz, without the noise of differencing counts); the stick's
//! pose and twist from the true state and the true geometry, because the operator's hand
//! holds the real stick.
//!
//! The true rig ([`MasterRig`]): with it on, friction, link masses and the DH chain (lengths,
//! joint zeros) are the data's `rig` applied to the nominal model, so the controller, which
//! computes with the nominal one, meets a real arm's deviations; with it off the plant is the
//! nominal model exactly.

use super::joint::{limit_bits, quantize, EndStop};
use super::rig::{scaled_friction, scaled_masses, MasterRig};
use super::{advance_checked, positive, Dynamics, Integration, Integrator, ModelError, StepFailure};
use crate::dynamics::{Chain, Energy, JointState, Linearization, Wrench};
use nalgebra::SMatrix;
use serde::Deserialize;
use teleop_core::control::JointFriction;
use teleop_core::kinematics::{MasterArm, MasterArmParams};
use teleop_core::math::{rot_to_row_major, Vec3};

/// The master arm's dynamics (`plant-fmus/data/master_arm_dynamics.json`).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MasterArmData {
    /// Where the numbers come from.
    #[serde(default)]
    pub notes: serde::de::IgnoredAny,
    /// Joint friction (the controller's `master_friction` model).
    pub friction: [JointFriction; 6],
    /// End stops beyond `joint_min` / `joint_max`.
    pub end_stops: [EndStop; 6],
    /// Encoder counts per joint revolution (per metre for joint 3).
    pub encoder_counts: [f64; 6],
    /// Fraction of the arm's gravity torque balanced by counterweights.
    pub counterbalance: f64,
    /// How the internal steps integrate.
    pub integration: Integration,
    /// How the true rig deviates from the nominal model.
    pub rig: MasterRig,
}

/// What acts on the master arm over a step (held constant).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MasterInputs {
    /// Motor torques at the joints, N·m (joint 3: N).
    pub tau: [f64; 6],
    /// The hand's force on the stick, base frame, N.
    pub force: [f64; 3],
    /// The hand's moment on the stick about the stick point, base frame, N·m.
    pub moment: [f64; 3],
}

/// What the master arm shows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MasterOutputs {
    /// Encoder readings, rad (joint 3: m).
    pub q: [f64; 6],
    /// True joint rates, rad/s (joint 3: m/s).
    pub qd: [f64; 6],
    /// Stick position, base frame, m.
    pub x: [f64; 3],
    /// Stick velocity, m/s.
    pub v: [f64; 3],
    /// Stick orientation, row-major.
    pub r: [f64; 9],
    /// Stick angular velocity, rad/s.
    pub w: [f64; 3],
    /// Bit `i` set while joint `i + 1` is beyond a limit (in its end stop).
    pub limits: u8,
}

/// The master arm: kinematics, dynamics, joint effects and its state.
#[derive(Clone, Debug)]
pub struct MasterArmPlant {
    arm: MasterArm,
    /// The true kinematics (the nominal ones with the rig off).
    true_arm: MasterArm,
    chain: Chain<6>,
    data: MasterArmData,
    /// The friction in force: the data's, times the rig's scales with the rig on.
    friction: [JointFriction; 6],
    rig: bool,
    state: JointState<6>,
}

impl MasterArmPlant {
    /// The arm of `arm` (kinematics, limits) with the dynamics of `data`, at rest at home: the
    /// true rig of `data.rig` if `rig`, else the nominal model exactly.
    pub fn new(arm: MasterArmParams, data: MasterArmData, rig: bool) -> Result<Self, ModelError> {
        let kin = MasterArm::new(arm);
        let (true_arm, inertial, friction) = if rig {
            let r = &data.rig;
            let dynamics = scaled_masses(&arm.dynamics, &r.mass_scale);
            (
                MasterArm::new(MasterArmParams { dynamics, ..arm }).calibrated(&r.calibration()),
                dynamics,
                scaled_friction(&data.friction, &r.friction_scale),
            )
        } else {
            (kin, arm.dynamics, data.friction)
        };
        // The rotors are the nominal ones: a motor's data sheet is trusted.
        let chain = Chain::new(*true_arm.chain(), inertial.chain_dynamics(arm.dynamics.reflected_inertias())?)?;
        for (i, c) in data.encoder_counts.iter().enumerate() {
            positive(&format!("encoder_counts[{}]", i + 1), *c)?;
        }
        data.integration.checked()?;
        let state = JointState { q: arm.home, qd: [0.0; 6] };
        let mut plant = MasterArmPlant { arm: kin, true_arm, chain, data, friction, rig, state };
        plant.set_counterbalance(data.counterbalance)?;
        Ok(plant)
    }

    /// The shipped arm (`teleop-core/data/master_arm.json` and
    /// `plant-fmus/data/master_arm_dynamics.json`), the true rig.
    pub fn from_defaults() -> Self {
        MasterArmPlant::new(teleop_core::params::defaults::master_arm(), super::defaults::master_arm(), true)
            .expect("shipped master arm data is valid")
    }

    /// The nominal kinematics (Table 1, limits), the controller's.
    pub fn arm(&self) -> &MasterArm {
        &self.arm
    }

    /// The true kinematics (the nominal ones with the rig off).
    pub fn true_arm(&self) -> &MasterArm {
        &self.true_arm
    }

    /// Whether the true rig is on.
    pub fn rig(&self) -> bool {
        self.rig
    }

    /// The joint friction in force.
    pub fn friction(&self) -> &[JointFriction; 6] {
        &self.friction
    }

    /// The rigid-body chain (true geometry and masses), with the gravity the counterweights
    /// leave, `(1 - c) g`.
    pub fn chain(&self) -> &Chain<6> {
        &self.chain
    }

    /// The dynamics data in force (its friction the nominal one: [`friction`](Self::friction) is
    /// what acts).
    pub fn data(&self) -> &MasterArmData {
        &self.data
    }

    /// The true joint state.
    pub fn state(&self) -> &JointState<6> {
        &self.state
    }

    /// Puts the arm at `state` (e.g. the start joints `q0` at rest).
    pub fn set_state(&mut self, state: JointState<6>) {
        self.state = state;
    }

    /// Sets the counterbalanced fraction of gravity (0 none, 1 full; up to 1.5 allowed).
    pub fn set_counterbalance(&mut self, fraction: f64) -> Result<(), ModelError> {
        self.data.counterbalance = check_counterbalance(fraction)?;
        let left = Vec3::from(self.arm.params.dynamics.gravity) * (1.0 - self.data.counterbalance);
        self.chain.set_gravity(left).map_err(ModelError::Dynamics)
    }

    /// Sets how the internal steps integrate and their length, s.
    pub fn set_integration(&mut self, integrator: Integrator, h_internal: f64) -> Result<(), ModelError> {
        self.data.integration = self.data.integration.with(integrator, h_internal)?;
        Ok(())
    }

    /// The joint torques other than the hand's and gravity's: clamped motor torques,
    /// friction and end stops, at state `x`.
    pub fn joint_torques(&self, x: &JointState<6>, tau_motor: &[f64; 6]) -> [f64; 6] {
        let p = &self.arm.params;
        core::array::from_fn(|i| {
            let limit = p.torque_limit[i];
            tau_motor[i].clamp(-limit, limit) - self.friction[i].torque(x.qd[i])
                + self.data.end_stops[i].torque(x.q[i], x.qd[i], p.joint_min[i], p.joint_max[i])
        })
    }

    /// `d/dt (q, qd)` at `x` under `inputs`.
    pub fn rate(&self, x: &JointState<6>, inputs: &MasterInputs) -> JointState<6> {
        let tau = self.joint_torques(x, &inputs.tau);
        let wrench = Wrench { force: Vec3::from(inputs.force), moment: Vec3::from(inputs.moment) };
        self.chain.state_rate(x, &tau, Some(&wrench))
    }

    /// The mass matrix and the joints' stiff parts over a step from `x` toward `predicted`:
    /// the friction's chord between the two rates, the end stops' spring and damper where they
    /// push at `x`.
    pub fn linearize(&self, x: &JointState<6>, predicted: &JointState<6>) -> Linearization<6> {
        let p = &self.arm.params;
        let (mut k, mut d) = ([0.0; 6], [0.0; 6]);
        for i in 0..6 {
            let (ks, ds) = self.data.end_stops[i].linearization(x.q[i], x.qd[i], p.joint_min[i], p.joint_max[i]);
            k[i] = ks;
            d[i] = ds + self.friction[i].chord(x.qd[i], predicted.qd[i]);
        }
        Linearization {
            mass: self.chain.mass_matrix(&x.q),
            stiffness: SMatrix::from_diagonal(&k.into()),
            damping: SMatrix::from_diagonal(&d.into()),
        }
    }

    /// Advances the state over `h` seconds with `inputs` held, in `ceil(h / h_internal)` equal
    /// steps of the data's integrator. A non-finite result is refused and the state kept.
    pub fn advance(&mut self, inputs: &MasterInputs, h: f64) -> Result<(), StepFailure> {
        let mut state = self.state;
        let model = Held { plant: self, inputs };
        let result = advance_checked(&mut state, h, self.data.integration, &model);
        self.state = state;
        result
    }

    /// The outputs at the current state.
    pub fn outputs(&self) -> MasterOutputs {
        let (q, qd) = (&self.state.q, &self.state.qd);
        let s = self.true_arm.state(q, qd);
        let kinds = self.arm.params.links.map(|l| l.kind);
        MasterOutputs {
            q: core::array::from_fn(|i| quantize(q[i], self.data.encoder_counts[i], kinds[i])),
            qd: *qd,
            x: s.pose.p.into(),
            v: s.v.into(),
            r: rot_to_row_major(&s.pose.r),
            w: s.w.into(),
            limits: limit_bits(q, &self.arm.params.joint_min, &self.arm.params.joint_max),
        }
    }

    /// Kinetic energy and the potential energy left unbalanced, `(1 - c) V(q)` (J): with
    /// friction and end stops off and no inputs, their sum is constant.
    pub fn energy(&self) -> Energy {
        self.chain.energy(&self.state.q, &self.state.qd)
    }
}

/// The arm under inputs held over a step.
struct Held<'a> {
    plant: &'a MasterArmPlant,
    inputs: &'a MasterInputs,
}

impl Dynamics for Held<'_> {
    fn rate(&self, x: &JointState<6>) -> JointState<6> {
        self.plant.rate(x, self.inputs)
    }
    fn linearize(&self, x: &JointState<6>, predicted: &JointState<6>) -> Linearization<6> {
        self.plant.linearize(x, predicted)
    }
    fn in_stop(&self, q: &[f64; 6]) -> bool {
        let p = &self.plant.arm.params;
        limit_bits(q, &p.joint_min, &p.joint_max) != 0
    }
}

fn check_counterbalance(c: f64) -> Result<f64, ModelError> {
    if (0.0..=1.5).contains(&c) {
        Ok(c)
    } else {
        Err(ModelError::Data(format!("counterbalance must be in [0, 1.5], got {c}")))
    }
}
