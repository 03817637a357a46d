//! Expedited SDO (CiA 301 §7.2.4): download/upload of up to 4 bytes, abort codes, and a
//! non-blocking client with a timeout. Every object this rig configures fits in 4 bytes, so the
//! server side answers segmented and block requests with an abort ("command specifier not
//! valid"); the client takes a segmented upload of up to 4 bytes, which some servers send for
//! small objects too, and responses shorter than 8 bytes (zero padded), which some send.
//!
//! Byte 0 of every SDO frame is the command specifier; bytes 1-2 the index (little-endian),
//! byte 3 the sub-index, bytes 4-7 the data or the abort code (little-endian).

use super::cob;
use crate::bus::{BusError, CanBus, Frame};

/// An SDO request (client → server, COB-ID 0x600 + node).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdoRequest {
    /// Write `len` (1..=4) bytes of `value` (little-endian) to `index:sub`.
    Download {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Value, low `len` bytes used.
        value: u32,
        /// Size in bytes, 1..=4.
        len: u8,
    },
    /// Read `index:sub`.
    Upload {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
}

/// An SDO response (server → client, COB-ID 0x580 + node).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdoResponse {
    /// Download confirmed.
    Downloaded {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
    },
    /// Upload data (expedited).
    Uploaded {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Value, zero-extended.
        value: u32,
        /// Size in bytes, 1..=4.
        len: u8,
    },
    /// Transfer aborted.
    Abort {
        /// Object index.
        index: u16,
        /// Sub-index.
        sub: u8,
        /// Why.
        code: AbortCode,
    },
}

/// An SDO abort code (CiA 301 table 22).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct AbortCode(pub u32);

impl AbortCode {
    /// Toggle bit not alternated.
    pub const TOGGLE: AbortCode = AbortCode(0x0503_0000);
    /// SDO protocol timed out.
    pub const TIMEOUT: AbortCode = AbortCode(0x0504_0000);
    /// Client/server command specifier not valid or unknown.
    pub const COMMAND: AbortCode = AbortCode(0x0504_0001);
    /// Unsupported access to an object.
    pub const UNSUPPORTED_ACCESS: AbortCode = AbortCode(0x0601_0000);
    /// Attempt to read a write only object.
    pub const WRITE_ONLY: AbortCode = AbortCode(0x0601_0001);
    /// Attempt to write a read only object.
    pub const READ_ONLY: AbortCode = AbortCode(0x0601_0002);
    /// Object does not exist in the object dictionary.
    pub const NO_OBJECT: AbortCode = AbortCode(0x0602_0000);
    /// Object cannot be mapped to the PDO.
    pub const NOT_MAPPABLE: AbortCode = AbortCode(0x0604_0041);
    /// The number and length of the objects to be mapped would exceed PDO length.
    pub const PDO_TOO_LONG: AbortCode = AbortCode(0x0604_0042);
    /// General parameter incompatibility reason.
    pub const PARAMETER_INCOMPATIBLE: AbortCode = AbortCode(0x0604_0043);
    /// Data type does not match, length of service parameter does not match.
    pub const LENGTH: AbortCode = AbortCode(0x0607_0010);
    /// Sub-index does not exist.
    pub const NO_SUB: AbortCode = AbortCode(0x0609_0011);
    /// Invalid value for parameter (download only).
    pub const INVALID_VALUE: AbortCode = AbortCode(0x0609_0030);
    /// Value of parameter written too high.
    pub const TOO_HIGH: AbortCode = AbortCode(0x0609_0031);
    /// Value of parameter written too low.
    pub const TOO_LOW: AbortCode = AbortCode(0x0609_0032);
    /// General error.
    pub const GENERAL: AbortCode = AbortCode(0x0800_0000);
    /// Data cannot be transferred or stored to the application because of the present device state.
    pub const DEVICE_STATE: AbortCode = AbortCode(0x0800_0022);

