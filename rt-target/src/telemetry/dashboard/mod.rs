//! `teleop-rt dashboard`: a web page of a rig's live telemetry, served by this process (never by
//! the rig: the dashboard is one more zenoh subscriber, as `watch` is). The page plots the slave
//! tool's position, the tracking errors, the wall's force and the slave's torques, shows the
//! state and the faults, and draws both arms from above and from the side, from their URDF
//! models and the joint angles in the telemetry (its own forward kinematics, so the drawing
//! checks the models against the poses the rig publishes).
//!
//! Twenty times a second the latest payload of every key (and the last faults) goes to each
//! browser as one JSON message over a WebSocket: a browser sees the rig's state at a rate it can
//! draw, however fast the rig publishes, and a slow one is skipped ahead, never queued.

mod server;

use std::collections::{BTreeMap, VecDeque};
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use serde_json::{json, Value};
use teleop_telemetry::Key;

use super::watch::{silence, Feed};
pub use server::Hub;

/// What to show, and where.
#[derive(Clone, Debug)]
pub struct DashboardOptions {
    /// Endpoints of the rig's zenoh peer.
    pub connect: Vec<String>,
    /// `<rig>` of the keys (`*` for every rig).
    pub rig: String,
    /// Where to serve the page (port 0: any free port, printed).
    pub http: SocketAddr,
    /// Stop after this long, s.
    pub duration_s: Option<f64>,
}

/// What the dashboard saw, for its caller.
#[derive(Clone, Copy, Debug, Default)]
pub struct DashboardSummary {
    /// Telemetry messages received.
    pub messages: u64,
    /// WebSocket clients served.
    pub clients: u64,
}

/// How often the browsers get the latest values.
const UPDATE: Duration = Duration::from_millis(50);

/// The faults each update carries (the newest last).
const FAULTS_KEPT: usize = 20;

/// The page, its script and style: embedded, so the dashboard needs nothing from the network.
const PAGE_HTML: &str = include_str!("page.html");
const PAGE_JS: &str = include_str!("page.js");
const PAGE_CSS: &str = include_str!("page.css");

/// The arms' URDF models, generated from the data files into docs/urdf/ (and checked there to be
/// current by `cargo xtask docs --check`).
const MASTER_URDF: &str = include_str!("../../../../docs/urdf/master_arm.urdf");
const SLAVE_URDF: &str = include_str!("../../../../docs/urdf/chula3.urdf");

/// What the page draws the arms from: both URDF models and the five-bar's offset of the slave,
/// which URDF cannot express (the slave's telemetry carries actuator angles, the model DH joints).
fn model() -> String {
    let five_bar = teleop_core::params::defaults::chula3().phi3_offset;
    json!({ "master": MASTER_URDF, "slave": SLAVE_URDF, "phi3_offset": five_bar }).to_string()
}

/// Serves the page on `opts.http` and feeds it until `stop` or the duration.
pub fn dashboard(opts: &DashboardOptions, stop: &AtomicBool) -> Result<DashboardSummary, String> {
    let feed = Feed::open(&opts.connect, &opts.rig)?;
    let hub = Arc::new(Hub::default());
    let assets = server::Assets { html: PAGE_HTML, js: PAGE_JS, css: PAGE_CSS, model: model() };
    let server = server::serve(opts.http, assets, Arc::clone(&hub))?;
    crate::outln!(
        "dashboard on http://{}/ showing teleop/{}/** from {}",
        server.addr,
        opts.rig,
        opts.connect.join(", ")
    );
    let start = Instant::now();
    let mut last_update = start;
    let mut last_message: Option<Instant> = None;
    let mut latest = Latest::default();
    let mut messages = 0;
    while !stop.load(Ordering::Relaxed) && opts.duration_s.is_none_or(|d| start.elapsed().as_secs_f64() < d) {
        if let Some((key, bytes)) = feed.next(Duration::from_millis(10)) {
            messages += 1;
            last_message = Some(Instant::now());
            latest.take(&key, &bytes);
        }
        if last_update.elapsed() >= UPDATE {
            let link = silence(&opts.rig, &opts.connect, start, last_message);
            hub.publish(latest.update(&opts.connect, link, messages).to_string());
            last_update = Instant::now();
        }
    }
    let clients = server.stop();
    Ok(DashboardSummary { messages, clients })
}

/// The latest payload of each key, and the last faults.
#[derive(Default)]
struct Latest {
    by_suffix: BTreeMap<&'static str, Value>,
    faults: VecDeque<Value>,
    rig: Option<String>,
}

impl Latest {
    /// Keeps the message of `key` (unknown keys and the schema are not shown).
    fn take(&mut self, key: &str, bytes: &[u8]) {
        let Some((rig, k)) = Key::parse(key) else { return };
        let Ok(v) = serde_json::from_slice::<Value>(bytes) else { return };
        self.rig = Some(rig.to_owned());
        match k {
            Key::Schema => {}
            Key::Fault => {
                if self.faults.len() == FAULTS_KEPT {
                    self.faults.pop_front();
                }
                self.faults.push_back(v);
            }
            k => {
                self.by_suffix.insert(k.suffix(), v);
            }
        }
    }

    /// The message to the browsers: the rig, whether it is heard (`silence`: what to say if not),
    /// the messages so far, the latest payloads by key suffix, the last faults.
    fn update(&self, connect: &[String], silence: Option<String>, messages: u64) -> Value {
        json!({
            "rig": self.rig,
            "connect": connect,
            "silence": silence,
            "messages": messages,
            "latest": self.by_suffix,
            "faults": self.faults,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_update_keeps_the_latest_payload_per_key_and_the_last_faults() {
        let mut l = Latest::default();
        l.take("teleop/sim/state", br#"{"state":"enabling"}"#);
        l.take("teleop/sim/state", br#"{"state":"enabled"}"#);
        l.take("teleop/sim/schema", br#"{"big":"document"}"#);
        l.take("teleop/sim/no_such_key", b"{}");
        for i in 0..FAULTS_KEPT + 3 {
            l.take("teleop/sim/fault", format!(r#"{{"seq":{i}}}"#).as_bytes());
        }
        let u = l.update(&["tcp/127.0.0.1:1".into()], None, 7);
        assert_eq!(u["rig"], "sim");
        assert_eq!(u["latest"]["state"]["state"], "enabled");
        assert_eq!(u["latest"].as_object().unwrap().len(), 1, "{u}");
        let faults = u["faults"].as_array().unwrap();
        assert_eq!(faults.len(), FAULTS_KEPT);
        assert_eq!(faults.last().unwrap()["seq"], FAULTS_KEPT + 2);
    }

    #[test]
    fn the_model_carries_both_urdf_models() {
        let m: Value = serde_json::from_str(&model()).unwrap();
        assert!(m["master"].as_str().unwrap().contains("<robot name=\"master_arm\""));
        assert!(m["slave"].as_str().unwrap().contains("<robot name=\"chula3\""));
        assert!(m["phi3_offset"].is_number());
    }
}
