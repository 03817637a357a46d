//! `teleop-rt watch`: subscribes to a rig's telemetry and shows, once a second, the numbers an
//! operator looks at: the state and fault, the tracking errors `err.pos` and `err.rot`, the
//! wall's force and penetration, the slave's torques in % of their limits, the loop's latency
//! and rate, and the health of the stream (rates per key, sequence gaps). On a terminal one
//! screen refreshed in place; otherwise (a pipe, a log) one line per second. When nothing
//! arrives it says so, and where it is listening.

use std::collections::BTreeMap;
use std::io::IsTerminal;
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
    window: u64,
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

/// The last payload of each key the view shows, by suffix.
#[derive(Default)]
struct Latest {
    by_suffix: BTreeMap<String, Value>,
    rig: Option<String>,
}

impl Latest {
    fn get(&self, suffix: &str) -> &Value {
        self.by_suffix.get(suffix).unwrap_or(&Value::Null)
    }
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

/// The telemetry of `teleop/<rig>/**` from a peer session connected to `connect`: what `watch`,
/// `record` and `dashboard` read.
pub struct Feed {
    // The subscription lives as long as its session.
    _session: zenoh::Session,
    sub: zenoh::pubsub::Subscriber<zenoh::handlers::FifoChannelHandler<zenoh::sample::Sample>>,
}

impl Feed {
    /// Subscribes to `teleop/<rig>/**` (`rig` may be `*`).
    pub fn open(connect: &[String], rig: &str) -> Result<Feed, String> {
        let session = session(connect)?;
        let sub = session
            .declare_subscriber(format!("teleop/{rig}/**"))
            .wait()
            .map_err(|e| format!("zenoh subscriber: {e}"))?;
        Ok(Feed { _session: session, sub })
    }

