//! The telemetry thread: drains the loop's rings, logs events to stderr, aggregates timing,
//! publishes JSON on zenoh (when built with the `telemetry` feature and asked to) and records
//! to MCAP (when asked to). It never touches the loop: a slow network or disk only fills the
//! zenoh queues, which drop (`CongestionControl::Drop`), or the rings, which drop and count.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

use serde_json::{json, Value};
use teleop_telemetry::record::Recorder;
use teleop_telemetry::{schema, Key};

use super::json;
use super::sample::{Event, EventKind, Sample, TimingSample};
use super::{SAMPLE, SAMPLE_KEYS};
use crate::rt::{ring, Consumer, Histogram};
use crate::teleop::{Command, Outlets};

/// The telemetry thread's ends of the rings.
pub struct Rings {
    /// Samples from the loop.
    pub samples: Consumer<Sample>,
    /// Events from the loop.
    pub events: Consumer<Event>,
    /// Per-cycle timing from the loop.
    pub timing: Consumer<TimingSample>,
}

/// Both ends of every ring: the loop's ([`Outlets`], with a command ring whose producer is
/// returned third) and the telemetry thread's ([`Rings`]).
pub fn rings(sample_capacity: usize) -> (Outlets, Rings, crate::rt::Producer<Command>) {
    let (sp, sc) = ring(sample_capacity);
    let (ep, ec) = ring(256);
    // A few seconds of cycles: the thread drains every few ms.
    let (tp, tc) = ring(8192);
    let (cp, cc) = ring(64);
    (
        Outlets { samples: Some(sp), events: Some(ep), timing: Some(tp), commands: Some(cc), ..Outlets::default() },
        Rings { samples: sc, events: ec, timing: tc },
        cp,
    )
}

/// Where and how to publish.
#[derive(Clone, Debug)]
pub struct Sinks {
    /// `<rig>` of the keys.
    pub rig: String,
    /// Publish on zenoh (false: drain, log, count only).
    pub publish: bool,
    /// Listen endpoints of the zenoh peer.
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// Multicast scouting on.
    pub multicast_scouting: bool,
    /// A JSON5 zenoh config file (replaces the three above).
    pub zenoh_config: Option<String>,
    /// Period of the `stats` key, s.
    pub stats_period_s: f64,
    /// Log events to stderr.
    pub log_events: bool,
    /// Publishing was asked for explicitly: when zenoh cannot start, the thread ends at once
    /// (with the reason in its report) instead of running on without it.
    pub required: bool,
    /// Publish every this many cycles' sample on zenoh (the ring carries every cycle's when
    /// recording).
    pub zenoh_decimation: u64,
    /// Record every sample the ring carries, the faults, the timing and the parameters to
    /// this MCAP file (it cannot be created: the thread ends at once, as above).
    pub record: Option<std::path::PathBuf>,
    /// The `parameters` payload (its `seq` is the thread's): recorded first, and published
    /// with the schema every stats period.
    pub parameters: Value,
    /// Where to hand a clone of the zenoh session once it is open (the network commands'
    /// queryable lives on it: one session, one listener, one access control).
    pub share_session: Option<SessionShare>,
}

/// The sending end that takes the zenoh session.
#[cfg(feature = "telemetry")]
pub type SessionShare = std::sync::mpsc::Sender<zenoh::Session>;
/// Without zenoh there is no session to share.
#[cfg(not(feature = "telemetry"))]
pub type SessionShare = std::sync::mpsc::Sender<()>;

/// The zenoh configuration the telemetry thread opens its session with.
#[cfg(feature = "telemetry")]
pub fn zenoh_config(s: &Sinks) -> Result<zenoh::Config, String> {
    zenoh_sink::config(s)
}

/// What the thread did, returned when it ends.
#[derive(Clone, Debug, Default)]
pub struct PublisherReport {
    /// Samples taken from the ring.
    pub samples: u64,
    /// zenoh publications made.
    pub published: u64,
    /// Publications refused by zenoh.
    pub publish_errors: u64,
    /// Samples the ring dropped (full).
    pub samples_dropped: u64,
    /// Timing records the ring dropped.
    pub timing_dropped: u64,
    /// Events the ring dropped.
    pub events_dropped: u64,
    /// Every event, in order.
    pub events: Vec<Event>,
    /// Why zenoh could not be used, if it could not.
    pub zenoh_error: Option<String>,
    /// Messages written to the recording.
    pub recorded: u64,
    /// Why the recording stopped or could not start, if it did.
    pub record_error: Option<String>,
}