    /// "Object does not exist" or "sub-index does not exist": the device lacks an object
    /// (what an optional one may answer), as against refusing a value.
    pub fn is_missing_object(self) -> bool {
        self == AbortCode::NO_OBJECT || self == AbortCode::NO_SUB
    }

    /// The CiA 301 text of the code.
    pub fn name(self) -> &'static str {
        match self.0 {
            0x0503_0000 => "toggle bit not alternated",
            0x0504_0000 => "SDO protocol timed out",
            0x0504_0001 => "client/server command specifier not valid or unknown",
            0x0504_0002 => "invalid block size",
            0x0504_0003 => "invalid sequence number",
            0x0504_0004 => "CRC error",
            0x0504_0005 => "out of memory",
            0x0601_0000 => "unsupported access to an object",
            0x0601_0001 => "attempt to read a write only object",
            0x0601_0002 => "attempt to write a read only object",
            0x0602_0000 => "object does not exist in the object dictionary",
            0x0604_0041 => "object cannot be mapped to the PDO",
            0x0604_0042 => "the number and length of the objects to be mapped would exceed PDO length",
            0x0604_0043 => "general parameter incompatibility reason",
            0x0604_0047 => "general internal incompatibility in the device",
            0x0606_0000 => "access failed due to a hardware error",
            0x0607_0010 => "data type does not match, length of service parameter does not match",
            0x0607_0012 => "data type does not match, length of service parameter too high",
            0x0607_0013 => "data type does not match, length of service parameter too low",
            0x0609_0011 => "sub-index does not exist",
            0x0609_0030 => "invalid value for parameter",
            0x0609_0031 => "value of parameter written too high",
            0x0609_0032 => "value of parameter written too low",
            0x0609_0036 => "maximum value is less than minimum value",
            0x060A_0023 => "resource not available: SDO connection",
            0x0800_0000 => "general error",
            0x0800_0020 => "data cannot be transferred or stored to the application",
            0x0800_0021 => "data cannot be transferred or stored to the application because of local control",
            0x0800_0022 => {
                "data cannot be transferred or stored to the application because of the present device state"
            }
            0x0800_0023 => "object dictionary dynamic generation fails or no object dictionary is present",
            0x0800_0024 => "no data available",
            _ => "unknown abort code",
        }
    }
}

impl core::fmt::Display for AbortCode {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{:08X} ({})", self.0, self.name())
    }
}

/// Why an SDO transfer did not complete.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SdoError {
    /// The server aborted.
    Abort(AbortCode),
    /// No response within the timeout.
    Timeout,
    /// A response for another object than requested.
    WrongObject {
        /// Index in the response.
        index: u16,
        /// Sub-index in the response.
        sub: u8,
    },
    /// A response that does not answer the request (wrong command specifier, a segment out of
    /// turn).
    Unexpected(u8),
    /// A segmented upload of more than the 4 bytes an object of this rig has.
    TooLong,
    /// The request could not be sent.
    Bus(BusError),
}

impl core::fmt::Display for SdoError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            SdoError::Abort(c) => write!(f, "aborted: {c}"),
            SdoError::Timeout => write!(f, "no response (timeout)"),
            SdoError::WrongObject { index, sub } => write!(f, "response for another object {index:04X}:{sub:02X}"),
            SdoError::Unexpected(cs) => write!(f, "unexpected response, command specifier {cs:#04x}"),
            SdoError::TooLong => write!(f, "segmented upload longer than 4 bytes"),
            SdoError::Bus(e) => write!(f, "bus: {e}"),
        }
    }
}

fn frame(base: u16, node: u8, cs: u8, index: u16, sub: u8, payload: u32) -> Frame {
    let i = index.to_le_bytes();
    let p = payload.to_le_bytes();
    Frame::classic(base + u16::from(node), &[cs, i[0], i[1], sub, p[0], p[1], p[2], p[3]])
}

fn fields(f: &Frame) -> Option<(u8, u16, u8, u32)> {
    let d: &[u8; 8] = f.data().try_into().ok()?;
    Some((d[0], u16::from_le_bytes([d[1], d[2]]), d[3], u32::from_le_bytes([d[4], d[5], d[6], d[7]])))
}

