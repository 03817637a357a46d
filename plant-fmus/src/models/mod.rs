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
//! equal steps with its inputs held, by the linearly implicit ROS2 at 1 ms
//! ([`ros2_advance`](crate::dynamics::ros2_advance), the default) or by RK4
//! ([`rk4_advance`](crate::dynamics::rk4_advance)) at a quarter of that ([`Integrator`]). A step
//! whose result is not finite is refused and leaves the state as it was. Nothing in the
//! per-step path allocates.

mod chula3;
pub mod defaults;
pub mod environment;
pub mod ft_sensor;
mod joint;
mod master_arm;
mod operator;
mod rig;

pub use chula3::{ActuatorData, Chula3Data, Chula3Outputs, Chula3Plant, MotorKind};
pub use joint::{quantize, EndStop};
pub use master_arm::{MasterArmData, MasterArmPlant, MasterInputs, MasterOutputs};
pub use operator::{HandWrench, Operator, OperatorData, StickState, Task};
pub use rig::{Chula3Lengths, Chula3Rig, MasterRig};
pub use teleop_core::dynamics::params::MotorData;

use crate::dynamics::rk4::equal_steps;
use crate::dynamics::rosenbrock::{ros2_advance_frozen, ros2_step};
use crate::dynamics::{rk4_advance, DynamicsError, JointState, Linearization};
use core::fmt;
use serde::Deserialize;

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
    /// 1-based joint whose position or rate became non-finite (0: not known, the implicit
    /// step's matrix did not factorise).
    pub joint: usize,
    /// The internal step used, s.
    pub h_internal: f64,
}

impl fmt::Display for StepFailure {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.joint {
            0 => {
                write!(f, "the implicit step's matrix was not positive definite (internal step {} s)", self.h_internal)?
            }
            j => write!(
                f,
                "the state of joint {j} became non-finite during the step (internal step {} s)",
                self.h_internal
            )?,
        }
        f.write_str("; the step was not taken: try a smaller h_internal or smaller inputs")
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

teleop_core::coded! {
    /// How a plant integrates over a communication step ([`ros2_advance`]: the linearly
    /// implicit ROS2, friction near rest and the end stops implicit, second order, L-stable;
    /// [`rk4_advance`]: classical RK4, fully explicit, fourth order, the reference the tests
    /// hold ROS2 against).
    #[derive(Default, Deserialize)]
    #[serde(rename_all = "lowercase")]
    pub enum Integrator {
        #[default]
        Rosenbrock2 = 1, "rosenbrock2",
            "linearly implicit ROS2 (friction near rest and end stops implicit; 1 ms steps, h_contact in the stops)";
        Rk4 = 2, "rk4", "explicit RK4 (needs h_internal of about 0.25 ms)";
    }
}

impl Integrator {
    /// The FMUs' `integrator` parameter, or why it is none.
    pub fn from_fmu(code: i32) -> Result<Integrator, String> {
        Integrator::from_code(code).ok_or_else(|| {
            format!("integrator must be one of {}, got {code}", teleop_core::codes::CodeList::<Integrator>::new())
        })
    }
}

/// A plant's right-hand side: `d/dt (q, qd)`, the stiff linear part that ROS2 treats
/// implicitly, and where its end stops are.
pub(crate) trait Dynamics {
    /// `d/dt (q, qd)` at `x`.
    fn rate(&self, x: &JointState<6>) -> JointState<6>;
    /// Mass matrix, stiffness and damping over a step from `x` toward `predicted`.
    fn linearize(&self, x: &JointState<6>, predicted: &JointState<6>) -> Linearization<6>;
    /// Is any joint beyond a limit (in its end stop) at positions `q`?
    fn in_stop(&self, q: &[f64; 6]) -> bool;
}

/// How a plant covers a communication step (the `integration` object of its data file):
/// equal steps of at most `h_internal`, and for ROS2, each step that starts in an end stop or
/// would end in one by its start velocity split into steps of at most `h_contact` (a stop
/// rings at up to about 500 rad/s, which a second-order method follows closely only at a
/// fraction of a millisecond; free motion does not need that, and teleoperation spends little
/// time in the stops).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Integration {
    /// How the internal steps integrate.
    pub integrator: Integrator,
    /// Internal step, s.
    pub h_internal: f64,
    /// Internal step of ROS2 while a joint is in (or about to enter) an end stop, s.
    pub h_contact: f64,
}

impl Integration {
    /// Checks that both steps are finite and positive.
    pub fn checked(self) -> Result<Integration, ModelError> {
        positive("h_internal", self.h_internal)?;
        positive("h_contact", self.h_contact)?;
        Ok(self)
    }

    /// This with another integrator and internal step (`h_contact` kept).
    pub fn with(self, integrator: Integrator, h_internal: f64) -> Result<Integration, ModelError> {
        Integration { integrator, h_internal, ..self }.checked()
    }
}

/// Advances `state` over `h` as `stepping` says, and commits the result only if it is finite.
pub(crate) fn advance_checked(
    state: &mut JointState<6>,
    h: f64,
    stepping: Integration,
    model: &impl Dynamics,
) -> Result<(), StepFailure> {
    let h_internal = stepping.h_internal;
    let next = match stepping.integrator {
        Integrator::Rk4 => Some(rk4_advance(|_t, x| model.rate(x), 0.0, state, h, h_internal)),
        Integrator::Rosenbrock2 => ros2_with_contact(state, h, stepping, model),
    };
    let finite = |s: &JointState<6>| (0..6).find(|&i| !(s.q[i].is_finite() && s.qd[i].is_finite()));
    match next {
        Some(next) if finite(&next).is_none() => {
            *state = next;
            Ok(())
        }
        Some(next) => Err(StepFailure { joint: finite(&next).map_or(0, |i| i + 1), h_internal }),
        // The step's matrix did not factorise: a non-finite state or rate at its start.
        None => Err(StepFailure { joint: finite(state).map_or(0, |i| i + 1), h_internal }),
    }
}

fn ros2_with_contact(
    state: &JointState<6>,
    h: f64,
    stepping: Integration,
    model: &impl Dynamics,
) -> Option<JointState<6>> {
    let Some((steps, h_step)) = equal_steps(h, stepping.h_internal) else {
        return Some(*state);
    };
    let mut x = *state;
    for _ in 0..steps {
        let ahead: [f64; 6] = core::array::from_fn(|i| x.q[i] + h_step * x.qd[i]);
        x = if model.in_stop(&x.q) || model.in_stop(&ahead) {
            ros2_advance_frozen(|x| model.rate(x), |x, p| model.linearize(x, p), &x, h_step, stepping.h_contact)?
        } else {
            ros2_step(|x| model.rate(x), |x, p| model.linearize(x, p), &x, h_step)?
        };
    }
    Some(x)
}
