//! The cyclic path does not allocate: a counting global allocator around 500 cycles of
//! read + write + emulated drives on all four buses, after boot.

mod common;

use test_support::{assert_counter_works, counted, CountingAllocator};

#[global_allocator]
static GLOBAL: CountingAllocator = CountingAllocator;

#[test]
fn read_write_and_drive_emulation_do_not_allocate() {
    let mut rig = common::SimRig::default_rig();
    rig.boot().unwrap();
    let ((), n) = counted(|| {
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
    });
    assert_counter_works();
    assert_eq!(n, 0, "allocations in the cyclic path");
}
