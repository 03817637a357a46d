//! `teleop-rt`'s command line, on the built binary: refusals (status 2, naming the option and
//! the range), `--help` per subcommand, `--version`, and `run` as the default subcommand.

use std::process::{Command, Output, Stdio};

use rt_target::teleop::ranges::{Range, OVERRUN_LIMIT, RATE_HZ, RUN_TIME_S};

const BIN: &str = env!("CARGO_BIN_EXE_teleop-rt");

fn teleop_rt(args: &[&str]) -> Output {
    Command::new(BIN).args(args).stdin(Stdio::null()).output().expect("teleop-rt starts")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

/// Refused with status 2 and a message on stderr that contains every one of `names`.
fn refused(args: &[&str], names: &[&str]) {
    let o = teleop_rt(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}{}", stdout(&o));
    for n in names {
        assert!(e.contains(n), "{args:?}: `{n}` not named in: {e}");
    }
    assert!(!e.contains("panicked"), "{args:?}: {e}");
    assert!(!stdout(&o).contains("TELEOP-RT-DONE"), "{args:?}: nothing ran");
}

/// How a range reads in messages: `[min, max] unit`.
fn shown(r: Range) -> String {
    format!("[{}, {}] {}", r.min, r.max, r.unit)
}

#[test]
fn an_unknown_option_is_refused_naming_it() {
    refused(&["--bogus"], &["--bogus"]);
    refused(&["run", "--duartion", "1"], &["--duartion"]);
    refused(&["bench", "--bogus"], &["--bogus"]);
}

#[test]
fn an_option_the_subcommand_does_not_use_is_refused() {
    // Each was accepted and ignored: watch publishes nothing anyway, soak injects its own
    // faults, run writes no ready file, emulate logs no events.
    refused(&["watch", "--no-telemetry", "--duration", "0.5"], &["--no-telemetry"]);
    refused(&["soak", "--inject", "silence:12@1", "--seconds", "1"], &["--inject"]);
    refused(&["run", "--ready", "/tmp/x", "--duration", "0.5"], &["--ready"]);
    refused(&["emulate", "--bus", "data/bus-vcan.json", "--quiet"], &["--quiet"]);
    refused(&["--seed", "3", "--duration", "0.5"], &["--seed"]);
}

#[test]
fn bad_numbers_are_refused_naming_the_option_and_its_range() {
    refused(&["--rate", "abc"], &["--rate", "`abc` is not a number"]);
    refused(&["--rate", "1e9"], &["--rate = 1000000000.0", &shown(RATE_HZ)]);
    refused(&["run", "--rate", "5"], &["--rate = 5.0", &shown(RATE_HZ)]);
    refused(&["--duration", "-1"], &["--duration = -1.0", &shown(RUN_TIME_S)]);
    refused(&["--duration", "nan"], &["--duration = NaN", &shown(RUN_TIME_S)]);
    refused(&["--overrun-limit", "0"], &["--overrun-limit = 0", &shown(OVERRUN_LIMIT)]);
    refused(&["--overrun-limit", "-1"], &["--overrun-limit", "not a number"]);
    refused(&["bench", "--seconds", "1e8"], &["--seconds = 100000000.0", &shown(RUN_TIME_S)]);
    refused(&["soak", "--minutes", "1e6"], &["--minutes (as seconds) = 60000000.0", &shown(RUN_TIME_S)]);
    refused(&["watch", "--duration", "x"], &["--duration", "`x` is not a number"]);
    refused(&["dashboard", "--http", "localhost"], &["--http"]);
    refused(&["--rate"], &["--rate"]);
}

#[test]
fn injections_are_parsed_when_the_arguments_are() {
    refused(&["--inject", "bogus@1"], &["--inject", "unknown fault `bogus`"]);
    refused(&["--inject", "silence:12"], &["--inject", "FAULT@SECONDS"]);
    refused(&["--inject", "silence:12@1e9"], &["--inject", &shown(RUN_TIME_S)]);
    refused(&["soak", "--minutes", "1", "--seconds", "2"], &["--minutes", "--seconds"]);
    refused(&["emulate"], &["--bus"]);
}

#[test]
fn version_is_the_crate_version() {
    let o = teleop_rt(&["--version"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stdout(&o).trim(), format!("teleop-rt {}", env!("CARGO_PKG_VERSION")));
}

#[test]
fn every_subcommand_has_help_naming_its_options() {
    let run_options = [
        "--duration",
        "--bus",
        "--config",
        "--rate",
        "--inject",
        "--listen",
        "--connect",
        "--zenoh-config",
        "--rig",
        "--no-telemetry",
        "--no-script",
        "--quiet",
        "--overrun-limit",
    ];
    let cases: [(&[&str], &[&str]); 8] = [
        (&["--help"], &run_options),
        (&["run", "--help"], &run_options),
        (&["help", "run"], &run_options),
        (&["bench", "--help"], &["--seconds", "--duration", "--bus", "--inject", "--no-telemetry"]),
        (&["soak", "--help"], &["--minutes", "--seconds", "--seed", "--bus", "--config", "--quiet"]),
        (&["emulate", "--help"], &["--bus", "--config", "--duration", "--inject", "--ready"]),
        (&["watch", "--help"], &["--connect", "--rig", "--duration"]),
        (&["dashboard", "--help"], &["--connect", "--rig", "--http", "--duration", "[default: 127.0.0.1:8080]"]),
    ];
    for (args, options) in cases {
        let o = teleop_rt(args);
        let text = stdout(&o);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", stderr(&o));
        for opt in options {
            assert!(text.contains(opt), "{args:?}: {opt} missing from\n{text}");
        }
        assert!(text.contains("exit status:"), "{args:?}: {text}");
    }
    // What the hand-written usage said: the stdin commands, the signals, defaults.
    let top = stdout(&teleop_rt(&["--help"]));
    for s in ["deadman on|off", "quit", "SIGTERM", "SIGPIPE is ignored", "3 after a fault", "emulate", "watch", "soak"]
    {
        assert!(top.contains(s), "`{s}` missing from\n{top}");
    }
    let watch = stdout(&teleop_rt(&["watch", "--help"]));
    assert!(watch.contains("[default: tcp/127.0.0.1:7447]"), "{watch}");
    let soak = stdout(&teleop_rt(&["soak", "--help"]));
    assert!(soak.contains("[default: 60]") && soak.contains("[default: 1]"), "{soak}");
}

#[test]
fn run_is_the_default_subcommand() {
    let plain = teleop_rt(&["--no-telemetry", "--quiet", "--duration", "0.3"]);
    let named = teleop_rt(&["run", "--no-telemetry", "--quiet", "--duration", "0.3"]);
    for o in [&plain, &named] {
        assert_eq!(o.status.code(), Some(0), "{}", stderr(o));
        assert!(stdout(o).contains("TELEOP-RT-DONE state=disabled"), "{}", stdout(o));
    }
    // Options of run before a subcommand are no mix of both.
    refused(&["--duration", "1", "watch"], &["watch", "--duration"]);
}
