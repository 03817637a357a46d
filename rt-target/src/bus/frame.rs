//! One CAN frame, classic or FD, as a plain `Copy` value: the unit every bus moves.

/// Largest payload of a CAN FD frame.
pub const MAX_DATA: usize = 64;
/// Largest payload of a classic CAN 2.0 frame.
pub const MAX_CLASSIC_DATA: usize = 8;
/// The largest (29-bit) extended identifier.
pub const MAX_EXTENDED_ID: u32 = 0x1FFF_FFFF;

/// A CAN data frame. Fixed size (no heap), so queues of frames never allocate.
#[derive(Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    id: u32,
    flags: u8,
    len: u8,
    data: [u8; MAX_DATA],
}

const EXTENDED: u8 = 1;
const FD: u8 = 2;
const BRS: u8 = 4;

/// The payload lengths a CAN FD frame can carry (ISO 11898-1: DLC 9..15 map to 12..64 bytes).
pub const FD_LENGTHS: [usize; 16] = [0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64];

/// The smallest valid CAN FD payload length that holds `len` bytes (`None` above 64).
pub fn fd_padded_len(len: usize) -> Option<usize> {
    FD_LENGTHS.iter().copied().find(|&l| l >= len)
}

impl Frame {
    /// A classic frame with an 11-bit identifier. Panics on more than 8 bytes or an id above
    /// 0x7FF: both are programming errors, never data-dependent.
    pub fn classic(id: u16, data: &[u8]) -> Frame {
        assert!(id <= 0x7FF && data.len() <= MAX_CLASSIC_DATA, "classic frame id {id:#x} / {} bytes", data.len());
        Frame::build(u32::from(id), 0, data)
    }

    /// A CAN FD frame with an 11-bit identifier, bit-rate switch as given. The payload is padded
    /// with zeros to the next valid FD length. Panics above 64 bytes or an id above 0x7FF.
    pub fn fd(id: u16, data: &[u8], brs: bool) -> Frame {
        let padded = fd_padded_len(data.len()).expect("CAN FD payload above 64 bytes");
        assert!(id <= 0x7FF, "FD frame id {id:#x}");
        let mut f = Frame::build(u32::from(id), FD | if brs { BRS } else { 0 }, data);
        f.len = padded as u8;
        f
    }

    /// A frame from raw parts as a driver reports them; `None` when the length is not valid for
    /// the frame kind or the id does not fit its format.
    pub fn from_parts(id: u32, extended: bool, fd: bool, brs: bool, data: &[u8]) -> Option<Frame> {
        let id_ok = if extended { id <= MAX_EXTENDED_ID } else { id <= 0x7FF };
        let len_ok = if fd { FD_LENGTHS.contains(&data.len()) } else { data.len() <= MAX_CLASSIC_DATA };
        if !id_ok || !len_ok {
            return None;
        }
        let flags = if extended { EXTENDED } else { 0 } | if fd { FD } else { 0 } | if fd && brs { BRS } else { 0 };
        Some(Frame::build(id, flags, data))
    }

    fn build(id: u32, flags: u8, data: &[u8]) -> Frame {
        let mut buf = [0u8; MAX_DATA];
        buf[..data.len()].copy_from_slice(data);
        Frame { id, flags, len: data.len() as u8, data: buf }
    }

    /// The identifier (11 or 29 bits).
    pub fn id(&self) -> u32 {
        self.id
    }
    /// True for a 29-bit identifier.
    pub fn is_extended(&self) -> bool {
        self.flags & EXTENDED != 0
    }
    /// True for a CAN FD frame.
    pub fn is_fd(&self) -> bool {
        self.flags & FD != 0
    }
    /// True when the FD data phase runs at the data bit rate.
    pub fn is_brs(&self) -> bool {
        self.flags & BRS != 0
    }
    /// The payload.
    pub fn data(&self) -> &[u8] {
        &self.data[..usize::from(self.len)]
    }
    /// The payload length in bytes.
    pub fn len(&self) -> usize {
        usize::from(self.len)
    }
    /// True for a frame with no payload (a SYNC without counter, for one).
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Changes the payload length in place, keeping the bytes (zeros beyond the old end). This
    /// exists for fault injection (a wrong DLC); `None` when the length is invalid for the kind.
    pub fn with_len(mut self, len: usize) -> Option<Frame> {
        let ok = if self.is_fd() { FD_LENGTHS.contains(&len) } else { len <= MAX_CLASSIC_DATA };
        if !ok {
            return None;
        }
        let keep = len.min(self.len());
        for b in &mut self.data[keep..] {
            *b = 0;
        }
        self.len = len as u8;
        Some(self)
    }

    /// XORs one payload byte (fault injection: a flipped bit the CRC did not catch).
    pub fn flip(mut self, byte: usize, mask: u8) -> Frame {
        if byte < self.len() {
            self.data[byte] ^= mask;
        }
        self
    }

    /// The frame packed into 9 little-endian words: word 0 holds id, flags and length, words
    /// 1..9 the 64 payload bytes. The in-process bus stores frames this way in atomics.
    pub(crate) fn to_words(self) -> [u64; 9] {
        let mut w = [0u64; 9];
        w[0] = u64::from(self.id) | u64::from(self.flags) << 32 | u64::from(self.len) << 40;
        for (i, chunk) in self.data.chunks_exact(8).enumerate() {
            w[i + 1] = u64::from_le_bytes(chunk.try_into().expect("8-byte chunk"));
        }
        w
    }

    /// Inverse of [`Frame::to_words`].
    pub(crate) fn from_words(w: &[u64; 9]) -> Frame {
        let mut data = [0u8; MAX_DATA];
        for i in 0..8 {
            data[i * 8..i * 8 + 8].copy_from_slice(&w[i + 1].to_le_bytes());
        }
        let len = ((w[0] >> 40) as u8).min(MAX_DATA as u8);
        Frame { id: w[0] as u32, flags: (w[0] >> 32) as u8, len, data }
    }
}

impl core::fmt::Debug for Frame {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{:03X}{} [{}]", self.id, if self.is_fd() { " FD" } else { "" }, self.len)?;
        for b in self.data() {
            write!(f, " {b:02X}")?;
        }
        Ok(())
    }
}
