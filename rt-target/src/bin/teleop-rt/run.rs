//! `teleop-rt [run]` and `teleop-rt bench`: the rig's loop, its telemetry thread, the stdin
//! command thread, and the exit report.

use rt_target::{errln, outln};
use std::io::BufRead;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use rt_target::bus::description::BusDescription;
use rt_target::bus::socketcan::SocketCanBus;
use rt_target::bus::CanBus;
use rt_target::hw::canopen::CanopenHardware;
use rt_target::rt::sched::{lock_memory, setup_thread, RtOutcome};
use rt_target::rt::{self, MonotonicClock, TimingStats};
use rt_target::telemetry::{self, Sinks};
use rt_target::teleop::cycle::{RunOptions, RunRecord};
use rt_target::teleop::{Command, Teleop, TeleopConfig, TeleopState};
use teleop_core::controller::Controller;

use crate::cli::RunArgs;

/// The sample ring's least capacity when recording, cycles: seconds of them at 1 kHz, against
/// the disk's and the compressor's stalls.
const RECORD_RING_CYCLES: usize = 4096;

/// The settings and the bus description as given (the shipped ones by default), checked, with
/// the loop's rate; nothing of the command line's run options applied.
pub fn described(a: &RunArgs) -> Result<(TeleopConfig, BusDescription, f64), String> {
    let cfg = match &a.config {
        Some(p) => TeleopConfig::load(std::path::Path::new(p))?,
        None => TeleopConfig::defaults(),
    };
    let mut desc = match &a.bus {
        Some(p) => BusDescription::load(std::path::Path::new(p)).map_err(|e| e.to_string())?,
        None => BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).map_err(|e| e.to_string())?,
    };
    let rate = a.rate_hz.or(cfg.cycle.rate_hz).unwrap_or(desc.cycle_hz);
    // The SYNC period is the loop period: the drives and their plants step by it.
    desc.cycle_hz = rate;
    desc.validate().map_err(|e| e.to_string())?;
    rt_target::bus::load::check_load(&desc).map_err(|e| format!("refused: {e}"))?;
    cfg.validate()?;
    Ok((cfg, desc, rate))
}

/// The settings and description of a run, with the command line applied.
pub fn setup(a: &RunArgs) -> Result<(TeleopConfig, BusDescription, f64), String> {
    let (mut cfg, desc, rate) = described(a)?;
    if let Some(r) = &a.rig {
        cfg.rig = r.clone();
    }
    if !a.listen.is_empty() {
        cfg.telemetry.listen = a.listen.clone();
    }
    cfg.telemetry.connect.extend(a.connect.iter().cloned());
    if a.zenoh_config.is_some() {
        cfg.telemetry.zenoh_config = a.zenoh_config.clone();
    }
    if let Some(n) = a.overrun_limit {
        cfg.safety.overrun_limit = n;
    } else if let Some(w) = cfg.use_virtual_rig_overrun_limit(&desc) {
        errln!("teleop-rt: warning: {w}");
    }
    cfg.validate()?;
    rt_target::teleop::ranges::check_timing(&cfg, rate)?;
    for (_, i) in &a.injections {
        i.check(&desc)?;
    }
    Ok((cfg, desc, rate))
}

/// True when the command line or the settings file asked for telemetry somewhere other than
/// the default listener: then a zenoh that cannot start refuses the run.
fn telemetry_explicit(a: &RunArgs, cfg: &TeleopConfig) -> bool {
    let shipped = TeleopConfig::defaults().telemetry;
    !a.listen.is_empty()
        || !a.connect.is_empty()
        || cfg.telemetry.zenoh_config.is_some()
        || !cfg.telemetry.connect.is_empty()
        || cfg.telemetry.listen != shipped.listen
}

pub fn run(a: &RunArgs, bench: bool) -> Result<i32, String> {
    let (cfg, desc, rate) = setup(a)?;
    let mut controller = Controller::from_defaults();
    if let Some(f) = &a.walls {
        let walls = rt_target::teleop::input::load_walls(f)?;
        controller.set_walls(walls.as_slice()).map_err(|e| format!("fixtures `{f}`: {e}"))?;
    }
    let inproc = desc.buses.iter().filter(|b| b.interface == "inproc").count();
    let nodes: usize = desc.buses.iter().map(|b| b.nodes.len()).sum();
    if desc.all_in_process() {
        let hw = rt_target::rig::in_process_hardware(&desc, &cfg.virtual_rig)?;
        outln!(
            "teleop-rt: virtual rig `{}`: {nodes} emulated drives on {} in-process buses, {rate} Hz",
            cfg.rig,
            desc.buses.len()
        );
        outln!("teleop-rt: {}", rt_target::rig::plants_summary(&cfg.virtual_rig));
        drive(hw, controller, &cfg, &desc, rate, a, bench)
    } else if inproc == 0 {
        let mut buses = Vec::with_capacity(desc.buses.len());
        for b in &desc.buses {
            buses.push(SocketCanBus::open(&b.interface, b.is_fd()).map_err(|e| format!("{}: {e}", b.interface))?);
        }
        let hw = CanopenHardware::new(&desc, buses)?;
        let names: Vec<&str> = desc.buses.iter().map(|b| b.interface.as_str()).collect();
        outln!("teleop-rt: rig `{}`: {nodes} drives on SocketCAN {}, {rate} Hz", cfg.rig, names.join(", "));
        drive(hw, controller, &cfg, &desc, rate, a, bench)
    } else {
        Err("the bus description mixes `inproc` and SocketCAN interfaces".into())
    }
}

