//! Serialized FMU states edited and read back: bit flips, extreme Reals and Integers written
//! over the fields, truncation; most re-sealed with a correct checksum, as a deliberate forger
//! (or a buggy tool) would. Each must be refused with a log line, or restore a state that steps
//! on with finite values in bounded time.

use std::path::Path;
use std::time::Duration;

use fuzz_tests::fmu::{unpacked, MODELS};
use fuzz_tests::subprocess::run_case;
use fuzz_tests::{run, strategy};

const DRIVER: &str = env!("CARGO_BIN_EXE_fmi-driver");

fn fuzz(id: &str, share_s: f64) {
    let info = unpacked(id).unwrap();
    run(
        &format!("fmu_state {id}"),
        share_s,
        concat!(env!("CARGO_MANIFEST_DIR"), "/corpus/regressions/fmu_state.txt"),
        strategy::state_cases(&info),
        |case| {
            let v = run_case(Path::new(DRIVER), &info.dir, &case, Duration::from_secs(12), Duration::from_secs(5))?;
            if v.violations.is_empty() {
                Ok(())
            } else {
                Err(format!("{}\ncase: {}", v.violations.join("\n"), serde_json::to_string(&case).unwrap()))
            }
        },
    );
}

#[test]
fn controller() {
    fuzz(MODELS[0], 10.0);
}

#[test]
fn master_arm() {
    fuzz(MODELS[1], 8.0);
}

#[test]
fn chula3() {
    fuzz(MODELS[2], 8.0);
}

#[test]
fn operator() {
    fuzz(MODELS[3], 6.0);
}
