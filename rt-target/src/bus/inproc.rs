//! An in-process CAN bus: several endpoints on one virtual medium, for the default run (master
//! and drive emulators in one process) and the tests.
//!
//! # Design
//!
//! A real CAN bus is one medium with a single total order of frames that every node sees. The
//! in-process bus models exactly that with one shared ring of `capacity` frame slots (allocated
//! once, in [`InprocBus::new`]) and a global ticket counter:
//!
//! - **send**: take a ticket `t` with one `fetch_add` (this is the arbitration: tickets give the
//!   total order), then write the frame into slot `t % capacity` under a per-slot sequence
//!   number (a seqlock: odd while being written, `2(t+1)` when complete). Frames are stored as
//!   nine `AtomicU64` words, so readers racing a writer never read torn data unknowingly and
//!   no `unsafe` is needed.
//! - **recv**: each endpoint keeps its own read cursor and copies the slot at its cursor when the
//!   slot's sequence says "ticket `cursor`, complete"; it skips its own frames (a CAN controller
//!   does not receive what it sent). An endpoint that falls more than `capacity` frames behind
//!   finds newer tickets in its slots: that is a receive overrun, counted in
//!   [`BusStatus::rx_lost`], and the cursor jumps to the oldest frame still held — what a CAN
//!   controller's full receive FIFO does.
//!
//! Both paths are lock-free and allocation-free, so the master and the emulators may run in
//! one thread (call them in turn) or in different threads (move each [`InprocEndpoint`] to its
//! thread). A writer only waits when the writer of the previous lap of its slot is still
//! copying, which needs `capacity` frames sent during one frame copy; a writer that finds its
//! slot already taken by a newer lap drops its (obsolete) frame and counts it as failed.
//!
//! Fault injection hooks act at send time: [`InprocBus::silence_node`] drops every frame a node
//! sends (a cut cable), [`InprocBus::corrupt_next`] damages the next frames with a given id (a
//! wrong DLC, flipped bits), [`InprocBus::set_bus_off`] puts one endpoint's controller bus-off.

use std::sync::atomic::{fence, AtomicU32, AtomicU64, Ordering};
use std::sync::Arc;

use super::{BusError, BusStatus, CanBus, Frame};

/// The most endpoints one in-process bus carries (the bus-off mask is one `u64`).
pub const MAX_ENDPOINTS: usize = 64;

struct Slot {
    seq: AtomicU64,
    words: [AtomicU64; 9],
}

struct Shared {
    slots: Box<[Slot]>,
    mask: u64,
    head: AtomicU64,
    endpoints: AtomicU32,
    silenced: [AtomicU64; 2],
    bus_off: AtomicU64,
    corrupt_id: AtomicU32,
    corrupt_left: AtomicU32,
    corrupt_how: AtomicU64,
    fault_dropped: AtomicU64,
    corrupted: AtomicU64,
}

/// How [`InprocBus::corrupt_next`] damages a frame.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Corruption {
    /// Sets the payload length (DLC) to this many bytes (zeros appended or bytes cut).
    Length(u8),
    /// XORs payload byte `byte` with `mask`.
    FlipBits {
        /// Index of the payload byte.
        byte: u8,
        /// Bits to flip.
        mask: u8,
    },
}

impl Corruption {
    fn encode(self) -> u64 {
        match self {
            Corruption::Length(n) => 1 << 32 | u64::from(n),
            Corruption::FlipBits { byte, mask } => 2 << 32 | u64::from(byte) << 8 | u64::from(mask),
        }
    }
    fn decode(v: u64) -> Option<Corruption> {
        match v >> 32 {
            1 => Some(Corruption::Length(v as u8)),
            2 => Some(Corruption::FlipBits { byte: (v >> 8) as u8, mask: v as u8 }),
            _ => None,
        }
    }
    fn apply(self, f: Frame) -> Frame {
        match self {
            // An impossible length for this frame kind leaves a classic frame at 8 bytes, the
            // largest a controller would accept.
            Corruption::Length(n) => f.with_len(usize::from(n)).unwrap_or_else(|| f.with_len(8).unwrap_or(f)),
            Corruption::FlipBits { byte, mask } => f.flip(usize::from(byte), mask),
        }
    }
}

