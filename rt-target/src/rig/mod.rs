//! The virtual rig: emulated CiA 402 drives on the far side of the buses, moving the plant
//! models of `plant-fmus`, with the scripted operator's hand on the master.
//!
//! Whole-arm plants plug in through [`plant::ArmPlant`] (six axes stepped together from the
//! six drives' torques, braked axes held); [`plant::PlantAxis`] is the adapter that makes one
//! axis of such a plant look like an emulator [`crate::emulator::Axis`] to its drive;
//! [`model::ModelArm`] is the `ArmPlant` of any `plant-fmus` model. The plants:
//! [`master_model::OperatedMaster`] (the master arm model with the operator's hand on its
//! stick) and [`slave_model::Chula3Arm`] (the Chula III model with its payload).

pub mod build;
pub mod master_model;
pub mod model;
pub mod plant;
pub mod slave_model;
pub mod virtual_rig;

pub use build::{in_process_hardware, model_plants, plants_summary, virtual_rig};
pub use master_model::{HeldArm, OperatedMaster};
pub use model::{JointModel, ModelArm};
pub use plant::{ArmLink, ArmPlant, PlantAxis};
pub use slave_model::Chula3Arm;
pub use virtual_rig::VirtualRig;
