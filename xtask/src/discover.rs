//! Finds the FMU crates of the workspace through `cargo metadata`.

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

/// Whether a target is a crate's library or one of its examples.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// `[package.metadata.fmu]`: the crate's cdylib.
    Lib,
    /// `[package.metadata.fmu-examples]`: a cdylib example.
    Example,
}

/// One FMU to build and package.
#[derive(Clone, Debug)]
pub struct FmuTarget {
    /// The cargo package.
    pub package: String,
    /// The cdylib target's name (library or example).
    pub target_name: String,
    /// `modelIdentifier`.
    pub model_identifier: String,
    /// Lib or example.
    pub kind: Kind,
    /// The package's folder.
    pub dir: PathBuf,
    /// Resource paths relative to `dir`; `None` means "the crate's resources/ folder, if any".
    pub resources: Option<Vec<String>>,
}

/// The workspace's root, target folder and FMU targets.
pub struct Workspace {
    /// The workspace root.
    pub root: PathBuf,
    /// cargo's target folder (honours CARGO_TARGET_DIR).
    pub target_dir: PathBuf,
    /// Every FMU target declared.
    pub targets: Vec<FmuTarget>,
}

impl FmuTarget {
    /// The release shared library cargo builds for this target on the host (Linux).
    pub fn library_path(&self, target_dir: &Path) -> PathBuf {
        crate::platform::LINUX64.library_path(self, target_dir)
    }

    /// `(path inside resources/, file on disk)` of every resource file, sorted. A listed file
    /// goes in under its file name, a listed folder under its own name with its whole tree;
    /// without a list, the tree of the crate's `resources/` folder goes in as it is.
    pub fn resource_files(&self) -> Result<Vec<(String, PathBuf)>, String> {
        let mut out = Vec::new();
        match &self.resources {
            None => {
                let dir = self.dir.join("resources");
                if dir.is_dir() {
                    walk(&dir, "", &mut out)?;
                }
            }
            Some(list) => {
                for entry in list {
                    let path = self.dir.join(entry);
                    let name = path
                        .file_name()
                        .and_then(|n| n.to_str())
                        .ok_or_else(|| format!("resource `{entry}` of {} has no file name", self.package))?
                        .to_owned();
                    if path.is_dir() {
                        walk(&path, &format!("{name}/"), &mut out)?;
                    } else if path.is_file() {
                        out.push((name, path));
                    } else {
                        return Err(format!("resource `{entry}` of {} does not exist", self.package));
                    }
                }
            }
        }
        out.sort();
        if let Some(w) = out.windows(2).find(|w| w[0].0 == w[1].0) {
            return Err(format!("two resources of {} would both be resources/{}", self.package, w[0].0));
        }
        Ok(out)
    }
}