    /// The next message within `timeout`: its key and payload.
    pub fn next(&self, timeout: Duration) -> Option<(String, Vec<u8>)> {
        let sample = self.sub.recv_timeout(timeout).ok()??;
        Some((sample.key_expr().as_str().to_owned(), sample.payload().to_bytes().into_owned()))
    }
}

/// Runs until `stop` or the duration.
pub fn watch(opts: &WatchOptions, stop: &AtomicBool) -> Result<WatchSummary, String> {
    let feed = Feed::open(&opts.connect, &opts.rig)?;
    let screen = std::io::stdout().is_terminal();
    let start = Instant::now();
    let mut last_print = start;
    let mut last_message: Option<Instant> = None;
    let mut keys: BTreeMap<String, KeyStats> = BTreeMap::new();
    let mut latest = Latest::default();
    let mut summary = WatchSummary::default();
    let mut faults: Vec<String> = Vec::new();
    crate::outln!("watching teleop/{}/** on {}", opts.rig, opts.connect.join(", "));
    while !stop.load(Ordering::Relaxed) && opts.duration_s.is_none_or(|d| start.elapsed().as_secs_f64() < d) {
        if let Some((key, bytes)) = feed.next(Duration::from_millis(100)) {
            let v: Value = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
            summary.messages += 1;
            last_message = Some(Instant::now());
            let k = keys.entry(key.clone()).or_default();
            k.window += 1;
            if let Some(seq) = v["seq"].as_u64() {
                if let Some(last) = k.last_seq {
                    summary.gaps += seq.saturating_sub(last + 1);
                }
                k.last_seq = Some(seq);
            }
            let mut parts = key.splitn(3, '/');
            let (rig, suffix) = (parts.nth(1).unwrap_or("?"), parts.next().unwrap_or(""));
            latest.rig = Some(rig.to_owned());
            if suffix == "fault" {
                let line = format!("FAULT {}", v["detail"].as_str().unwrap_or("?"));
                if !screen {
                    crate::outln!("{line}");
                }
                faults.push(line);
            }
            if suffix == "state" {
                summary.last_state = Some(v.clone());
            }
            latest.by_suffix.insert(suffix.to_owned(), v);
        }
        let dt = last_print.elapsed().as_secs_f64();
        if dt >= 1.0 {
            let text = if let Some(silent) = silence(&opts.rig, &opts.connect, start, last_message) {
                silent
            } else if screen {
                view(&latest, &summary, &mut keys, dt, &faults).join("\n")
            } else {
                line(&latest, &summary, &mut keys, dt)
            };
            if screen {
                // Home, clear, the screen: one view refreshed in place.
                crate::outln!("\x1b[H\x1b[2J{text}");
            } else {
                crate::outln!("{text}");
            }
            last_print = Instant::now();
        }
    }
    Ok(summary)
}

/// How long without a message before the views say that nothing arrives.
pub const SILENCE: Duration = Duration::from_secs(2);

/// Nothing yet since `start`, or nothing for [`SILENCE`] since `last`: what to say, rather than
/// show stale values or dashes; `None` while the rig is heard.
pub fn silence(rig: &str, connect: &[String], start: Instant, last: Option<Instant>) -> Option<String> {
    let silent = last.map_or(start.elapsed(), |t| t.elapsed());
    if last.is_some() && silent < SILENCE {
        return None;
    }
    let what = if last.is_some() { "nothing more" } else { "no telemetry" };
    Some(format!(
        "{what} from teleop/{rig}/** for {:.0} s on {}: is the rig running, publishing (not --no-telemetry) and listening there?",
        silent.as_secs_f64(),
        connect.join(", ")
    ))
}

/// `x` in units of `scale` with `digits` decimals, `-` when not a number.
fn fixed(x: &Value, scale: f64, digits: usize) -> String {
    x.as_f64().map_or_else(|| "-".into(), |v| format!("{:.digits$}", v * scale))
}

/// The figures of the view, each `(label, value)`.
fn figures(l: &Latest) -> Vec<(&'static str, String)> {
    let (state, pose, wall, stats) = (l.get("state"), l.get("slave/pose"), l.get("wall"), l.get("stats"));
    let name = |v: &Value| v.as_str().unwrap_or("-").to_owned();
    let force = wall["F"].as_array().map_or("-".to_owned(), |f| {
        let n: f64 = f.iter().filter_map(Value::as_f64).map(|x| x * x).sum::<f64>().sqrt();
        format!("{n:.2} N")
    });
    let limits = &l.get("parameters")["slave_tau_limit"];
    let tau = l.get("slave/torque")["tau"].as_array().map_or("-".to_owned(), |t| {
        let pct = t.iter().enumerate().map(|(j, x)| match (x.as_f64(), limits[j].as_f64()) {
            (Some(x), Some(m)) if m > 0.0 => format!("{:.0}", 100.0 * x.abs() / m),
            (Some(x), _) => format!("{x:.2} N.m"),
            _ => "-".into(),
        });
        let unit = if limits.is_array() { " % of limit" } else { "" };
        format!("[{}]{unit}", pct.collect::<Vec<_>>().join(" "))
    });
    let fault = state["fault"]["detail"].as_str().unwrap_or("none").to_owned();
    vec![
        ("state", format!("{} (mode {})", name(&state["state"]), name(&state["mode"]))),
        ("fault", fault),
        ("err.pos", format!("{} mm", fixed(&pose["err_pos"], 1e3, 2))),
        ("err.rot", format!("{} deg", fixed(&pose["err_rot"], 180.0 / std::f64::consts::PI, 2))),
        (
            "wall",
            format!(
                "{force}, penetration {} mm{}",
                fixed(&wall["penetration"], 1e3, 2),
                if wall["contact"] == true { ", contact" } else { "" }
            ),
        ),
        ("slave tau", tau),
        (
            "latency",
            format!(
                "{} µs now, p99 {} max {} µs",
                fixed(&state["latency_us"], 1.0, 0),
                fixed(&stats["latency_us"]["p99"], 1.0, 0),
                fixed(&stats["latency_us"]["max"], 1.0, 0)
            ),
        ),
        (
            "loop",
            format!(
                "{} Hz, misses {}, ring drops {}",
                fixed(&stats["rate_hz"], 1.0, 0),
                stats["misses_total"].as_u64().map_or("-".into(), |n| n.to_string()),
                stats["ring"]["samples_dropped"].as_u64().map_or("-".into(), |n| n.to_string())
            ),
        ),
    ]
}

/// The rates of the keys over the last `dt` s (and the window restarted).
fn rates(keys: &mut BTreeMap<String, KeyStats>, dt: f64) -> String {
    keys.iter_mut()
        .map(|(k, st)| {
            let short = k.splitn(3, '/').nth(2).unwrap_or(k);
            let r = format!("{short} {:.0} Hz", st.window as f64 / dt);
            st.window = 0;
            r
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// One line: every figure, then the stream's gaps.
fn line(l: &Latest, summary: &WatchSummary, keys: &mut BTreeMap<String, KeyStats>, dt: f64) -> String {
    let body: Vec<String> = figures(l).into_iter().map(|(k, v)| format!("{k} {v}")).collect();
    let messages: u64 = keys.values().map(|k| k.window).sum();
    rates(keys, dt);
    format!("{} | {:.0} msg/s, gaps {}", body.join(" | "), messages as f64 / dt, summary.gaps)
}

/// The screen: a title, one figure a line, the stream, the faults seen.
fn view(
    l: &Latest,
    summary: &WatchSummary,
    keys: &mut BTreeMap<String, KeyStats>,
    dt: f64,
    faults: &[String],
) -> Vec<String> {
    let mut v = vec![format!("teleop-rt watch: rig `{}`", l.rig.as_deref().unwrap_or("?")), String::new()];
    v.extend(figures(l).into_iter().map(|(k, x)| format!("{k:>10}  {x}")));
    v.push(String::new());
    v.push(format!("{:>10}  {} (gaps {})", "keys", rates(keys, dt), summary.gaps));
    for f in faults.iter().rev().take(5) {
        v.push(format!("{:>10}  {f}", ""));
    }
    v
}
