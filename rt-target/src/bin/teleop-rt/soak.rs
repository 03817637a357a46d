//! `teleop-rt soak`: the virtual rig in real time under random abuse, from a seed: node
//! silences and restores, corrupted frames, bus-off and bus-on, bad stdin lines, clutch and
//! deadman toggles, and a reset after every safe stop. Every command goes through the stdin
//! thread's reader ([`read_commands`]), the loop is the run's (`rt::run_until` on the real
//! clock). At the end: faults per kind, safe stops, each reaction against its bound, VmRSS at
//! start, mid-run and end (sampled on this thread, off the loop). Non-zero exit when a fault
//! went without its safe stop or beyond its bound, or when RSS grew by more than
//! [`RSS_MARGIN_KB`].

use std::collections::BTreeMap;
use std::sync::atomic::Ordering;
use std::sync::Arc;
use std::time::{Duration, Instant};

use rt_target::rt::sched::{setup_thread, RtOutcome};
use rt_target::rt::{self, MonotonicClock, TimingStats};
use rt_target::telemetry::{self, EventKind};
use rt_target::teleop::cycle::RunOptions;
use rt_target::teleop::{Injection, Teleop, TeleopState};
use rt_target::{errln, outln};
use teleop_core::controller::Controller;

use crate::cli::RunArgs;
use crate::run::{read_commands, setup};

/// RSS growth from the sample after warm-up to the end that fails the soak, kB: the rig
/// allocates nothing per cycle, so more than this is a leak (the soak's own tallies are a few kB).
pub const RSS_MARGIN_KB: u64 = 8 * 1024;
/// A fault injected while the rig runs must bring a safe stop within this wall time at the
/// latest, or it counts as missed (the bound in cycles is checked on the reaction itself).
const NO_STOP_AFTER: Duration = Duration::from_secs(2);
/// Lines that the reader must refuse and skip (each is followed by commands that must work).
const BAD_LINES: [&[u8]; 7] = [
    b"\xff\xfe deadman off\n",
    b"inject silence:200\n",
    b"inject bus-off:9\n",
    b"gain -1\n",
    b"warp 9\n",
    b"clutch sideways\n",
    b"\xc3\x28\n",
];

/// xorshift64*: a seeded generator, so a failing soak can be run again identically.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_F491_4F6C_DD1D)
    }
    fn below(&mut self, n: u64) -> u64 {
        self.next() % n.max(1)
    }
}

/// VmRSS of this process, kB.
fn rss_kb() -> u64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.trim().trim_end_matches("kB").trim().parse().ok())
        .unwrap_or(0)
}

#[derive(Default)]
struct Tally {
    injected: BTreeMap<&'static str, u64>,
    safe_stops: u64,
    reactions: Vec<u64>,
    within: u64,
    missed: Vec<String>,
    unprovoked: BTreeMap<&'static str, u64>,
    holds_lost: u64,
    bad_lines: u64,
    toggles: u64,
    resets: u64,
}

fn kind(i: &Injection) -> &'static str {
    match i {
        Injection::Silence(_) => "silence",
        Injection::Restore(_) => "restore",
        Injection::Corrupt { .. } => "corrupt",
        Injection::BusOff(_) => "bus-off",
        Injection::BusOn(_) => "bus-on",
    }
}

