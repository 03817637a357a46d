//! `teleop-rt record`: records any rig's telemetry from the network to MCAP, as `--record`
//! does on the rig itself (the same channels, schemas and Foxglove messages), but with what
//! zenoh delivers: the published (decimated) samples, each payload as it came (its `seq` the
//! rig's, so a gap in the file is a publication lost on the way).

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use serde_json::Value;
use teleop_telemetry::record::Recorder;
use teleop_telemetry::Key;

/// What to record.
#[derive(Clone, Debug)]
pub struct RecordOptions {
    /// Endpoints of the rig's zenoh peer.
    pub connect: Vec<String>,
    /// `<rig>` of the keys (`*` for every rig).
    pub rig: String,
    /// Stop after this long, s.
    pub duration_s: Option<f64>,
    /// The MCAP file.
    pub file: PathBuf,
}

/// What was recorded.
#[derive(Clone, Copy, Debug, Default)]
pub struct RecordSummary {
    /// Messages written (the Foxglove ones included).
    pub messages: u64,
    /// Channels.
    pub channels: usize,
    /// Sequence numbers missing, all keys.
    pub gaps: u64,
}

/// Records until `stop` or the duration; the file is finished (summary, index) either way.
pub fn record(opts: &RecordOptions, stop: &AtomicBool) -> Result<RecordSummary, String> {
    let feed = super::watch::Feed::open(&opts.connect, &opts.rig)?;
    let meta = [("source", "teleop-rt record".to_owned()), ("connect", opts.connect.join(","))];
    let mut rec = Recorder::create(&opts.file, concat!("teleop-rt ", env!("CARGO_PKG_VERSION")), &meta)?;
    crate::outln!("recording teleop/{}/** from {} to {}", opts.rig, opts.connect.join(", "), opts.file.display());
    let start = Instant::now();
    let mut last_seq: BTreeMap<String, u64> = BTreeMap::new();
    let mut gaps = 0;
    while !stop.load(Ordering::Relaxed) && opts.duration_s.is_none_or(|d| start.elapsed().as_secs_f64() < d) {
        let Some((key, bytes)) = feed.next(Duration::from_millis(100)) else { continue };
        let v: Value = serde_json::from_slice(&bytes).unwrap_or(Value::Null);
        let wall = v["t_wall_ns"].as_u64().unwrap_or_else(teleop_telemetry::wall_clock_ns);
        if let Some(seq) = v["seq"].as_u64() {
            if let Some(last) = last_seq.insert(key.clone(), seq) {
                gaps += seq.saturating_sub(last + 1);
            }
        }
        match Key::parse(&key) {
            // Every channel carries its own schema.
            Some((_, Key::Schema)) => {}
            Some((rig, k)) if v.is_object() => rec.write_payload(rig, k, &v, wall)?,
            // A key this version does not know, or not JSON: kept as it came.
            _ => rec.write_json(&key, "", None, &bytes, wall)?,
        }
    }
    let s = rec.finish()?;
    Ok(RecordSummary { messages: s.messages, channels: s.channels, gaps })
}
