//! The master arm of `plant-fmus` (Table 1 kinematics, link dynamics, friction, end stops,
//! counterweights) with the scripted operator's hand on its stick, behind the master's drives.
//!
//! Per step: the stick's pose and twist from the arm's state, the hand's wrench toward the
//! script's reference at the plant's own time (`Operator::wrench`), then one step of the arm
//! under the drives' torques and that wrench. The hand acts through the stick, in Cartesian
//! space, as the co-simulation's operator FMU does.

use plant_fmus::dynamics::JointState;
use plant_fmus::models::{HandWrench, MasterArmPlant, MasterInputs, Operator, OperatorData, StickState};
use teleop_core::math::{rot_from_row_major, Pose, Vec3};

use super::model::{JointModel, ModelArm};

/// The master arm held by the scripted operator; its axes are the arm's joints (joint 3
/// prismatic: m and N).
pub type OperatedMaster = ModelArm<HeldArm>;

/// The arm model and the hand on it.
pub struct HeldArm {
    plant: MasterArmPlant,
    hand: Operator,
    t: f64,
    wrench: HandWrench,
}

fn stick(plant: &MasterArmPlant) -> StickState {
    let o = plant.outputs();
    StickState { x: Vec3::from(o.x), v: Vec3::from(o.v), r: rot_from_row_major(&o.r), w: Vec3::from(o.w) }
}

impl HeldArm {
    /// `plant` where it is, held by a hand following `script` from the stick's current pose.
    pub fn new(plant: MasterArmPlant, script: OperatorData) -> Result<HeldArm, String> {
        let s = stick(&plant);
        let hand = Operator::new(script, Pose { p: s.x, r: s.r }).map_err(|e| format!("operator: {e}"))?;
        let wrench = HandWrench { force: Vec3::zeros(), moment: Vec3::zeros() };
        Ok(HeldArm { plant, hand, t: 0.0, wrench })
    }

    /// The arm model.
    pub fn plant(&self) -> &MasterArmPlant {
        &self.plant
    }

    /// The hand (its script and start pose).
    pub fn hand(&self) -> &Operator {
        &self.hand
    }

    /// The hand's wrench of the last step.
    pub fn wrench(&self) -> HandWrench {
        self.wrench
    }

    /// Time since the first step, s (the script's clock).
    pub fn time(&self) -> f64 {
        self.t
    }
}

impl JointModel for HeldArm {
    fn joint_state(&self) -> JointState<6> {
        *self.plant.state()
    }
    fn put_state(&mut self, state: JointState<6>) {
        self.plant.set_state(state);
    }
    fn advance_by(&mut self, tau: &[f64; 6], dt: f64) -> bool {
        self.wrench = self.hand.wrench(self.t, &self.hand.reference(self.t), &stick(&self.plant));
        let inputs = MasterInputs { tau: *tau, force: self.wrench.force.into(), moment: self.wrench.moment.into() };
        self.t += dt;
        self.plant.advance(&inputs, dt).is_ok()
    }
}
