//! The Chula III of `plant-fmus` (anthropomorphic arm with a five-bar, link dynamics under
//! gravity, payload, actuator saturation, friction, end stops) as one [`ArmPlant`]. Its state
//! is in actuator coordinates `theta`, which is what the slave's drives move.

use plant_fmus::dynamics::JointState;
use plant_fmus::models::Chula3Plant;

use super::plant::ArmPlant;

/// The slave arm; axes are its six actuators.
pub struct Chula3Arm {
    plant: Chula3Plant,
    failed: u64,
}

impl Chula3Arm {
    /// The shipped arm carrying `payload` kg (the data's default when `None`), at rest at its
    /// home pose.
    pub fn from_defaults(payload: Option<f64>) -> Result<Chula3Arm, String> {
        let payload = payload.unwrap_or_else(|| plant_fmus::models::defaults::chula3().payload);
        let mut plant = Chula3Plant::from_defaults(payload).map_err(|e| format!("Chula III: {e}"))?;
        plant.set_state(JointState { q: plant.home_actuators(), qd: [0.0; 6] });
        Ok(Chula3Arm { plant, failed: 0 })
    }

    /// The arm model.
    pub fn plant(&self) -> &Chula3Plant {
        &self.plant
    }
}

impl ArmPlant for Chula3Arm {
    fn step(&mut self, drive: &[f64; 6], dt: f64) {
        if self.plant.advance(drive, dt).is_err() {
            self.failed += 1;
        }
    }
    fn q(&self) -> [f64; 6] {
        self.plant.state().q
    }
    fn qd(&self) -> [f64; 6] {
        self.plant.state().qd
    }
    fn set_state(&mut self, q: &[f64; 6], qd: &[f64; 6]) {
        self.plant.set_state(JointState { q: *q, qd: *qd });
    }
    fn failed_steps(&self) -> u64 {
        self.failed
    }
}