/// A place to put payloads: zenoh, or nowhere.
trait Sink {
    /// Publishes `payload` on key number `key` (0..8 the sample keys, 8 stats, 9 fault).
    fn put(&mut self, key: usize, payload: String) -> bool;
}

struct Nowhere;

impl Sink for Nowhere {
    fn put(&mut self, _key: usize, _payload: String) -> bool {
        true
    }
}

/// The keys in publisher order: the samples', then [`OTHER`].
const OTHER: [Key; 4] = [Key::Stats, Key::Fault, Key::Parameters, Key::Schema];
/// Sink key of the timing statistics (after the sample keys).
const STATS: usize = SAMPLE_KEYS.len();
/// Sink key of faults.
const FAULT: usize = STATS + 1;
/// Sink key of the parameters.
const PARAMETERS: usize = STATS + 2;
/// Sink key of the schema.
const SCHEMA: usize = STATS + 3;

/// The key suffixes in publisher order.
fn suffixes() -> Vec<&'static str> {
    SAMPLE.iter().chain(&OTHER).map(|k| k.suffix()).collect()
}

/// The recording, while it lasts: a write that fails ends it (reason in the report), not the
/// run.
struct Recording {
    rig: String,
    file: Option<Recorder>,
    seq: [u64; SAMPLE_KEYS.len() + OTHER.len()],
}

impl Recording {
    fn write(&mut self, report: &mut PublisherReport, k: usize, key: Key, mut v: Value, wall_ns: u64) {
        let Some(f) = &mut self.file else { return };
        v["seq"] = json!(self.seq[k]);
        self.seq[k] += 1;
        match f.write_payload(&self.rig, key, &v, wall_ns) {
            Ok(()) => report.recorded = f.messages(),
            Err(e) => {
                crate::errln!("teleop-rt: {e}: recording stopped");
                report.record_error = Some(e);
                self.file = None;
            }
        }
    }

    fn finish(&mut self, report: &mut PublisherReport) {
        if let Some(f) = self.file.take() {
            if let Err(e) = f.finish() {
                report.record_error = Some(e);
            }
        }
    }
}

#[cfg(feature = "telemetry")]
mod zenoh_sink {
    use zenoh::bytes::Encoding;
    use zenoh::qos::CongestionControl;
    use zenoh::Wait;

    use super::{Sink, Sinks};

    /// The zenoh configuration of `s`.
    pub fn config(s: &Sinks) -> Result<zenoh::Config, String> {
        if let Some(path) = &s.zenoh_config {
            return zenoh::Config::from_file(path).map_err(|e| format!("zenoh config {path}: {e}"));
        }
        let mut c = zenoh::Config::default();
        let list = |v: &Vec<String>| serde_json::to_string(v).expect("strings serialise");
        let set = |c: &mut zenoh::Config, k: &str, v: &str| c.insert_json5(k, v).map_err(|e| format!("zenoh {k}: {e}"));
        set(&mut c, "mode", "\"peer\"")?;
        set(&mut c, "listen/endpoints", &list(&s.listen))?;
        set(&mut c, "connect/endpoints", &list(&s.connect))?;
        set(&mut c, "scouting/multicast/enabled", if s.multicast_scouting { "true" } else { "false" })?;
        Ok(c)
    }

    pub struct Zenoh {
        // Kept open for the publishers' lifetime.
        _session: zenoh::Session,
        publishers: Vec<zenoh::pubsub::Publisher<'static>>,
    }

