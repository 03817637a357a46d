//! `teleop-cosim` with its stdout closed (`teleop-cosim --help | head -1`): the text is lost,
//! no panic message, and the exit status is the command's own.

use std::process::{Command, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_teleop-cosim");

/// `/dev/full`: every write fails, as into a pipe whose reader left (EPIPE and ENOSPC take the
/// same path in the standard library's printing).
fn full() -> std::fs::File {
    std::fs::OpenOptions::new().write(true).open("/dev/full").expect("/dev/full")
}

#[test]
fn help_into_a_closed_stdout_is_quiet_and_succeeds() {
    let out = Command::new(BIN).arg("--help").stdout(full()).stderr(Stdio::piped()).output().unwrap();
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(out.stderr.is_empty(), "no panic message: {}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn help_and_version_of_every_command_into_a_closed_stdout_are_quiet() {
    for args in [&["run", "--help"][..], &["sweep", "--help"], &["help", "bench"], &["--version"]] {
        let out = Command::new(BIN).args(args).stdout(full()).stderr(Stdio::piped()).output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        assert!(out.stderr.is_empty(), "{args:?}: no panic message: {}", String::from_utf8_lossy(&out.stderr));
    }
}

#[test]
fn errors_into_a_closed_stderr_keep_their_exit_status() {
    let out = Command::new(BIN).arg("--bogus").stdout(full()).stderr(full()).status().unwrap();
    assert_eq!(out.code(), Some(2), "bad arguments, whatever happened to the message");
    for args in [&["run", "x.json", "--sigals", "a"][..], &["bench", "--runs", "x"], &[]] {
        let out = Command::new(BIN).args(args).stdout(full()).stderr(full()).status().unwrap();
        assert_eq!(out.code(), Some(2), "{args:?}");
    }
    let out = Command::new(BIN).args(["run", "/nonexistent.json"]).stdout(full()).stderr(full()).status().unwrap();
    assert_eq!(out.code(), Some(1));
}
