//! Telemetry over zenoh, end to end: `teleop-rt --duration 5` (the default virtual rig) on a
//! free port of its own and a subscriber on loopback. Checks the rate of the `state` key
//! against the configured one (every decimated cycle published; the wall-clock rate within
//! what this shared VM's stalls explain; no silence), the sequence numbers (gaps counted and
//! small), and the payloads (fields present, numbers finite, the state reaching "enabled").
#![cfg(feature = "telemetry")]

use std::collections::BTreeMap;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use zenoh::Wait;

const DURATION_S: f64 = 5.0;

/// A TCP port free on loopback right now: bound at port 0 (the kernel picks an unused one),
/// then released for teleop-rt to listen on. Another process may take it in between: then
/// teleop-rt's zenoh session fails to open, and [`run_and_subscribe`] tries another port.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

/// What one run of the binary and the subscriber gave.
struct Received {
    stdout: String,
    by_key: BTreeMap<String, Vec<Value>>,
}

/// `teleop-rt --duration 5` listening on `endpoint` (with the shipped settings otherwise: the
/// virtual rig's own overrun limit rides out this shared VM's stalls), and a peer subscriber
/// connected to it; `None` when teleop-rt could not listen there.
fn run_and_subscribe(endpoint: &str) -> Option<Received> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_teleop-rt"))
        .args(["--duration", &DURATION_S.to_string(), "--listen", endpoint, "--quiet"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("teleop-rt starts");
    std::thread::sleep(Duration::from_millis(300));
    let mut c = zenoh::Config::default();
    c.insert_json5("mode", "\"peer\"").unwrap();
    c.insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]")).unwrap();
    c.insert_json5("scouting/multicast/enabled", "false").unwrap();
    let session = zenoh::open(c).wait().expect("zenoh session");
    let sub = session.declare_subscriber("teleop/sim/**").wait().unwrap();
    let start = Instant::now();
    let mut by_key: BTreeMap<String, Vec<Value>> = BTreeMap::new();
    while start.elapsed() < Duration::from_secs(12) {
        match sub.recv_timeout(Duration::from_millis(200)) {
            Ok(Some(s)) => {
                let text = s.payload().try_to_string().unwrap().into_owned();
                let v: Value = serde_json::from_str(&text).expect("JSON payload");
                by_key.entry(s.key_expr().as_str().to_string()).or_default().push(v);
            }
            _ if child.try_wait().unwrap().is_some() => break,
            _ => {}
        }
    }
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    if stdout.contains("zenoh session:") {
        // This run could not listen there: whatever came in was another process's.
        return None;
    }
    assert!(out.status.success(), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    Some(Received { stdout, by_key })
}

#[test]
fn a_default_run_publishes_its_state_at_the_configured_rate_with_few_gaps() {
    let cfg = rt_target::teleop::TeleopConfig::defaults();
    let Received { stdout, by_key } = (0..3)
        .find_map(|_| run_and_subscribe(&format!("tcp/127.0.0.1:{}", free_port())))
        .expect("teleop-rt could listen on one of three free ports");
    assert!(stdout.contains("TELEOP-RT-DONE state=disabled furthest=enabled faults=0"), "{stdout}");

    for k in rt_target::telemetry::SAMPLE_KEYS.iter().chain(&["stats"]) {
        assert!(by_key.contains_key(&format!("teleop/sim/{k}")), "no {k}: {:?}", by_key.keys());
    }
    let state = &by_key["teleop/sim/state"];
    let decimation = u64::from(cfg.telemetry.decimation);
    let want = 1000.0 / decimation as f64;
    let t: Vec<f64> = state.iter().map(|m| m["t"].as_f64().unwrap()).collect();
    let cycles: Vec<u64> = state.iter().map(|m| m["cycle"].as_u64().unwrap()).collect();
    // Every `decimation`-th cycle of the loop is published: the samples cover the cycles the
    // loop ran (this is what halves if telemetry drops every other sample).
    let expected = (cycles[cycles.len() - 1] - cycles[0]) / decimation + 1;
    assert!(
        state.len() as f64 >= 0.97 * expected as f64,
        "{} state samples for {expected} decimated cycles",
        state.len()
    );
    // In wall time the rate is the configured one less the cycles the host's stalls cost
    // (about 10 % on this VM under load): at least 60 % of it, never more than 110 %.
    let rate = (state.len() - 1) as f64 / (t[t.len() - 1] - t[0]);
    assert!(rate >= 0.6 * want && rate <= 1.1 * want, "state at {rate:.1} Hz, configured {want} Hz");
    // It never stopped: samples from the first second to the last, no silence over 1 s.
    assert!(t[0] < 1.0 && t[t.len() - 1] > DURATION_S - 1.0, "samples from {} s to {} s", t[0], t[t.len() - 1]);
    let silence = t.windows(2).map(|w| w[1] - w[0]).fold(0.0, f64::max);
    assert!(silence < 1.0, "no state sample for {silence} s");
    // Sequence continuity on every key (the schema key is the JSON Schema document itself).
    for (k, msgs) in by_key.iter().filter(|(k, _)| !k.ends_with("/schema")) {
        let seqs: Vec<u64> = msgs.iter().map(|m| m["seq"].as_u64().unwrap()).collect();
        let gaps: u64 = seqs.windows(2).map(|w| w[1] - w[0] - 1).sum();
        assert!(seqs.windows(2).all(|w| w[1] > w[0]), "{k}: sequence not increasing");
        assert!(gaps as f64 <= 0.01 * seqs.len() as f64, "{k}: {gaps} gaps in {}", seqs.len());
    }
    // Cycles step by the decimation (ring drops would show as larger steps).
    assert!(cycles.windows(2).all(|w| (w[1] - w[0]) % decimation == 0));
    // Content.
    let names: Vec<&str> = state.iter().map(|m| m["state"].as_str().unwrap()).collect();
    let enabled_at = names.iter().position(|&n| n == "enabled").expect("reaches enabled");
    assert!(names[..enabled_at].iter().all(|n| ["disabled", "enabling", "aligned"].contains(n)), "{names:?}");
    assert!(state.iter().any(|m| m["mode"] == "clutched"), "the script's clutch shows");
    let finite = |v: &Value| v.as_array().unwrap().iter().all(|x| x.as_f64().is_some_and(f64::is_finite));
    for m in &by_key["teleop/sim/master/joint_state"] {
        assert!(finite(&m["q"]) && finite(&m["qd"]) && m["q"].as_array().unwrap().len() == 6);
    }
    for m in &by_key["teleop/sim/slave/pose"] {
        assert!(finite(&m["x"]) && finite(&m["R"]) && finite(&m["x_des"]) && m["err_pos"].as_f64().is_some());
    }
    let xs: Vec<f64> = by_key["teleop/sim/master/pose"].iter().map(|m| m["x"][1].as_f64().unwrap()).collect();
    let span = xs.iter().cloned().fold(f64::MIN, f64::max) - xs.iter().cloned().fold(f64::MAX, f64::min);
    assert!(span > 0.01, "the stick moved {span} m sideways");
    let stats = by_key["teleop/sim/stats"].last().unwrap();
    assert!(stats["latency_us"]["p50"].as_f64().is_some() && stats["ring"]["samples_dropped"] == 0, "{stats}");
}

#[test]
fn the_shipped_site_config_is_a_valid_zenoh_client_config() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/data/zenoh-client.json5");
    let c = zenoh::Config::from_file(path).expect("valid zenoh JSON5");
    let text = format!("{c:?}");
    assert!(text.contains("192.0.2.10"), "the router endpoint is read");
}
