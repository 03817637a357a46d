//! The system to simulate: components (instance name and FMU file) and scalar connections,
//! read from the project's `system.json` or from an SSP 1.0 `SystemStructure.ssd` (given as
//! the `.ssd` file or inside its `.ssp` package).

use std::io::Read;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{Error, Result};

/// One end of a connection: component and variable name.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct End {
    /// The component's instance name.
    pub component: String,
    /// The variable's name in that component's model description.
    pub variable: String,
}

/// A scalar connection from an output to an input.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Connection {
    /// The output.
    pub from: End,
    /// The input.
    pub to: End,
}

/// A component of the system.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ComponentSpec {
    /// Instance name.
    pub name: String,
    /// The FMU file.
    pub fmu: PathBuf,
}

/// A system of FMUs and their connections.
#[derive(Debug)]
pub struct System {
    /// The system's name.
    pub name: String,
    /// Default start time, s.
    pub start_time: f64,
    /// Default stop time, s.
    pub stop_time: f64,
    /// The components, in the order they are stepped and recorded.
    pub components: Vec<ComponentSpec>,
    /// Scalar connections (arrays expanded).
    pub connections: Vec<Connection>,
    /// The system's own outputs: component outputs an SSP exposes as output connectors of the
    /// system, named as the variable (they drive no input).
    pub outputs: Vec<End>,
    // An SSP's FMUs are extracted here and live as long as the system.
    _unpacked: Option<tempfile::TempDir>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonSystem {
    #[allow(dead_code)]
    notes: Option<String>,
    name: String,
    start_time: f64,
    stop_time: f64,
    components: Vec<JsonComponent>,
    connections: Vec<JsonConnection>,
    #[serde(default)]
    outputs: Vec<(String, String)>,
    /// Which scenarios an SSP carries as parameter sets (read by `cargo xtask dist`).
    #[allow(dead_code)]
    parameter_sets: Option<serde_json::Value>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonComponent {
    name: String,
    fmu: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct JsonConnection {
    from: (String, String),
    to: (String, String),
    size: Option<usize>,
}

impl System {
    /// Reads `path`: a `.json` system file (its FMU names are looked up in `fmu_dir`), an
    /// `.ssd` (its component sources are relative to the file's folder) or an `.ssp`.
    pub fn load(path: &Path, fmu_dir: &Path) -> Result<System> {
        match path.extension().and_then(|e| e.to_str()) {
            Some("json") => System::from_json(path, fmu_dir),
            Some("ssd") => {
                let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, e))?;
                let base = path.parent().unwrap_or(Path::new("."));
                System::from_ssd(&text, base, path)
            }
            Some("ssp") => System::from_ssp(path),
            _ => Err(Error::file(path, "expected a .json system file, an .ssd or an .ssp")),
        }
    }

    /// The project's JSON form (see `cosim/data/system.json`).
    pub fn from_json(path: &Path, fmu_dir: &Path) -> Result<System> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, e))?;
        let s: JsonSystem = serde_json::from_str(&text).map_err(|e| Error::file(path, e))?;
        let components =
            s.components.into_iter().map(|c| ComponentSpec { name: c.name, fmu: fmu_dir.join(c.fmu) }).collect();
        let mut connections = Vec::new();
        for c in s.connections {
            let end = |(component, variable): &(String, String), i: Option<usize>| End {
                component: component.clone(),
                variable: match i {
                    Some(i) => format!("{variable}[{i}]"),
                    None => variable.clone(),
                },
            };
            match c.size {
                None => connections.push(Connection { from: end(&c.from, None), to: end(&c.to, None) }),
                Some(n) => {
                    for i in 1..=n {
                        connections.push(Connection { from: end(&c.from, Some(i)), to: end(&c.to, Some(i)) });
                    }
                }
            }
        }
        let outputs = s.outputs.into_iter().map(|(component, variable)| End { component, variable }).collect();
        let system = System {
            name: s.name,
            start_time: s.start_time,
            stop_time: s.stop_time,
            components,
            connections,
            outputs,
            _unpacked: None,
        };
        system.check_names().map_err(|e| Error::file(path, e))?;
        Ok(system)
    }

    /// An SSP package: the SSD is read from the archive, the FMUs extracted to a temporary
    /// folder that lives as long as the returned system.
    pub fn from_ssp(path: &Path) -> Result<System> {
        let file = std::fs::File::open(path).map_err(|e| Error::file(path, e))?;
        let mut zip = zip::ZipArchive::new(file).map_err(|e| Error::file(path, e))?;
        let dir = tempfile::tempdir().map_err(|e| Error::file(path, e))?;
        zip.extract(dir.path()).map_err(|e| Error::file(path, e))?;
        let mut ssd = String::new();
        std::fs::File::open(dir.path().join("SystemStructure.ssd"))
            .and_then(|mut f| f.read_to_string(&mut ssd))
            .map_err(|e| Error::file(path, format!("SystemStructure.ssd: {e}")))?;
        let mut system = System::from_ssd(&ssd, dir.path(), path)?;
        system._unpacked = Some(dir);
        Ok(system)
    }

    /// An SSD's text; component sources are resolved against `base`; `origin` names the
    /// file in messages.
    pub fn from_ssd(text: &str, base: &Path, origin: &Path) -> Result<System> {
        let bad = |m: String| Error::file(origin, m);
        let doc = roxmltree::Document::parse(text).map_err(|e| bad(e.to_string()))?;
        let root = doc.root_element();
        let sys = root
            .children()
            .find(|n| n.has_tag_name("System") || n.tag_name().name() == "System")
            .ok_or_else(|| bad("no <ssd:System>".into()))?;
        let attr = |n: roxmltree::Node<'_, '_>, a: &str| {
            n.attribute(a).map(str::to_owned).ok_or_else(|| bad(format!("<{}> without `{a}`", n.tag_name().name())))
        };
        let mut components = Vec::new();
        let mut connections = Vec::new();
        let mut outputs = Vec::new();
        for n in sys.descendants().filter(|n| n.is_element()) {
            match n.tag_name().name() {
                "Component" => {
                    components.push(ComponentSpec { name: attr(n, "name")?, fmu: base.join(attr(n, "source")?) })
                }
                "Connection" => {
                    let start = n.attribute("startElement");
                    let end = n.attribute("endElement");
                    let (Some(start), Some(end)) = (start, end) else {
                        // A component's output exposed as the system's own output connector
                        // of the same name drives nothing; a system input would.
                        let exposed = attr(n, "endConnector")? == attr(n, "startConnector")?;
                        if let (Some(start), None, true) = (start, end, exposed) {
                            outputs.push(End { component: start.to_owned(), variable: attr(n, "startConnector")? });
                            continue;
                        }
                        return Err(bad(
                            "connections from the system's own connectors (system inputs) are not supported".into(),
                        ));
                    };
                    connections.push(Connection {
                        from: End { component: start.to_owned(), variable: attr(n, "startConnector")? },
                        to: End { component: end.to_owned(), variable: attr(n, "endConnector")? },
                    });
                }
                "System" if n != sys => return Err(bad("nested systems are not supported".into())),
                _ => {}
            }
        }
        let experiment = root.children().find(|n| n.tag_name().name() == "DefaultExperiment");
        let time = |a: &str, default: f64| -> Result<f64> {
            match experiment.and_then(|e| e.attribute(a)) {
                None => Ok(default),
                Some(v) => v.parse().map_err(|_| bad(format!("DefaultExperiment {a}=\"{v}\" is not a number"))),
            }
        };
        let system = System {
            name: attr(root, "name")?,
            start_time: time("startTime", 0.0)?,
            stop_time: time("stopTime", 1.0)?,
            components,
            connections,
            outputs,
            _unpacked: None,
        };
        system.check_names().map_err(bad)?;
        Ok(system)
    }

    /// Every connection names known components; no input is driven twice; names are unique.
    fn check_names(&self) -> std::result::Result<(), String> {
        let mut seen = std::collections::HashSet::new();
        for c in &self.components {
            if !seen.insert(c.name.as_str()) {
                return Err(format!("two components are called `{}`", c.name));
            }
        }
        let mut driven = std::collections::HashSet::new();
        for c in &self.connections {
            for e in [&c.from, &c.to] {
                if !seen.contains(e.component.as_str()) {
                    return Err(format!("a connection names the unknown component `{}`", e.component));
                }
            }
            if !driven.insert((&c.to.component, &c.to.variable)) {
                return Err(format!("{}.{} is driven by two connections", c.to.component, c.to.variable));
            }
        }
        let mut exposed = std::collections::HashSet::new();
        for o in &self.outputs {
            if !seen.contains(o.component.as_str()) {
                return Err(format!("a system output names the unknown component `{}`", o.component));
            }
            if !exposed.insert(&o.variable) {
                return Err(format!("two system outputs are called `{}`", o.variable));
            }
        }
        Ok(())
    }

    /// A system of one FMU and no connections (for trying a single FMU).
    pub fn single(name: &str, fmu: &Path) -> System {
        System {
            name: name.to_owned(),
            start_time: 0.0,
            stop_time: 1.0,
            components: vec![ComponentSpec { name: name.to_owned(), fmu: fmu.to_owned() }],
            connections: Vec::new(),
            outputs: Vec::new(),
            _unpacked: None,
        }
    }
}