/// Reads command lines from `input` into `commands` until end of input. A line that is not
/// UTF-8, too long, not a command or an injection the description cannot take is reported on
/// stderr and skipped: the next lines still count. End of input (stdin closed, `< /dev/null`)
/// changes nothing: the switches stay where the script or the last commands put them, and the
/// run goes on until its duration, a signal or a fault. Returns the lines refused.
pub fn read_commands(mut input: impl BufRead, commands: &mut rt::Producer<Command>, desc: &BusDescription) -> u64 {
    use rt_target::teleop::input::MAX_LINE_BYTES;
    let mut refused = 0;
    let mut line = Vec::with_capacity(256);
    loop {
        line.clear();
        // One byte more than allowed shows that a line is too long without reading it whole.
        let limit = (MAX_LINE_BYTES + 2) as u64;
        match std::io::Read::take(&mut input, limit).read_until(b'\n', &mut line) {
            Ok(0) => return refused,
            Ok(_) => {}
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => {
                errln!("teleop-rt: stdin: {e}: no more commands (the switches stay as they are)");
                return refused;
            }
        }
        let complete = line.last() == Some(&b'\n');
        if !complete && line.len() as u64 == limit {
            // Skip the rest of the long line.
            let mut rest = Vec::new();
            let _ = input.read_until(b'\n', &mut rest);
        }
        let text = line.strip_suffix(b"\n").unwrap_or(&line);
        let text = text.strip_suffix(b"\r").unwrap_or(text);
        let parsed = Command::parse_line(text).and_then(|c| match c {
            Some(Command::Inject(i)) => i.check(desc).map(|()| c),
            _ => Ok(c),
        });
        match parsed {
            Ok(None) => {}
            Ok(Some(c)) => {
                if !commands.push(c) {
                    refused += 1;
                    errln!("teleop-rt: command ring full, `{}` dropped", String::from_utf8_lossy(text));
                }
            }
            Err(e) => {
                refused += 1;
                errln!("teleop-rt: stdin: {e}");
            }
        }
    }
}

fn spawn_stdin(mut commands: rt::Producer<Command>, desc: BusDescription) {
    let spawned = std::thread::Builder::new().name("stdin".into()).spawn(move || {
        read_commands(std::io::stdin().lock(), &mut commands, &desc);
    });
    if let Err(e) = spawned {
        errln!("teleop-rt: no stdin commands ({e})");
    }
}

struct LoopResult {
    record: RunRecord,
    state: TeleopState,
    stats: TimingStats,
}