/// A response's bytes, zero padded to 8 (`None` below the 4 of specifier, index and sub-index).
fn padded(f: &Frame) -> Option<[u8; 8]> {
    let d = f.data();
    if d.len() < 4 || d.len() > 8 {
        return None;
    }
    let mut b = [0u8; 8];
    b[..d.len()].copy_from_slice(d);
    Some(b)
}

fn mask(len: u8) -> u32 {
    if len >= 4 {
        u32::MAX
    } else {
        (1u32 << (8 * len)) - 1
    }
}

impl SdoRequest {
    /// The request frame to `node`. Expedited download: `0x23 | (4 - len) << 2` (0x23, 0x27,
    /// 0x2B, 0x2F); upload: 0x40.
    pub fn frame(&self, node: u8) -> Frame {
        match *self {
            SdoRequest::Download { index, sub, value, len } => {
                let len = len.clamp(1, 4);
                frame(cob::SDO_RX, node, 0x23 | (4 - len) << 2, index, sub, value & mask(len))
            }
            SdoRequest::Upload { index, sub } => frame(cob::SDO_RX, node, 0x40, index, sub, 0),
        }
    }

    /// Decodes a request frame (server side). `Err` carries the abort to answer with.
    pub fn decode(f: &Frame) -> Result<SdoRequest, (u16, u8, AbortCode)> {
        let (cs, index, sub, data) = fields(f).ok_or((0, 0, AbortCode::COMMAND))?;
        match cs >> 5 {
            1 if cs & 0x03 == 0x03 => {
                let len = 4 - (cs >> 2 & 0x03);
                Ok(SdoRequest::Download { index, sub, value: data & mask(len), len })
            }
            // A download with e = 1, s = 0 carries 4 bytes of unspecified size.
            1 if cs & 0x03 == 0x02 => Ok(SdoRequest::Download { index, sub, value: data, len: 4 }),
            2 => Ok(SdoRequest::Upload { index, sub }),
            _ => Err((index, sub, AbortCode::COMMAND)),
        }
    }

    /// The object it addresses.
    pub fn object(&self) -> (u16, u8) {
        match *self {
            SdoRequest::Download { index, sub, .. } | SdoRequest::Upload { index, sub } => (index, sub),
        }
    }
}

impl SdoResponse {
    /// The response frame from `node`. Download confirm: 0x60; expedited upload:
    /// `0x43 | (4 - len) << 2`; abort: 0x80 with the code in bytes 4-7.
    pub fn frame(&self, node: u8) -> Frame {
        match *self {
            SdoResponse::Downloaded { index, sub } => frame(cob::SDO_TX, node, 0x60, index, sub, 0),
            SdoResponse::Uploaded { index, sub, value, len } => {
                let len = len.clamp(1, 4);
                frame(cob::SDO_TX, node, 0x43 | (4 - len) << 2, index, sub, value & mask(len))
            }
            SdoResponse::Abort { index, sub, code } => frame(cob::SDO_TX, node, 0x80, index, sub, code.0),
        }
    }

    /// Decodes a response frame (client side; one shorter than 8 bytes is zero padded).
    pub fn decode(f: &Frame) -> Result<SdoResponse, SdoError> {
        let d = padded(f).ok_or(SdoError::Unexpected(0))?;
        let (cs, index, sub, data) =
            (d[0], u16::from_le_bytes([d[1], d[2]]), d[3], u32::from_le_bytes([d[4], d[5], d[6], d[7]]));
        match cs {
            0x60 => Ok(SdoResponse::Downloaded { index, sub }),
            0x80 => Ok(SdoResponse::Abort { index, sub, code: AbortCode(data) }),
            _ if cs >> 5 == 2 && cs & 0x03 == 0x03 => {
                let len = 4 - (cs >> 2 & 0x03);
                Ok(SdoResponse::Uploaded { index, sub, value: data & mask(len), len })
            }
            _ if cs >> 5 == 2 && cs & 0x03 == 0x02 => Ok(SdoResponse::Uploaded { index, sub, value: data, len: 4 }),
            _ => Err(SdoError::Unexpected(cs)),
        }
    }
}

