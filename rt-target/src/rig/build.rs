//! Wiring of the virtual rig: start positions, plants, and the in-process hardware (masters and
//! emulated drives on in-process buses, stepped in one thread).

use teleop_core::controller::Controller;

use super::hand::{HandParams, OperatedArm};
use super::virtual_rig::{decoupled_plants, sim_params, VirtualRig};
use crate::bus::description::{Arm, BusDescription};
use crate::bus::inproc::{InprocBus, InprocEndpoint};
use crate::hw::canopen::CanopenHardware;

/// Where the virtual arms start: the master where its description's `sim` values put it (its
/// home), the slave at the home pose of the controller's Chula III (inverse kinematics), which
/// the description cannot know.
pub fn start_positions(desc: &BusDescription, controller: &Controller) -> Result<[[f64; 6]; 2], String> {
    let master = sim_params(desc, Arm::Master)?.map(|s| s.initial_position);
    let slave = controller.slave();
    let home = slave.home_joints().map_err(|e| format!("slave home pose: {e:?}"))?;
    Ok([master, slave.five_bar().actuators_from_joints(&home.q)])
}

/// The drive side of the virtual rig on `buses`: the shipped decoupled plants at `q0`, the
/// operator's hand on the master.
pub fn virtual_rig<B: crate::bus::CanBus>(
    desc: &BusDescription,
    buses: Vec<B>,
    q0: [[f64; 6]; 2],
    hand: HandParams,
) -> Result<VirtualRig<B>, String> {
    let [master, slave] = decoupled_plants(desc, q0)?;
    VirtualRig::new(desc, buses, Box::new(OperatedArm::new(master, hand)), Box::new(slave))
}

/// Masters and emulated drives on one in-process bus per bus of `desc` (whatever interfaces
/// it names), the drives stepped after every write.
pub fn in_process_hardware(
    desc: &BusDescription,
    q0: [[f64; 6]; 2],
    hand: HandParams,
) -> Result<CanopenHardware<InprocEndpoint>, String> {
    let buses: Vec<InprocBus> = desc.buses.iter().map(|_| InprocBus::new(1024)).collect();
    let masters = buses.iter().map(InprocBus::endpoint).collect();
    let drives = buses.iter().map(InprocBus::endpoint).collect();
    let rig = virtual_rig(desc, drives, q0, hand)?;
    Ok(CanopenHardware::new(desc, masters)?.with_peer(Box::new(rig)))
}