fn drive<B: CanBus + Send + 'static>(
    hw: CanopenHardware<B>,
    controller: Controller,
    cfg: &TeleopConfig,
    desc: &BusDescription,
    rate: f64,
    a: &RunArgs,
    bench: bool,
) -> Result<i32, String> {
    let stop = crate::stop_flag();
    let publish = cfg.telemetry.enabled && !a.no_telemetry;
    // A recording takes every cycle's sample: the loop pushes each one, the telemetry thread
    // publishes every `decimation`-th on zenoh and records them all; the ring holds a few
    // seconds of them against the disk's stalls.
    let mut loop_cfg = cfg.clone();
    if a.record.is_some() {
        loop_cfg.telemetry.decimation = 1;
        loop_cfg.telemetry.ring_capacity = loop_cfg.telemetry.ring_capacity.max(RECORD_RING_CYCLES);
    }
    let (mut outlets, rings, commands) = telemetry::publisher::rings(loop_cfg.telemetry.ring_capacity);
    if a.no_telemetry && a.record.is_none() {
        // Without telemetry the loop pushes nothing per cycle (events are rare and still logged).
        outlets.samples = None;
        outlets.timing = None;
    }
    let (loop_ends, remote_ends) = rt_target::remote::rings();
    (outlets.requests, outlets.acks) = (Some(loop_ends.0), Some(loop_ends.1));
    let options =
        RunOptions { rate_hz: rate, duration_s: a.duration_s, injections: a.injections.clone(), script: !a.no_script };
    let teleop = Teleop::new(hw, controller, &loop_cfg, desc, &options, outlets, Arc::clone(&stop))?;
    #[cfg_attr(not(feature = "telemetry"), allow(unused_mut))]
    let mut sinks = Sinks {
        rig: cfg.rig.clone(),
        publish,
        listen: cfg.telemetry.listen.clone(),
        connect: cfg.telemetry.connect.clone(),
        multicast_scouting: cfg.telemetry.multicast_scouting,
        zenoh_config: cfg.telemetry.zenoh_config.clone(),
        stats_period_s: cfg.telemetry.stats_period_s,
        log_events: !a.quiet,
        required: telemetry_explicit(a, cfg),
        zenoh_decimation: u64::from(cfg.telemetry.decimation),
        record: a.record.clone().map(Into::into),
        parameters: telemetry::json::parameters(teleop.controller(), rate, desc),
        share_session: None,
    };
    let (done, ready) = (Arc::new(AtomicBool::new(false)), Arc::new(AtomicBool::new(false)));
    // Slow motion stretches the wall-clock period only: the cycles (controller, SYNC, plants)
    // keep the rate's period.
    let time_scale = cfg.cycle.time_scale.unwrap_or(1.0);
    #[cfg(feature = "telemetry")]
    let remote = match publish {
        true => Some(
            crate::remote::start(
                &mut sinks,
                teleop.controller(),
                remote_ends,
                time_scale / rate,
                Arc::clone(&done),
                !a.quiet,
            )
            .map_err(|why| if why.starts_with("refused:") { why } else { telemetry_refused(&why) })?,
        ),
        false => None,
    };
    #[cfg(not(feature = "telemetry"))]
    drop(remote_ends);
    if publish {
        match &sinks.zenoh_config {
            Some(f) => outln!("teleop-rt: telemetry on zenoh, configured by {f}, keys teleop/{}/...", sinks.rig),
            None => outln!(
                "teleop-rt: telemetry on zenoh, listening on {}, keys teleop/{}/...",
                sinks.listen.join(", "),
                sinks.rig
            ),
        }
    }
    let telemetry = telemetry::spawn(sinks, rings, Arc::clone(&done), Arc::clone(&ready))
        .map_err(|e| format!("telemetry thread: {e}"))?;
    spawn_stdin(commands, desc.clone());
    // zenoh's start-up (threads, sockets, allocations) before the loop, not during its first
    // cycles.
    let waited = std::time::Instant::now();
    while !ready.load(Ordering::Acquire) && !telemetry.is_finished() && waited.elapsed().as_secs() < 10 {
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    if telemetry.is_finished() {
        // Telemetry asked for explicitly and zenoh could not start: a refusal, before any drive
        // is enabled.
        let report = telemetry.join().map_err(|_| "the telemetry thread panicked".to_string())?;
        if let Some(e) = report.record_error {
            return Err(format!("refused: --record: {e}"));
        }
        let why = report.zenoh_error.unwrap_or_else(|| "the telemetry thread ended".into());
        return Err(telemetry_refused(&why));
    }

    let mut process = RtOutcome::default();
    lock_memory(&cfg.rt, &mut process);
    let settings = cfg.rt.clone();
    let hist = cfg.cycle.histogram_max_us;
    if time_scale != 1.0 {
        outln!(
            "teleop-rt: slow motion: each {:.3} ms cycle takes {:.3} ms of wall time",
            1e3 / rate,
            time_scale * 1e3 / rate
        );
    }
    // At most `ranges::MAX_WALL_PERIOD_S` (checked in `setup`): no saturation here.
    let period_ns = (time_scale * 1e9 / rate).round() as u64;
    let wake = Arc::clone(&stop);
    let looped = std::thread::Builder::new()
        .name("rt-loop".into())
        .spawn(move || {
            let mut granted = process;
            setup_thread(&settings, &mut granted);
            // Before the first cycle: the loop itself never logs.
            for w in &granted.warnings {
                errln!("teleop-rt: warning: {w}");
            }
            outln!(
                "teleop-rt: real-time: memory {}, {}, {}",
                if granted.memory_locked { "locked" } else { "not locked" },
                granted.fifo.map_or("normal scheduling".to_string(), |p| format!("SCHED_FIFO {p}")),
                granted.cpu.map_or("any CPU".to_string(), |c| format!("CPU {c}"))
            );
            let mut stats = TimingStats::new(hist);
            let mut teleop = teleop;
            rt::run_until(&mut MonotonicClock, period_ns, &mut teleop, &mut stats, &wake);
            LoopResult { record: teleop.record(), state: teleop.state(), stats }
        })
        .map_err(|e| format!("loop thread: {e}"))?;
    let result = looped.join().map_err(|_| "the loop thread panicked".to_string())?;
    done.store(true, Ordering::Release);
    let report = telemetry.join().map_err(|_| "the telemetry thread panicked".to_string())?;
    #[cfg(feature = "telemetry")]
    if let Some(r) = remote.map(|h| h.join().unwrap_or_default()) {
        outln!("teleop-rt: network commands: {} accepted, {} refused", r.accepted, r.refused);
    }
    Ok(exit_report(&result, &report, cfg, rate, bench, publish, a))
}

fn exit_report(
    r: &LoopResult,
    t: &telemetry::PublisherReport,
    cfg: &TeleopConfig,
    rate: f64,
    bench: bool,
    publish: bool,
    a: &RunArgs,
) -> i32 {
    let rec = &r.record;
    let cycles = r.stats.cycles;
    outln!(
        "teleop-rt: ended in state {} after {cycles} cycles ({:.3} s); furthest state {}; {} cycles enabled",
        r.state.name(),
        cycles as f64 / rate,
        rec.furthest.name(),
        rec.enabled_cycles
    );
    outln!("teleop-rt: timing: {}", r.stats.summary());
    outln!(
        "teleop-rt: telemetry: {} samples, {} publications ({} refused), ring drops: {} samples, {} timing, {} events{}",
        t.samples,
        t.published,
        t.publish_errors,
        t.samples_dropped,
        t.timing_dropped,
        t.events_dropped,
        t.zenoh_error.as_ref().map_or(String::new(), |e| format!("; {e}"))
    );
    if let Some(path) = &a.record {
        outln!(
            "teleop-rt: recorded {} messages to {path}{}",
            t.recorded,
            t.record_error.as_ref().map_or(String::new(), |e| format!(" (stopped: {e})"))
        );
    }
    let bound = rt_target::teleop::Injection::reaction_bound_cycles(&cfg.safety);
    for r in rec.injections.iter().flatten() {
        let reaction = match (r.reaction_cycles, r.supervised && r.owed) {
            (Some(c), _) => c.to_string(),
            (None, true) => "none".to_string(),
            (None, false) => "-".to_string(),
        };
        outln!(
            "TELEOP-RT-INJECTION fault={} cycle={} reaction_cycles={reaction} bound_cycles={bound}",
            r.injection,
            r.cycle
        );
    }
    if rec.injections_total > rec.injections.len() as u64 {
        outln!("teleop-rt: {} injections, the first {} listed", rec.injections_total, rec.injections.len());
    }
    if let Some(f) = rec.first_fault {
        let reaction = rec.reaction_cycles.map_or("no injection before it".to_string(), |c| {
            format!("safe stop {c} cycles after the injection (bound for a silent drive: {bound} cycles)")
        });
        outln!("teleop-rt: fault: {f}; {reaction}");
        outln!(
            "TELEOP-RT-FAULT kind={} node={} cycle={} reaction_cycles={} bound_cycles={bound}",
            f.kind.name(),
            f.node,
            f.cycle,
            rec.reaction_cycles.map_or("-".to_string(), |c| c.to_string())
        );
    }
    let h = |h: &rt_target::rt::Histogram| {
        format!(
            "p50={:.0} p99={:.0} p999={:.0} max={:.1}",
            h.quantile_us(0.5),
            h.quantile_us(0.99),
            h.quantile_us(0.999),
            h.max_ns() as f64 * 1e-3
        )
    };
    if bench {
        outln!(
            "BENCH telemetry={} record={} rate_hz={rate} cycles={cycles} latency_us {} period_us {} work_us {} misses={} max_consecutive={}",
            if publish { "on" } else { "off" },
            if a.record.is_some() { "on" } else { "off" },
            h(&r.stats.latency),
            h(&r.stats.period),
            h(&r.stats.work),
            r.stats.misses,
            r.stats.max_consecutive
        );
    }
    outln!(
        "TELEOP-RT-DONE state={} furthest={} faults={} cycles={cycles} misses={} enabled_cycles={}",
        r.state.name(),
        rec.furthest.name(),
        rec.faults,
        r.stats.misses,
        rec.enabled_cycles
    );
    if rec.faults > 0 {
        3
    } else {
        0
    }
}

/// Telemetry asked for and unavailable (its configuration unreadable, zenoh not starting): the
/// run is refused before any drive is enabled.
fn telemetry_refused(why: &str) -> String {
    format!("refused: telemetry asked for (--listen, --connect or a zenoh config) and unavailable: {why}")
}