/// A segmented upload in progress: what came so far.
#[derive(Clone, Copy, Debug)]
struct Segments {
    /// The toggle bit the next segment carries.
    toggle: bool,
    data: [u8; 4],
    len: usize,
    /// The size the server announced, if it did.
    size: Option<u32>,
    /// The next segment request is to be sent by [`SdoClient::poll_timeout`].
    request_due: bool,
}

/// A non-blocking SDO client for one server: one transfer at a time, completed by
/// [`SdoClient::on_frame`] or failed by [`SdoClient::poll_timeout`], which also sends what a
/// segmented upload asks next.
#[derive(Clone, Debug)]
pub struct SdoClient {
    node: u8,
    timeout_us: u64,
    pending: Option<(SdoRequest, u64)>,
    segments: Option<Segments>,
    /// An abort owed to the server (a segmented upload ended by the client).
    abort_due: Option<Frame>,
}

impl SdoClient {
    /// A client for the server of `node`.
    pub fn new(node: u8, timeout_us: u64) -> SdoClient {
        SdoClient { node, timeout_us, pending: None, segments: None, abort_due: None }
    }

    /// True while a transfer waits for its response.
    pub fn busy(&self) -> bool {
        self.pending.is_some()
    }

    /// Forgets the pending transfer without a word to the server (it was reset: nothing of
    /// the transfer is left there to abort).
    pub fn cancel(&mut self) {
        self.pending = None;
        self.segments = None;
        self.abort_due = None;
    }

    /// Sends `request`, replacing any pending one.
    pub fn start<B: CanBus + ?Sized>(&mut self, bus: &mut B, request: SdoRequest, now_us: u64) -> Result<(), SdoError> {
        bus.send(&request.frame(self.node)).map_err(SdoError::Bus)?;
        self.pending = Some((request, now_us));
        self.segments = None;
        Ok(())
    }

    /// Ends the transfer with `error`, owing the server an abort with `code`.
    fn fail(&mut self, request: SdoRequest, code: AbortCode, error: SdoError) -> Option<Result<SdoResponse, SdoError>> {
        let (index, sub) = request.object();
        self.abort_due = Some(frame(cob::SDO_RX, self.node, 0x80, index, sub, code.0));
        self.pending = None;
        self.segments = None;
        Some(Err(error))
    }

    /// A segment of the upload in progress (server command specifier 0: toggle in bit 4, the
    /// bytes without data in bits 1-3, the last segment in bit 0).
    fn on_segment(
        &mut self,
        request: SdoRequest,
        mut s: Segments,
        d: &[u8; 8],
    ) -> Option<Result<SdoResponse, SdoError>> {
        let cs = d[0];
        if cs >> 5 != 0 || (cs & 0x10 != 0) != s.toggle {
            let code = if cs >> 5 == 0 { AbortCode::TOGGLE } else { AbortCode::COMMAND };
            return self.fail(request, code, SdoError::Unexpected(cs));
        }
        let bytes = 7 - usize::from(cs >> 1 & 0x07);
        if s.len + bytes > s.data.len() {
            return self.fail(request, AbortCode::LENGTH, SdoError::TooLong);
        }
        s.data[s.len..s.len + bytes].copy_from_slice(&d[1..1 + bytes]);
        s.len += bytes;
        if cs & 0x01 == 0 {
            self.segments = Some(Segments { toggle: !s.toggle, request_due: true, ..s });
            return None;
        }
        self.pending = None;
        self.segments = None;
        if s.size.is_some_and(|n| n as usize != s.len) || s.len == 0 {
            return Some(Err(SdoError::Unexpected(cs)));
        }
        let (index, sub) = request.object();
        Some(Ok(SdoResponse::Uploaded { index, sub, value: u32::from_le_bytes(s.data), len: s.len as u8 }))
    }

