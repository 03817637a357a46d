//! Rigid-body dynamics of serial chains in modified (Craig) DH form: the physics under the plant
//! FMUs and the controller's model of both arms (the master's gravity compensation, the slave's
//! gravity and inverse-dynamics feed-forward), one implementation for both.
//!
//! A [`Chain<N>`] joins `teleop-core`'s [`DhChain<N>`](crate::kinematics::dh::DhChain)
//! with one [`LinkInertia`] per link, one armature per joint and gravity ([`ChainDynamics`]),
//! read from JSON ([`params`]). On it:
//!
//! - [`Chain::rnea`]: inverse dynamics `tau = M qdd + C qd + g - J^T w` (recursive Newton–Euler);
//!   [`Chain::gravity_torques`] `g(q)` and [`Chain::bias_torques`] `C qd + g`;
//! - [`Chain::forward_dynamics`]: `qdd` by the articulated-body algorithm, and
//!   [`Chain::forward_dynamics_crba`] by `M(q)` and Cholesky;
//! - [`Chain::mass_matrix`]: `M(q)` by the composite-rigid-body algorithm;
//! - [`Chain::energy`]: kinetic and potential energy;
//! - [`Chain::actuator_forward_dynamics`] / [`Chain::actuator_inverse_dynamics`]: the same seen
//!   from actuators behind a constant linear [`Transmission`] `q = T a + c` (the Chula III's
//!   five-bar), rotor inertias on the actuator side;
//! - [`Chain::state_rate`]: the state derivative a plant's integrator advances.
//!
//! Conventions: link `i`'s body is rigid with DH frame `i`, and joint `i` turns about (or slides
//! along) that frame's z axis. Spatial vectors follow Featherstone (angular part first). Every
//! routine works on fixed-size stack arrays and never allocates. An external [`Wrench`] is the
//! force and moment the environment applies **on** the tool, about the tool point, in base-frame
//! coordinates; its joint-space effect is `+J^T [F; M]`.

mod chain;
mod energy;
mod error;
mod forward;
mod inertia;
mod inverse;
mod mass_matrix;
pub mod params;
mod spatial;
mod transmission;

pub use chain::{Chain, ChainDynamics, Energy, JointState, Wrench};
pub use error::{DynamicsError, InertiaError};
pub use inertia::LinkInertia;
pub use transmission::Transmission;
