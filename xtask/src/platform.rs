//! The platforms an FMU carries a binary for: FMI 2.0's folder name under `binaries/`, the
//! Rust target that builds it and the library's file name there.

use std::path::{Path, PathBuf};

use crate::discover::{FmuTarget, Kind};

/// One platform of `binaries/`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Platform {
    /// FMI 2.0's platform folder (`binaries/<fmi>/<modelIdentifier>.<extension>`).
    pub fmi: &'static str,
    /// The Rust target it is cross-built for; `None`: the host's (the build's own).
    pub triple: Option<&'static str>,
    /// The prefix cargo gives a cdylib there (`lib` on Linux, none on Windows).
    pub prefix: &'static str,
    /// The shared library's extension.
    pub extension: &'static str,
    /// The binutils `objcopy` that reads its binaries (splits off the debug information).
    pub objcopy: &'static str,
    /// The oldest glibc the binaries must load with: built by `cargo zigbuild` for
    /// `<triple>.<glibc>` (zig links against that glibc's symbol versions); `None`: plain cargo.
    pub glibc: Option<&'static str>,
}

/// The oldest glibc the linux64 binaries load with: 2.17, the oldest Rust's std supports
/// (CentOS / RHEL 7 and every distribution since).
pub const OLDEST_GLIBC: &str = "2.17";

/// Linux x86_64, built for the oldest glibc with cargo-zigbuild (`scripts/setup.sh` installs
/// it and zig): it also answers for the XML (the binaries of one build describe themselves
/// alike), loaded on the host.
pub const LINUX64: Platform = Platform {
    fmi: "linux64",
    triple: Some("x86_64-unknown-linux-gnu"),
    prefix: "lib",
    extension: "so",
    objcopy: "objcopy",
    glibc: Some(OLDEST_GLIBC),
};

/// Windows x86_64, cross-built with MinGW-w64 (`x86_64-w64-mingw32-gcc` links it); the DLL
/// imports only system DLLs.
pub const WIN64: Platform = Platform {
    fmi: "win64",
    triple: Some("x86_64-pc-windows-gnu"),
    prefix: "",
    extension: "dll",
    objcopy: "x86_64-w64-mingw32-objcopy",
    glibc: None,
};

/// Every platform a library FMU of `dist/` carries, in archive order.
pub const DIST: [Platform; 2] = [LINUX64, WIN64];

/// The platforms an FMU of `kind` is built for: the example FMUs serve the host's tests only.
pub fn of(kind: Kind) -> &'static [Platform] {
    match kind {
        Kind::Lib => &DIST,
        Kind::Example => &DIST[..1],
    }
}

impl Platform {
    /// The release library cargo builds for `t` on this platform.
    pub fn library_path(&self, t: &FmuTarget, target_dir: &Path) -> PathBuf {
        let mut dir = target_dir.to_path_buf();
        if let Some(triple) = self.triple {
            dir.push(triple);
        }
        dir.push("release");
        if t.kind == Kind::Example {
            dir.push("examples");
        }
        dir.join(format!("{}{}.{}", self.prefix, t.target_name.replace('-', "_"), self.extension))
    }

    /// The binary's name inside the FMU.
    pub fn entry(&self, model_identifier: &str) -> String {
        format!("binaries/{}/{model_identifier}.{}", self.fmi, self.extension)
    }

    /// The library at `lib` without its debug information, for the FMU; the debug information
    /// goes to `debug` (linked from the stripped binary by `.gnu_debuglink`, for a debugger
    /// that is given the folder). The release build keeps line tables for profiling: 3-4x the
    /// code's size, which users of the FMU do not need to download.
    pub fn stripped(&self, lib: &Path, debug: &Path) -> Result<Vec<u8>, String> {
        let run = |args: &[&std::ffi::OsStr]| -> Result<(), String> {
            let out = std::process::Command::new(self.objcopy)
                .args(args)
                .output()
                .map_err(|e| format!("cannot run {} (binutils): {e}", self.objcopy))?;
            if out.status.success() {
                Ok(())
            } else {
                Err(format!("{} {args:?} failed: {}", self.objcopy, String::from_utf8_lossy(&out.stderr)))
            }
        };
        if let Some(dir) = debug.parent() {
            std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
        }
        let stripped = debug.with_extension("stripped");
        run(&["--only-keep-debug".as_ref(), lib.as_os_str(), debug.as_os_str()])?;
        let link = format!("--add-gnu-debuglink={}", debug.display());
        run(&["--strip-debug".as_ref(), link.as_ref(), lib.as_os_str(), stripped.as_os_str()])?;
        let bytes = std::fs::read(&stripped).map_err(|e| format!("{}: {e}", stripped.display()))?;
        std::fs::remove_file(&stripped).map_err(|e| format!("{}: {e}", stripped.display()))?;
        Ok(bytes)
    }

