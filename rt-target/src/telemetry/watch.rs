//! `teleop-rt watch`: subscribes to a rig's telemetry and prints, once a second, its state, its
//! fault, the rate of every key, the sequence gaps (lost publications) and the loop's timing.

use std::collections::BTreeMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde_json::Value;
use zenoh::Wait;

/// What to watch.
#[derive(Clone, Debug)]
pub struct WatchOptions {
    /// Endpoints of the rig's zenoh peer.
    pub connect: Vec<String>,
    /// `<rig>` of the keys (`*` for every rig).
    pub rig: String,
    /// Stop after this long, s.
    pub duration_s: Option<f64>,
}

#[derive(Default)]
struct KeyStats {
    count: u64,
    window: u64,
    gaps: u64,
    last_seq: Option<u64>,
}

/// What the watcher saw, for its caller.
#[derive(Debug, Default)]
pub struct WatchSummary {
    /// Messages received.
    pub messages: u64,
    /// Sequence numbers missing, all keys.
    pub gaps: u64,
    /// The last `state` payload.
    pub last_state: Option<Value>,
}

/// A zenoh peer session connected to `connect` (no scouting: only the endpoints given).
pub fn session(connect: &[String]) -> Result<zenoh::Session, String> {
    let mut c = zenoh::Config::default();
    let eps = serde_json::to_string(connect).expect("strings serialise");
    for (k, v) in [("mode", "\"peer\""), ("connect/endpoints", eps.as_str()), ("scouting/multicast/enabled", "false")] {
        c.insert_json5(k, v).map_err(|e| format!("zenoh {k}: {e}"))?;
    }
    zenoh::open(c).wait().map_err(|e| format!("zenoh session: {e}"))
}

/// Runs until `stop` or the duration.
pub fn watch(opts: &WatchOptions, stop: &AtomicBool) -> Result<WatchSummary, String> {
    let session = session(&opts.connect)?;
    let sub = session
        .declare_subscriber(format!("teleop/{}/**", opts.rig))
        .wait()
        .map_err(|e| format!("zenoh subscriber: {e}"))?;
    let start = Instant::now();
    let mut last_print = start;
    let mut keys: BTreeMap<String, KeyStats> = BTreeMap::new();
    let mut summary = WatchSummary::default();
    let mut last_stats: Option<Value> = None;
    crate::outln!("watching teleop/{}/** on {}", opts.rig, opts.connect.join(", "));
    while !stop.load(Ordering::Relaxed) && opts.duration_s.is_none_or(|d| start.elapsed().as_secs_f64() < d) {
        if let Ok(Some(sample)) = sub.recv_timeout(Duration::from_millis(100)) {
            let key = sample.key_expr().as_str().to_string();
            let text = sample.payload().try_to_string().map(|s| s.into_owned()).unwrap_or_default();
            let v: Value = serde_json::from_str(&text).unwrap_or(Value::Null);
            summary.messages += 1;
            let k = keys.entry(key.clone()).or_default();
            k.count += 1;
            k.window += 1;
            if let Some(seq) = v["seq"].as_u64() {
                if let Some(last) = k.last_seq {
                    let gap = seq.saturating_sub(last + 1);
                    k.gaps += gap;
                    summary.gaps += gap;
                }
                k.last_seq = Some(seq);
            }
            if key.ends_with("/state") {
                summary.last_state = Some(v);
            } else if key.ends_with("/stats") {
                last_stats = Some(v);
            } else if key.ends_with("/fault") {
                crate::outln!("FAULT {}", v["detail"].as_str().unwrap_or("?"));
            }
        }
        let dt = last_print.elapsed().as_secs_f64();
        if dt >= 1.0 {
            print_status(&summary, last_stats.as_ref(), &mut keys, dt);
            last_print = Instant::now();
        }
    }
    Ok(summary)
}

fn print_status(summary: &WatchSummary, stats: Option<&Value>, keys: &mut BTreeMap<String, KeyStats>, dt: f64) {
    let s = summary.last_state.as_ref();
    let field = |k: &str| s.and_then(|v| v[k].as_str()).unwrap_or("-").to_string();
    let fault = s.and_then(|v| v["fault"]["detail"].as_str()).unwrap_or("none");
    let errors = s.map(|v| v["status_names"].to_string()).unwrap_or_default();
    let rates: Vec<String> = keys
        .iter_mut()
        .map(|(k, st)| {
            let short = k.splitn(3, '/').nth(2).unwrap_or(k);
            let r = format!("{short} {:.0} Hz", st.window as f64 / dt);
            st.window = 0;
            r
        })
        .collect();
    let timing = stats.map_or("-".to_string(), |v| {
        format!(
            "loop {:.0} Hz, latency p99 {} max {} µs, misses {}, ring drops {}",
            v["rate_hz"].as_f64().unwrap_or(0.0),
            v["latency_us"]["p99"],
            v["latency_us"]["max"],
            v["misses_total"],
            v["ring"]["samples_dropped"]
        )
    });
    crate::outln!(
        "state {} mode {} | fault {fault} | status {errors} | {timing} | gaps {} | {}",
        field("state"),
        field("mode"),
        summary.gaps,
        rates.join(", ")
    );
}
