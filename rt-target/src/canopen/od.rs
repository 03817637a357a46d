//! Object dictionary indices as CiA 301 (communication) and CiA 402 (drives) define them, those
//! of the wrist force/torque sensor ([`crate::canopen::profile::ft_sensor`]), and the
//! process-data objects this rig maps into PDOs.

use serde::Deserialize;

/// Device type (CiA 301); the low 16 bits are the device profile number (402 for drives).
pub const DEVICE_TYPE: u16 = 0x1000;
/// Error register (CiA 301).
pub const ERROR_REGISTER: u16 = 0x1001;
/// COB-ID of the SYNC message.
pub const SYNC_COB_ID: u16 = 0x1005;
/// Communication cycle period, µs.
pub const COMM_CYCLE_PERIOD: u16 = 0x1006;
/// Synchronous counter overflow value (0: SYNC without a counter).
pub const SYNC_COUNTER_OVERFLOW: u16 = 0x1019;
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
/// Abort connection option code (CiA 402): what the drive does on a loss of its master.
pub const ABORT_CONNECTION: u16 = 0x6007;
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
/// Velocity offset, increments/s (CSP's velocity feed-forward).
pub const VELOCITY_OFFSET: u16 = 0x60B1;
/// Torque offset, per mille of rated torque (CSP's torque feed-forward).
pub const TORQUE_OFFSET: u16 = 0x60B2;
/// Interpolation time period (sub 1 value, sub 2 exponent: `value · 10^exponent` s).
pub const INTERPOLATION_PERIOD: u16 = 0x60C2;
/// The wrist sensor's status per group (sub 1 forces, sub 2 moments), u8 (CiA 404 "AI status").
pub const FT_STATUS: u16 = 0x6150;
/// The wrist sensor's readings in counts (sub 1-3 Fx, Fy, Fz; sub 4-6 Mx, My, Mz), i16
/// (CiA 404 "AI input process value").
pub const FT_VALUE: u16 = 0x7130;
/// The wrist sensor's scale (manufacturer area): sub 1 counts per N, sub 2 counts per N·m, u32.
pub const FT_SCALE: u16 = 0x2100;

/// Which way a process-data object travels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Direction {
    /// Master → drive (mapped in an RPDO of the drive).
    Command,
    /// Drive → master (mapped in a TPDO of the drive).
    Feedback,
}

/// The process-data objects of this rig, one row each: `Name = index, sub-index, bits, signed,
/// direction;` (the JSON bus description names them in snake case: `"controlword"`,
/// `"position_actual"`, ...).
macro_rules! pdo_objects {
    ($($(#[$doc:meta])* $name:ident = $index:expr, $sub:expr, $bits:expr, $signed:expr, $dir:ident;)*) => {
        /// A process-data object that a PDO of this rig may carry.
        #[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Deserialize)]
        #[serde(rename_all = "snake_case")]
        pub enum PdoObject {
            $($(#[$doc])* $name,)*
        }

        impl PdoObject {
            /// Every mappable object.
            pub const ALL: [PdoObject; [$(stringify!($name)),*].len()] = [$(PdoObject::$name),*];

            /// Its row: index, sub-index, bits, signed, direction.
            const fn row(self) -> (u16, u8, u8, bool, Direction) {
                match self {
                    $(PdoObject::$name => ($index, $sub, $bits, $signed, Direction::$dir),)*
                }
            }
        }
    };
}

pdo_objects! {
    /// 0x6040, u16.
    Controlword = CONTROLWORD, 0, 16, false, Command;
    /// 0x6071, i16: the target in CST (CSP ignores it).
    TargetTorque = TARGET_TORQUE, 0, 16, true, Command;
    /// 0x607A, i32: the target in CSP.
    TargetPosition = TARGET_POSITION, 0, 32, true, Command;
    /// 0x60B2, i16: the torque feed-forward of CSP (per mille of rated torque).
    TorqueOffset = TORQUE_OFFSET, 0, 16, true, Command;
    /// 0x60B1, i32: the velocity feed-forward of CSP (increments/s).
    VelocityOffset = VELOCITY_OFFSET, 0, 32, true, Command;
    /// 0x6041, u16.
    Statusword = STATUSWORD, 0, 16, false, Feedback;
    /// 0x6064, i32.
    PositionActual = POSITION_ACTUAL, 0, 32, true, Feedback;
    /// 0x606C, i32.
    VelocityActual = VELOCITY_ACTUAL, 0, 32, true, Feedback;
    /// 0x6077, i16.
    TorqueActual = TORQUE_ACTUAL, 0, 16, true, Feedback;
    /// 0x6061, i8.
    ModesDisplay = MODES_DISPLAY, 0, 8, true, Feedback;
    /// 0x7130:1, i16: the wrist sensor's Fx in counts.
    ForceX = FT_VALUE, 1, 16, true, Feedback;
    /// 0x7130:2, i16.
    ForceY = FT_VALUE, 2, 16, true, Feedback;
    /// 0x7130:3, i16.
    ForceZ = FT_VALUE, 3, 16, true, Feedback;
    /// 0x7130:4, i16: the wrist sensor's Mx in counts.
    MomentX = FT_VALUE, 4, 16, true, Feedback;
    /// 0x7130:5, i16.
    MomentY = FT_VALUE, 5, 16, true, Feedback;
    /// 0x7130:6, i16.
    MomentZ = FT_VALUE, 6, 16, true, Feedback;
    /// 0x6150:1, u8: the status of the force readings.
    ForceStatus = FT_STATUS, 1, 8, false, Feedback;
    /// 0x6150:2, u8: the status of the moment readings.
    MomentStatus = FT_STATUS, 2, 8, false, Feedback;
}

impl PdoObject {
    /// The wrench's six readings, in `[Fx, Fy, Fz, Mx, My, Mz]` order.
    pub const WRENCH: [PdoObject; 6] = [
        PdoObject::ForceX,
        PdoObject::ForceY,
        PdoObject::ForceZ,
        PdoObject::MomentX,
        PdoObject::MomentY,
        PdoObject::MomentZ,
    ];

    /// Object dictionary index.
    pub fn index(self) -> u16 {
        self.row().0
    }

    /// Sub-index (0 for the drives' objects, the channel for the sensor's).
    pub fn sub(self) -> u8 {
        self.row().1
    }

    /// Size in bits.
    pub fn bits(self) -> u8 {
        self.row().2
    }

    /// True for signed integer types (sign-extended when unpacked).
    pub fn signed(self) -> bool {
        self.row().3
    }

    /// Which PDO kind may carry it.
    pub fn direction(self) -> Direction {
        self.row().4
    }

    /// The CiA 301 mapping entry `index << 16 | subindex << 8 | bit length`.
    pub fn mapping_entry(self) -> u32 {
        u32::from(self.index()) << 16 | u32::from(self.sub()) << 8 | u32::from(self.bits())
    }

    /// The object a mapping entry names, if it is one of ours.
    pub fn from_mapping_entry(entry: u32) -> Option<PdoObject> {
        PdoObject::ALL.into_iter().find(|o| o.mapping_entry() == entry)
    }
}
