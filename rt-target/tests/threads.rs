//! The master and the drives in two threads on one in-process bus, on the real clock at 1 kHz:
//! the layout of the SocketCAN self-test, without a kernel CAN bus.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rt_target::bus::description::BusDescription;
use rt_target::bus::inproc::InprocBus;
use rt_target::canopen::{CanopenMaster, Commands, Feedback};
use rt_target::emulator::DriveRack;

#[test]
fn master_and_drives_in_separate_threads() {
    let mut desc = BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap();
    desc.buses.truncate(1);
    let bus = InprocBus::new(4096);
    let (mut master_ep, mut drive_ep) = (bus.endpoint(), bus.endpoint());
    let stop = Arc::new(AtomicBool::new(false));
    let (cfg, s) = (desc.buses[0].clone(), Arc::clone(&stop));
    let start = Instant::now();
    let drives = std::thread::spawn(move || {
        let mut rack = DriveRack::simulated(&cfg).unwrap();
        while !s.load(Ordering::Relaxed) {
            rack.poll(&mut drive_ep, start.elapsed().as_micros() as u64);
            std::thread::sleep(Duration::from_micros(100));
        }
        rack
    });
    let mut master = CanopenMaster::new(&desc, 0).unwrap();
    let cycle = Duration::from_micros(desc.cycle_us());
    let mut next = start;
    let mut tick = move || {
        next += cycle;
        if let Some(w) = next.checked_duration_since(Instant::now()) {
            std::thread::sleep(w);
        }
        start.elapsed().as_micros() as u64
    };
    master.boot(&mut master_ep, &mut tick).expect("boot over threads");
    let (mut fb, mut cmd) = (Feedback::default(), Commands::default());
    master.read(&mut master_ep, tick(), &mut fb);
    let q0: Vec<f64> = fb.axes().iter().map(|a| a.position).collect();
    for _ in 0..300 {
        let now = tick();
        master.read(&mut master_ep, now, &mut fb);
        for i in 0..3 {
            cmd.axes[i].torque = 0.1 * desc.buses[0].nodes[i].limits.torque_max;
        }
        master.write(&mut master_ep, &cmd).unwrap();
    }
    let now = tick();
    master.read(&mut master_ep, now, &mut fb);
    stop.store(true, Ordering::Relaxed);
    let rack = drives.join().unwrap();
    let h = master.health(now);
    // Scheduling on a loaded 2-core machine may delay a TPDO now and then, but nothing may be
    // lost, faulted or silent.
    assert!(h.silent().is_empty() && h.faulted().is_empty() && h.not_enabled().is_empty(), "{h}");
    assert_eq!(h.bus.rx_lost, 0);
    for (a, q) in fb.axes().iter().zip(&q0) {
        assert!(a.position > *q, "node {} did not move", a.node_id);
    }
    assert_eq!(rack.bus_errors(), 0);
}