/// Handle on one virtual bus; clone it freely (it is an `Arc`). Creates endpoints and holds the
/// fault-injection switches.
#[derive(Clone)]
pub struct InprocBus {
    shared: Arc<Shared>,
}

/// One controller on an [`InprocBus`]. Owned by one thread at a time (`Send`, not shared).
pub struct InprocEndpoint {
    shared: Arc<Shared>,
    id: u16,
    cursor: u64,
    status: BusStatus,
}

impl InprocBus {
    /// A bus whose ring holds `capacity` frames (rounded up to a power of two, at least 256):
    /// how far any endpoint may fall behind before it loses frames.
    pub fn new(capacity: usize) -> InprocBus {
        let cap = capacity.max(256).next_power_of_two();
        let slots = (0..cap).map(|_| Slot { seq: AtomicU64::new(0), words: Default::default() }).collect();
        InprocBus {
            shared: Arc::new(Shared {
                slots,
                mask: cap as u64 - 1,
                head: AtomicU64::new(0),
                endpoints: AtomicU32::new(0),
                silenced: [AtomicU64::new(0), AtomicU64::new(0)],
                bus_off: AtomicU64::new(0),
                corrupt_id: AtomicU32::new(u32::MAX),
                corrupt_left: AtomicU32::new(0),
                corrupt_how: AtomicU64::new(0),
                fault_dropped: AtomicU64::new(0),
                corrupted: AtomicU64::new(0),
            }),
        }
    }

    /// A new endpoint; it receives every frame the other endpoints send from now on. Panics past
    /// [`MAX_ENDPOINTS`] (a setup error).
    pub fn endpoint(&self) -> InprocEndpoint {
        let id = self.shared.endpoints.fetch_add(1, Ordering::Relaxed);
        assert!((id as usize) < MAX_ENDPOINTS, "more than {MAX_ENDPOINTS} endpoints on one in-process bus");
        InprocEndpoint {
            shared: Arc::clone(&self.shared),
            id: id as u16,
            cursor: self.shared.head.load(Ordering::Acquire),
            status: BusStatus::default(),
        }
    }

    /// Silences (or un-silences) CANopen node `node` (1..=127): every frame it sends whose
    /// identifier carries its node id (EMCY, PDOs, SDO, heartbeat) is dropped from the bus.
    pub fn silence_node(&self, node: u8, silent: bool) {
        let (word, bit) = (usize::from(node >> 6) & 1, node & 63);
        if silent {
            self.shared.silenced[word].fetch_or(1 << bit, Ordering::Relaxed);
        } else {
            self.shared.silenced[word].fetch_and(!(1 << bit), Ordering::Relaxed);
        }
    }

    /// Damages the next `count` frames sent with identifier `id`.
    pub fn corrupt_next(&self, id: u32, count: u32, how: Corruption) {
        self.shared.corrupt_how.store(how.encode(), Ordering::Relaxed);
        self.shared.corrupt_id.store(id, Ordering::Relaxed);
        self.shared.corrupt_left.store(count, Ordering::Release);
    }

    /// Puts endpoint `endpoint` (its [`InprocEndpoint::id`]) bus-off, or recovers it.
    pub fn set_bus_off(&self, endpoint: u16, off: bool) {
        let bit = 1u64 << (endpoint & 63);
        if off {
            self.shared.bus_off.fetch_or(bit, Ordering::Relaxed);
        } else {
            self.shared.bus_off.fetch_and(!bit, Ordering::Relaxed);
        }
    }

    /// Frames dropped by [`InprocBus::silence_node`] so far.
    pub fn fault_dropped(&self) -> u64 {
        self.shared.fault_dropped.load(Ordering::Relaxed)
    }

    /// Frames damaged by [`InprocBus::corrupt_next`] so far.
    pub fn corrupted(&self) -> u64 {
        self.shared.corrupted.load(Ordering::Relaxed)
    }
}

impl Shared {
    fn is_silenced(&self, id: u32) -> bool {
        let node = (id & 0x7F) as u8;
        let function = id & 0x780;
        // NMT (0x000) and SYNC (0x080 with node 0) carry no node id.
        if node == 0 || function == 0 {
            return false;
        }
        self.silenced[usize::from(node >> 6)].load(Ordering::Relaxed) & 1 << (node & 63) != 0
    }

