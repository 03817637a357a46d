//! `cargo xtask dist [--examples]`: builds every FMU crate of the workspace in release mode and
//! writes `dist/<modelIdentifier>.fmu`; with `--examples` also the example FMUs crates list
//! under `[package.metadata.fmu-examples]`, into `target/test-fmus/`. It also writes
//! `dist/integer-codes/`: the same FMUs with coded variables declared as plain Integers, and
//! their SSP (see [`ssp::components`]), for importers without FMI enumerations.
//!
//! `cargo xtask docs [--check]`: builds the same FMU libraries and writes the interface
//! contract `docs/interface.md` from them (see [`interface`]), a copy of the arms' URDF
//! models in `docs/urdf/` and the telemetry's JSON Schema in `docs/telemetry/`; `--check`
//! only compares and exits with 1 when a file is not what would be written.
//!
//! `cargo xtask urdf`: writes the URDF models of both arms into `dist/urdf/` (see [`urdf`]);
//! `dist` writes them too, beside the FMUs.
//!
//! FMU crates are found by `[package.metadata.fmu] model-identifier = "..."` in their
//! Cargo.toml, so new crates need no change here. The XML and documentation come from the
//! built library itself (`modeldescription_export_document`), so they match its GUID.

mod archive;
mod discover;
mod fmudoc;
mod interface;
mod library;
mod platform;
mod ssp;
mod urdf;
mod xmlscan;

use std::process::{Command, ExitCode};

use discover::{FmuTarget, Kind};

const USAGE: &str = concat!(
    "usage: cargo xtask dist [--examples] | cargo xtask docs [--check] | cargo xtask urdf\n",
    "  dist        build every crate with [package.metadata.fmu] and write dist/<id>.fmu\n",
    "              (and the arms' URDF models, dist/urdf/*.urdf)\n",
    "  --examples  also package [package.metadata.fmu-examples] into target/test-fmus/<id>.fmu\n",
    "  docs        build the same crates and write docs/interface.md from their tables,\n",
    "              docs/urdf/*.urdf and docs/telemetry/teleop-telemetry.schema.json\n",
    "  --check     write nothing; exit 1 when a file docs writes is not current\n",
    "  urdf        write the arms' URDF models, dist/urdf/*.urdf",
);

/// The closed loop's system file, relative to the workspace root.
pub(crate) const SYSTEM_FILE: &str = "cosim/data/system.json";
/// Under `dist/`: the FMUs with coded variables as plain Integers, and their SSP.
const INTEGER_CODES_DIR: &str = "integer-codes";

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (name, result) = match args.iter().map(String::as_str).collect::<Vec<_>>()[..] {
        ["dist"] => ("dist", dist(false).map(|()| true)),
        ["dist", "--examples"] => ("dist", dist(true).map(|()| true)),
        ["docs"] => ("docs", docs(false)),
        ["docs", "--check"] => ("docs", docs(true)),
        ["urdf"] => ("urdf", discover::workspace(&mut cargo()).and_then(|ws| write_urdf(&ws.root)).map(|()| true)),
        _ => {
            eprintln!("{USAGE}");
            return ExitCode::from(2);
        }
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            eprintln!("xtask {name}: {e}");
            ExitCode::FAILURE
        }
    }
}

fn cargo() -> Command {
    Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
}

fn dist(examples: bool) -> Result<(), String> {
    let ws = discover::workspace(&mut cargo())?;
    write_urdf(&ws.root)?;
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
    for p in platform::DIST {
        let on = |t: &&FmuTarget| platform::of(t.kind).contains(&p);
        let of_platform: Vec<FmuTarget> = targets.iter().filter(on).cloned().collect();
        if let Some(missing) = p.missing_toolchain() {
            return Err(format!("cannot build the {} binaries: {missing}", p.fmi));
        }
        build(&of_platform, p)?;
    }
    let system_file = ws.root.join(SYSTEM_FILE);
    let system = if system_file.exists() { Some(ssp::System::load(&system_file)?) } else { None };
    for t in &targets {
        let so = t.library_path(&ws.target_dir);
        let mut docs = library::documents(&so, &t.model_identifier)?;
        let out_dir = match t.kind {
            Kind::Lib => ws.root.join("dist"),
            Kind::Example => ws.target_dir.join("test-fmus"),
        };
        let mut binaries = Vec::new();
        for p in platform::of(t.kind) {
            let lib = p.library_path(t, &ws.target_dir);
            let debug = out_dir.join("debug").join(p.fmi).join(format!("{}.{}.debug", t.model_identifier, p.extension));
            binaries.push((p.entry(&t.model_identifier), p.stripped(&lib, &debug)?));
        }
        std::fs::create_dir_all(&out_dir).map_err(|e| format!("{}: {e}", out_dir.display()))?;
        let fmu = out_dir.join(format!("{}.fmu", t.model_identifier));
        let resources = t.resource_files()?;
        docs.html = fmudoc::page(&docs.html, &docs.xml, &t.model_identifier, system.as_ref(), &resources)?;
        docs.icon = fmudoc::icon(&t.model_identifier);
        archive::write_fmu(&fmu, &docs, &binaries, &resources)?;
        if t.kind == Kind::Lib {
            // The same binaries under a description without enumerations, for importers that
            // lack them (libcosim drops every Enumeration variable, parameters included).
            let dir = out_dir.join(INTEGER_CODES_DIR);
            std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
            let integer = library::Documents { xml: docs.xml_integer_codes.clone(), ..docs.clone() };
            archive::write_fmu(&dir.join(format!("{}.fmu", t.model_identifier)), &integer, &binaries, &resources)?;
        }
        let platforms: Vec<&str> = platform::of(t.kind).iter().map(|p| p.fmi).collect();
        println!(
            "xtask dist: wrote {} (GUID {}, {}, {} resource files)",
            fmu.display(),
            docs.guid,
            platforms.join(" + "),
            resources.len()
        );
    }
    write_system(&ws.root)
}

