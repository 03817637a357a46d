//! The one [`ArmPlant`] over any plant model of `plant-fmus`: the models keep their state as a
//! [`JointState`] and step under held torques; [`ModelArm`] adds the count of refused steps.

use plant_fmus::dynamics::JointState;

use super::plant::ArmPlant;

/// A plant model as the rig drives it.
pub trait JointModel: Send {
    /// Positions and velocities of the drives' axes.
    fn joint_state(&self) -> JointState<6>;
    /// Puts the model at `state`.
    fn put_state(&mut self, state: JointState<6>);
    /// One step of `dt` under the drives' torques `tau`; false when the model refused it (a
    /// non-finite result), its state then kept.
    fn advance_by(&mut self, tau: &[f64; 6], dt: f64) -> bool;
    /// The wrench on its wrist sensor ([`ArmPlant::wrist_wrench`]); `None` without one.
    fn wrist_wrench(&self, _tau: &[f64; 6], _at_rest: bool) -> Option<[f64; 6]> {
        None
    }
}

/// A plant model behind the drives of one arm.
pub struct ModelArm<M> {
    model: M,
    failed: u64,
}

impl<M: JointModel> ModelArm<M> {
    /// `model`, where it is.
    pub fn new(model: M) -> ModelArm<M> {
        ModelArm { model, failed: 0 }
    }

    /// The model.
    pub fn model(&self) -> &M {
        &self.model
    }
}

impl<M: JointModel> ArmPlant for ModelArm<M> {
    fn step(&mut self, drive: &[f64; 6], dt: f64) {
        if !self.model.advance_by(drive, dt) {
            self.failed += 1;
        }
    }
    fn q(&self) -> [f64; 6] {
        self.model.joint_state().q
    }
    fn qd(&self) -> [f64; 6] {
        self.model.joint_state().qd
    }
    fn set_state(&mut self, q: &[f64; 6], qd: &[f64; 6]) {
        self.model.put_state(JointState { q: *q, qd: *qd });
    }
    fn failed_steps(&self) -> u64 {
        self.failed
    }
    fn wrist_wrench(&self, tau: &[f64; 6], at_rest: bool) -> Option<[f64; 6]> {
        self.model.wrist_wrench(tau, at_rest)
    }
}
