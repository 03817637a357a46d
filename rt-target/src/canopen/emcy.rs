//! EMCY (emergency) messages of CiA 301 §7.2.7: COB-ID 0x080 + node, 8 bytes: emergency error
//! code (u16, little-endian), error register (object 0x1001), 5 manufacturer-specific bytes.

use super::cob;
use crate::bus::Frame;

/// One emergency message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Emcy {
    /// Emergency error code (CiA 301 table 21, CiA 402 drive codes).
    pub code: u16,
    /// Error register (object 0x1001) at the time of the error.
    pub register: u8,
    /// Manufacturer-specific error field.
    pub manufacturer: [u8; 5],
}

/// Error register bits (object 0x1001).
pub mod register {
    /// Generic error (set whenever any error is present).
    pub const GENERIC: u8 = 1 << 0;
    /// Current.
    pub const CURRENT: u8 = 1 << 1;
    /// Voltage.
    pub const VOLTAGE: u8 = 1 << 2;
    /// Temperature.
    pub const TEMPERATURE: u8 = 1 << 3;
    /// Communication error (overrun, error state).
    pub const COMMUNICATION: u8 = 1 << 4;
    /// Device profile specific.
    pub const PROFILE: u8 = 1 << 5;
    /// Manufacturer specific.
    pub const MANUFACTURER: u8 = 1 << 7;
}

/// Emergency error codes used by the emulator and named in reports.
pub mod code {
    /// Error reset or no error.
    pub const NO_ERROR: u16 = 0x0000;
    /// Continuous over-current (device output side).
    pub const OVER_CURRENT: u16 = 0x2310;
    /// DC link over-voltage.
    pub const DC_LINK_OVER_VOLTAGE: u16 = 0x3210;
    /// Excess temperature, drive.
    pub const DRIVE_TEMPERATURE: u16 = 0x4310;
    /// Life guard or heartbeat error.
    pub const HEARTBEAT: u16 = 0x8130;
    /// Communication error (CANopenNode's SYNC timeout: no SYNC for 1.5 periods of 0x1006).
    pub const SYNC_TIMEOUT: u16 = 0x8100;
    /// PDO not processed due to length error.
    pub const PDO_LENGTH: u16 = 0x8210;
    /// PDO length exceeded.
    pub const PDO_LENGTH_EXCEEDED: u16 = 0x8220;
    /// Following error.
    pub const FOLLOWING_ERROR: u16 = 0x8611;
}

impl Emcy {
    /// The EMCY frame of `node`.
    pub fn frame(&self, node: u8) -> Frame {
        let c = self.code.to_le_bytes();
        let m = self.manufacturer;
        Frame::classic(cob::EMCY + u16::from(node), &[c[0], c[1], self.register, m[0], m[1], m[2], m[3], m[4]])
    }

    /// Decodes an EMCY payload (8 bytes; shorter payloads, which some devices send, are zero
    /// padded, but at least code and register must be there).
    pub fn decode(f: &Frame) -> Option<Emcy> {
        let d = f.data();
        if d.len() < 3 || d.len() > 8 {
            return None;
        }
        let mut m = [0u8; 5];
        m[..d.len() - 3].copy_from_slice(&d[3..]);
        Some(Emcy { code: u16::from_le_bytes([d[0], d[1]]), register: d[2], manufacturer: m })
    }

    /// The standard's name for the error code: the exact code when known, else its class.
    pub fn name(&self) -> &'static str {
        code_name(self.code)
    }
}

/// The CiA 301 / CiA 402 name of an emergency error code, falling back to its class
/// (the high nibble, or high byte where the standard subdivides).
pub fn code_name(code: u16) -> &'static str {
    let exact = match code {
        0x0000 => Some("error reset or no error"),
        0x1000 => Some("generic error"),
        0x2310 => Some("continuous over-current"),
        0x2320 => Some("short circuit / earth leakage"),
        0x3210 => Some("DC link over-voltage"),
        0x3220 => Some("DC link under-voltage"),
        0x4210 => Some("excess temperature device"),
        0x4310 => Some("excess temperature drive"),
        0x5530 => Some("data storage (EEPROM) error"),
        0x7305 => Some("incremental sensor 1 fault"),
        0x8100 => Some("communication (SYNC timeout)"),
        0x8110 => Some("CAN overrun (objects lost)"),
        0x8120 => Some("CAN in error passive mode"),
        0x8130 => Some("life guard error or heartbeat error"),
        0x8140 => Some("recovered from bus off"),
        0x8150 => Some("CAN-ID collision"),
        0x8210 => Some("PDO not processed due to length error"),
        0x8220 => Some("PDO length exceeded"),
        0x8240 => Some("unexpected SYNC data length"),
        0x8250 => Some("RPDO timeout"),
        0x8611 => Some("following error"),
        0x8612 => Some("reference limit"),
        _ => None,
    };
    if let Some(name) = exact {
        return name;
    }
    match code >> 8 {
        0x21 => "current, device input side",
        0x22 => "current inside the device",
        0x23 => "current, device output side",
        0x31 => "mains voltage",
        0x32 => "voltage inside the device",
        0x33 => "output voltage",
        0x41 => "ambient temperature",
        0x42 => "device temperature",
        0x81 => "communication",
        0x82 => "protocol error",
        0x83 => "external error",
        0x84 => "velocity / speed controller",
        0x85 => "position controller",
        0x86 => "positioning controller",
        0x87 => "sync controller",
        0xFF => "device specific",
        _ => match code >> 12 {
            0x1 => "generic error",
            0x2 => "current",
            0x3 => "voltage",
            0x4 => "temperature",
            0x5 => "device hardware",
            0x6 => "device software",
            0x7 => "additional modules",
            0x8 => "monitoring",
            0x9 => "external error",
            0xF => "additional functions",
            _ => "unknown error code",
        },
    }
}

impl core::fmt::Display for Emcy {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "EMCY {:04X} ({}), error register {:02X}, manufacturer", self.code, self.name(), self.register)?;
        for b in self.manufacturer {
            write!(f, " {b:02X}")?;
        }
        Ok(())
    }
}
