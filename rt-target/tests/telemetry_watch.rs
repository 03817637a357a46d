//! `teleop-rt watch` against a running `teleop-rt` (a real zenoh session on loopback, piped:
//! one line per second) shows the operator's numbers; against nothing it says it hears nothing.
#![cfg(feature = "telemetry")]

use std::process::{Command, Stdio};

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0").unwrap().local_addr().unwrap().port()
}

fn watch(endpoint: &str, seconds: &str) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_teleop-rt"))
        .args(["watch", "--connect", endpoint, "--duration", seconds])
        .stdin(Stdio::null())
        .output()
        .expect("teleop-rt watch runs");
    (out.status.success(), String::from_utf8_lossy(&out.stdout).into_owned())
}

#[test]
fn watch_shows_the_values_of_a_running_rig() {
    let endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut rig = Command::new(env!("CARGO_BIN_EXE_teleop-rt"))
        .args(["--duration", "5", "--listen", &endpoint, "--quiet"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(300));
    let (ok, text) = watch(&endpoint, "4");
    rig.wait().unwrap();
    assert!(ok, "{text}");
    let lines: Vec<&str> = text.lines().filter(|l| l.starts_with("state ")).collect();
    assert!(lines.len() >= 2, "a line a second: {text}");
    let enabled = lines.iter().find(|l| l.starts_with("state enabled")).unwrap_or_else(|| panic!("{text}"));
    for part in ["err.pos ", " mm", "err.rot ", " deg", "wall ", "penetration ", "% of limit", "latency ", "loop "] {
        assert!(enabled.contains(part), "`{part}` missing: {enabled}");
    }
    assert!(!enabled.contains("err.pos - mm"), "a number, not a dash: {enabled}");
}

#[test]
fn watch_says_when_it_hears_no_rig() {
    let (ok, text) = watch(&format!("tcp/127.0.0.1:{}", free_port()), "2.5");
    assert!(!ok, "no messages: exit status 1");
    assert!(text.contains("no telemetry from teleop/*/** for"), "{text}");
    assert!(!text.lines().any(|l| l.starts_with("state ")), "no empty lines of values: {text}");
}
