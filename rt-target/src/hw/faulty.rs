//! Fault injection in front of any [`CanBus`]: a cut cable to one node (its frames are lost in
//! both directions), damaged frames, a controller gone bus-off. Used by `--inject` on the
//! master's side of SocketCAN and in-process buses alike; every switch is a plain field, set
//! from the loop's thread between cycles, so nothing here locks or allocates.

use crate::bus::{BusError, BusStatus, CanBus, Frame};
use crate::canopen::NodeSet;

/// A bus with fault switches.
pub struct FaultyBus<B> {
    inner: B,
    silenced: NodeSet,
    corrupt_id: Option<u32>,
    corrupt_left: u32,
    bus_off: bool,
    dropped: u64,
    corrupted: u64,
}

/// Whether a frame carries the node id of a node in `set` (every CANopen service but NMT and
/// SYNC puts the node id in the low 7 bits of the identifier).
fn carries(set: &NodeSet, id: u32) -> bool {
    let node = (id & 0x7F) as u8;
    node != 0 && id & 0x780 != 0 && id <= 0x7FF && set.contains(node)
}

impl<B: CanBus> FaultyBus<B> {
    /// `inner` with every switch off.
    pub fn new(inner: B) -> FaultyBus<B> {
        FaultyBus {
            inner,
            silenced: NodeSet::EMPTY,
            corrupt_id: None,
            corrupt_left: 0,
            bus_off: false,
            dropped: 0,
            corrupted: 0,
        }
    }

    /// Cuts (or restores) node `node`: its frames, and frames addressed to it, are lost.
    pub fn silence(&mut self, node: u8, silent: bool) {
        if silent {
            self.silenced.insert(node);
        } else {
            let mut s = NodeSet::EMPTY;
            for n in self.silenced.iter().filter(|&n| n != node) {
                s.insert(n);
            }
            self.silenced = s;
        }
    }

    /// Damages the next `count` received frames with identifier `id`: cut to one byte, as a
    /// frame whose DLC was hit (the master drops it as malformed).
    pub fn corrupt(&mut self, id: u32, count: u32) {
        self.corrupt_id = Some(id);
        self.corrupt_left = count;
    }

    /// Puts the controller bus-off (nothing sent or received) or recovers it.
    pub fn set_bus_off(&mut self, off: bool) {
        self.bus_off = off;
    }

    /// Frames lost to [`FaultyBus::silence`].
    pub fn dropped(&self) -> u64 {
        self.dropped
    }

    /// Frames damaged by [`FaultyBus::corrupt`].
    pub fn corrupted(&self) -> u64 {
        self.corrupted
    }

    /// The wrapped bus.
    pub fn inner_mut(&mut self) -> &mut B {
        &mut self.inner
    }
}

impl<B: CanBus> CanBus for FaultyBus<B> {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        if self.bus_off {
            return Err(BusError::BusOff);
        }
        if carries(&self.silenced, frame.id()) {
            self.dropped += 1;
            return Ok(());
        }
        self.inner.send(frame)
    }

    fn recv(&mut self) -> Result<Option<Frame>, BusError> {
        loop {
            if self.bus_off {
                // Drain what the controller would not have received.
                while let Ok(Some(_)) = self.inner.recv() {}
                return Ok(None);
            }
            let Some(f) = self.inner.recv()? else { return Ok(None) };
            if carries(&self.silenced, f.id()) {
                self.dropped += 1;
                continue;
            }
            if self.corrupt_left > 0 && self.corrupt_id == Some(f.id()) {
                self.corrupt_left -= 1;
                self.corrupted += 1;
                return Ok(Some(f.with_len(1).unwrap_or(f)));
            }
            return Ok(Some(f));
        }
    }

    fn status(&self) -> BusStatus {
        let mut s = self.inner.status();
        if self.bus_off {
            s.bus_off = true;
        }
        s
    }
}
