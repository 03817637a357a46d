//! Self-test of the CANopen layer over real SocketCAN (e.g. a vcan interface in a VM):
//! the master boots 1–2 emulated drives and runs 500 cycles at 1 kHz, then prints
//! `CAN-SELFTEST-OK` or `CAN-SELFTEST-FAIL <why>` (exit status 0 / 1).
//!
//! ```text
//! can_selftest vcan0                       # master and drives in two threads of this process
//! can_selftest vcan0 --role drives &       # drives alone (second process)...
//! can_selftest vcan0 --role master         # ...and the master alone
//! options: --drives 1|2 (default 2), --seconds S (drives role: run time, default 10),
//!          --csp (the drives of the first slave bus of `data/bus-csp.json`, in CSP)
//! ```
//!
//! The drives are the first nodes of the first bus of the shipped `data/bus.json` (classic).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use rt_target::bus::description::BusDescription;
use rt_target::bus::socketcan::SocketCanBus;
use rt_target::bus::CanBus;
use rt_target::canopen::{CanopenMaster, Commands, Feedback};
use rt_target::emulator::DriveRack;

struct Args {
    interface: String,
    drives: usize,
    role: String,
    seconds: f64,
    csp: bool,
}

fn parse() -> Result<Args, String> {
    let mut it = std::env::args().skip(1);
    let mut a = Args { interface: String::new(), drives: 2, role: "both".into(), seconds: 10.0, csp: false };
    while let Some(arg) = it.next() {
        let mut value = || it.next().ok_or(format!("{arg} needs a value"));
        match arg.as_str() {
            "--drives" => a.drives = value()?.parse().map_err(|e| format!("--drives: {e}"))?,
            "--role" => a.role = value()?,
            "--csp" => a.csp = true,
            "--seconds" => a.seconds = value()?.parse().map_err(|e| format!("--seconds: {e}"))?,
            s if !s.starts_with("--") && a.interface.is_empty() => a.interface = s.to_string(),
            s => return Err(format!("unknown argument `{s}`")),
        }
    }
    if a.interface.is_empty() {
        return Err(
            "usage: can_selftest <interface> [--drives 1|2] [--role both|master|drives] [--seconds S] [--csp]".into()
        );
    }
    if !(1..=2).contains(&a.drives) || !["both", "master", "drives"].contains(&a.role.as_str()) {
        return Err("--drives takes 1 or 2, --role both, master or drives".into());
    }
    Ok(a)
}

fn description(a: &Args) -> Result<BusDescription, String> {
    let json = if a.csp { include_str!("../data/bus-csp.json") } else { rt_target::DEFAULT_BUS_JSON };
    let mut d = BusDescription::from_json(json).map_err(|e| e.to_string())?;
    if a.csp {
        // The first slave bus.
        d.buses.retain(|b| b.nodes.iter().any(|n| n.mode == rt_target::canopen::cia402::OperationMode::Csp));
    }
    d.buses.truncate(1);
    d.buses[0].nodes.truncate(a.drives);
    d.buses[0].interface = a.interface.clone();
    Ok(d)
}

/// Runs the emulated drives until `stop` (or `seconds`), polling every 100 µs.
fn run_drives(desc: &BusDescription, stop: &AtomicBool, seconds: f64) -> Result<(), String> {
    let mut bus = SocketCanBus::open(&desc.buses[0].interface, desc.buses[0].is_fd()).map_err(|e| e.to_string())?;
    let mut rack = DriveRack::simulated(&desc.buses[0])?;
    let start = Instant::now();
    while !stop.load(Ordering::Relaxed) && start.elapsed().as_secs_f64() < seconds {
        rack.poll(&mut bus, start.elapsed().as_micros() as u64);
        std::thread::sleep(Duration::from_micros(100));
    }
    if rack.bus_errors() > 0 {
        return Err(format!("drives saw {} receive errors", rack.bus_errors()));
    }
    Ok(())
}

