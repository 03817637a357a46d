//! NMT node control, SYNC and heartbeat (NMT error control) frames of CiA 301.

use super::cob;
use crate::bus::Frame;

/// NMT command specifiers (byte 0 of the NMT frame).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NmtCommand {
    /// Start remote node → Operational.
    Start = 0x01,
    /// Stop remote node → Stopped.
    Stop = 0x02,
    /// Enter Pre-operational.
    PreOperational = 0x80,
    /// Reset node (application and communication).
    ResetNode = 0x81,
    /// Reset communication.
    ResetCommunication = 0x82,
}

impl NmtCommand {
    /// The command for a command specifier.
    pub fn from_byte(b: u8) -> Option<NmtCommand> {
        Some(match b {
            0x01 => NmtCommand::Start,
            0x02 => NmtCommand::Stop,
            0x80 => NmtCommand::PreOperational,
            0x81 => NmtCommand::ResetNode,
            0x82 => NmtCommand::ResetCommunication,
            _ => return None,
        })
    }
}

/// NMT state of a node as its heartbeat reports it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NmtState {
    /// Boot-up message (the node has just initialised).
    BootUp = 0x00,
    /// Stopped.
    Stopped = 0x04,
    /// Operational.
    Operational = 0x05,
    /// Pre-operational.
    PreOperational = 0x7F,
}

impl NmtState {
    /// The state for a heartbeat byte (bit 7 is the toggle bit of node guarding; ignored).
    pub fn from_byte(b: u8) -> Option<NmtState> {
        Some(match b & 0x7F {
            0x00 => NmtState::BootUp,
            0x04 => NmtState::Stopped,
            0x05 => NmtState::Operational,
            0x7F => NmtState::PreOperational,
            _ => return None,
        })
    }
}

/// NMT frame: COB-ID 0, two bytes `[command, node]`; node 0 addresses all nodes.
pub fn nmt_frame(command: NmtCommand, node: u8) -> Frame {
    Frame::classic(cob::NMT, &[command as u8, node])
}

/// Decodes an NMT frame addressed to `node` (or to all): the command.
pub fn decode_nmt(frame: &Frame, node: u8) -> Option<NmtCommand> {
    match frame.data() {
        [c, n] if frame.id() == u32::from(cob::NMT) && (*n == 0 || *n == node) => NmtCommand::from_byte(*c),
        _ => None,
    }
}

/// SYNC frame without counter: COB-ID `cob_id`, no data.
pub fn sync_frame(cob_id: u16) -> Frame {
    Frame::classic(cob_id, &[])
}

/// Heartbeat (or, with [`NmtState::BootUp`], boot-up) frame: COB-ID 0x700 + node, one byte.
pub fn heartbeat_frame(node: u8, state: NmtState) -> Frame {
    Frame::classic(cob::HEARTBEAT + u16::from(node), &[state as u8])
}

/// Decodes a heartbeat payload.
pub fn decode_heartbeat(frame: &Frame) -> Option<NmtState> {
    match frame.data() {
        [b] => NmtState::from_byte(*b),
        _ => None,
    }
}