    /// Offers a received frame; the outcome of the pending transfer if this frame ends it.
    pub fn on_frame(&mut self, f: &Frame) -> Option<Result<SdoResponse, SdoError>> {
        let (request, _) = self.pending?;
        if f.id() != u32::from(cob::SDO_TX + u16::from(self.node)) {
            return None;
        }
        let Some(d) = padded(f) else {
            self.pending = None;
            return Some(Err(SdoError::Unexpected(0)));
        };
        if let Some(s) = self.segments {
            if d[0] == 0x80 {
                self.pending = None;
                self.segments = None;
                return Some(Err(SdoError::Abort(AbortCode(u32::from_le_bytes([d[4], d[5], d[6], d[7]])))));
            }
            return self.on_segment(request, s, &d);
        }
        // The start of a segmented upload: server command specifier 2 with e = 0 (s = 1: the
        // size in bytes 4-7).
        if matches!(request, SdoRequest::Upload { .. }) && d[0] & 0xE2 == 0x40 {
            let (index, sub) = (u16::from_le_bytes([d[1], d[2]]), d[3]);
            if (index, sub) != request.object() {
                self.pending = None;
                return Some(Err(SdoError::WrongObject { index, sub }));
            }
            let size = (d[0] & 0x01 != 0).then(|| u32::from_le_bytes([d[4], d[5], d[6], d[7]]));
            if size.is_some_and(|n| n > 4) {
                return self.fail(request, AbortCode::LENGTH, SdoError::TooLong);
            }
            self.segments = Some(Segments { toggle: false, data: [0; 4], len: 0, size, request_due: true });
            return None;
        }
        self.pending = None;
        let response = match SdoResponse::decode(f) {
            Ok(r) => r,
            Err(e) => return Some(Err(e)),
        };
        let (index, sub) = match response {
            SdoResponse::Downloaded { index, sub }
            | SdoResponse::Uploaded { index, sub, .. }
            | SdoResponse::Abort { index, sub, .. } => (index, sub),
        };
        Some(match (request, response) {
            (_, SdoResponse::Abort { code, .. }) => Err(SdoError::Abort(code)),
            _ if (index, sub) != request.object() => Err(SdoError::WrongObject { index, sub }),
            (SdoRequest::Download { .. }, SdoResponse::Downloaded { .. }) => Ok(response),
            (SdoRequest::Upload { .. }, SdoResponse::Uploaded { .. }) => Ok(response),
            _ => Err(SdoError::Unexpected(f.data()[0])),
        })
    }

    /// Sends what the transfer owes the server (the next segment request of an upload, an
    /// abort), and fails the pending transfer once it is older than the timeout, telling the
    /// server with an abort "SDO protocol timed out" as CiA 301 asks. (The timeout runs from
    /// the last frame sent.)
    pub fn poll_timeout<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) -> Option<SdoError> {
        if let Some(f) = self.abort_due.take() {
            // A courtesy to the server, as the timeout's abort is.
            let _ = bus.send(&f);
        }
        if let (Some(s), Some((request, _))) = (&mut self.segments, self.pending) {
            if s.request_due {
                s.request_due = false;
                let toggle = if s.toggle { 0x10 } else { 0x00 };
                if let Err(e) =
                    bus.send(&Frame::classic(cob::SDO_RX + u16::from(self.node), &[0x60 | toggle, 0, 0, 0, 0, 0, 0, 0]))
                {
                    self.cancel();
                    return Some(SdoError::Bus(e));
                }
                self.pending = Some((request, now_us));
            }
        }
        let (request, sent) = self.pending?;
        if now_us.saturating_sub(sent) < self.timeout_us {
            return None;
        }
        self.pending = None;
        self.segments = None;
        let (index, sub) = request.object();
        // The abort is a courtesy to the server; the timeout is reported whether it goes out or not.
        let _ = bus.send(&frame(cob::SDO_RX, self.node, 0x80, index, sub, AbortCode::TIMEOUT.0));
        Some(SdoError::Timeout)
    }
}
