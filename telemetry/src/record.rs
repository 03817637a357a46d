//! Recording telemetry to MCAP: one channel per key (`teleop/<rig>/<suffix>`, JSON encoding,
//! the key's JSON Schema), the Foxglove channels derived from the joint states and poses
//! ([`crate::foxglove`]), zstd-compressed chunks, and the summary and indexes at the end.
//!
//! A recorder killed (SIGKILL, power) leaves a file readable up to its last flushed chunk: the
//! chunk in progress is closed and flushed to the kernel every [`FLUSH_PERIOD`], so at most
//! that much is lost; only a finished file has the summary (readers stream the rest).
//!
//! ```
//! use teleop_telemetry::record::Recorder;
//! use teleop_telemetry::Key;
//! let path = std::env::temp_dir().join(format!("doc-{}.mcap", std::process::id()));
//! let mut r = Recorder::create(&path, "doc example", &[("rig", "sim".into())]).unwrap();
//! let v = serde_json::json!({ "seq": 0, "cycle": 0, "t": 0.0, "t_wall_ns": 1, "tau": vec![0.0; 6] });
//! r.write_payload("sim", Key::SlaveTorque, &v, 1).unwrap();
//! let summary = r.finish().unwrap();
//! assert_eq!(summary.messages, 1);
//! std::fs::remove_file(&path).unwrap();
//! ```

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;
use std::time::{Duration, Instant};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Compression, WriteOptions, Writer};
use serde_json::Value;

use crate::foxglove::{self, Frames};
use crate::{schema, Key};

/// How often the chunk in progress is closed and flushed: what a killed recorder can lose.
pub const FLUSH_PERIOD: Duration = Duration::from_millis(500);
/// Chunks close at this size, bytes before compression (about 0.1 s of a 1 kHz recording).
pub const CHUNK_BYTES: u64 = 1 << 20;

/// What a recording holds when it ends.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RecordSummary {
    /// Messages written, every channel.
    pub messages: u64,
    /// Channels.
    pub channels: usize,
}

struct Channel {
    id: u16,
    next_seq: u32,
}

/// An MCAP file being written.
pub struct Recorder {
    w: Writer<BufWriter<File>>,
    channels: HashMap<String, Channel>,
    frames: Frames,
    last_flush: Instant,
    messages: u64,
}

fn err(what: &str) -> impl Fn(mcap::McapError) -> String + '_ {
    move |e| format!("recording: {what}: {e}")
}

impl Recorder {
    /// Creates `path` (replacing it), written by `library` (the writer's name, e.g.
    /// `teleop-rt 0.1.0`), with `metadata` as the file's `teleop` metadata record.
    pub fn create(path: &Path, library: &str, metadata: &[(&str, String)]) -> Result<Recorder, String> {
        let file = File::create(path).map_err(|e| format!("recording {}: {e}", path.display()))?;
        let options = WriteOptions::new()
            .compression(Some(Compression::Zstd))
            .chunk_size(Some(CHUNK_BYTES))
            .profile("")
            .library(library);
        let mut w = options.create(BufWriter::new(file)).map_err(err("header"))?;
        let mut m: BTreeMap<String, String> = metadata.iter().map(|(k, v)| ((*k).to_owned(), v.clone())).collect();
        m.insert("schema_version".into(), schema::VERSION.into());
        w.write_metadata(&Metadata { name: "teleop".into(), metadata: m }).map_err(err("metadata"))?;
        Ok(Recorder { w, channels: HashMap::new(), frames: Frames::default(), last_flush: Instant::now(), messages: 0 })
    }

    /// Messages written so far.
    pub fn messages(&self) -> u64 {
        self.messages
    }

    fn channel(&mut self, topic: &str, schema_name: &str, schema: Option<&Value>) -> Result<&mut Channel, String> {
        if !self.channels.contains_key(topic) {
            let schema_id = match schema {
                Some(s) => {
                    self.w.add_schema(schema_name, "jsonschema", s.to_string().as_bytes()).map_err(err(topic))?
                }
                None => 0,
            };
            let id = self.w.add_channel(schema_id, topic, "json", &BTreeMap::new()).map_err(err(topic))?;
            self.channels.insert(topic.to_owned(), Channel { id, next_seq: 0 });
        }
        Ok(self.channels.get_mut(topic).expect("inserted above"))
    }

    /// Writes `data` (JSON) on `topic`, stamped `log_ns` (ns since the Unix epoch), on a channel
    /// with `schema` (none: a schemaless JSON channel, for keys this version does not know).
    pub fn write_json(
        &mut self,
        topic: &str,
        schema_name: &str,
        schema: Option<&Value>,
        data: &[u8],
        log_ns: u64,
    ) -> Result<(), String> {
        let c = self.channel(topic, schema_name, schema)?;
        let header = MessageHeader { channel_id: c.id, sequence: c.next_seq, log_time: log_ns, publish_time: log_ns };
        c.next_seq = c.next_seq.wrapping_add(1);
        self.w.write_to_known_channel(&header, data).map_err(err(topic))?;
        self.messages += 1;
        if self.last_flush.elapsed() >= FLUSH_PERIOD {
            self.flush()?;
        }
        Ok(())
    }

    /// Writes payload `v` of key `k` of rig `rig` on its channel, and the Foxglove message
    /// derived from it, if any, on its own.
    pub fn write_payload(&mut self, rig: &str, k: Key, v: &Value, log_ns: u64) -> Result<(), String> {
        let topic = crate::key(rig, k);
        if self.channels.contains_key(&topic) {
            self.write_json(&topic, "", None, v.to_string().as_bytes(), log_ns)?;
        } else {
            let s = schema::channel_schema(k);
            self.write_json(&topic, &schema::mcap_name(k), Some(&s), v.to_string().as_bytes(), log_ns)?;
        }
        if let Some(d) = self.frames.derive(rig, k, v, log_ns) {
            let s = (!self.channels.contains_key(&d.topic)).then(|| foxglove::schema(d.schema));
            self.write_json(&d.topic, d.schema, s.as_ref(), d.message.to_string().as_bytes(), log_ns)?;
        }
        Ok(())
    }

    /// Closes the chunk in progress and hands it to the kernel: readable after a kill.
    pub fn flush(&mut self) -> Result<(), String> {
        self.last_flush = Instant::now();
        self.w.flush().map_err(err("flush"))
    }

    /// Writes the summary and the indexes and closes the file.
    pub fn finish(self) -> Result<RecordSummary, String> {
        let Recorder { mut w, channels, messages, .. } = self;
        w.finish().map_err(err("summary"))?;
        w.into_inner().flush().map_err(|e| format!("recording: close: {e}"))?;
        Ok(RecordSummary { messages, channels: channels.len() })
    }
}

/// Calls `f(topic, log_time_ns, data)` for every message of the MCAP file at `path`, in file
/// order (a recording's order: cycle by cycle); `f`'s error stops the reading.
pub fn read_messages(path: &Path, mut f: impl FnMut(&str, u64, &[u8]) -> Result<(), String>) -> Result<(), String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    for m in mcap::MessageStream::new(&bytes).map_err(|e| format!("{}: {e}", path.display()))? {
        let m = m.map_err(|e| format!("{}: {e}", path.display()))?;
        f(&m.channel.topic, m.log_time, &m.data)?;
    }
    Ok(())
}