    impl Zenoh {
        pub fn open(s: &Sinks, suffixes: &[&str]) -> Result<Zenoh, String> {
            let session = zenoh::open(config(s)?).wait().map_err(|e| format!("zenoh session: {e}"))?;
            if let Some(share) = &s.share_session {
                // The receiver gone (no network commands) loses nothing.
                let _ = share.send(session.clone());
            }
            let mut publishers = Vec::new();
            for k in suffixes {
                let key = crate::telemetry::key(&s.rig, k);
                let p = session
                    .declare_publisher(key.clone())
                    .congestion_control(CongestionControl::Drop)
                    .encoding(Encoding::APPLICATION_JSON)
                    .wait()
                    .map_err(|e| format!("zenoh publisher {key}: {e}"))?;
                publishers.push(p);
            }
            Ok(Zenoh { _session: session, publishers })
        }
    }

    impl Sink for Zenoh {
        fn put(&mut self, key: usize, payload: String) -> bool {
            self.publishers[key].put(payload).wait().is_ok()
        }
    }
}

/// Timing over one stats window.
struct Window {
    latency: Histogram,
    period: Histogram,
    work: Histogram,
    misses: u64,
    misses_total: u64,
}

impl Window {
    fn json(
        &mut self,
        seq: u64,
        t: f64,
        window_s: f64,
        report: &PublisherReport,
        last_cycle: u64,
    ) -> serde_json::Value {
        let h = |h: &Histogram| {
            json!({ "p50": h.quantile_us(0.5), "p99": h.quantile_us(0.99), "p999": h.quantile_us(0.999),
                    "max": h.max_ns() as f64 * 1e-3, "mean": h.mean_ns() * 1e-3 })
        };
        let v = json!({
            "seq": seq, "cycle": last_cycle, "t": t, "t_wall_ns": teleop_telemetry::wall_clock_ns(), "window_s": window_s,
            "cycles": self.work.count(),
            "rate_hz": self.work.count() as f64 / window_s,
            "latency_us": h(&self.latency), "period_us": h(&self.period), "work_us": h(&self.work),
            "misses": self.misses, "misses_total": self.misses_total,
            "ring": { "samples_dropped": report.samples_dropped, "timing_dropped": report.timing_dropped,
                      "events_dropped": report.events_dropped },
            "published": report.published,
            "recorded": report.recorded,
        });
        self.latency.clear();
        self.period.clear();
        self.work.clear();
        self.misses = 0;
        v
    }
}

