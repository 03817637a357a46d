//! The hardware seen by the control loop, as ros2_control structures it: per cycle
//! [`Hardware::read`] (feedback of both arms), the update (the loop's business), then
//! [`Hardware::write`] (commands). The CANopen implementation ([`canopen::CanopenHardware`])
//! sits behind it, over SocketCAN or the in-process bus; [`faulty::FaultyBus`] injects faults.

pub mod canopen;
pub mod faulty;

use crate::bus::description::Arm;
use crate::canopen::emcy::Emcy;
use crate::canopen::{BootError, NodeSet};

/// Feedback of one arm's six joints, in joint SI units (rad or m; N·m or N).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArmFeedback {
    /// Positions.
    pub q: [f64; 6],
    /// Velocities.
    pub qd: [f64; 6],
    /// Torques (forces) actual, 0 when the drive does not report them.
    pub tau: [f64; 6],
    /// New feedback arrived this cycle.
    pub fresh: [bool; 6],
    /// The drive is in "operation enabled".
    pub enabled: [bool; 6],
    /// The drive is in quick stop active.
    pub quick_stopped: [bool; 6],
    /// Node id of each joint's drive.
    pub node: [u8; 6],
}

/// Health of all drives and buses this cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HwHealth {
    /// The drives are being booted (NMT reset, SDO configuration): no feedback yet.
    pub booting: bool,
    /// Booted and running the cyclic exchange.
    pub running: bool,
    /// Why the boot failed, if it did.
    pub boot_error: Option<BootError>,
    /// Nodes without heartbeat within their consumer timeout.
    pub silent: NodeSet,
    /// Nodes whose drive is in Fault.
    pub faulted: NodeSet,
    /// Nodes whose NMT state is wrong (rebooted, stopped).
    pub nmt_problem: NodeSet,
    /// Index of a bus that is bus-off, if any.
    pub bus_off: Option<u8>,
    /// Last emergency message received this cycle, with its node.
    pub emcy: Option<(u8, Emcy)>,
    /// PDOs dropped as malformed, all buses, since boot.
    pub malformed: u64,
    /// Frames the master could not send, all buses, since boot.
    pub send_failures: u64,
    /// Frames lost on receive (overruns), all buses.
    pub rx_lost: u64,
}

/// The slave's wrist force/torque sensor this cycle.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct FtFeedback {
    /// The rig has one (the bus description puts it on a bus).
    pub present: bool,
    /// Its node id.
    pub node: u8,
    /// `[Fx, Fy, Fz, Mx, My, Mz]`, sensor frame, N and N·m: the last complete reading (zero
    /// before the first).
    pub wrench: [f64; 6],
    /// A complete reading arrived this cycle.
    pub fresh: bool,
    /// The last reading is clipped at the sensor's range.
    pub saturated: bool,
}

/// Feedback of both arms and the health of what carries it.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HwFeedback {
    /// The master arm.
    pub master: ArmFeedback,
    /// The slave arm (actuator angles).
    pub slave: ArmFeedback,
    /// The slave's wrist sensor.
    pub ft: FtFeedback,
    /// Drives and buses.
    pub health: HwHealth,
}

impl HwFeedback {
    /// The feedback of `arm`.
    pub fn arm(&self, arm: Arm) -> &ArmFeedback {
        match arm {
            Arm::Master => &self.master,
            Arm::Slave => &self.slave,
        }
    }
}

/// Commands for one cycle, in joint SI units. Drives in CST use the torques, in CSP the
/// positions.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct HwCommands {
    /// Master joint torques (joint 3: N).
    pub master_tau: [f64; 6],
    /// Slave actuator torques.
    pub slave_tau: [f64; 6],
    /// Slave actuator position targets.
    pub slave_position: [f64; 6],
    /// Master joint position targets (for CSP master drives; the hold position otherwise).
    pub master_position: [f64; 6],
}

/// The rig's drives, as the loop drives them. Every method is allocation-free and non-blocking.
pub trait Hardware {
    /// Drains what arrived and fills `fb`. First in a cycle.
    fn read(&mut self, now_us: u64, fb: &mut HwFeedback);
    /// Sends this cycle's commands. Last in a cycle.
    fn write(&mut self, cmd: &HwCommands);
    /// Brings every drive to "operation enabled" (booting them first when needed).
    fn enable(&mut self);
    /// Power stage off on every drive.
    fn disable(&mut self);
    /// CiA 402 quick stop of the drives of `arm`.
    fn quick_stop(&mut self, arm: Arm);
    /// Clears drive faults at the next enable; drives that lost their configuration (silence,
    /// reboot, boot failure) are booted again.
    fn fault_reset(&mut self);
    /// Injects a fault into the buses; false when this hardware cannot (or the bus does not
    /// exist).
    fn inject(&mut self, _injection: crate::teleop::Injection) -> bool {
        false
    }
}