fn walk(dir: &Path, prefix: &str, out: &mut Vec<(String, PathBuf)>) -> Result<(), String> {
    let entries = std::fs::read_dir(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    for e in entries {
        let e = e.map_err(|e| format!("{}: {e}", dir.display()))?;
        let name = e.file_name().to_string_lossy().into_owned();
        let path = e.path();
        if path.is_dir() {
            walk(&path, &format!("{prefix}{name}/"), out)?;
        } else {
            out.push((format!("{prefix}{name}"), path));
        }
    }
    Ok(())
}

fn cdylib_target(pkg: &Value, kind: &str, name: Option<&str>) -> Option<String> {
    pkg["targets"].as_array()?.iter().find_map(|t| {
        let kinds = t["kind"].as_array()?;
        let crate_types = t["crate_types"].as_array()?;
        let is_kind = kinds.iter().any(|k| k == kind);
        let is_cdylib = crate_types.iter().any(|k| k == "cdylib");
        let tname = t["name"].as_str()?;
        (is_kind && is_cdylib && name.is_none_or(|n| n == tname)).then(|| tname.to_owned())
    })
}

fn string_list(v: &Value, what: &str) -> Result<Option<Vec<String>>, String> {
    match v {
        Value::Null => Ok(None),
        Value::Array(items) => items
            .iter()
            .map(|i| i.as_str().map(str::to_owned).ok_or_else(|| format!("{what}: not a string: {i}")))
            .collect::<Result<Vec<_>, _>>()
            .map(Some),
        other => Err(format!("{what} must be a list of paths, not {other}")),
    }
}

/// Runs `cargo metadata` and collects the FMU targets.
pub fn workspace(cargo: &mut Command) -> Result<Workspace, String> {
    let out = cargo
        .args(["metadata", "--format-version", "1", "--no-deps"])
        .output()
        .map_err(|e| format!("cannot run cargo metadata: {e}"))?;
    if !out.status.success() {
        return Err(format!("cargo metadata failed: {}", String::from_utf8_lossy(&out.stderr)));
    }
    let meta: Value = serde_json::from_slice(&out.stdout).map_err(|e| format!("cargo metadata: {e}"))?;
    let path = |k: &str| meta[k].as_str().map(PathBuf::from).ok_or(format!("cargo metadata has no {k}"));
    let (root, target_dir) = (path("workspace_root")?, path("target_directory")?);
    let mut targets = Vec::new();
    for pkg in meta["packages"].as_array().into_iter().flatten() {
        let name = pkg["name"].as_str().unwrap_or_default().to_owned();
        let dir = PathBuf::from(pkg["manifest_path"].as_str().unwrap_or_default())
            .parent()
            .map(Path::to_path_buf)
            .unwrap_or_default();
        let fmu = &pkg["metadata"]["fmu"];
        if let Some(id) = fmu["model-identifier"].as_str() {
            let target_name = cdylib_target(pkg, "cdylib", None)
                .ok_or_else(|| format!("{name} declares [package.metadata.fmu] but its lib is no cdylib"))?;
            let resources = string_list(&fmu["resources"], &format!("{name}: resources"))?;
            targets.push(FmuTarget {
                package: name.clone(),
                target_name,
                model_identifier: id.to_owned(),
                kind: Kind::Lib,
                dir: dir.clone(),
                resources,
            });
        }
        for (example, v) in pkg["metadata"]["fmu-examples"].as_object().into_iter().flatten() {
            let (id, resources) = match v {
                Value::String(id) => (id.clone(), None),
                Value::Object(_) => {
                    let id = v["model-identifier"]
                        .as_str()
                        .ok_or(format!("{name}: fmu-examples.{example} has no model-identifier"))?;
                    (id.to_owned(), string_list(&v["resources"], &format!("{name}: fmu-examples.{example}.resources"))?)
                }
                _ => return Err(format!("{name}: fmu-examples.{example} must be a string or a table")),
            };
            let target_name = cdylib_target(pkg, "example", Some(example))
                .ok_or_else(|| format!("{name}: example `{example}` is no cdylib example"))?;
            targets.push(FmuTarget {
                package: name.clone(),
                target_name,
                model_identifier: id,
                kind: Kind::Example,
                dir: dir.clone(),
                resources,
            });
        }
    }
    Ok(Workspace { root, target_dir, targets })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn target(dir: &Path, resources: Option<Vec<String>>) -> FmuTarget {
        FmuTarget {
            package: "p".into(),
            target_name: "my-fmu".into(),
            model_identifier: "my_fmu".into(),
            kind: Kind::Lib,
            dir: dir.to_path_buf(),
            resources,
        }
    }

    #[test]
    fn resources_come_from_the_list_or_the_resources_folder() {
        let dir = std::env::temp_dir().join(format!("xtask-discover-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(dir.join("resources/sub")).unwrap();
        std::fs::create_dir_all(dir.join("data/walls")).unwrap();
        std::fs::write(dir.join("resources/a.txt"), "a").unwrap();
        std::fs::write(dir.join("resources/sub/b.txt"), "b").unwrap();
        std::fs::write(dir.join("data/arm.json"), "{}").unwrap();
        std::fs::write(dir.join("data/walls/w.json"), "{}").unwrap();

        let names = |t: &FmuTarget| t.resource_files().unwrap().into_iter().map(|(n, _)| n).collect::<Vec<_>>();
        assert_eq!(names(&target(&dir, None)), ["a.txt", "sub/b.txt"]);
        let listed = target(&dir, Some(vec!["data/arm.json".into(), "data/walls".into()]));
        assert_eq!(names(&listed), ["arm.json", "walls/w.json"]);
        let missing = target(&dir, Some(vec!["data/none.json".into()]));
        assert!(missing.resource_files().unwrap_err().contains("does not exist"));
        let twice = target(&dir, Some(vec!["data/arm.json".into(), "data/../data/arm.json".into()]));
        assert!(twice.resource_files().unwrap_err().contains("would both be resources/arm.json"));
        assert_eq!(
            target(&dir, None).library_path(Path::new("/t")),
            PathBuf::from("/t/x86_64-unknown-linux-gnu/release/libmy_fmu.so")
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