pub fn soak(a: &RunArgs, seed: u64) -> Result<i32, String> {
    let (cfg, desc, rate) = setup(a)?;
    if !desc.all_in_process() {
        return Err("soak runs the virtual rig: every bus `inproc`".into());
    }
    let seconds = a.duration_s.unwrap_or(60.0);
    let hw = rt_target::rig::in_process_hardware(&desc, &cfg.virtual_rig)?;
    let stop = crate::stop_flag();
    let (mut outlets, mut rings, mut commands) = telemetry::publisher::rings(cfg.telemetry.ring_capacity);
    outlets.samples = None;
    outlets.timing = None;
    let options = RunOptions { rate_hz: rate, duration_s: None, injections: vec![], script: false };
    let teleop = Teleop::new(hw, Controller::from_defaults(), &cfg, &desc, &options, outlets, Arc::clone(&stop))?;
    let nodes: Vec<u8> = desc.buses.iter().flat_map(|b| b.nodes.iter().map(|n| n.node_id)).collect();
    let buses = desc.buses.len() as u64;
    let timeout = cfg.safety.feedback_timeout_cycles;
    let bound = u64::from(Injection::reaction_bound_cycles(&cfg.safety));
    outln!(
        "teleop-rt soak: {seconds} s, seed {seed}, {} nodes on {buses} buses, {rate} Hz, reaction bound {bound} cycles",
        nodes.len()
    );

    let period_ns = (cfg.cycle.time_scale.unwrap_or(1.0) * 1e9 / rate).round() as u64;
    let settings = cfg.rt.clone();
    let wake = Arc::clone(&stop);
    let looped = std::thread::Builder::new()
        .name("rt-loop".into())
        .spawn(move || {
            let mut granted = RtOutcome::default();
            setup_thread(&settings, &mut granted);
            let mut stats = TimingStats::new(5000);
            let mut teleop = teleop;
            rt::run_until(&mut MonotonicClock, period_ns, &mut teleop, &mut stats, &wake);
            (teleop.record(), stats)
        })
        .map_err(|e| format!("loop thread: {e}"))?;

    let mut send = |line: &[u8]| read_commands(std::io::Cursor::new(line), &mut commands, &desc);
    let mut rng = Rng(seed.max(1));
    let verbose = !a.quiet;
    let mut t = Tally::default();
    let started = Instant::now();
    let rss_start = rss_kb();
    let (mut rss_warm, mut rss_mid) = (None, None);
    let mut state = TeleopState::Disabled;
    let mut since = Instant::now();
    let mut owed: Option<(Injection, Instant)> = None;
    let mut broken: Vec<Injection> = Vec::new();
    let mut next_action = Instant::now();
    // A switch is pressed in two actions (off, then on): an edge needs a cycle in between.
    let mut pressing = false;
    let end = started + Duration::from_secs_f64(seconds);
    while Instant::now() < end && !stop.load(Ordering::Relaxed) {
        std::thread::sleep(Duration::from_millis(5));
        let elapsed = started.elapsed().as_secs_f64();
        if rss_warm.is_none() && elapsed >= (seconds * 0.1).min(10.0) {
            rss_warm = Some(rss_kb());
        }
        if rss_mid.is_none() && elapsed >= seconds / 2.0 {
            rss_mid = Some(rss_kb());
        }
        while let Some(e) = rings.events.pop() {
            if verbose {
                errln!("teleop-rt soak: {}", telemetry::json::event_line(&e));
            }
            match e.kind {
                EventKind::State { to, .. } => {
                    state = to;
                    since = Instant::now();
                }
                EventKind::Fault(f) => {
                    t.safe_stops += 1;
                    if owed.take().is_none() {
                        *t.unprovoked.entry(f.kind.name()).or_default() += 1;
                    }
                }
                EventKind::Reaction { injection, cycles, bound } => {
                    t.reactions.push(cycles);
                    if cycles <= u64::from(bound) {
                        t.within += 1;
                    } else {
                        t.missed.push(format!("{injection}: {cycles} cycles > bound {bound}"));
                    }
                }
                EventKind::HoldLost { .. } => t.holds_lost += 1,
                _ => {}
            }
        }
        if let Some((i, at)) = owed {
            if at.elapsed() > NO_STOP_AFTER {
                t.missed.push(format!("{i}: no safe stop within {NO_STOP_AFTER:?}"));
                owed = None;
            }
        }
        if Instant::now() < next_action {
            continue;
        }
        // The next action in 50..500 ms.
        next_action = Instant::now() + Duration::from_millis(50 + rng.below(450));
        match state {
            TeleopState::Disabled => {
                send(if pressing { b"enable\n" } else { b"disable\n" });
                pressing = !pressing;
            }
            TeleopState::Enabling => {}
            TeleopState::Aligned => {
                send(if pressing { b"deadman on\n" } else { b"deadman off\n" });
                pressing = !pressing;
            }
            TeleopState::Fault if since.elapsed() > Duration::from_millis(300) => {
                // Undo what broke it, release the deadman, reset; then the enable anew.
                for i in broken.drain(..) {
                    let undo = match i {
                        Injection::Silence(n) => format!("inject restore:{n}\n"),
                        Injection::BusOff(b) => format!("inject bus-on:{b}\n"),
                        _ => continue,
                    };
                    *t.injected.entry(if undo.contains("restore") { "restore" } else { "bus-on" }).or_default() += 1;
                    send(undo.as_bytes());
                }
                send(b"deadman off\nclutch off\nreset\n");
                t.resets += 1;
            }
            TeleopState::Fault => {}
            TeleopState::Enabled if since.elapsed() > Duration::from_millis(500) && owed.is_none() => {
                let choice = rng.below(10);
                let injection = match choice {
                    0 | 1 => Some(Injection::Silence(nodes[rng.below(nodes.len() as u64) as usize])),
                    2 => Some(Injection::BusOff(rng.below(buses) as u8)),
                    3 => {
                        let n = nodes[rng.below(nodes.len() as u64) as usize];
                        let id = u32::from(rt_target::canopen::cob::tpdo(0, n));
                        Some(Injection::Corrupt { id, count: timeout + 10 })
                    }
                    4 => {
                        // Fewer damaged frames than the feedback timeout: tolerated, no stop.
                        let n = nodes[rng.below(nodes.len() as u64) as usize];
                        let id = u32::from(rt_target::canopen::cob::tpdo(0, n));
                        let line = format!("inject corrupt:{id:#x},{}\n", 1 + rng.below(u64::from(timeout / 2)));
                        send(line.as_bytes());
                        *t.injected.entry("corrupt (tolerated)").or_default() += 1;
                        None
                    }
                    5 | 6 => {
                        t.bad_lines += 1;
                        send(BAD_LINES[rng.below(BAD_LINES.len() as u64) as usize]);
                        None
                    }
                    7 => {
                        t.toggles += 1;
                        send(if rng.below(2) == 0 { b"clutch on\n" } else { b"clutch off\n" });
                        None
                    }
                    8 => {
                        t.toggles += 1;
                        send(b"clutch off\ndeadman off\n");
                        None
                    }
                    _ => None,
                };
                if let Some(i) = injection {
                    *t.injected.entry(kind(&i)).or_default() += 1;
                    send(format!("inject {i}\n").as_bytes());
                    owed = Some((i, Instant::now()));
                    if matches!(i, Injection::Silence(_) | Injection::BusOff(_)) {
                        broken.push(i);
                    }
                }
            }
            TeleopState::Enabled => {}
        }
    }
    stop.store(true, Ordering::Relaxed);
    let (record, stats) = looped.join().map_err(|_| "the loop thread panicked".to_string())?;
    let rss_end = rss_kb();
    let rss_warm = rss_warm.unwrap_or(rss_start);
    report(&t, &record, &stats, [rss_start, rss_warm, rss_mid.unwrap_or(rss_end), rss_end], bound, started)
}

