//! The Chula III of `plant-fmus` (anthropomorphic arm with a five-bar, link dynamics under
//! gravity, payload, actuator saturation, friction, end stops) behind the slave's drives. Its
//! state is in actuator coordinates `theta`, which is what the slave's drives move.

use plant_fmus::dynamics::JointState;
use plant_fmus::models::Chula3Plant;

use super::model::{JointModel, ModelArm};

/// The slave arm; its axes are the six actuators.
pub type Chula3Arm = ModelArm<Chula3Plant>;

impl JointModel for Chula3Plant {
    fn joint_state(&self) -> JointState<6> {
        *self.state()
    }
    fn put_state(&mut self, state: JointState<6>) {
        self.set_state(state);
    }
    fn advance_by(&mut self, tau: &[f64; 6], dt: f64) -> bool {
        self.advance(tau, dt).is_ok()
    }
    fn wrist_wrench(&self, tau: &[f64; 6], at_rest: bool) -> Option<[f64; 6]> {
        // At rest the drives' torques are not what holds the arm (its brakes are): the
        // torques that hold it still give the static wrench, the payload's weight.
        let held = if at_rest { self.holding_torques(&self.state().q) } else { *tau };
        Some(Chula3Plant::wrist_wrench(self, &held))
    }
}

impl ModelArm<Chula3Plant> {
    /// The shipped arm carrying `payload` kg (the data's default when `None`), at rest at its
    /// home pose.
    pub fn chula3(payload: Option<f64>) -> Result<Chula3Arm, String> {
        let payload = payload.unwrap_or_else(|| plant_fmus::models::defaults::chula3().payload);
        let mut plant = Chula3Plant::from_defaults(payload).map_err(|e| format!("Chula III: {e}"))?;
        plant.set_state(JointState { q: plant.home_actuators(), qd: [0.0; 6] });
        Ok(ModelArm::new(plant))
    }
}
