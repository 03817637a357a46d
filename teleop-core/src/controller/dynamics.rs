//! The controller's model of the two arms' dynamics: the master's gravity torques (gravity
//! compensation) and the slave's gravity or inverse-dynamics feed-forward, from the nominal
//! inertias of `master_arm.json` and `chula3.json` (`dynamics`), through the same rigid-body
//! code the plants use ([`crate::dynamics`]). Every evaluation is a recursion over stack arrays:
//! nothing allocates.

use super::ParamError;
use crate::dynamics::{Chain, Transmission};
use crate::kinematics::dh::ChainFrames;
use crate::kinematics::{Chula3, MasterArm};
use crate::math::Vec3;

crate::coded! {
    /// What the slave's PIDs get as feed-forward (FMU parameter `slave.feedforward`,
    /// `controller.json`'s `slave_feedforward`: read as its code).
    #[derive(serde::Deserialize)]
    #[serde(try_from = "i32")]
    pub enum SlaveFeedForward {
        None = 0, "none", "no feed-forward (the PIDs' integrators carry gravity)";
        Gravity = 1, "gravity", "gravity of the arm and its payload at the measured pose (the default)";
        InverseDynamics = 2, "inverse_dynamics", "inverse dynamics (RNEA with gravity) at the reference pose, rates and accelerations";
    }
}

/// The arms' rigid-body models, as the controller assumes them.
#[derive(Clone, Debug)]
pub struct ArmModels {
    master: Chain<6>,
    /// The slave's links without payload (the payload is set on a copy, `slave`).
    slave_bare: Chain<6>,
    slave: Chain<6>,
    transmission: Transmission<6>,
    payload: f64,
}

impl ArmModels {
    /// The models of `master` and `slave` (their data files' `dynamics`), the slave holding
    /// `payload` kg at its tool point.
    pub fn new(master: &MasterArm, slave: &Chula3, payload: f64) -> Result<Self, ParamError> {
        let invalid = |_| ParamError::Invalid("an arm's inertial data (dynamics) is invalid");
        let m = &master.params.dynamics;
        let master_chain =
            Chain::new(*master.chain(), m.chain_dynamics(m.reflected_inertias()).map_err(invalid)?).map_err(invalid)?;
        let s = &slave.params.dynamics;
        // The slave's rotors sit behind the five-bar, on the actuators (the transmission's).
        let slave_bare = Chain::new(*slave.chain(), s.chain_dynamics([0.0; 6]).map_err(invalid)?).map_err(invalid)?;
        let transmission = Transmission { t: slave.five_bar().jacobian(), rotor: s.reflected_inertias() };
        let mut models =
            ArmModels { master: master_chain, slave: slave_bare.clone(), slave_bare, transmission, payload: 0.0 };
        models.set_payload(payload)?;
        Ok(models)
    }

    /// Sets the payload the slave holds at its tool point, kg.
    pub fn set_payload(&mut self, payload: f64) -> Result<(), ParamError> {
        if !(payload.is_finite() && payload >= 0.0) {
            return Err(ParamError::Invalid("slave payload must be finite and >= 0 kg"));
        }
        let mut slave = self.slave_bare.clone();
        if payload > 0.0 {
            slave
                .add_payload(payload, &Vec3::zeros())
                .map_err(|_| ParamError::Invalid("slave payload cannot be added to the last link"))?;
        }
        self.slave = slave;
        self.payload = payload;
        Ok(())
    }

    /// The payload assumed, kg.
    pub fn payload(&self) -> f64 {
        self.payload
    }

    /// The master's gravity torques `g(q)` (N·m; joint 3: N): what holds the arm still against
    /// gravity, without counterweights.
    pub fn master_gravity(&self, q: &[f64; 6]) -> [f64; 6] {
        self.master_gravity_at(&self.master.kinematics().frames(q))
    }

    /// [`master_gravity`](Self::master_gravity) at the link frames of the master's chain
    /// (`MasterArm::state(q, _).frames`): the tick's frames, no second pass.
    pub fn master_gravity_at(&self, frames: &ChainFrames<6>) -> [f64; 6] {
        self.master.gravity_torques_from_frames(frames)
    }

    /// The slave's actuator torques against gravity (payload included) at the link frames of
    /// its DH joints (`Chula3::chain().frames(q)`): `T^T g(q)`.
    pub fn slave_gravity(&self, frames: &ChainFrames<6>) -> [f64; 6] {
        let g = self.slave.gravity_torques_from_frames(frames);
        let t = self.transmission.t.tr_mul(&nalgebra::Vector6::from(g));
        t.into()
    }

    /// Gravity as the slave's model has it, base frame, m/s².
    pub fn slave_gravity_vector(&self) -> Vec3 {
        self.slave.dynamics().gravity
    }

    /// The slave's actuator torques that give actuator accelerations `thetadd` at DH joints `q`
    /// and rates `qd` (gravity and payload included, rotors on the actuators).
    pub fn slave_inverse_dynamics(&self, q: &[f64; 6], qd: &[f64; 6], thetadd: &[f64; 6]) -> [f64; 6] {
        self.slave.actuator_inverse_dynamics(&self.transmission, q, qd, thetadd, None)
    }
}
