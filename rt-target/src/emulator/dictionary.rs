//! The object dictionary of the emulated drive and its SDO access rules (types, access rights,
//! the CiA 301 procedure for changing a PDO mapping).

use crate::canopen::cob;
use crate::canopen::od::{self, Direction};
use crate::canopen::pdo::{PdoLayout, MAX_ENTRIES, MAX_PDOS};
use crate::canopen::sdo::AbortCode;

/// Device type 0x1000: profile 402, type "servo drive" (0x02 in bits 16-23).
pub const DEVICE_TYPE_SERVO: u32 = 0x0002_0192;
/// Bit 31 of a PDO COB-ID: the PDO does not exist (invalid).
pub const PDO_INVALID: u32 = 1 << 31;

/// Communication and mapping parameters of one PDO.
#[derive(Clone, Copy, Debug)]
pub struct PdoParams {
    /// COB-ID (bit 31 set: invalid).
    pub cob_id: u32,
    /// Transmission type (1..=240: synchronous, every n-th SYNC).
    pub transmission: u8,
    /// Number of mapped objects (sub-index 0 of the mapping).
    pub count: u8,
    /// Mapping entries.
    pub entries: [u32; MAX_ENTRIES],
    /// Layout of the mapped entries (valid when `count > 0`).
    pub layout: PdoLayout,
}

impl PdoParams {
    fn new(cob_id: u16) -> PdoParams {
        PdoParams {
            cob_id: PDO_INVALID | u32::from(cob_id),
            transmission: 1,
            count: 0,
            entries: [0; MAX_ENTRIES],
            layout: PdoLayout::EMPTY,
        }
    }
    /// True when the PDO exists and has something mapped.
    pub fn active(&self) -> bool {
        self.cob_id & PDO_INVALID == 0 && self.count > 0
    }
}

/// The drive's object dictionary.
#[derive(Clone, Debug)]
pub struct Dictionary {
    /// 0x1001.
    pub error_register: u8,
    /// 0x1005.
    pub sync_cob_id: u32,
    /// 0x1006, µs.
    pub cycle_period_us: u32,
    /// 0x1016:1: the consumer heartbeat entry (node id << 16 | time ms; 0: none).
    pub consumer_heartbeat: u32,
    /// 0x1017, ms.
    pub heartbeat_ms: u16,
    /// 0x1019: synchronous counter overflow value (0: SYNC without a counter).
    pub sync_counter_overflow: u8,
    /// 0x1400.. / 0x1600..
    pub rpdo: [PdoParams; MAX_PDOS],
    /// 0x1800.. / 0x1A00..
    pub tpdo: [PdoParams; MAX_PDOS],
    /// 0x603F.
    pub error_code: u16,
    /// 0x6040.
    pub controlword: u16,
    /// 0x6041.
    pub statusword: u16,
    /// 0x6007: what the drive does when the master's heartbeat stops.
    pub abort_connection: i16,
    /// 0x605A.
    pub quick_stop_option: i16,
    /// 0x6060.
    pub mode: i8,
    /// 0x6061.
    pub mode_display: i8,
    /// 0x6064.
    pub position_actual: i32,
    /// 0x606C.
    pub velocity_actual: i32,
    /// 0x6071.
    pub target_torque: i16,
    /// 0x6072, per mille.
    pub max_torque: u16,
    /// 0x6076, mN·m.
    pub rated_torque_mnm: u32,
    /// 0x6077.
    pub torque_actual: i16,
    /// 0x607A.
    pub target_position: i32,
    /// 0x607D sub 1 (min) and 2 (max).
    pub position_limit: [i32; 2],
    /// 0x60B1, increments/s.
    pub velocity_offset: i32,
    /// 0x60B2, per mille.
    pub torque_offset: i16,
    /// 0x60C2 sub 1 (value) and 2 (exponent): the period `value · 10^exponent` s over which
    /// the drive moves from one target to the next.
    pub interpolation_period: (u8, i8),
    max_pdo_bytes: usize,
}

