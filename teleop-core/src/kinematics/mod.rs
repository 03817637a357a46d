//! Kinematics of both arms: the master of the paper's Table 1 and the Chula III slave.

pub mod calibration;
pub mod chula3;
pub mod dh;
pub mod five_bar;
pub mod master;
pub mod plausible;

pub use calibration::Calibration;
pub use chula3::{Chula3, Chula3Params, IkError, IkSolution, Singularities};
pub use five_bar::FiveBar;
pub use master::{MasterArm, MasterArmParams, MasterState};
pub use plausible::Plausible;
