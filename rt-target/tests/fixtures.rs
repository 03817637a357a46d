//! `teleop-rt` with virtual fixtures: a wall-set file in force from the start (`--walls`), swapped
//! on stdin while the rig runs (`walls FILE`, `walls none`), a bad file refused and reported with
//! the run going on, and a bad file at the start refused before any drive is enabled.

use std::io::{Read, Write};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_teleop-rt");

fn walls(name: &str) -> String {
    format!("{}/../teleop-core/data/walls/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn fixtures_from_the_start_are_swapped_on_stdin_and_a_bad_file_changes_nothing() {
    let started = Instant::now();
    let cylinder = walls("paper_cylinder.json");
    let mut child = Command::new(BIN)
        .args(["--no-script", "--no-telemetry", "--duration", "20", "--walls", &cylinder])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("teleop-rt starts");
    let mut stdin = child.stdin.take().unwrap();
    let circle = walls("paper_circle.json");
    stdin.write_all(b"enable\ndeadman on\n").unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    for line in [format!("walls {circle}"), "walls /no/such/fixtures.json".into(), "walls none".into(), "quit".into()] {
        stdin.write_all(format!("{line}\n").as_bytes()).unwrap();
        std::thread::sleep(Duration::from_millis(200));
    }
    let mut err = String::new();
    child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
    let status = child.wait().unwrap();
    assert!(status.success(), "{status:?} {err}");
    assert!(started.elapsed() < Duration::from_secs(15), "quit ended the run");
    let swapped = err.find("fixtures replaced: 1 in force").expect(&err);
    let refused = err.find("fixtures `/no/such/fixtures.json`").expect(&err);
    let cleared = err.find("fixtures replaced: 0 in force").expect(&err);
    assert!(swapped < refused && refused < cleared, "{err}");
    // The fixtures never left the rig's states: it was enabled until the quit.
    assert!(!err.contains("FAULT"), "{err}");
}

#[test]
fn a_bad_fixture_file_at_the_start_is_refused_before_the_rig_moves() {
    let bad = std::env::temp_dir().join(format!("teleop-rt-bad-walls-{}.json", std::process::id()));
    std::fs::write(&bad, r#"{"walls": [{"shape": "line", "center": [0.357, 0, 0.182], "radius": 0.03, "allowed": "outside", "k1": 1000, "k2": 1}]}"#).unwrap();
    let out = Command::new(BIN)
        .args(["--no-script", "--no-telemetry", "--duration", "5", "--walls", bad.to_str().unwrap()])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let _ = std::fs::remove_file(&bad);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{err}");
    assert!(err.contains("must be allowed inside"), "{err}");
    assert!(!String::from_utf8_lossy(&out.stdout).contains("state=enabled"), "{err}");
}