impl Dictionary {
    /// Power-on values of a drive at `node`, with `rated_torque_mnm` and PDOs of up to
    /// `max_pdo_bytes` (8 classic, 64 FD). All PDOs start invalid and unmapped.
    pub fn new(node: u8, rated_torque_mnm: u32, quick_stop_option: i16, max_pdo_bytes: usize) -> Dictionary {
        Dictionary {
            error_register: 0,
            sync_cob_id: u32::from(cob::SYNC),
            cycle_period_us: 0,
            consumer_heartbeat: 0,
            heartbeat_ms: 0,
            sync_counter_overflow: 0,
            rpdo: core::array::from_fn(|i| PdoParams::new(cob::rpdo(i, node))),
            tpdo: core::array::from_fn(|i| PdoParams::new(cob::tpdo(i, node))),
            error_code: 0,
            controlword: 0,
            statusword: 0,
            abort_connection: 1,
            quick_stop_option,
            mode: 0,
            mode_display: 0,
            position_actual: 0,
            velocity_actual: 0,
            target_torque: 0,
            max_torque: 1000,
            rated_torque_mnm,
            torque_actual: 0,
            target_position: 0,
            position_limit: [i32::MIN, i32::MAX],
            velocity_offset: 0,
            torque_offset: 0,
            // A drive's own default where the master sets none (AKD's: 2 ms).
            interpolation_period: (2, -3),
            max_pdo_bytes,
        }
    }

    /// Resets the communication area (0x1000-0x1FFF) to `defaults` (NMT reset communication).
    pub fn reset_communication(&mut self, defaults: &Dictionary) {
        self.error_register = defaults.error_register;
        self.sync_cob_id = defaults.sync_cob_id;
        self.cycle_period_us = defaults.cycle_period_us;
        self.consumer_heartbeat = defaults.consumer_heartbeat;
        self.heartbeat_ms = defaults.heartbeat_ms;
        self.sync_counter_overflow = defaults.sync_counter_overflow;
        self.rpdo = defaults.rpdo;
        self.tpdo = defaults.tpdo;
    }

    /// SDO upload: `(value, size in bytes)`.
    pub fn read(&self, index: u16, sub: u8) -> Result<(u32, u8), AbortCode> {
        let only0 = |v: u32, len: u8| if sub == 0 { Ok((v, len)) } else { Err(AbortCode::NO_SUB) };
        match index {
            od::DEVICE_TYPE => only0(DEVICE_TYPE_SERVO, 4),
            od::ERROR_REGISTER => only0(u32::from(self.error_register), 1),
            od::SYNC_COB_ID => only0(self.sync_cob_id, 4),
            od::COMM_CYCLE_PERIOD => only0(self.cycle_period_us, 4),
            od::PRODUCER_HEARTBEAT => only0(u32::from(self.heartbeat_ms), 2),
            od::CONSUMER_HEARTBEAT => match sub {
                0 => Ok((1, 1)),
                1 => Ok((self.consumer_heartbeat, 4)),
                _ => Err(AbortCode::NO_SUB),
            },
            od::SYNC_COUNTER_OVERFLOW => only0(u32::from(self.sync_counter_overflow), 1),
            0x1400..=0x1403 | 0x1800..=0x1803 => {
                let p = self.pdo(index)?;
                match sub {
                    0 => Ok((2, 1)),
                    1 => Ok((p.cob_id, 4)),
                    2 => Ok((u32::from(p.transmission), 1)),
                    _ => Err(AbortCode::NO_SUB),
                }
            }
            0x1600..=0x1603 | 0x1A00..=0x1A03 => {
                let p = self.pdo(index)?;
                match sub {
                    0 => Ok((u32::from(p.count), 1)),
                    1..=8 => Ok((p.entries[usize::from(sub - 1)], 4)),
                    _ => Err(AbortCode::NO_SUB),
                }
            }
            od::ERROR_CODE => only0(u32::from(self.error_code), 2),
            od::CONTROLWORD => only0(u32::from(self.controlword), 2),
            od::STATUSWORD => only0(u32::from(self.statusword), 2),
            od::ABORT_CONNECTION => only0(self.abort_connection as u16 as u32, 2),
            od::QUICK_STOP_OPTION => only0(self.quick_stop_option as u16 as u32, 2),
            od::MODES_OF_OPERATION => only0(self.mode as u8 as u32, 1),
            od::MODES_DISPLAY => only0(self.mode_display as u8 as u32, 1),
            od::POSITION_ACTUAL => only0(self.position_actual as u32, 4),
            od::VELOCITY_ACTUAL => only0(self.velocity_actual as u32, 4),
            od::TARGET_TORQUE => only0(self.target_torque as u16 as u32, 2),
            od::MAX_TORQUE => only0(u32::from(self.max_torque), 2),
            od::MOTOR_RATED_TORQUE => only0(self.rated_torque_mnm, 4),
            od::TORQUE_ACTUAL => only0(self.torque_actual as u16 as u32, 2),
            od::TARGET_POSITION => only0(self.target_position as u32, 4),
            od::SOFTWARE_POSITION_LIMIT => match sub {
                0 => Ok((2, 1)),
                1 | 2 => Ok((self.position_limit[usize::from(sub - 1)] as u32, 4)),
                _ => Err(AbortCode::NO_SUB),
            },
            od::VELOCITY_OFFSET => only0(self.velocity_offset as u32, 4),
            od::TORQUE_OFFSET => only0(self.torque_offset as u16 as u32, 2),
            od::INTERPOLATION_PERIOD => match sub {
                0 => Ok((2, 1)),
                1 => Ok((u32::from(self.interpolation_period.0), 1)),
                2 => Ok((u32::from(self.interpolation_period.1 as u8), 1)),
                _ => Err(AbortCode::NO_SUB),
            },
            _ => Err(AbortCode::NO_OBJECT),
        }
    }

