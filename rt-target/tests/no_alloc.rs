//! The cyclic path does not allocate: a counting global allocator around 500 cycles of
//! read + write + emulated drives on all four buses, after boot; and around every other job
//! of the master (boot, bad frames, intents, fault reset, health).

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

/// Every job of the master without allocating: boots (and a failed one), dropped PDOs, EMCYs,
/// frames of no node, intents, a fault reset, health reports.
#[test]
fn boot_bad_frames_intents_and_fault_reset_do_not_allocate() {
    use rt_target::bus::inproc::Corruption;
    use rt_target::canopen::BootProgress;
    let mut rig = common::SimRig::default_rig();
    rig.boot().unwrap();
    let cycle_us = rig.cycle_us;
    let reboot = |rig: &mut common::SimRig| loop {
        let b = &mut rig.buses[0];
        b.rack.poll(&mut b.rack_ep, rig.now_us);
        rig.now_us += cycle_us;
        match b.master.poll_boot(&mut b.master_ep, rig.now_us) {
            Ok(BootProgress::Ready) => return Ok(()),
            Ok(_) => {}
            Err(e) => return Err(e),
        }
    };
    let ((), n) = counted(|| {
        for c in 0..600 {
            rig.cycle(|_, _, _| {});
            match c {
                50 => {
                    let id = u32::from(rt_target::canopen::cob::tpdo(0, 11));
                    rig.buses[2].bus.corrupt_next(id, 3, Corruption::Length(1));
                }
                60 => {
                    // A statusword that codes no state.
                    let id = u32::from(rt_target::canopen::cob::tpdo(0, 12));
                    rig.buses[2].bus.corrupt_next(id, 2, Corruption::FlipBits { byte: 0, mask: 0x09 });
                }
                100 => rig.buses[1].rack.drive_mut(5).unwrap().inject_fault(0x2310, [0; 5]),
                150 => {
                    assert!(rig.buses[1].master.fault_reset(5));
                    rig.buses[3].master.disable();
                }
                200 => {
                    rig.buses[1].master.enable();
                    rig.buses[3].master.enable();
                }
                250 => {
                    rig.buses[0].bus.silence_node(2, true);
                    assert!(reboot(&mut rig).is_err(), "node 2 does not boot");
                    rig.buses[0].bus.silence_node(2, false);
                    reboot(&mut rig).unwrap();
                }
                _ => {}
            }
            for b in &rig.buses {
                std::hint::black_box(b.master.health(rig.now_us));
            }
        }
    });
    assert_counter_works();
    assert_eq!(n, 0, "allocations in the master's jobs");
    let h = rig.buses[2].master.health(rig.now_us);
    assert_eq!(h.nodes[0].unwrap().malformed_pdos + h.nodes[1].unwrap().malformed_pdos, 5, "{h:?}");
    // The fault's EMCY, then the drive's "error reset" EMCY after the fault reset.
    let n5 = rig.buses[1].master.health(rig.now_us).nodes[1].unwrap();
    assert_eq!((n5.emcy_count, n5.last_emcy.map(|e| e.code)), (2, Some(0x0000)));
    assert!(rig.buses.iter().all(|b| b.master.health(rig.now_us).ok()), "all back");
}

/// The wrist sensor's path: its emulator sampling and sending on every SYNC, the master
/// decoding both TPDOs, a load beyond its range, its silence.
#[test]
fn the_wrist_sensor_path_does_not_allocate() {
    let desc = rt_target::bus::description::BusDescription::from_json(include_str!("../data/bus-ft.json")).unwrap();
    let mut rig = common::SimRig::new(desc);
    rig.boot().unwrap();
    let (bus, _) = rig.desc.ft_sensor().unwrap();
    let ((), n) = counted(|| {
        for c in 0..300 {
            rig.cycle(|_, fb, _| {
                std::hint::black_box(fb.wrench);
            });
            let s = rig.buses[bus].rack.ft_sensor_mut().unwrap();
            match c {
                50 => s.set_load([1.0, 2.0, 3.0, 0.1, 0.2, 0.3]),
                100 => s.set_external([0.0, 0.0, 500.0, 0.0, 0.0, 9.0]),
                150 => s.set_silent(true),
                200 => s.set_silent(false),
                _ => {}
            }
            std::hint::black_box(rig.buses[bus].master.health(rig.now_us));
        }
    });
    assert_counter_works();
    assert_eq!(n, 0, "allocations in the sensor's path");
    assert!(rig.buses[bus].feedback.wrench.unwrap().reading.unwrap().saturated);
}
