//! `teleop-rt check` on the built binary, on this machine: each finding against what the test
//! reads of the system itself (so the test holds on a rig and on a machine without CAN), the
//! exit status (0 all ok, 1 something to fix, 2 refused).

use std::path::Path;
use std::process::{Command, Output, Stdio};

const BIN: &str = env!("CARGO_BIN_EXE_teleop-rt");

fn check(args: &[&str]) -> Output {
    Command::new(BIN).arg("check").args(args).stdin(Stdio::null()).output().expect("teleop-rt starts")
}

fn text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn data(file: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data").join(file).display().to_string()
}

/// The line of the finding that starts with `what` (after its tag), and its tag.
fn finding(out: &str, what: &str) -> (String, String) {
    out.lines()
        .find_map(|l| {
            let (tag, rest) = l.split_at(l.len().min(6));
            rest.starts_with(what).then(|| (tag.trim().to_owned(), rest.to_owned()))
        })
        .unwrap_or_else(|| panic!("no finding `{what}` in:\n{out}"))
}

#[test]
fn missing_can_interfaces_are_named_with_what_to_do() {
    // bus-vcan.json puts the rig on vcan0 and vcan1.
    let o = check(&["--bus", &data("bus-vcan.json")]);
    let out = text(&o);
    for dev in ["vcan0", "vcan1"] {
        if Path::new("/sys/class/net").join(dev).exists() {
            eprintln!("{dev} exists on this machine: its finding is not the missing interface's");
            continue;
        }
        let line = out.lines().find(|l| l.contains(&format!("no network interface `{dev}`"))).unwrap_or_else(|| {
            panic!("{dev} is missing here and the check does not say so:\n{out}");
        });
        assert!(line.starts_with("FIX "), "{line}");
    }
    assert!(out.contains("fix: plug in the adapter"), "{out}");
    let summary = out.lines().last().unwrap();
    assert!(summary.starts_with("TELEOP-RT-CHECK ok="), "{summary}");
    let fixes: usize = summary.rsplit("fix=").next().unwrap().parse().unwrap();
    assert_eq!(fixes, out.lines().filter(|l| l.starts_with("FIX ")).count());
    assert_eq!(o.status.code(), Some(if fixes == 0 { 0 } else { 1 }), "{out}");
}

#[test]
fn the_virtual_rigs_description_has_no_can_to_check_and_the_system_is_read_as_it_is() {
    let o = check(&[]);
    let out = text(&o);
    let (tag, line) = finding(&out, "CAN: the bus description");
    assert_eq!(tag, "note", "{line}");
    assert!(line.contains("every bus is `inproc`"), "{line}");
    // The kernel's preemption model, as uname -v and /sys/kernel/realtime give it.
    let version = String::from_utf8(Command::new("uname").arg("-v").output().unwrap().stdout).unwrap();
    let rt = std::fs::read_to_string("/sys/kernel/realtime").is_ok_and(|s| s.trim() == "1");
    let (tag, line) = finding(&out, "kernel: ");
    assert_eq!(tag == "ok", rt || version.contains("PREEMPT_RT"), "{line} (uname -v: {version})");
    assert!(line.contains(version.trim()), "{line} names `{}`", version.trim());
    // CPU isolation of the shipped settings' CPU 1.
    let isolated = std::fs::read_to_string("/sys/devices/system/cpu/isolated").unwrap_or_default();
    let (tag, line) = finding(&out, "CPU isolation: ");
    if isolated.trim().is_empty() {
        assert_eq!(tag, "FIX", "{line}");
        assert!(out.contains("isolcpus=1"), "{out}");
    }
    // The limits: as root (CI, this machine) the capabilities grant both.
    let root = unsafe { libc::geteuid() } == 0;
    for what in ["real-time priority: ", "memory lock: "] {
        let (tag, line) = finding(&out, what);
        if root {
            assert_eq!(tag, "ok", "{line}");
        }
        assert!(tag == "ok" || out.contains("/etc/security/limits.d/"), "{line}");
    }
    let fixes = out.lines().filter(|l| l.starts_with("FIX ")).count();
    assert_eq!(o.status.code(), Some(if fixes == 0 { 0 } else { 1 }), "{out}");
}

#[test]
fn a_bad_description_or_option_is_refused_with_status_2() {
    for args in [&["--bus", "/nonexistent/bus.json"][..], &["--bogus"][..], &["--bus", &data("bus-overload.json")][..]]
    {
        let o = check(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}{}", text(&o), String::from_utf8_lossy(&o.stderr));
        assert!(!text(&o).contains("TELEOP-RT-CHECK"), "{args:?}: nothing checked");
    }
}
