//! Object dictionary indices as CiA 301 (communication) and CiA 402 (drives) define them, and
//! the process-data objects this rig maps into PDOs.

use serde::Deserialize;

/// Device type (CiA 301); the low 16 bits are the device profile number (402 for drives).
pub const DEVICE_TYPE: u16 = 0x1000;
/// Error register (CiA 301).
pub const ERROR_REGISTER: u16 = 0x1001;
/// COB-ID of the SYNC message.
pub const SYNC_COB_ID: u16 = 0x1005;
/// Communication cycle period, µs.
pub const COMM_CYCLE_PERIOD: u16 = 0x1006;
/// Consumer heartbeat time (sub 1..: node id << 16 | time ms).
pub const CONSUMER_HEARTBEAT: u16 = 0x1016;
/// Producer heartbeat time, ms.
pub const PRODUCER_HEARTBEAT: u16 = 0x1017;
/// First RPDO communication parameter (0x1400..0x15FF).
pub const RPDO_COMM: u16 = 0x1400;
/// First RPDO mapping parameter (0x1600..0x17FF).
pub const RPDO_MAP: u16 = 0x1600;
/// First TPDO communication parameter (0x1800..0x19FF).
pub const TPDO_COMM: u16 = 0x1800;
/// First TPDO mapping parameter (0x1A00..0x1BFF).
pub const TPDO_MAP: u16 = 0x1A00;
/// Error code of the last drive fault (CiA 402).
pub const ERROR_CODE: u16 = 0x603F;
/// Controlword.
pub const CONTROLWORD: u16 = 0x6040;
/// Statusword.
pub const STATUSWORD: u16 = 0x6041;
/// Quick stop option code.
pub const QUICK_STOP_OPTION: u16 = 0x605A;
/// Modes of operation.
pub const MODES_OF_OPERATION: u16 = 0x6060;
/// Modes of operation display.
pub const MODES_DISPLAY: u16 = 0x6061;
/// Position actual value, increments.
pub const POSITION_ACTUAL: u16 = 0x6064;
/// Velocity actual value, increments/s.
pub const VELOCITY_ACTUAL: u16 = 0x606C;
/// Target torque, per mille of rated torque.
pub const TARGET_TORQUE: u16 = 0x6071;
/// Max torque, per mille of rated torque.
pub const MAX_TORQUE: u16 = 0x6072;
/// Motor rated torque, mN·m.
pub const MOTOR_RATED_TORQUE: u16 = 0x6076;
/// Torque actual value, per mille of rated torque.
pub const TORQUE_ACTUAL: u16 = 0x6077;
/// Target position, increments.
pub const TARGET_POSITION: u16 = 0x607A;
/// Software position limit (sub 1 min, sub 2 max), increments.
pub const SOFTWARE_POSITION_LIMIT: u16 = 0x607D;

/// Which way a process-data object travels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Master → drive (mapped in an RPDO of the drive).
    Command,
    /// Drive → master (mapped in a TPDO of the drive).
    Feedback,
}

/// A process-data object that a PDO of this rig may carry. The JSON bus description names them
/// in snake case (`"controlword"`, `"position_actual"`, ...).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PdoObject {
    /// 0x6040, u16.
    Controlword,
    /// 0x6071, i16.
    TargetTorque,
    /// 0x607A, i32.
    TargetPosition,
    /// 0x6041, u16.
    Statusword,
    /// 0x6064, i32.
    PositionActual,
    /// 0x606C, i32.
    VelocityActual,
    /// 0x6077, i16.
    TorqueActual,
    /// 0x6061, i8.
    ModesDisplay,
}

impl PdoObject {
    /// Every mappable object.
    pub const ALL: [PdoObject; 8] = [
        PdoObject::Controlword,
        PdoObject::TargetTorque,
        PdoObject::TargetPosition,
        PdoObject::Statusword,
        PdoObject::PositionActual,
        PdoObject::VelocityActual,
        PdoObject::TorqueActual,
        PdoObject::ModesDisplay,
    ];

    /// Object dictionary index.
    pub fn index(self) -> u16 {
        match self {
            PdoObject::Controlword => CONTROLWORD,
            PdoObject::TargetTorque => TARGET_TORQUE,
            PdoObject::TargetPosition => TARGET_POSITION,
            PdoObject::Statusword => STATUSWORD,
            PdoObject::PositionActual => POSITION_ACTUAL,
            PdoObject::VelocityActual => VELOCITY_ACTUAL,
            PdoObject::TorqueActual => TORQUE_ACTUAL,
            PdoObject::ModesDisplay => MODES_DISPLAY,
        }
    }

    /// Size in bits.
    pub fn bits(self) -> u8 {
        match self {
            PdoObject::Controlword | PdoObject::Statusword | PdoObject::TargetTorque | PdoObject::TorqueActual => 16,
            PdoObject::TargetPosition | PdoObject::PositionActual | PdoObject::VelocityActual => 32,
            PdoObject::ModesDisplay => 8,
        }
    }

    /// True for signed integer types (sign-extended when unpacked).
    pub fn signed(self) -> bool {
        !matches!(self, PdoObject::Controlword | PdoObject::Statusword)
    }

    /// Which PDO kind may carry it.
    pub fn direction(self) -> Direction {
        match self {
            PdoObject::Controlword | PdoObject::TargetTorque | PdoObject::TargetPosition => Direction::Command,
            _ => Direction::Feedback,
        }
    }

    /// The CiA 301 mapping entry `index << 16 | subindex << 8 | bit length` (all these objects
    /// live at sub-index 0).
    pub fn mapping_entry(self) -> u32 {
        u32::from(self.index()) << 16 | u32::from(self.bits())
    }

    /// The object a mapping entry names, if it is one of ours.
    pub fn from_mapping_entry(entry: u32) -> Option<PdoObject> {
        PdoObject::ALL.into_iter().find(|o| o.mapping_entry() == entry)
    }
}