    fn take_corruption(&self, id: u32) -> Option<Corruption> {
        if self.corrupt_id.load(Ordering::Relaxed) != id {
            return None;
        }
        let mut left = self.corrupt_left.load(Ordering::Acquire);
        while left > 0 {
            match self.corrupt_left.compare_exchange_weak(left, left - 1, Ordering::AcqRel, Ordering::Acquire) {
                Ok(_) => return Corruption::decode(self.corrupt_how.load(Ordering::Relaxed)),
                Err(now) => left = now,
            }
        }
        None
    }

    /// Writes `words` as ticket `t`; false when a newer lap already owns the slot.
    fn publish(&self, t: u64, words: &[u64; 9]) -> bool {
        let slot = &self.slots[(t & self.mask) as usize];
        let done = 2 * (t + 1);
        let mut spins = 0u32;
        loop {
            let s = slot.seq.load(Ordering::Acquire);
            if s >= done {
                return false;
            }
            if s & 1 == 0 && slot.seq.compare_exchange_weak(s, done + 1, Ordering::Acquire, Ordering::Relaxed).is_ok() {
                break;
            }
            spins += 1;
            if spins < 64 {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
        fence(Ordering::Release);
        for (cell, w) in slot.words.iter().zip(words) {
            cell.store(*w, Ordering::Relaxed);
        }
        slot.seq.store(done, Ordering::Release);
        true
    }
}

const SENDER_SHIFT: u32 = 48;

impl InprocEndpoint {
    /// This endpoint's index on its bus (for [`InprocBus::set_bus_off`]).
    pub fn id(&self) -> u16 {
        self.id
    }
}

impl CanBus for InprocEndpoint {
    fn send(&mut self, frame: &Frame) -> Result<(), BusError> {
        let sh = &*self.shared;
        if sh.bus_off.load(Ordering::Relaxed) & 1 << (self.id & 63) != 0 {
            self.status.tx_failed += 1;
            return Err(BusError::BusOff);
        }
        self.status.tx_frames += 1;
        if sh.is_silenced(frame.id()) {
            sh.fault_dropped.fetch_add(1, Ordering::Relaxed);
            return Ok(());
        }
        let frame = match sh.take_corruption(frame.id()) {
            Some(how) => {
                sh.corrupted.fetch_add(1, Ordering::Relaxed);
                how.apply(*frame)
            }
            None => *frame,
        };
        let mut words = frame.to_words();
        words[0] |= u64::from(self.id) << SENDER_SHIFT;
        let t = sh.head.fetch_add(1, Ordering::AcqRel);
        if !sh.publish(t, &words) {
            self.status.tx_failed += 1;
        }
        Ok(())
    }

    fn recv(&mut self) -> Result<Option<Frame>, BusError> {
        let sh = &*self.shared;
        loop {
            if self.cursor >= sh.head.load(Ordering::Acquire) {
                return Ok(None);
            }
            let slot = &sh.slots[(self.cursor & sh.mask) as usize];
            let want = 2 * (self.cursor + 1);
            let s1 = slot.seq.load(Ordering::Acquire);
            if s1 < want || s1 == want + 1 {
                // Ticket taken, frame still being written: it comes next call, in order.
                return Ok(None);
            }
            let mut words = [0u64; 9];
            for (w, cell) in words.iter_mut().zip(&slot.words) {
                *w = cell.load(Ordering::Relaxed);
            }
            fence(Ordering::Acquire);
            let s2 = slot.seq.load(Ordering::Relaxed);
            if s1 != want || s2 != want {
                // Overrun: newer laps own our slots. Resume at the oldest frame still held.
                let head = sh.head.load(Ordering::Acquire);
                let resume = (self.cursor + 1).max(head.saturating_sub(sh.mask + 1));
                self.status.rx_lost += resume - self.cursor;
                self.cursor = resume;
                continue;
            }
            self.cursor += 1;
            if (words[0] >> SENDER_SHIFT) as u16 == self.id {
                continue;
            }
            words[0] &= (1 << SENDER_SHIFT) - 1;
            self.status.rx_frames += 1;
            return Ok(Some(Frame::from_words(&words)));
        }
    }

    fn status(&self) -> BusStatus {
        let off = self.shared.bus_off.load(Ordering::Relaxed) & 1 << (self.id & 63) != 0;
        BusStatus { bus_off: off, ..self.status }
    }
}
