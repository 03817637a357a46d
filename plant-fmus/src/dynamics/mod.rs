//! The plants' physics: `teleop-core`'s rigid-body dynamics of serial chains
//! ([`teleop_core::dynamics`], re-exported here: the controller's model of the arms uses the
//! same code) and the fixed-step integrators that advance a plant's state:
//!
//! - [`rk4`]: a fixed-step RK4 integrator over [`JointState`] (or any [`Integrable`] state),
//!   driven by [`Chain::state_rate`];
//! - [`rosenbrock`]: the linearly implicit ROS2, which treats the stiff joint effects (friction
//!   near rest, end stops) implicitly and so takes 1 ms steps.
//!
//! Every routine works on fixed-size stack arrays and never allocates.

pub mod rk4;
pub mod rosenbrock;

pub use rk4::{rk4_advance, rk4_step, Integrable};
pub use rosenbrock::{ros2_advance, ros2_step, Linearization};
pub use teleop_core::dynamics::*;