/// A fixed-rate clock: `tick` sleeps to the next cycle and returns µs since start.
struct Clock {
    start: Instant,
    next: Instant,
    cycle: Duration,
    late: u32,
}

impl Clock {
    fn new(cycle: Duration) -> Clock {
        let start = Instant::now();
        Clock { start, next: start, cycle, late: 0 }
    }
    fn tick(&mut self) -> u64 {
        self.next += self.cycle;
        match self.next.checked_duration_since(Instant::now()) {
            Some(wait) => std::thread::sleep(wait),
            None => self.late += 1,
        }
        self.start.elapsed().as_micros() as u64
    }
}

fn run_master(desc: &BusDescription) -> Result<String, String> {
    let mut bus = SocketCanBus::open(&desc.buses[0].interface, desc.buses[0].is_fd()).map_err(|e| e.to_string())?;
    let mut master = CanopenMaster::new(desc, 0).map_err(|e| e.to_string())?;
    let mut clock = Clock::new(Duration::from_micros(desc.cycle_us()));
    let start = clock.start;
    master.boot(&mut bus, || clock.tick()).map_err(|e| format!("boot: {e}"))?;
    let booted_after = start.elapsed();
    let mut fb = Feedback::default();
    let mut cmd = Commands::default();
    master.read(&mut bus, clock.tick(), &mut fb);
    let q0: Vec<f64> = fb.axes().iter().map(|a| a.position).collect();
    let torques: Vec<f64> = desc.buses[0].nodes.iter().map(|n| 0.1 * n.limits.torque_max).collect();
    for _ in 0..500 {
        let now = clock.tick();
        master.read(&mut bus, now, &mut fb);
        for (i, t) in torques.iter().enumerate() {
            cmd.axes[i].torque = *t;
        }
        master.write(&mut bus, &cmd).map_err(|e| format!("write: {e}"))?;
    }
    let now = clock.tick();
    master.read(&mut bus, now, &mut fb);
    let late = clock.late;
    let health = master.health(now);
    if !health.ok() {
        return Err(format!("health after 500 cycles: {health}"));
    }
    for (a, q) in fb.axes().iter().zip(&q0) {
        if a.position - q <= 0.0 {
            return Err(format!("node {} did not move with a positive torque ({q} -> {})", a.node_id, a.position));
        }
    }
    master.disable();
    master.write(&mut bus, &cmd).map_err(|e| format!("write: {e}"))?;
    let moved: Vec<String> =
        fb.axes().iter().zip(&q0).map(|(a, q)| format!("node {} +{:.4}", a.node_id, a.position - q)).collect();
    Ok(format!(
        "{} drive(s) on {} booted in {} ms, 500 cycles ({late} late), {}, bus rx {} tx {} lost {}",
        fb.axes().len(),
        desc.buses[0].interface,
        booted_after.as_millis(),
        moved.join(", "),
        bus.status().rx_frames,
        bus.status().tx_frames,
        bus.status().rx_lost
    ))
}

fn run(a: &Args) -> Result<String, String> {
    let desc = description(a)?;
    match a.role.as_str() {
        "drives" => run_drives(&desc, &AtomicBool::new(false), a.seconds).map(|_| "drives done".into()),
        "master" => run_master(&desc),
        _ => {
            let stop = Arc::new(AtomicBool::new(false));
            let (d, s) = (desc.clone(), Arc::clone(&stop));
            let drives = std::thread::spawn(move || run_drives(&d, &s, 60.0));
            // Let the drives' socket exist before the master's NMT reset goes out.
            std::thread::sleep(Duration::from_millis(50));
            let result = run_master(&desc);
            stop.store(true, Ordering::Relaxed);
            let drives = drives.join().map_err(|_| "drive thread panicked".to_string())?;
            drives.and(result)
        }
    }
}

fn main() {
    let outcome = parse().and_then(|a| run(&a));
    match outcome {
        Ok(msg) => println!("CAN-SELFTEST-OK {msg}"),
        Err(why) => {
            println!("CAN-SELFTEST-FAIL {why}");
            std::process::exit(1);
        }
    }
}
