//! Each FMU instantiated on a copy of its resources folder in which one data file is mutated
//! (extreme numbers, wrong types, missing or unknown keys, cut text). The FMU must refuse at
//! fmi2Instantiate with a log line, or run — initialize and step with finite values — on what
//! it read. A data file it did not read, or a silent fallback to compiled-in data, is not
//! detectable here; the FMUs' own tests check that every file is read.

use std::path::{Path, PathBuf};
use std::time::Duration;

use fuzz_tests::calls::{Call, Case, Guid, Resources, F};
use fuzz_tests::fmu::{unpacked, ModelInfo, MODELS};
use fuzz_tests::json::{mutants, render};
use fuzz_tests::run;
use fuzz_tests::subprocess::run_case;

const DRIVER: &str = env!("CARGO_BIN_EXE_fmi-driver");
const REGRESSIONS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/corpus/regressions/fmu_resources.txt");

/// The data files of the FMU's resources folder and their texts.
fn data_files(info: &ModelInfo) -> Vec<(PathBuf, String)> {
    let mut files: Vec<(PathBuf, String)> = std::fs::read_dir(info.dir.join("resources"))
        .unwrap()
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap();
            (p, text)
        })
        .collect();
    files.sort();
    assert!(!files.is_empty(), "{}: no data files", info.dir.display());
    files
}

fn copy_resources(files: &[(PathBuf, String)], to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for (p, text) in files {
        std::fs::write(to.join(p.file_name().unwrap()), text).unwrap();
    }
}

fn fuzz(id: &str, share_s: f64) {
    let info = unpacked(id).unwrap();
    let files = data_files(&info);
    let dir = std::env::temp_dir().join(format!("fuzz-resources-{id}-{}", std::process::id()));
    copy_resources(&files, &dir);
    let uri = format!("file://{}", dir.display());
    run(
        &format!("fmu_resources {id}"),
        share_s,
        REGRESSIONS,
        (0..files.len(), mutants(), 1u16..200),
        |(k, m, steps)| {
            let (path, text) = &files[k];
            let target = dir.join(path.file_name().unwrap());
            let mutated = render(std::slice::from_ref(text), &m);
            std::fs::write(&target, &mutated).map_err(|e| e.to_string())?;
            let case = Case {
                fmu: id.to_owned(),
                calls: vec![
                    Call::Instantiate {
                        guid: Guid::Right,
                        resources: Resources::Text(uri.clone()),
                        fmu_type: 1,
                        logging: false,
                        empty_name: false,
                    },
                    Call::Setup { tolerance: None, start: F(0.0), stop: None },
                    Call::EnterInit,
                    Call::ExitInit,
                    Call::Run { n: steps },
                ],
            };
            let outcome =
                run_case(Path::new(DRIVER), &info.dir, &case, Duration::from_secs(12), Duration::from_secs(5));
            std::fs::write(&target, text).map_err(|e| e.to_string())?;
            match outcome {
                Ok(v) if v.violations.is_empty() => Ok(()),
                Ok(v) => Err(format!("{}\n{} mutated:\n{mutated}", v.violations.join("\n"), path.display())),
                Err(e) => Err(format!("{e}\n{} mutated:\n{mutated}", path.display())),
            }
        },
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn controller() {
    fuzz(MODELS[0], 8.0);
}

#[test]
fn master_arm() {
    fuzz(MODELS[1], 6.0);
}

#[test]
fn chula3() {
    fuzz(MODELS[2], 6.0);
}

#[test]
fn operator() {
    fuzz(MODELS[3], 5.0);
}