    fn pdo(&self, index: u16) -> Result<&PdoParams, AbortCode> {
        // RPDO parameters are 0x14xx/0x16xx (bit 11 clear), TPDO 0x18xx/0x1Axx (bit 11 set).
        let i = usize::from(index & 0x3);
        Ok(if index & 0x0800 == 0 { &self.rpdo[i] } else { &self.tpdo[i] })
    }

    /// SDO download of `len` bytes of `value`.
    pub fn write(&mut self, index: u16, sub: u8, value: u32, len: u8) -> Result<(), AbortCode> {
        // The size check comes first, as a drive checks the data type before the value.
        let size = self.read(index, sub)?.1;
        if size != len {
            return Err(AbortCode::LENGTH);
        }
        let only0 = || if sub == 0 { Ok(()) } else { Err(AbortCode::NO_SUB) };
        match index {
            od::DEVICE_TYPE | od::ERROR_REGISTER | od::ERROR_CODE | od::STATUSWORD | od::MODES_DISPLAY => {
                Err(AbortCode::READ_ONLY)
            }
            od::POSITION_ACTUAL | od::VELOCITY_ACTUAL | od::TORQUE_ACTUAL => Err(AbortCode::READ_ONLY),
            od::SYNC_COB_ID => {
                // Bit 30 set would make this drive the SYNC producer: not supported.
                if value & 0xBFFF_F800 != 0 || value & 1 << 30 != 0 {
                    return Err(AbortCode::INVALID_VALUE);
                }
                self.sync_cob_id = value;
                Ok(())
            }
            od::COMM_CYCLE_PERIOD => only0().map(|_| self.cycle_period_us = value),
            od::PRODUCER_HEARTBEAT => only0().map(|_| self.heartbeat_ms = value as u16),
            od::CONSUMER_HEARTBEAT => match sub {
                // Bits 24-31 reserved; node id 1..=127 or 0 (entry unused).
                1 if value >> 24 == 0 && (value >> 16 & 0xFF) <= 127 => {
                    self.consumer_heartbeat = value;
                    Ok(())
                }
                1 => Err(AbortCode::INVALID_VALUE),
                _ => Err(AbortCode::READ_ONLY),
            },
            od::SYNC_COUNTER_OVERFLOW => match value {
                // Only SYNC without a counter is emulated; 1 and above 240 are invalid anyway.
                0 => only0().map(|_| self.sync_counter_overflow = 0),
                _ => Err(AbortCode::INVALID_VALUE),
            },
            0x1400..=0x1403 | 0x1800..=0x1803 => self.write_pdo_comm(index, sub, value),
            0x1600..=0x1603 | 0x1A00..=0x1A03 => self.write_pdo_map(index, sub, value),
            od::CONTROLWORD => only0().map(|_| self.controlword = value as u16),
            od::ABORT_CONNECTION => {
                let v = value as u16 as i16;
                if !(0..=3).contains(&v) {
                    return Err(AbortCode::INVALID_VALUE);
                }
                self.abort_connection = v;
                Ok(())
            }
            od::QUICK_STOP_OPTION => {
                let v = value as u16 as i16;
                if !(0..=8).contains(&v) {
                    return Err(AbortCode::INVALID_VALUE);
                }
                self.quick_stop_option = v;
                Ok(())
            }
            od::MODES_OF_OPERATION => {
                let m = value as u8 as i8;
                if crate::canopen::cia402::OperationMode::from_code(m).is_none() {
                    return Err(AbortCode::INVALID_VALUE);
                }
                self.mode = m;
                // Switching modes is immediate here; a real drive may take a few cycles.
                self.mode_display = m;
                Ok(())
            }
            od::TARGET_TORQUE => only0().map(|_| self.target_torque = value as u16 as i16),
            od::MAX_TORQUE => only0().map(|_| self.max_torque = value as u16),
            od::MOTOR_RATED_TORQUE => {
                if value == 0 {
                    return Err(AbortCode::TOO_LOW);
                }
                self.rated_torque_mnm = value;
                Ok(())
            }
            od::TARGET_POSITION => only0().map(|_| self.target_position = value as i32),
            od::SOFTWARE_POSITION_LIMIT => match sub {
                1 | 2 => {
                    self.position_limit[usize::from(sub - 1)] = value as i32;
                    Ok(())
                }
                _ => Err(AbortCode::READ_ONLY),
            },
            od::VELOCITY_OFFSET => only0().map(|_| self.velocity_offset = value as i32),
            od::TORQUE_OFFSET => only0().map(|_| self.torque_offset = value as u16 as i16),
            od::INTERPOLATION_PERIOD => match sub {
                1 if value > 0 => {
                    self.interpolation_period.0 = value as u8;
                    Ok(())
                }
                2 if (-6..=0).contains(&(value as u8 as i8)) => {
                    self.interpolation_period.1 = value as u8 as i8;
                    Ok(())
                }
                1 | 2 => Err(AbortCode::INVALID_VALUE),
                _ => Err(AbortCode::READ_ONLY),
            },
            _ => Err(AbortCode::NO_OBJECT),
        }
    }

