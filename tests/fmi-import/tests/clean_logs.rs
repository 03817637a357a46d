//! Every FMU of `dist/` and `dist/integer-codes/`, imported with the crates.io `fmi` crate,
//! logging on: it instantiates, initializes at its defaults, steps 0.1 s at 1 ms and
//! terminates with every call answering fmi2OK and no warning or error in the log.

use std::path::PathBuf;
use std::sync::Mutex;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common};
use fmi::fmi2::Fmi2Res;

const MODELS: [&str; 4] = ["chula3", "master_arm", "operator", "teleop_controller"];

/// Records `(level, target, message)` of every record.
struct Recorder(Mutex<Vec<(log::Level, String, String)>>);

impl log::Log for Recorder {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, r: &log::Record) {
        self.0.lock().unwrap().push((r.level(), r.target().to_owned(), r.args().to_string()));
    }
    fn flush(&self) {}
}

static LOG: Recorder = Recorder(Mutex::new(Vec::new()));

fn ok(what: &str, r: Result<Fmi2Res, fmi::fmi2::Fmi2Error>) {
    match r {
        Ok(Fmi2Res::OK) => {}
        other => panic!("{what}: {other:?}"),
    }
}

#[test]
fn every_fmu_runs_with_fmi2ok_and_no_warning_or_error_in_its_log() {
    log::set_logger(&LOG).expect("one logger per test binary");
    log::set_max_level(log::LevelFilter::Trace);
    let dist = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../dist");
    for dir in [dist.clone(), dist.join("integer-codes")] {
        for model in MODELS {
            let path = dir.join(format!("{model}.fmu"));
            assert!(path.is_file(), "{} is missing: build it with `cargo xtask dist`", path.display());
            let name = format!("{}/{model}", dir.file_name().unwrap().to_string_lossy());
            let import: Fmi2Import =
                fmi::import::from_path(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            let mut fmu = import.instantiate_cs(&name, false, true).expect("fmi2Instantiate");
            ok("fmi2SetupExperiment", fmu.setup_experiment(None, 0.0, None));
            ok("fmi2EnterInitializationMode", fmu.enter_initialization_mode());
            ok("fmi2ExitInitializationMode", fmu.exit_initialization_mode());
            for k in 0..100 {
                ok("fmi2DoStep", fmu.do_step(k as f64 * 1e-3, 1e-3, true));
            }
            ok("fmi2Terminate", fmu.terminate());
            let lines = LOG.0.lock().unwrap().clone();
            let own: Vec<_> = lines.iter().filter(|(_, target, _)| target == &name).collect();
            assert!(own.iter().any(|(_, _, m)| m.contains("fmi2Instantiate")), "{name}: the log reached us: {own:?}");
            let trouble: Vec<_> = lines.iter().filter(|(level, _, _)| *level <= log::Level::Warn).collect();
            assert!(trouble.is_empty(), "{name}: {trouble:?}");
        }
    }
}
