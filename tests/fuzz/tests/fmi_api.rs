//! Random FMI call sequences to each packaged FMU, each case in its own driver process. The
//! corpus (corpus/fmi/*.json) is replayed first: every case there must keep the contract.

use std::path::Path;
use std::time::Duration;

use fuzz_tests::calls::Case;
use fuzz_tests::fmu::{unpacked, ModelInfo, MODELS};
use fuzz_tests::subprocess::run_case;
use fuzz_tests::{corpus, run, strategy};

const DRIVER: &str = env!("CARGO_BIN_EXE_fmi-driver");
/// A case may take this long (a few hundred steps of the slowest model take well under 1 s).
const CASE_TIMEOUT: Duration = Duration::from_secs(12);
/// One call may take this long: a step that would take longer must be refused instead.
const CALL_LIMIT: Duration = Duration::from_secs(5);

fn check(info: &ModelInfo, case: &Case) -> Result<(), String> {
    let verdict = run_case(Path::new(DRIVER), &info.dir, case, CASE_TIMEOUT, CALL_LIMIT)?;
    if verdict.violations.is_empty() {
        Ok(())
    } else {
        Err(verdict.violations.join("\n"))
    }
}

#[test]
fn corpus_cases_keep_the_contract() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("corpus/fmi");
    let files = corpus(&dir, "json");
    assert!(!files.is_empty(), "no corpus in {}", dir.display());
    let mut failures = Vec::new();
    for f in &files {
        let case: Case = serde_json::from_str(&std::fs::read_to_string(f).unwrap())
            .unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        let info = unpacked(&case.fmu).unwrap();
        if let Err(e) = check(&info, &case) {
            failures.push(format!("{}:\n{e}", f.display()));
        }
    }
    fuzz_tests::record(&format!("fuzz fmi_api corpus: {} cases replayed", files.len()));
    assert!(failures.is_empty(), "{}", failures.join("\n\n"));
}

fn fuzz(id: &str, share_s: f64) {
    let info = unpacked(id).unwrap();
    let strategy = strategy::cases(&info, 40);
    run(
        &format!("fmi_api {id}"),
        share_s,
        concat!(env!("CARGO_MANIFEST_DIR"), "/corpus/regressions/fmi_api.txt"),
        strategy,
        |case| check(&info, &case).map_err(|e| format!("{e}\ncase: {}", serde_json::to_string(&case).unwrap())),
    );
}

#[test]
fn controller() {
    fuzz(MODELS[0], 20.0);
}

#[test]
fn master_arm() {
    fuzz(MODELS[1], 15.0);
}

#[test]
fn chula3() {
    fuzz(MODELS[2], 15.0);
}

#[test]
fn operator() {
    fuzz(MODELS[3], 10.0);
}