    /// `cargo build`'s subcommand and `--target` for this platform: `zigbuild` and
    /// `<triple>.<glibc>` where a glibc is pinned.
    pub fn cargo_target(&self) -> Option<(&'static str, String)> {
        let triple = self.triple?;
        Some(match self.glibc {
            Some(glibc) => ("zigbuild", format!("{triple}.{glibc}")),
            None => ("build", triple.to_owned()),
        })
    }

    /// What is missing to cross-build for this platform, said with how to get it; `None`
    /// when nothing is.
    pub fn missing_toolchain(&self) -> Option<String> {
        let triple = self.triple?;
        if self.glibc.is_some() {
            let runs = |cmd: &str, args: &[&str]| {
                std::process::Command::new(cmd).args(args).output().is_ok_and(|o| o.status.success())
            };
            if !runs("cargo-zigbuild", &["--version"]) {
                return Some("cargo-zigbuild is missing (scripts/setup.sh installs the pinned version)".into());
            }
            if !runs("zig", &["version"]) && !runs("python3", &["-m", "ziglang", "version"]) {
                return Some("zig is missing (scripts/setup.sh installs the pinned ziglang)".into());
            }
            return None;
        }
        let installed = std::process::Command::new("rustup")
            .args(["target", "list", "--installed"])
            .output()
            .map(|o| String::from_utf8_lossy(&o.stdout).lines().any(|l| l.trim() == triple))
            .unwrap_or(false);
        if !installed {
            return Some(format!(
                "the Rust target {triple} is not installed (`rustup target add {triple}`, or scripts/setup.sh)"
            ));
        }
        let linker = "x86_64-w64-mingw32-gcc";
        let found = std::process::Command::new(linker).arg("--version").output().is_ok_and(|o| o.status.success());
        (!found).then(|| format!("the linker {linker} is missing (Debian: gcc-mingw-w64-x86-64, or scripts/setup.sh)"))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target(kind: Kind) -> FmuTarget {
        FmuTarget {
            package: "p".into(),
            target_name: "teleop_controller".into(),
            model_identifier: "teleop_controller".into(),
            kind,
            dir: PathBuf::from("/w/p"),
            resources: None,
        }
    }

    #[test]
    fn the_libraries_are_where_cargo_puts_them_and_named_as_fmi_wants() {
        let t = target(Kind::Lib);
        let dir = Path::new("/w/target");
        assert_eq!(
            LINUX64.library_path(&t, dir),
            Path::new("/w/target/x86_64-unknown-linux-gnu/release/libteleop_controller.so")
        );
        assert_eq!(LINUX64.cargo_target(), Some(("zigbuild", "x86_64-unknown-linux-gnu.2.17".to_owned())));
        assert_eq!(WIN64.cargo_target(), Some(("build", "x86_64-pc-windows-gnu".to_owned())));
        assert_eq!(
            WIN64.library_path(&t, dir),
            Path::new("/w/target/x86_64-pc-windows-gnu/release/teleop_controller.dll")
        );
        assert_eq!(WIN64.entry("teleop_controller"), "binaries/win64/teleop_controller.dll");
        assert_eq!(LINUX64.entry("m"), "binaries/linux64/m.so");
        assert_eq!(of(Kind::Example), &[LINUX64]);
        assert_eq!(
            LINUX64.library_path(&target(Kind::Example), dir),
            Path::new("/w/target/x86_64-unknown-linux-gnu/release/examples/libteleop_controller.so")
        );
    }
}
