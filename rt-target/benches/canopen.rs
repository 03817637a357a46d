//! One control cycle of the CANopen master for the 12 axes of the default rig (4 in-process
//! buses of 3 drives), the emulated drives answering every SYNC.
//!
//! - `master_read_write_12_axes`: the master's `read` + `write` on all four buses only (the
//!   drives' work is done between the timed sections);
//! - `cycle_with_emulated_drives_12_axes`: the same plus the drives' processing.

use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use rt_target::bus::description::BusDescription;
use rt_target::bus::inproc::{InprocBus, InprocEndpoint};
use rt_target::canopen::{CanopenMaster, Commands, Feedback};
use rt_target::emulator::{DriveRack, InertiaAxis};

struct Bus {
    master: CanopenMaster,
    master_ep: InprocEndpoint,
    rack: DriveRack<InertiaAxis>,
    rack_ep: InprocEndpoint,
    fb: Feedback,
    cmd: Commands,
}

fn rig() -> (Vec<Bus>, u64, u64) {
    let desc = BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap();
    let cycle = desc.cycle_us();
    let mut now = 0;
    let buses = (0..desc.buses.len())
        .map(|i| {
            let bus = InprocBus::new(1024);
            let (mut master_ep, mut rack_ep) = (bus.endpoint(), bus.endpoint());
            let mut master = CanopenMaster::new(&desc, i).unwrap();
            let mut rack = DriveRack::simulated(&desc.buses[i]).unwrap();
            master
                .boot(&mut master_ep, || {
                    rack.poll(&mut rack_ep, now);
                    now += cycle;
                    now
                })
                .unwrap();
            Bus { master, master_ep, rack, rack_ep, fb: Feedback::default(), cmd: Commands::default() }
        })
        .collect();
    (buses, now, cycle)
}

fn master_part(b: &mut Bus, now: u64) {
    b.master.read(&mut b.master_ep, now, &mut b.fb);
    for (i, a) in b.fb.axes().iter().enumerate() {
        b.cmd.axes[i].torque = -0.01 * a.velocity;
    }
    b.master.write(&mut b.master_ep, &b.cmd).unwrap();
}

fn bench(c: &mut Criterion) {
    let (mut buses, mut now, cycle) = rig();
    c.bench_function("master_read_write_12_axes", |bench| {
        bench.iter_custom(|iters| {
            let mut timed = Duration::ZERO;
            for _ in 0..iters {
                let t = Instant::now();
                for b in &mut buses {
                    master_part(b, now);
                }
                timed += t.elapsed();
                for b in &mut buses {
                    b.rack.poll(&mut b.rack_ep, now);
                }
                now += cycle;
            }
            timed
        })
    });
    c.bench_function("cycle_with_emulated_drives_12_axes", |bench| {
        bench.iter(|| {
            for b in &mut buses {
                master_part(b, now);
                b.rack.poll(&mut b.rack_ep, now);
            }
            now += cycle;
        })
    });
    for b in &buses {
        let h = b.master.health(now);
        assert!(h.ok(), "{h}");
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
