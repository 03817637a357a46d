//! The three physical models behind the plant FMUs, as plain Rust structs usable without FMI
//! (by the FMU crates, and by the real-time target's virtual rig):
//!
//! - [`MasterArmPlant`]: the tendon-pulley master arm (Table 1 kinematics from `teleop-core`,
//!   assumed inertias, reflected motor inertia, friction, end stops, counterbalance, encoders);
//! - [`Chula3Plant`]: the Chula III slave, joints 2 and 3 behind the parallelogram five-bar,
//!   geared motors with torque limits, friction, end stops, a payload at the tool, encoders;
//! - [`Operator`]: a scripted hand holding the master's stick as a spring-damper towards a
//!   reference pose.
//!
//! The numbers come from JSON files: `teleop-core/data/master_arm.json` and `chula3.json`
//! (geometry, limits; the same files the controller reads) and `plant-fmus/data/*.json`
//! (masses, motors, friction, stops, encoders, the operator's script), compiled in as
//! defaults ([`defaults`]) and loadable from elsewhere.
//!
//! Integration: each plant advances over a communication step `h` in `ceil(h / h_internal)`
//! equal RK4 steps with its inputs held ([`rk4_advance`](crate::dynamics::rk4_advance)). A step
//! whose result is not finite is refused and leaves the state as it was. Nothing in the
//! per-step path allocates.

mod chula3;
pub mod defaults;
mod joint;
mod master_arm;
mod operator;

pub use chula3::{ActuatorData, Chula3Data, Chula3Outputs, Chula3Plant, MotorKind};
pub use joint::{quantize, EndStop, MotorData};
pub use master_arm::{MasterArmData, MasterArmPlant, MasterInputs, MasterOutputs};
pub use operator::{HandWrench, Operator, OperatorData, StickState, Task};

use crate::dynamics::params::BodyData;
use crate::dynamics::{rk4_advance, ChainDynamics, DynamicsError, JointState};
use core::fmt;
use teleop_core::Vec3;

/// Why a model could not be built from its data.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelError {
    /// A data file does not parse or has an impossible value; the text says which.
    Data(String),
    /// The inertial data was refused.
    Dynamics(DynamicsError),
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::Data(why) => f.write_str(why),
            ModelError::Dynamics(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for ModelError {}

impl From<DynamicsError> for ModelError {
    fn from(e: DynamicsError) -> Self {
        ModelError::Dynamics(e)
    }
}

/// A step that was not taken: its result was not finite (the state is unchanged).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepFailure {
    /// 1-based joint whose position or rate became non-finite.
    pub joint: usize,
    /// The internal step used, s.
    pub h_internal: f64,
}

impl fmt::Display for StepFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "the state of joint {} became non-finite during the step (internal step {} s); \
             the step was not taken: try a smaller h_internal or smaller inputs",
            self.joint, self.h_internal
        )
    }
}

/// Checks that `value` is finite and strictly positive.
pub(crate) fn positive(what: &str, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ModelError::Data(format!("{what} must be finite and > 0, got {value}")))
    }
}

/// Advances `state` over `h` in equal RK4 steps of at most `h_internal` under `rate`, and
/// commits the result only if it is finite.
pub(crate) fn advance_checked(
    state: &mut JointState<6>,
    h: f64,
    h_internal: f64,
    rate: impl FnMut(f64, &JointState<6>) -> JointState<6>,
) -> Result<(), StepFailure> {
    let next = rk4_advance(rate, 0.0, state, h, h_internal);
    if let Some(i) = (0..6).find(|&i| !(next.q[i].is_finite() && next.qd[i].is_finite())) {
        return Err(StepFailure { joint: i + 1, h_internal });
    }
    *state = next;
    Ok(())
}

/// The inertial half of a chain from the bodies of a data file.
pub(crate) fn chain_dynamics(
    bodies: &[BodyData; 6],
    armature: [f64; 6],
    gravity: [f64; 3],
) -> Result<ChainDynamics<6>, ModelError> {
    let mut links = [crate::dynamics::LinkInertia::new(1.0, Vec3::zeros(), teleop_core::Mat3::identity())
        .expect("a unit body is valid"); 6];
    for (i, body) in bodies.iter().enumerate() {
        links[i] = body.to_inertia().map_err(|error| DynamicsError::Link { link: i + 1, error })?;
    }
    Ok(ChainDynamics { links, armature, gravity: Vec3::from(gravity) })
}
