//! What several crates' tests share.
//!
//! [`CountingAllocator`] counts the allocations of the calling thread, so that a test can
//! assert that a per-tick or per-step path allocates nothing while the test harness's other
//! threads go on allocating. Install it in the test binary:
//!
//! ```
//! #[global_allocator]
//! static GLOBAL: test_support::CountingAllocator = test_support::CountingAllocator;
//!
//! fn main() {
//!     test_support::assert_counter_works();
//!     let mut v = Vec::with_capacity(4);
//!     assert_eq!(test_support::allocations_in(|| v.push(1)), 0, "within capacity");
//! }
//! ```
#![deny(missing_docs)]

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

/// The system allocator, counting each thread's allocations.
pub struct CountingAllocator;

thread_local! {
    static ALLOCATIONS: Cell<usize> = const { Cell::new(0) };
}

// SAFETY: every call is forwarded unchanged to the system allocator; the count is a
// thread-local `Cell` with a const initialiser, which does not allocate.
unsafe impl GlobalAlloc for CountingAllocator {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        // SAFETY: the caller's contract is the system allocator's.
        unsafe { System.alloc(layout) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        // SAFETY: as above.
        unsafe { System.alloc_zeroed(layout) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.with(|n| n.set(n.get() + 1));
        // SAFETY: `ptr` came from this allocator, which is the system's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` came from `System` with this layout.
        unsafe { System.dealloc(ptr, layout) }
    }
}

/// Allocations made by this thread so far (0 unless [`CountingAllocator`] is the global
/// allocator).
pub fn allocations() -> usize {
    ALLOCATIONS.with(Cell::get)
}

/// What `f` returns, with the number of allocations it made on this thread.
pub fn counted<R>(f: impl FnOnce() -> R) -> (R, usize) {
    let before = allocations();
    let r = f();
    (r, allocations() - before)
}

/// How many allocations `f` makes on this thread.
pub fn allocations_in(f: impl FnOnce()) -> usize {
    counted(f).1
}

/// Checks the counter itself (a test that sees zero must know the allocator is installed):
/// a `Vec` counts one allocation.
pub fn assert_counter_works() {
    let n = allocations_in(|| drop(std::hint::black_box(vec![1u8; 3])));
    assert_eq!(n, 1, "the counting allocator is installed and counts");
}
