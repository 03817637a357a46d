//! A bounded single-producer single-consumer ring of `Copy` values (Lamport's queue).
//!
//! The producer (the loop) never waits and never allocates: [`Producer::push`] either stores
//! the value or, when the ring is full, drops it and counts the drop, which the consumer can
//! read ([`Consumer::dropped`]). Capacity is fixed at construction.

use std::cell::UnsafeCell;
use std::mem::MaybeUninit;
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::Arc;

/// Keeps the two indices on different cache lines, so the two threads do not share one.
#[repr(align(64))]
struct Padded(AtomicUsize);

struct Shared<T> {
    slots: Box<[UnsafeCell<MaybeUninit<T>>]>,
    mask: usize,
    /// Next slot to write; only the producer stores it.
    head: Padded,
    /// Next slot to read; only the consumer stores it.
    tail: Padded,
    dropped: AtomicU64,
    pushed: AtomicU64,
}

// SAFETY: a slot is written only by the producer while it is outside [tail, head) and read only
// by the consumer while it is inside; the Release stores and Acquire loads of `head` and `tail`
// order those accesses. `T: Copy` means no value needs dropping.
unsafe impl<T: Copy + Send> Sync for Shared<T> {}
unsafe impl<T: Copy + Send> Send for Shared<T> {}

/// The writing end; owned by one thread.
pub struct Producer<T> {
    shared: Arc<Shared<T>>,
    head: usize,
    tail_cache: usize,
}

/// The reading end; owned by one thread.
pub struct Consumer<T> {
    shared: Arc<Shared<T>>,
    tail: usize,
}

/// The largest capacity [`ring`] takes: 2^20 slots (a sample ring of them is ~1 GB: more is
/// a mistake in the settings, which refuse it before a ring is made).
pub const MAX_CAPACITY: usize = 1 << 20;

/// A ring holding at least `capacity` values (rounded up to a power of two, at least 2).
///
/// # Panics
/// When `capacity` exceeds [`MAX_CAPACITY`] (a caller's bug: settings are checked against it).
pub fn ring<T: Copy + Send>(capacity: usize) -> (Producer<T>, Consumer<T>) {
    assert!(capacity <= MAX_CAPACITY, "ring capacity {capacity} above {MAX_CAPACITY}");
    let cap = capacity.max(2).next_power_of_two();
    let slots = (0..cap).map(|_| UnsafeCell::new(MaybeUninit::uninit())).collect();
    let shared = Arc::new(Shared {
        slots,
        mask: cap - 1,
        head: Padded(AtomicUsize::new(0)),
        tail: Padded(AtomicUsize::new(0)),
        dropped: AtomicU64::new(0),
        pushed: AtomicU64::new(0),
    });
    (Producer { shared: Arc::clone(&shared), head: 0, tail_cache: 0 }, Consumer { shared, tail: 0 })
}

impl<T: Copy + Send> Producer<T> {
    /// Stores `value`; `false` (and one more drop counted) when the ring is full. Wait-free.
    pub fn push(&mut self, value: T) -> bool {
        let sh = &*self.shared;
        if self.head.wrapping_sub(self.tail_cache) > sh.mask {
            self.tail_cache = sh.tail.0.load(Ordering::Acquire);
            if self.head.wrapping_sub(self.tail_cache) > sh.mask {
                sh.dropped.fetch_add(1, Ordering::Relaxed);
                return false;
            }
        }
        // SAFETY: the slot is outside [tail, head): the consumer does not read it (see Shared).
        unsafe { (*sh.slots[self.head & sh.mask].get()).write(value) };
        self.head = self.head.wrapping_add(1);
        sh.head.0.store(self.head, Ordering::Release);
        sh.pushed.fetch_add(1, Ordering::Relaxed);
        true
    }

    /// Values dropped because the ring was full.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Slots in the ring.
    pub fn capacity(&self) -> usize {
        self.shared.mask + 1
    }
}

impl<T: Copy + Send> Consumer<T> {
    /// The oldest value, if any. Wait-free.
    pub fn pop(&mut self) -> Option<T> {
        let sh = &*self.shared;
        if self.tail == sh.head.0.load(Ordering::Acquire) {
            return None;
        }
        // SAFETY: the slot is inside [tail, head): written, and not rewritten until tail moves.
        let value = unsafe { (*sh.slots[self.tail & sh.mask].get()).assume_init_read() };
        self.tail = self.tail.wrapping_add(1);
        sh.tail.0.store(self.tail, Ordering::Release);
        Some(value)
    }

    /// Values the producer dropped because the ring was full.
    pub fn dropped(&self) -> u64 {
        self.shared.dropped.load(Ordering::Relaxed)
    }

    /// Values the producer stored.
    pub fn pushed(&self) -> u64 {
        self.shared.pushed.load(Ordering::Relaxed)
    }
}
