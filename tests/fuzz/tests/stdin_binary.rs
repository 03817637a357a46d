//! `teleop-rt` itself fed random stdin: valid commands mixed with lines that are not UTF-8,
//! NUL bytes, control characters, very long lines. Whatever came before, the `quit` at the end
//! must end the run promptly with its exit report: a bad line is reported and skipped, never
//! the end of command input.
//!
//! Runs the binary the workspace's tests build (`target/release/teleop-rt`).

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use proptest::collection::vec;
use proptest::prelude::*;

use fuzz_tests::run;

const REGRESSIONS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/corpus/regressions/stdin_binary.txt");
/// From `quit` to the exit report: the loop's shutdown sequence plus process teardown.
const QUIT_WITHIN: Duration = Duration::from_secs(5);

fn teleop_rt() -> PathBuf {
    let exe = fuzz_tests::fmu::workspace_root().join("target/release/teleop-rt");
    assert!(exe.is_file(), "{} is missing: cargo build --release -p rt-target", exe.display());
    exe
}

fn line() -> impl Strategy<Value = Vec<u8>> {
    let command = prop_oneof![
        Just("enable"),
        Just("disable"),
        Just("deadman on"),
        Just("deadman off"),
        Just("clutch on"),
        Just("clutch off"),
        Just("reset"),
        Just("gain 1.5"),
        Just("gain nan"),
        Just("inject corrupt:0x18B,2"),
        Just("bogus"),
        Just(""),
    ]
    .prop_map(|s| s.as_bytes().to_vec());
    prop_oneof![
        4 => command,
        2 => vec(any::<u8>().prop_filter("a line", |b| *b != b'\n'), 0..40),
        1 => Just(vec![0xFF, 0xFE, b'q', b'u', b'i', b't']),
        1 => Just(vec![0xC3, 0x28, b' ', 0x00, 0x1B, b'[', b'2', b'J']),
        1 => (1usize..200_000).prop_map(|n| vec![b'a'; n]),
    ]
}

#[test]
fn quit_ends_the_run_whatever_came_before() {
    let exe = teleop_rt();
    run("stdin_binary teleop-rt", 20.0, REGRESSIONS, vec(line(), 0..12), |lines| {
        let mut child = Command::new(&exe)
            .args(["--no-script", "--no-telemetry", "--quiet", "--duration", "30"])
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .map_err(|e| e.to_string())?;
        let mut stdin = child.stdin.take().expect("piped");
        let mut input = Vec::new();
        for l in &lines {
            input.extend_from_slice(l);
            input.push(b'\n');
        }
        input.extend_from_slice(b"disable\nquit\n");
        stdin.write_all(&input).map_err(|e| e.to_string())?;
        let sent = Instant::now();
        // stdin stays open: the end of input must not be what stops the run.
        let out = loop {
            if let Some(status) = child.try_wait().map_err(|e| e.to_string())? {
                break status;
            }
            if sent.elapsed() > QUIT_WITHIN {
                let _ = child.kill();
                let _ = child.wait();
                return Err(format!("`quit` ignored: still running {} s later", QUIT_WITHIN.as_secs()));
            }
            std::thread::sleep(Duration::from_millis(10));
        };
        drop(stdin);
        let mut stdout = String::new();
        std::io::Read::read_to_string(&mut child.stdout.take().expect("piped"), &mut stdout)
            .map_err(|e| e.to_string())?;
        if !out.success() || !stdout.lines().any(|l| l.starts_with("TELEOP-RT-DONE")) {
            return Err(format!("exit {out}, no exit report; stdout:\n{stdout}"));
        }
        Ok(())
    });
}