    /// The interpolation time period 0x60C2, µs.
    pub fn interpolation_period_us(&self) -> f64 {
        let (v, e) = self.interpolation_period;
        f64::from(v) * 10f64.powi(i32::from(e) + 6)
    }

    /// The node whose heartbeat this drive consumes, and the consumer time in µs, when set.
    pub fn consumed_heartbeat(&self) -> Option<(u8, u64)> {
        let (node, ms) = ((self.consumer_heartbeat >> 16 & 0x7F) as u8, self.consumer_heartbeat & 0xFFFF);
        (node != 0 && ms != 0).then_some((node, u64::from(ms) * 1000))
    }

    fn pdo_mut(&mut self, index: u16) -> (&mut PdoParams, Direction) {
        // RPDO parameters are 0x14xx/0x16xx (bit 11 clear), TPDO 0x18xx/0x1Axx (bit 11 set).
        let i = usize::from(index & 0x3);
        if index & 0x0800 == 0 {
            (&mut self.rpdo[i], Direction::Command)
        } else {
            (&mut self.tpdo[i], Direction::Feedback)
        }
    }

    fn write_pdo_comm(&mut self, index: u16, sub: u8, value: u32) -> Result<(), AbortCode> {
        let (p, _) = self.pdo_mut(index);
        match sub {
            1 => {
                let was_valid = p.cob_id & PDO_INVALID == 0;
                let valid = value & PDO_INVALID == 0;
                // CiA 301: the COB-ID may only change while the PDO is invalid; extended ids
                // (bit 29) are not supported. Bit 30: reserved in an RPDO's (either value), "no
                // RTR" in a TPDO's, which this drive requires, as drives without remote frames do.
                let tpdo = index >= 0x1800;
                let no_rtr = value & 1 << 30 != 0;
                if value & 0x3FFF_F800 != 0 || (tpdo && valid && !no_rtr) || (was_valid && valid && value != p.cob_id) {
                    return Err(AbortCode::INVALID_VALUE);
                }
                p.cob_id = value;
                Ok(())
            }
            2 => {
                if !(1..=240).contains(&value) {
                    // Only synchronous PDOs are emulated.
                    return Err(AbortCode::INVALID_VALUE);
                }
                p.transmission = value as u8;
                Ok(())
            }
            _ => Err(AbortCode::READ_ONLY),
        }
    }

    fn write_pdo_map(&mut self, index: u16, sub: u8, value: u32) -> Result<(), AbortCode> {
        let max = self.max_pdo_bytes;
        let (p, dir) = self.pdo_mut(index);
        if p.cob_id & PDO_INVALID == 0 {
            return Err(AbortCode::DEVICE_STATE);
        }
        match sub {
            0 => {
                if value as usize > MAX_ENTRIES {
                    return Err(AbortCode::PDO_TOO_LONG);
                }
                let entries = &p.entries[..value as usize];
                let layout = PdoLayout::from_mapping(entries, max)?;
                if layout.objects().iter().any(|o| o.direction() != dir) {
                    return Err(AbortCode::NOT_MAPPABLE);
                }
                p.layout = layout;
                p.count = value as u8;
                Ok(())
            }
            _ => {
                // Entries change only while the mapping is disabled (sub 0 = 0).
                if p.count != 0 {
                    return Err(AbortCode::DEVICE_STATE);
                }
                p.entries[usize::from(sub - 1)] = value;
                Ok(())
            }
        }
    }
}
