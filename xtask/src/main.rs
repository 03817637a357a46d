//! `cargo xtask dist [--examples]`: builds every FMU crate of the workspace in release mode and
//! writes `dist/<modelIdentifier>.fmu`; with `--examples` also the example FMUs crates list
//! under `[package.metadata.fmu-examples]`, into `target/test-fmus/`.
//!
//! FMU crates are found by `[package.metadata.fmu] model-identifier = "..."` in their
//! Cargo.toml, so new crates need no change here. The XML and documentation come from the
//! built library itself (`modeldescription_export_document`), so they match its GUID.

mod archive;
mod discover;
mod library;
mod ssp;

use std::process::{Command, ExitCode};

use discover::{FmuTarget, Kind};

const USAGE: &str = concat!(
    "usage: cargo xtask dist [--examples]\n",
    "  dist        build every crate with [package.metadata.fmu] and write dist/<id>.fmu\n",
    "  --examples  also package [package.metadata.fmu-examples] into target/test-fmus/<id>.fmu",
);

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let examples = match args.iter().map(String::as_str).collect::<Vec<_>>()[..] {
        ["dist"] => false,
        ["dist", "--examples"] => true,
        _ => {
            eprintln!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    match dist(examples) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("xtask dist: {e}");
            ExitCode::FAILURE
        }
    }
}

fn cargo() -> Command {
    Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
}

fn dist(examples: bool) -> Result<(), String> {
    let ws = discover::workspace(&mut cargo())?;
    let mut targets: Vec<FmuTarget> = ws.targets.iter().filter(|t| examples || t.kind == Kind::Lib).cloned().collect();
    if !ws.targets.iter().any(|t| t.kind == Kind::Lib) {
        println!(
            "xtask dist: no FMU crate in the workspace yet (none declares [package.metadata.fmu] model-identifier)"
        );
    }
    if targets.is_empty() {
        return Ok(());
    }
    targets.sort_by(|a, b| a.model_identifier.cmp(&b.model_identifier));
    build(&targets)?;
    for t in &targets {
        let so = t.library_path(&ws.target_dir);
        let docs = library::documents(&so, &t.model_identifier)?;
        let out_dir = match t.kind {
            Kind::Lib => ws.root.join("dist"),
            Kind::Example => ws.target_dir.join("test-fmus"),
        };
        std::fs::create_dir_all(&out_dir).map_err(|e| format!("{}: {e}", out_dir.display()))?;
        let fmu = out_dir.join(format!("{}.fmu", t.model_identifier));
        let resources = t.resource_files()?;
        let binary = std::fs::read(&so).map_err(|e| format!("{}: {e}", so.display()))?;
        archive::write_fmu(&fmu, &t.model_identifier, &docs, &binary, &resources)?;
        println!("xtask dist: wrote {} (GUID {}, {} resource files)", fmu.display(), docs.guid, resources.len());
    }
    write_system(&ws.root)
}

/// `dist/<system>.ssp` from `cosim/data/system.json`, once every FMU it names is in `dist/`.
fn write_system(root: &std::path::Path) -> Result<(), String> {
    let file = root.join("cosim/data/system.json");
    if !file.exists() {
        return Ok(());
    }
    let system = ssp::System::load(&file)?;
    let dist = root.join("dist");
    let missing: Vec<_> = system.fmu_paths(&dist).into_iter().filter(|p| !p.exists()).collect();
    if !missing.is_empty() {
        let names: Vec<_> = missing.iter().map(|p| p.display().to_string()).collect();
        println!("xtask dist: no SSP yet, the system needs {}", names.join(", "));
        return Ok(());
    }
    let out = ssp::write(&system, &dist)?;
    println!("xtask dist: wrote {}", out.display());
    Ok(())
}

/// One `cargo build` per target: target-selection flags apply to every `-p` of a command.
fn build(targets: &[FmuTarget]) -> Result<(), String> {
    for t in targets {
        let mut cmd = cargo();
        cmd.args(["build", "--release", "-p", &t.package]);
        match t.kind {
            Kind::Lib => cmd.arg("--lib"),
            Kind::Example => cmd.args(["--example", &t.target_name]),
        };
        let status = cmd.status().map_err(|e| format!("cannot run cargo: {e}"))?;
        if !status.success() {
            return Err(format!("`{cmd:?}` failed"));
        }
    }
    Ok(())
}
