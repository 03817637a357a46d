//! `teleop-rt` as a process under abuse: stdin that is not UTF-8 or ends, stop signals, a
//! closed stdout, absurd settings, injections naming nothing, telemetry that cannot start.
//! Every run is bounded by `--duration` and by a kill after a deadline, so nothing hangs.

use std::io::{Read, Write};
use std::os::fd::{FromRawFd, OwnedFd};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_teleop-rt");

struct Run {
    status: Option<ExitStatus>,
    stdout: String,
    stderr: String,
    took: Duration,
}

fn spawn(args: &[&str]) -> Child {
    Command::new(BIN)
        .args(args)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("teleop-rt starts")
}

/// Waits for `child` at most `limit` (then kills it: `status` None), collecting its output.
fn finish(mut child: Child, started: Instant, limit: Duration) -> Run {
    let mut out = child.stdout.take().unwrap();
    let mut err = child.stderr.take().unwrap();
    let o = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = out.read_to_string(&mut s);
        s
    });
    let e = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = err.read_to_string(&mut s);
        s
    });
    let mut status = None;
    while started.elapsed() < limit {
        if let Some(s) = child.try_wait().unwrap() {
            status = Some(s);
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let took = started.elapsed();
    if status.is_none() {
        let _ = child.kill();
        let _ = child.wait();
    }
    Run { status, stdout: o.join().unwrap(), stderr: e.join().unwrap(), took }
}

fn run(args: &[&str], limit: Duration) -> Run {
    let started = Instant::now();
    finish(spawn(args), started, limit)
}

/// The tests wait for the loop by time (its log is read only at the end): the virtual rig is
/// aligned well within this (about 60 ms here).
const RIG_UP: Duration = Duration::from_millis(1500);

#[test]
fn a_line_that_is_not_utf8_is_reported_and_the_next_commands_still_count() {
    let started = Instant::now();
    let mut child = spawn(&["--no-script", "--no-telemetry", "--duration", "20"]);
    let mut stdin = child.stdin.take().unwrap();
    stdin.write_all(b"enable\n").unwrap();
    std::thread::sleep(RIG_UP);
    stdin.write_all(b"\xff\xfe deadman\n").unwrap();
    stdin.write_all(b"disable\n").unwrap();
    std::thread::sleep(Duration::from_millis(300));
    stdin.write_all(b"quit\n").unwrap();
    let r = finish(child, started, Duration::from_secs(25));
    assert!(r.status.is_some_and(|s| s.success()), "{:?} {}", r.status, r.stderr);
    assert!(r.took < Duration::from_secs(10), "quit after the bad line ended the run: {:?}", r.took);
    assert!(r.stderr.contains("not UTF-8"), "the bad line is reported: {}", r.stderr);
    // The disable after it took effect before the stop.
    let disabled = r.stderr.find("state aligned -> disabled").expect(&r.stderr);
    let stopping = r.stderr.find("stopping").expect(&r.stderr);
    assert!(disabled < stopping, "{}", r.stderr);
    assert!(r.stdout.contains("TELEOP-RT-DONE state=disabled furthest=aligned"), "{}", r.stdout);
}

#[test]
fn the_end_of_stdin_changes_no_switch() {
    let started = Instant::now();
    let mut child = spawn(&["--no-script", "--no-telemetry", "--duration", "3"]);
    let mut stdin = child.stdin.take().unwrap();
    stdin.write_all(b"enable\n").unwrap();
    drop(stdin);
    let r = finish(child, started, Duration::from_secs(15));
    assert!(r.status.is_some_and(|s| s.success()), "{:?} {}", r.status, r.stderr);
    // Aligned until the duration's stop: the end of input disabled nothing.
    let aligned = r.stderr.find("state enabling -> aligned").expect(&r.stderr);
    let stopping = r.stderr.find("stopping").expect(&r.stderr);
    assert!(aligned < stopping);
    assert!(!r.stderr[..stopping].contains("-> disabled"), "{}", r.stderr);
    assert!(r.took >= Duration::from_secs(3));
}

fn stops_safely_on(signal: libc::c_int) {
    let started = Instant::now();
    let child = spawn(&["--no-telemetry", "--duration", "30"]);
    std::thread::sleep(RIG_UP);
    // SAFETY: a plain kill(2) of our own child.
    unsafe { libc::kill(child.id() as libc::pid_t, signal) };
    let sent = started.elapsed();
    let r = finish(child, started, Duration::from_secs(20));
    assert_eq!(r.status.and_then(|s| s.code()), Some(0), "signal {signal}: {:?} {}", r.status, r.stderr);
    assert!(r.took - sent < Duration::from_secs(2), "signal {signal}: stopped {:?} after it", r.took - sent);
    assert!(r.stderr.contains("stopping: drives disabled"), "signal {signal}: {}", r.stderr);
    assert!(r.stdout.contains("TELEOP-RT-DONE state=disabled"), "signal {signal}: {}", r.stdout);
}

#[test]
fn sighup_and_sigquit_stop_safely_with_the_exit_report() {
    stops_safely_on(libc::SIGHUP);
    stops_safely_on(libc::SIGQUIT);
    stops_safely_on(libc::SIGTERM);
}

#[test]
fn sigpipe_does_not_kill_the_rig() {
    let started = Instant::now();
    let child = spawn(&["--no-telemetry", "--duration", "3"]);
    std::thread::sleep(Duration::from_millis(800));
    // SAFETY: as above.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGPIPE) };
    let r = finish(child, started, Duration::from_secs(15));
    assert_eq!(r.status.and_then(|s| s.code()), Some(0), "{:?} {}", r.status, r.stderr);
    assert!(r.stdout.contains("TELEOP-RT-DONE"), "{}", r.stdout);
}

/// A pipe whose reading end is already closed: every write to the other end fails (EPIPE).
fn closed_pipe() -> OwnedFd {
    let mut fds = [0; 2];
    // SAFETY: a valid array for pipe(2); both fds are ours, the reader closed at once.
    unsafe {
        assert_eq!(libc::pipe(fds.as_mut_ptr()), 0);
        libc::close(fds[0]);
        OwnedFd::from_raw_fd(fds[1])
    }
}

#[test]
fn a_closed_stdout_or_stderr_ends_the_output_quietly() {
    // `teleop-rt --help | head -1`: the reader gone before the first line.
    let s = Command::new(BIN).arg("--help").stdout(closed_pipe()).stderr(Stdio::piped()).output().unwrap();
    assert_eq!(s.status.code(), Some(0), "{}", String::from_utf8_lossy(&s.stderr));
    assert!(s.stderr.is_empty(), "no panic message: {}", String::from_utf8_lossy(&s.stderr));
    // A whole run with both closed: it runs, stops and reports its status as usual.
    let s = Command::new(BIN)
        .args(["--no-telemetry", "--duration", "1"])
        .stdin(Stdio::null())
        .stdout(closed_pipe())
        .stderr(closed_pipe())
        .status()
        .unwrap();
    assert_eq!(s.code(), Some(0));
}

#[test]
fn help_version_and_refusals_into_closed_streams_keep_their_status() {
    // `teleop-rt run --help | head -1` and the like: the text is lost, never a panic message.
    for args in [&["run", "--help"][..], &["soak", "--help"], &["help", "watch"], &["--version"]] {
        let s = Command::new(BIN).args(args).stdout(closed_pipe()).stderr(Stdio::piped()).output().unwrap();
        assert_eq!(s.status.code(), Some(0), "{args:?}: {}", String::from_utf8_lossy(&s.stderr));
        assert!(s.stderr.is_empty(), "{args:?}: no panic message: {}", String::from_utf8_lossy(&s.stderr));
    }
    // A refusal with both streams closed: still status 2, and nothing ran.
    for args in [&["--bogus"][..], &["--rate", "1e9"], &["watch", "--no-telemetry", "--duration", "0.5"]] {
        let s = Command::new(BIN).args(args).stdout(closed_pipe()).stderr(closed_pipe()).status().unwrap();
        assert_eq!(s.code(), Some(2), "{args:?}");
    }
}

fn settings_file(name: &str, path: &str, value: &str) -> std::path::PathBuf {
    let mut v: serde_json::Value = serde_json::from_str(rt_target::DEFAULT_TELEOP_JSON).unwrap();
    let mut at = &mut v;
    for k in path.split('.') {
        at = &mut at[k];
    }
    *at = serde_json::from_str(value).unwrap();
    let file = std::env::temp_dir().join(format!("teleop-rt-abuse-{}-{name}.json", std::process::id()));
    std::fs::write(&file, v.to_string()).unwrap();
    file
}

#[test]
fn absurd_rates_and_settings_are_refused_before_the_start() {
    let cases = [
        ("ring", "telemetry.ring_capacity", "18446744073709551615"),
        ("ring62", "telemetry.ring_capacity", "4611686018427387904"),
        ("hist", "loop.histogram_max_us", "2305843009213693952"),
        ("scale", "loop.time_scale", "1e300"),
        ("scale4", "loop.time_scale", "1e4"),
        ("shutdown", "states.shutdown_cycles", "4294967295"),
        ("align", "states.align_cycles", "0"),
    ];
    for (name, path, value) in cases {
        let file = settings_file(name, path, value);
        let r =
            run(&["--config", file.to_str().unwrap(), "--no-telemetry", "--duration", "2"], Duration::from_secs(20));
        let _ = std::fs::remove_file(&file);
        assert_eq!(r.status.and_then(|s| s.code()), Some(2), "{path} = {value}: {:?} {}", r.status, r.stderr);
        assert!(r.stderr.contains(path) && r.stderr.contains("allowed range"), "{path}: {}", r.stderr);
        assert!(!r.stderr.contains("panicked"), "{path}: {}", r.stderr);
    }
    let r = run(&["--rate", "0.001", "--no-telemetry", "--duration", "2"], Duration::from_secs(20));
    assert_eq!(r.status.and_then(|s| s.code()), Some(2), "{:?} {}", r.status, r.stderr);
    assert!(r.stderr.contains("--rate = 0.001 is outside the allowed range [10, 10000] Hz"), "{}", r.stderr);
}

#[test]
fn a_stop_is_seen_within_a_bounded_time_at_the_slowest_period() {
    // 100 x slow motion: a 0.1 s wall period, the longest allowed; the stop within 10 ms of the
    // signal plus the 5 shutdown cycles (0.5 s).
    let file = settings_file("slow", "loop.time_scale", "100");
    // The shipped rig's drives watch the master's heartbeat for 15 ms: refused at this period.
    let r = run(&["--config", file.to_str().unwrap(), "--no-telemetry", "--duration", "2"], Duration::from_secs(20));
    assert_eq!(r.status.and_then(|s| s.code()), Some(2), "{:?} {}", r.status, r.stderr);
    assert!(r.stderr.contains("master.heartbeat_timeout_ms 15"), "{}", r.stderr);
    // With a heartbeat for slow motion: 250 ms, watched for 500 ms.
    let mut bus: serde_json::Value = serde_json::from_str(rt_target::DEFAULT_BUS_JSON).unwrap();
    bus["master"]["heartbeat_ms"] = 250.into();
    bus["master"]["heartbeat_timeout_ms"] = 500.into();
    let bus_file = std::env::temp_dir().join(format!("teleop-rt-abuse-{}-slow-bus.json", std::process::id()));
    std::fs::write(&bus_file, bus.to_string()).unwrap();
    let started = Instant::now();
    let child = spawn(&[
        "--config",
        file.to_str().unwrap(),
        "--bus",
        bus_file.to_str().unwrap(),
        "--no-telemetry",
        "--duration",
        "60",
    ]);
    std::thread::sleep(Duration::from_millis(1000));
    // SAFETY: as above.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGINT) };
    let sent = started.elapsed();
    let r = finish(child, started, Duration::from_secs(20));
    let _ = std::fs::remove_file(&file);
    let _ = std::fs::remove_file(&bus_file);
    assert_eq!(r.status.and_then(|s| s.code()), Some(0), "{:?} {}", r.status, r.stderr);
    assert!(r.took - sent < Duration::from_millis(900), "stopped {:?} after the signal", r.took - sent);
}

#[test]
fn an_injection_naming_no_node_or_bus_is_refused() {
    for bad in ["silence:200@1", "restore:0@1", "bus-off:9@1", "corrupt:0x1c8@1"] {
        let r = run(&["--inject", bad, "--no-telemetry", "--duration", "2"], Duration::from_secs(20));
        assert_eq!(r.status.and_then(|s| s.code()), Some(2), "{bad}: {:?} {}", r.status, r.stdout);
        assert!(r.stderr.contains("no node") || r.stderr.contains("no bus"), "{bad}: {}", r.stderr);
    }
    // On stdin: refused with the reason, and the run goes on.
    let started = Instant::now();
    let mut child = spawn(&["--no-telemetry", "--duration", "2"]);
    child.stdin.take().unwrap().write_all(b"inject silence:200\n").unwrap();
    let r = finish(child, started, Duration::from_secs(20));
    assert_eq!(r.status.and_then(|s| s.code()), Some(0), "{}", r.stderr);
    assert!(r.stderr.contains("no node 200"), "{}", r.stderr);
    assert!(!r.stderr.contains("injected silence:200"), "{}", r.stderr);
}

#[test]
fn explicit_telemetry_that_cannot_start_is_a_refusal() {
    let taken = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    let endpoint = format!("tcp/127.0.0.1:{}", taken.local_addr().unwrap().port());
    let r = run(&["--listen", &endpoint, "--duration", "2"], Duration::from_secs(30));
    assert_eq!(r.status.and_then(|s| s.code()), Some(2), "{:?} {} {}", r.status, r.stdout, r.stderr);
    assert!(r.stderr.contains("refused: telemetry"), "{}", r.stderr);
    assert!(!r.stdout.contains("TELEOP-RT-DONE"), "no run: {}", r.stdout);
    let r = run(&["--zenoh-config", "/nonexistent/zenoh.json5", "--duration", "2"], Duration::from_secs(30));
    assert_eq!(r.status.and_then(|s| s.code()), Some(2), "{:?} {}", r.status, r.stderr);
    assert!(r.stderr.contains("refused: telemetry"), "{}", r.stderr);
}

#[test]
fn soak_short_run_reacts_within_its_bounds() {
    // The soak bench's own code path, 20 s: faults injected, each stopped within its bound.
    let r = run(&["soak", "--seconds", "20", "--seed", "11", "--quiet"], Duration::from_secs(60));
    assert_eq!(r.status.and_then(|s| s.code()), Some(0), "{:?}\n{}\n{}", r.status, r.stdout, r.stderr);
    assert!(r.stdout.contains("SOAK-OK"), "{}", r.stdout);
    let reactions = r.stdout.lines().find(|l| l.starts_with("SOAK reactions")).expect(&r.stdout);
    let n: u32 = reactions.split_whitespace().nth(2).unwrap().parse().unwrap();
    assert!(n >= 3, "at least three faults reacted to in 20 s: {reactions}");
    assert!(r.stdout.contains("SOAK rss_kb start="), "{}", r.stdout);
}
