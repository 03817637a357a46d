//! `teleop-cosim`'s command line, on the built binary: bad arguments exit 2 naming what is
//! wrong, before anything runs; `--help` per command, `--version`.

use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_teleop-cosim");
/// A scenario that exists (the refusals come before it is read; the last test runs none).
const SCENARIO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/data/scenarios/general_gp1.json");

fn cosim(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("teleop-cosim starts")
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

/// Status 2 (bad arguments), and stderr names every one of `names`.
fn bad_arguments(args: &[&str], names: &[&str]) {
    let o = cosim(args);
    let e = text(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    for n in names {
        assert!(e.contains(n), "{args:?}: `{n}` not named in: {e}");
    }
    assert!(!text(&o.stdout).contains("wrote"), "{args:?}: nothing ran");
}

#[test]
fn an_unknown_option_or_command_is_refused_naming_it() {
    // A misspelled option used to be ignored: the run went on with every output recorded.
    bad_arguments(&["run", SCENARIO, "--sigals", "chula3.x"], &["--sigals", "--signals"]);
    bad_arguments(&["sweep", "s.json", "--job", "2"], &["--job"]);
    // An option of another command.
    bad_arguments(&["bench", "--jobs", "2"], &["--jobs"]);
    bad_arguments(&["bogus"], &["bogus"]);
}

#[test]
fn bad_values_and_missing_arguments_are_bad_arguments() {
    // These exited 1, as a failed run does.
    bad_arguments(&["run", SCENARIO, "--stop", "abc"], &["--stop", "abc"]);
    bad_arguments(&["run", SCENARIO, "--init", "zeros"], &["--init", "propagate", "zero"]);
    bad_arguments(&["run"], &["SCENARIO"]);
    bad_arguments(&["sweep"], &["SWEEP"]);
    // Counts from 1: 0 and fractions were taken (as 1 thread or run, or cut to an integer).
    bad_arguments(&["sweep", "s.json", "--jobs", "0"], &["--jobs", "1.."]);
    bad_arguments(&["sweep", "s.json", "--jobs", "2.5"], &["--jobs", "2.5"]);
    bad_arguments(&["bench", "--runs", "0"], &["--runs", "1.."]);
    bad_arguments(&["bench", "--runs", "-3"], &["--runs"]);
    bad_arguments(&["run", SCENARIO, "--out"], &["--out"]);
    // No command at all: the help, as bad arguments.
    let o = cosim(&[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(text(&o.stderr).contains("Usage: teleop-cosim"), "{}", text(&o.stderr));
}

#[test]
fn version_is_the_crate_version() {
    let o = cosim(&["--version"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert_eq!(text(&o.stdout).trim(), format!("teleop-cosim {}", env!("CARGO_PKG_VERSION")));
}

#[test]
fn every_command_has_help_naming_its_options() {
    let cases: [(&[&str], &[&str]); 7] = [
        (&["--help"], &["run", "paper", "contact", "sweep", "bench", "--fmu-dir", "[default: dist]"]),
        (&["contact", "--help"], &["--build", "--list", "cosim/data/contact.json", "--out"]),
        (&["run", "--help"], &["--out", "--signals", "--system", "--init", "--stop", "--step", "--fmu-dir"]),
        (&["paper", "--help"], &["--build", "--docs", "--list", "cosim/data/paper.json", "--out"]),
        (&["sweep", "--help"], &["--jobs", "--out", "available cores"]),
        (&["bench", "--help"], &["--runs", "[default: 7]", "--scenario", "general_gp1.json", "--fmpy"]),
        (&["help", "sweep"], &["--jobs"]),
    ];
    for (args, names) in cases {
        let o = cosim(args);
        let help = text(&o.stdout);
        assert_eq!(o.status.code(), Some(0), "{args:?}: {}", text(&o.stderr));
        for n in names {
            assert!(help.contains(n), "{args:?}: `{n}` missing from\n{help}");
        }
        assert!(help.contains("2 bad\narguments"), "{args:?}: the exit statuses: {help}");
    }
}

#[test]
fn common_options_go_before_or_after_the_command() {
    // A missing FMU folder is an error of the run (1), not of the arguments, either way.
    for args in [
        &["--fmu-dir", "/nonexistent", "run", SCENARIO, "--stop", "0.01"][..],
        &["run", SCENARIO, "--stop", "0.01", "--fmu-dir", "/nonexistent"],
    ] {
        let o = cosim(args);
        let e = text(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {e}");
        assert!(e.contains("/nonexistent"), "{args:?}: {e}");
    }
}

/// `run` of general_gp1 for 5 ms with `init` in the scenario file (none: the default) and
/// `extra` arguments; the CSV of the controller's `x_m`.
fn first_steps(dir: &std::path::Path, init: Option<&str>, extra: &[&str]) -> String {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/..");
    let mut v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(SCENARIO).unwrap()).unwrap();
    v["system"] = format!("{root}/cosim/data/system.json").into();
    v["include"] = serde_json::json!([format!("{root}/cosim/data/calibration.json")]);
    v["stop_time"] = 0.005.into();
    if let Some(i) = init {
        v["init"] = i.into();
    }
    let n = std::fs::read_dir(dir).unwrap().count();
    let (file, csv) = (dir.join(format!("s{n}.json")), dir.join(format!("s{n}.csv")));
    std::fs::write(&file, v.to_string()).unwrap();
    let fmu_dir = format!("{root}/dist");
    let mut args = vec!["run", file.to_str().unwrap(), "--fmu-dir", &fmu_dir, "--signals", "controller.x_m"];
    args.extend(["--out", csv.to_str().unwrap()]);
    args.extend(extra);
    let o = cosim(&args);
    assert_eq!(o.status.code(), Some(0), "{args:?}: {}", text(&o.stderr));
    std::fs::read_to_string(csv).unwrap()
}

#[test]
fn init_on_the_command_line_overrides_the_scenarios() {
    // `--init propagate` was taken as "no override": a scenario saying zero kept zero.
    let dir = tempfile::tempdir().unwrap();
    let propagate = first_steps(dir.path(), None, &[]);
    let zero = first_steps(dir.path(), Some("zero"), &[]);
    assert_ne!(propagate, zero, "the two initializations differ in the first steps");
    assert_eq!(first_steps(dir.path(), Some("zero"), &["--init", "propagate"]), propagate);
    assert_eq!(first_steps(dir.path(), None, &["--init", "zero"]), zero);
}
