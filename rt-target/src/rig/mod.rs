//! The virtual rig: emulated CiA 402 drives on the far side of the buses, moving two arm
//! plants, with a scripted operator's hand on the master.
//!
//! Whole-arm plants plug in through [`plant::ArmPlant`] (six joints stepped together from the
//! six drives' torques); [`plant::PlantAxis`] is the adapter that makes one joint of such a plant
//! look like an emulator [`crate::emulator::Axis`] to its drive. The shipped plant is
//! [`plant::DecoupledArm`] (six independent inertias from the description's `sim` values);
//! [`hand::OperatedArm`] adds the operator's hand to any plant.

pub mod build;
pub mod hand;
pub mod plant;
pub mod virtual_rig;

pub use build::{in_process_hardware, start_positions, virtual_rig};
pub use hand::{HandParams, OperatedArm};
pub use plant::{ArmLink, ArmPlant, DecoupledArm, PlantAxis};
pub use virtual_rig::VirtualRig;
