//! `teleop-rt emulate`: only the drive side of the virtual rig (emulated drives and arm plants)
//! on the SocketCAN interfaces of a description, so that the master runs as another process.

use rt_target::bus::socketcan::SocketCanBus;
use rt_target::hw::faulty::FaultyBus;
use rt_target::outln;
use rt_target::rig::VirtualRig;
use rt_target::rt::{self, Control, CycleTask, LoopTiming, MonotonicClock, TimingStats};
use rt_target::teleop::Injection;

use crate::cli::RunArgs;

struct Emulator {
    rig: VirtualRig<FaultyBus<SocketCanBus>>,
    buses: usize,
    schedule: Vec<(u64, Injection)>,
    next: usize,
    stop_at_us: Option<u64>,
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    polls: u64,
}

impl CycleTask for Emulator {
    fn cycle(&mut self, t: &LoopTiming) -> Control {
        let now = t.since_start_us();
        while let Some(&(at, i)) = self.schedule.get(self.next) {
            if at > now {
                break;
            }
            self.next += 1;
            for b in 0..self.buses {
                if let Some(bus) = self.rig.bus_mut(b) {
                    match i {
                        Injection::Silence(n) => bus.silence(n, true),
                        Injection::Restore(n) => bus.silence(n, false),
                        _ => {}
                    }
                }
            }
        }
        self.rig.poll(now);
        self.polls += 1;
        let stop = self.stop.load(std::sync::atomic::Ordering::Relaxed) || self.stop_at_us.is_some_and(|s| now >= s);
        if stop {
            Control::Stop
        } else {
            Control::Continue
        }
    }
}

pub fn emulate(a: &RunArgs) -> Result<i32, String> {
    let (cfg, desc, rate) = crate::run::setup(a)?;
    if let Some((_, i)) = a.injections.iter().find(|(_, i)| !matches!(i, Injection::Silence(_) | Injection::Restore(_)))
    {
        return Err(format!("emulate injects silence and restore only, not {i}"));
    }
    let mut buses = Vec::with_capacity(desc.buses.len());
    for b in &desc.buses {
        if b.interface == "inproc" {
            return Err(format!("emulate needs SocketCAN interfaces; bus `{}` is in-process", b.name));
        }
        let bus = SocketCanBus::open(&b.interface, b.is_fd()).map_err(|e| format!("{}: {e}", b.interface))?;
        buses.push(FaultyBus::new(bus));
    }
    let rig = rt_target::rig::virtual_rig(&desc, buses, &cfg.virtual_rig)?;
    let nodes: usize = desc.buses.iter().map(|b| b.nodes.len()).sum();
    let names: Vec<&str> = desc.buses.iter().map(|b| b.interface.as_str()).collect();
    outln!("teleop-rt emulate: {nodes} emulated drives on {} ({rate} Hz SYNC expected)", names.join(", "));
    outln!("teleop-rt emulate: {}", rt_target::rig::plants_summary(&cfg.virtual_rig));
    if let Some(path) = &a.ready {
        std::fs::write(path, "ready\n").map_err(|e| format!("{path}: {e}"))?;
    }
    let mut schedule: Vec<(u64, Injection)> = a.injections.iter().map(|&(t, i)| ((t * 1e6) as u64, i)).collect();
    schedule.sort_by_key(|s| s.0);
    let mut task = Emulator {
        rig,
        buses: desc.buses.len(),
        schedule,
        next: 0,
        stop_at_us: a.duration_s.map(|d| (d * 1e6) as u64),
        stop: crate::stop_flag(),
        polls: 0,
    };
    let mut stats = TimingStats::new(cfg.cycle.histogram_max_us);
    rt::run(&mut MonotonicClock, cfg.virtual_rig.emulate_poll_us * 1000, &mut task, &mut stats);
    outln!(
        "TELEOP-RT-EMULATE-DONE polls={} plant_steps master={} slave={}",
        task.polls,
        task.rig.master().steps(),
        task.rig.slave().steps()
    );
    Ok(0)
}