fn report(
    t: &Tally,
    record: &rt_target::teleop::cycle::RunRecord,
    stats: &TimingStats,
    rss: [u64; 4],
    bound: u64,
    started: Instant,
) -> Result<i32, String> {
    let injected: Vec<String> = t.injected.iter().map(|(k, n)| format!("{k} {n}")).collect();
    outln!(
        "SOAK duration_s={:.0} cycles={} misses={} max_consecutive={}",
        started.elapsed().as_secs_f64(),
        stats.cycles,
        stats.misses,
        stats.max_consecutive
    );
    outln!("SOAK injected: {} (total {} through the loop)", injected.join(", "), record.injections_total);
    outln!(
        "SOAK other: bad stdin lines {}, clutch/deadman toggles {}, resets {}, holds lost {}",
        t.bad_lines,
        t.toggles,
        t.resets,
        t.holds_lost
    );
    let unprovoked: Vec<String> = t.unprovoked.iter().map(|(k, n)| format!("{k} {n}")).collect();
    outln!(
        "SOAK safe stops {} (not after an injection: {})",
        t.safe_stops,
        if unprovoked.is_empty() { "none".into() } else { unprovoked.join(", ") }
    );
    let max = t.reactions.iter().copied().max();
    outln!(
        "SOAK reactions {} within bound {}/{} max_cycles={} bound_cycles={bound}",
        t.reactions.len(),
        t.within,
        t.reactions.len(),
        max.map_or("-".into(), |m| m.to_string())
    );
    let [start, warm, mid, end] = rss;
    let grew = end.saturating_sub(warm);
    outln!(
        "SOAK rss_kb start={start} warm={warm} mid={mid} end={end} growth_after_warmup={grew} margin={RSS_MARGIN_KB}"
    );
    for m in &t.missed {
        errln!("teleop-rt soak: MISSED {m}");
    }
    let ok = t.missed.is_empty() && grew <= RSS_MARGIN_KB && !t.reactions.is_empty();
    outln!("SOAK-{}", if ok { "OK" } else { "FAIL" });
    Ok(if ok { 0 } else { 1 })
}
