//! The cyclic path does not allocate: a counting global allocator around 500 cycles of
//! read + write + emulated drives on all four buses, after boot.

mod common;

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use std::sync::atomic::{AtomicUsize, Ordering};

struct Counting;
static ALLOCATIONS: AtomicUsize = AtomicUsize::new(0);

thread_local! {
    // Only this test's thread counts: the test harness allocates on its own threads.
    static COUNTING: Cell<bool> = const { Cell::new(false) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        if COUNTING.with(Cell::get) {
            ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        }
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn read_write_and_drive_emulation_do_not_allocate() {
    let mut rig = common::SimRig::default_rig();
    rig.boot().unwrap();
    COUNTING.with(|c| c.set(true));
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    for c in 0..500 {
        rig.cycle(|_, fb, cmd| {
            for (i, a) in fb.axes().iter().enumerate() {
                cmd.axes[i].torque = 0.01 * (c as f64 * 0.01).sin() - 0.001 * a.velocity;
            }
        });
        if c == 250 {
            // The rare paths too: a quick stop, a fault with its EMCY, a health report.
            rig.buses[0].master.quick_stop();
            rig.buses[1].rack.drive_mut(5).unwrap().inject_fault(0x4310, [0; 5]);
        }
        let h = rig.buses[1].master.health(rig.now_us);
        std::hint::black_box(h);
    }
    let after = ALLOCATIONS.load(Ordering::Relaxed);
    COUNTING.with(|c| c.set(false));
    // The counter itself works: a Vec counts.
    COUNTING.with(|c| c.set(true));
    std::hint::black_box(vec![1u8; 3]);
    COUNTING.with(|c| c.set(false));
    assert_eq!(ALLOCATIONS.load(Ordering::Relaxed), after + 1);
    assert_eq!(after - before, 0, "allocations in the cyclic path");
}
