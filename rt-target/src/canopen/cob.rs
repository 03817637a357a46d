//! COB-IDs of the CiA 301 predefined connection set: function code (bits 7-10) + node id.

/// NMT node control (master → nodes).
pub const NMT: u16 = 0x000;
/// SYNC (default COB-ID, object 0x1005).
pub const SYNC: u16 = 0x080;
/// EMCY base (+ node id).
pub const EMCY: u16 = 0x080;
/// TPDO1 base (+ node id); TPDO n is at `0x180 + 0x100 (n - 1)`.
pub const TPDO1: u16 = 0x180;
/// RPDO1 base (+ node id); RPDO n is at `0x200 + 0x100 (n - 1)`.
pub const RPDO1: u16 = 0x200;
/// SDO server → client (response) base (+ node id).
pub const SDO_TX: u16 = 0x580;
/// SDO client → server (request) base (+ node id).
pub const SDO_RX: u16 = 0x600;
/// NMT error control (heartbeat, boot-up) base (+ node id).
pub const HEARTBEAT: u16 = 0x700;

/// Default COB-ID of TPDO `n` (0-based) of `node`.
pub fn tpdo(n: usize, node: u8) -> u16 {
    TPDO1 + 0x100 * n as u16 + u16::from(node)
}

/// Default COB-ID of RPDO `n` (0-based) of `node`.
pub fn rpdo(n: usize, node: u8) -> u16 {
    RPDO1 + 0x100 * n as u16 + u16::from(node)
}

/// What a received identifier is, in the predefined connection set.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cob {
    /// NMT command.
    Nmt,
    /// SYNC.
    Sync,
    /// EMCY of a node.
    Emcy(u8),
    /// TPDO `n` (0-based) of a node.
    Tpdo(usize, u8),
    /// RPDO `n` (0-based) of a node.
    Rpdo(usize, u8),
    /// SDO response from a node's server.
    SdoTx(u8),
    /// SDO request to a node's server.
    SdoRx(u8),
    /// Heartbeat or boot-up of a node.
    Heartbeat(u8),
    /// Anything else.
    Other,
}

impl Cob {
    /// Classifies an 11-bit identifier.
    pub fn classify(id: u32) -> Cob {
        if id > 0x7FF {
            return Cob::Other;
        }
        let node = (id & 0x7F) as u8;
        let function = (id & 0x780) as u16;
        match (function, node) {
            (NMT, 0) => Cob::Nmt,
            (SYNC, 0) => Cob::Sync,
            (EMCY, n) => Cob::Emcy(n),
            (0x180 | 0x280 | 0x380 | 0x480, n) if n > 0 => Cob::Tpdo(usize::from((function - TPDO1) / 0x100), n),
            (0x200 | 0x300 | 0x400 | 0x500, n) if n > 0 => Cob::Rpdo(usize::from((function - RPDO1) / 0x100), n),
            (SDO_TX, n) if n > 0 => Cob::SdoTx(n),
            (SDO_RX, n) if n > 0 => Cob::SdoRx(n),
            (HEARTBEAT, n) if n > 0 => Cob::Heartbeat(n),
            _ => Cob::Other,
        }
    }
}
