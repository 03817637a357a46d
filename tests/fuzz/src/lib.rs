#![doc = include_str!("../README.md")]

pub mod calls;
pub mod driver;
pub mod fmu;
pub mod json;
pub mod strategy;
pub mod subprocess;

use std::path::Path;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use proptest::strategy::Strategy;
use proptest::test_runner::{
    Config, FileFailurePersistence, RngAlgorithm, TestCaseError, TestError, TestRng, TestRunner,
};

/// A number from the environment, or `default`.
pub fn env_number(name: &str, default: f64) -> f64 {
    std::env::var(name).ok().and_then(|s| s.parse().ok()).unwrap_or(default)
}

/// How much one fuzz target may run: `FUZZ_SECONDS` scales every target's own share (1 = the
/// test command's few minutes in all), `FUZZ_CASES` caps the cases of each.
pub fn budget(share_s: f64) -> (f64, u32) {
    let scale = env_number("FUZZ_SCALE", 1.0);
    (share_s * scale, env_number("FUZZ_CASES", 1e6) as u32)
}

/// What one fuzz target did.
#[derive(Debug)]
pub struct Report {
    /// Cases run to the end (generated and checked; shrinking steps excluded).
    pub cases: u64,
    /// Wall time, seconds.
    pub seconds: f64,
}

/// Runs `check` on cases of `strategy` for at most `share_s` seconds (scaled by `FUZZ_SCALE`)
/// from the seed `FUZZ_SEED` (default 0: the same cases on every run, so that the test command
/// is repeatable; another seed explores further). A failing case is shrunk to a small one and
/// kept in `regressions` (a file below this crate), which every later run replays first.
/// Panics with the smallest failing case.
pub fn run<S: Strategy>(
    name: &str,
    share_s: f64,
    regressions: &'static str,
    strategy: S,
    check: impl Fn(S::Value) -> Result<(), String>,
) -> Report
where
    S::Value: std::fmt::Debug,
{
    let (seconds, max_cases) = budget(share_s);
    let seed = env_number("FUZZ_SEED", 0.0) as u64;
    let mut seed_bytes = [0u8; 32];
    seed_bytes[..8].copy_from_slice(&seed.to_le_bytes());
    let config = Config {
        cases: max_cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Direct(regressions))),
        max_shrink_iters: 2000,
        // A hang costs a whole case timeout per shrinking step: bound the shrinking.
        max_shrink_time: env_number("FUZZ_SHRINK_SECONDS", 90.0) as u32 * 1000,
        // Past the budget a case is rejected, and the first global reject ends the run.
        max_global_rejects: 0,
        ..Config::default()
    };
    let mut runner = TestRunner::new_with_rng(config, TestRng::from_seed(RngAlgorithm::ChaCha, &seed_bytes));
    let start = Instant::now();
    let ran = AtomicU64::new(0);
    let failing = AtomicBool::new(false);
    let result = runner.run(&strategy, |case| {
        // Past the budget the run ends (a reject); once a case failed, every shrinking step
        // runs, so that the reported case is the smallest found.
        if !failing.load(Ordering::Relaxed) && start.elapsed().as_secs_f64() > seconds {
            return Err(TestCaseError::reject("time budget spent"));
        }
        match check(case) {
            Ok(()) => {
                if !failing.load(Ordering::Relaxed) {
                    ran.fetch_add(1, Ordering::Relaxed);
                }
                Ok(())
            }
            Err(e) => {
                failing.store(true, Ordering::Relaxed);
                Err(TestCaseError::fail(e))
            }
        }
    });
    let report = Report { cases: ran.load(Ordering::Relaxed), seconds: start.elapsed().as_secs_f64() };
    let line = format!("fuzz {name}: {} cases in {:.1} s (seed {seed})", report.cases, report.seconds);
    eprintln!("{line}");
    record(&line);
    match result {
        Ok(()) => {}
        Err(TestError::Abort(_)) if !failing.load(Ordering::Relaxed) => {}
        Err(e) => panic!("fuzz {name}: {e}"),
    }
    report
}

/// Appends `line` to `target/fuzz-report.txt`, the run counts the test command prints at the
/// end (the test harness hides what passing tests print).
pub fn record(line: &str) {
    use std::io::Write;
    let path = fmu::workspace_root().join("target").join("fuzz-report.txt");
    if let Ok(mut f) = std::fs::OpenOptions::new().create(true).append(true).open(path) {
        let _ = writeln!(f, "{line}");
    }
}

/// The files of `dir` (sorted) with extension `ext`: a corpus replayed before random cases.
pub fn corpus(dir: &Path, ext: &str) -> Vec<std::path::PathBuf> {
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .map(|d| {
            d.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.extension().is_some_and(|x| x == ext)).collect()
        })
        .unwrap_or_default();
    files.sort();
    files
}