/// The FMU library targets (not the examples), by modelIdentifier.
fn libraries(ws: &discover::Workspace) -> Vec<FmuTarget> {
    let mut libs: Vec<FmuTarget> = ws.targets.iter().filter(|t| t.kind == Kind::Lib).cloned().collect();
    libs.sort_by(|a, b| a.model_identifier.cmp(&b.model_identifier));
    libs
}

/// Writes `docs/interface.md` and `docs/urdf/`, or with `check` tells whether they are current
/// (`Ok(false)`: not).
fn docs(check: bool) -> Result<bool, String> {
    let ws = discover::workspace(&mut cargo())?;
    let libs = libraries(&ws);
    if let Some(missing) = platform::LINUX64.missing_toolchain() {
        return Err(format!("cannot build the {} binaries: {missing}", platform::LINUX64.fmi));
    }
    build(&libs, platform::LINUX64)?;
    let mut files =
        vec![(interface::OUTPUT.to_owned(), interface::generate(&ws.root, &interface::load(&libs, &ws.target_dir)?)?)];
    files.extend(urdf::models().map(|(name, text)| (format!("{}/{name}", urdf::DOCS_DIR), text)));
    files.push((teleop_telemetry::schema::DOCS_PATH.to_owned(), teleop_telemetry::schema::document_text()));
    let mut current = true;
    for (path, text) in &files {
        current &= if check { is_current(&ws, path, text)? } else { write(&ws.root, path, text).map(|()| true)? };
    }
    Ok(current)
}

/// Whether the file at `path` (relative to the root) is `text`; when not, says where they
/// differ and writes `text` under the target directory for a diff.
fn is_current(ws: &discover::Workspace, path: &str, text: &str) -> Result<bool, String> {
    let current = std::fs::read_to_string(ws.root.join(path)).unwrap_or_default();
    let Some(diff) = interface::first_difference(&current, text) else {
        println!("xtask docs: {path} is current");
        return Ok(true);
    };
    let fresh = ws.target_dir.join("docs-check").join(path);
    write(&ws.target_dir.join("docs-check"), path, text)?;
    eprintln!(
        "xtask docs: {path} is not what would be generated ({diff}); see `diff -u {path} {}`, and run `cargo xtask docs`",
        fresh.display()
    );
    Ok(false)
}

/// Writes `text` to `path` under `root`, making its folder.
fn write(root: &std::path::Path, path: &str, text: &str) -> Result<(), String> {
    let out = root.join(path);
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    std::fs::write(&out, text).map_err(|e| format!("{}: {e}", out.display()))?;
    println!("xtask: wrote {}", out.display());
    Ok(())
}

/// `dist/urdf/*.urdf`, the arms' URDF models.
fn write_urdf(root: &std::path::Path) -> Result<(), String> {
    urdf::models().iter().try_for_each(|(name, text)| write(root, &format!("{}/{name}", urdf::DIST_DIR), text))
}

/// `dist/<system>.ssp` from the system file, once every FMU it names is in `dist/`.
fn write_system(root: &std::path::Path) -> Result<(), String> {
    let file = root.join(SYSTEM_FILE);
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
    let out = ssp::components::write(&system, &dist.join(INTEGER_CODES_DIR))?;
    println!("xtask dist: wrote {}", out.display());
    Ok(())
}

/// One `cargo build` per target: target-selection flags apply to every `-p` of a command.
fn build(targets: &[FmuTarget], platform: platform::Platform) -> Result<(), String> {
    for t in targets {
        let mut cmd = cargo();
        match platform.cargo_target() {
            Some((subcommand, target)) => cmd.args([subcommand, "--release", "-p", &t.package, "--target", &target]),
            None => cmd.args(["build", "--release", "-p", &t.package]),
        };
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
