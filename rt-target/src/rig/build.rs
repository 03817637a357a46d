//! Wiring of the virtual rig: the plant models, and the in-process hardware (masters and
//! emulated drives on in-process buses, stepped in one thread).

use super::master_model::{HeldArm, OperatedMaster};
use super::slave_model::Chula3Arm;
use super::virtual_rig::VirtualRig;
use crate::bus::description::BusDescription;
use crate::bus::inproc::{InprocBus, InprocEndpoint};
use crate::hw::canopen::CanopenHardware;
use crate::teleop::config::VirtualRigSettings;

/// The plants of the virtual rig: the master arm at its start (home unless the settings say)
/// with the operator's hand, the Chula III at its home with its payload.
pub fn model_plants(settings: &VirtualRigSettings) -> Result<(OperatedMaster, Chula3Arm), String> {
    let mut arm = plant_fmus::models::MasterArmPlant::from_defaults();
    if let Some(q) = settings.master_start {
        arm.set_state(plant_fmus::dynamics::JointState { q, qd: [0.0; 6] });
    }
    let master = OperatedMaster::new(HeldArm::new(arm, settings.hand_script())?);
    Ok((master, Chula3Arm::chula3(settings.payload_kg)?))
}

/// One line naming the plants [`model_plants`] builds, for the start-up report.
pub fn plants_summary(settings: &VirtualRigSettings) -> String {
    let hand = settings.hand_script();
    let payload = settings.payload_kg.unwrap_or_else(|| plant_fmus::models::defaults::chula3().payload);
    format!(
        "plants: master arm model (plant-fmus) held by the scripted operator (task {}, {} m, {} s), \
         Chula III model (plant-fmus) carrying {payload} kg",
        hand.task, hand.amplitude, hand.period
    )
}

/// The drive side of the virtual rig on `buses`: emulated drives moving the plant models.
pub fn virtual_rig<B: crate::bus::CanBus>(
    desc: &BusDescription,
    buses: Vec<B>,
    settings: &VirtualRigSettings,
) -> Result<VirtualRig<B>, String> {
    let (master, slave) = model_plants(settings)?;
    VirtualRig::new(desc, buses, Box::new(master), Box::new(slave))
}

/// Masters and emulated drives on one in-process bus per bus of `desc` (whatever interfaces
/// it names), the drives stepped after every write.
pub fn in_process_hardware(
    desc: &BusDescription,
    settings: &VirtualRigSettings,
) -> Result<CanopenHardware<InprocEndpoint>, String> {
    let buses: Vec<InprocBus> = desc.buses.iter().map(|_| InprocBus::new(1024)).collect();
    let masters = buses.iter().map(InprocBus::endpoint).collect();
    let drives = buses.iter().map(InprocBus::endpoint).collect();
    let rig = virtual_rig(desc, drives, settings)?;
    Ok(CanopenHardware::new(desc, masters)?.with_peer(Box::new(rig)))
}
