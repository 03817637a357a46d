//! Runs one [`Case`] in a driver process of its own, so that a crash (a signal) or a hang (no
//! answer within the time limit) is a finding instead of the end of the test run.

use std::io::{Read, Write};
use std::os::unix::process::ExitStatusExt;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use crate::calls::Case;
use crate::driver::Verdict;

/// How a case ended, when it did not end with a verdict.
pub type Outcome = Result<Verdict, String>;

/// Runs `case` with the driver binary `exe` on the FMU unpacked in `dir`; kills it after
/// `timeout`. `call_limit` is passed on as the longest one call may take.
pub fn run_case(exe: &Path, dir: &Path, case: &Case, timeout: Duration, call_limit: Duration) -> Outcome {
    let input = serde_json::to_vec(case).map_err(|e| e.to_string())?;
    let mut child = Command::new(exe)
        .arg(dir)
        .arg(format!("{}", call_limit.as_secs_f64()))
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("{}: {e}", exe.display()))?;
    let mut stdin = child.stdin.take().expect("piped");
    let writer = std::thread::spawn(move || stdin.write_all(&input));
    let mut stdout = child.stdout.take().expect("piped");
    let mut stderr = child.stderr.take().expect("piped");
    let out = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = stdout.read_to_end(&mut s);
        s
    });
    let err = std::thread::spawn(move || {
        let mut s = Vec::new();
        let _ = stderr.read_to_end(&mut s);
        s
    });
    let start = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().map_err(|e| e.to_string())? {
            break Some(s);
        }
        if start.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(2));
    };
    let _ = writer.join();
    let stdout = out.join().unwrap_or_default();
    let stderr = String::from_utf8_lossy(&err.join().unwrap_or_default()).into_owned();
    let tail = |s: &str| s.lines().rev().take(8).collect::<Vec<_>>().into_iter().rev().collect::<Vec<_>>().join("\n");
    let Some(status) = status else {
        return Err(format!("hung: no answer within {:.0} s; stderr:\n{}", timeout.as_secs_f64(), tail(&stderr)));
    };
    if let Some(sig) = status.signal() {
        return Err(format!("crashed: signal {sig}; stderr:\n{}", tail(&stderr)));
    }
    if !status.success() {
        return Err(format!("driver failed ({status}); stderr:\n{}", tail(&stderr)));
    }
    let verdict: Verdict =
        serde_json::from_slice(&stdout).map_err(|e| format!("no verdict ({e}); stderr:\n{}", tail(&stderr)))?;
    // The layer catches panics, but one that happened means a value reached code that did not
    // expect it: a missing check, reported as such.
    if let Some(line) = stderr.lines().find(|l| l.contains("panicked at")) {
        return Err(format!("a panic inside the FMU (caught by the layer): {line}\n{}", tail(&stderr)));
    }
    Ok(verdict)
}