/// Starts the telemetry thread; it runs until `stop` is set and the rings are empty. `ready`
/// is set once zenoh is open (or has failed) and the recording created, so the loop can start
/// after the start-up work is done; when zenoh fails and [`Sinks::required`], or the recording
/// cannot be created, the thread ends without setting it.
pub fn spawn(
    sinks: Sinks,
    mut rings: Rings,
    stop: Arc<AtomicBool>,
    ready: Arc<AtomicBool>,
) -> std::io::Result<JoinHandle<PublisherReport>> {
    std::thread::Builder::new().name("telemetry".into()).spawn(move || {
        let mut report = PublisherReport::default();
        let keys = suffixes();
        let mut sink: Box<dyn Sink> = Box::new(Nowhere);
        if sinks.publish {
            #[cfg(feature = "telemetry")]
            match zenoh_sink::Zenoh::open(&sinks, &keys) {
                Ok(z) => sink = Box::new(z),
                Err(e) => report.zenoh_error = Some(e),
            }
            #[cfg(not(feature = "telemetry"))]
            {
                report.zenoh_error = Some("built without the `telemetry` feature: publishing nothing".into());
            }
            if let Some(e) = &report.zenoh_error {
                if sinks.required {
                    return report;
                }
                crate::errln!("teleop-rt: telemetry: {e}; running without it");
            }
        }
        let mut recording = Recording { rig: sinks.rig.clone(), file: None, seq: [0; SAMPLE_KEYS.len() + OTHER.len()] };
        if let Some(path) = &sinks.record {
            let meta = [("rig", sinks.rig.clone()), ("source", "teleop-rt".to_owned())];
            match Recorder::create(path, concat!("teleop-rt ", env!("CARGO_PKG_VERSION")), &meta) {
                Ok(r) => recording.file = Some(r),
                Err(e) => {
                    report.record_error = Some(e);
                    return report;
                }
            }
        }
        let stamp = |v: &Value| v["t_wall_ns"].as_u64().unwrap_or_else(teleop_telemetry::wall_clock_ns);
        recording.write(&mut report, PARAMETERS, Key::Parameters, sinks.parameters.clone(), stamp(&sinks.parameters));
        ready.store(true, Ordering::Release);
        let mut seq = [0u64; SCHEMA + 1];
        let mut window = Window {
            latency: Histogram::new(5000),
            period: Histogram::new(5000),
            work: Histogram::new(5000),
            misses: 0,
            misses_total: 0,
        };
        let started = std::time::Instant::now();
        let mut last_stats = started;
        let (mut last_cycle, mut last_t) = (0u64, 0.0f64);
        // Without zenoh nothing is published (a recording alone still drains every sample).
        let publishing = sinks.publish && report.zenoh_error.is_none();
        let put = move |sink: &mut Box<dyn Sink>, report: &mut PublisherReport, key: usize, payload: String| {
            if !publishing {
                return;
            }
            if sink.put(key, payload) {
                report.published += 1;
            } else {
                report.publish_errors += 1;
            }
        };
        // What a subscriber that joins later needs to read the rest: sent every stats period.
        let schema_text = schema::document().to_string();
        let announce = |sink: &mut Box<dyn Sink>, report: &mut PublisherReport, seq: &mut [u64; SCHEMA + 1]| {
            let mut p = sinks.parameters.clone();
            p["seq"] = json!(seq[PARAMETERS]);
            seq[PARAMETERS] += 1;
            put(sink, report, PARAMETERS, p.to_string());
            put(sink, report, SCHEMA, schema_text.clone());
            seq[SCHEMA] += 1;
        };
        announce(&mut sink, &mut report, &mut seq);
        let decimation = sinks.zenoh_decimation.max(1);
        loop {
            let stopping = stop.load(Ordering::Acquire);
            while let Some(t) = rings.timing.pop() {
                window.latency.record(u64::from(t.latency_ns));
                if t.period_ns > 0 {
                    window.period.record(u64::from(t.period_ns));
                }
                window.work.record(u64::from(t.work_ns));
                if t.missed {
                    window.misses += 1;
                    window.misses_total += 1;
                }
            }
            while let Some(e) = rings.events.pop() {
                if sinks.log_events {
                    crate::errln!("teleop-rt: {}", json::event_line(&e));
                }
                if matches!(e.kind, EventKind::Fault(_)) {
                    let v = json::event(&e, seq[FAULT]);
                    put(&mut sink, &mut report, FAULT, v.to_string());
                    seq[FAULT] += 1;
                    recording.write(&mut report, FAULT, Key::Fault, v, e.wall_ns);
                }
                report.events.push(e);
            }
            while let Some(s) = rings.samples.pop() {
                report.samples += 1;
                (last_cycle, last_t) = (s.cycle, s.t_ns as f64 * 1e-9);
                let published = s.cycle.is_multiple_of(decimation);
                for (k, &key) in SAMPLE.iter().enumerate() {
                    if !published && recording.file.is_none() {
                        break;
                    }
                    let v = json::sample_payload(key, &s, seq[k]);
                    if published {
                        put(&mut sink, &mut report, k, v.to_string());
                        seq[k] += 1;
                    }
                    recording.write(&mut report, k, key, v, s.wall_ns);
                }
            }
            report.samples_dropped = rings.samples.dropped();
            report.timing_dropped = rings.timing.dropped();
            report.events_dropped = rings.events.dropped();
            let window_s = last_stats.elapsed().as_secs_f64();
            if window_s >= sinks.stats_period_s || (stopping && window.work.count() > 0) {
                let v = window.json(seq[STATS], last_t, window_s, &report, last_cycle);
                put(&mut sink, &mut report, STATS, v.to_string());
                seq[STATS] += 1;
                let wall = stamp(&v);
                recording.write(&mut report, STATS, Key::Stats, v, wall);
                announce(&mut sink, &mut report, &mut seq);
                last_stats = std::time::Instant::now();
            }
            if stopping {
                break;
            }
            std::thread::sleep(Duration::from_millis(2));
        }
        recording.finish(&mut report);
        report
    })
}
