//! `dist/<system>.ssp`: the closed loop as an SSP 1.0 package — `SystemStructure.ssd` with the
//! components, their connectors and the connections of `cosim/data/system.json`, the system's
//! own output connectors (its `outputs`), the FMUs under `resources/`, and one parameter set
//! `resources/<scenario>.ssv` (SSP 1.0 SSV) per scenario of its `parameter_sets` list, the
//! `default` one bound in the SSD. Every wired name and every parameter is checked against the
//! FMU's own modelDescription.xml (it must exist, with the right causality at each end and the
//! same type at both; a parameter is a parameter of the component).

use std::collections::BTreeMap;
use std::io::Read;
use std::path::{Path, PathBuf};

use serde_json::Value;

use crate::xmlscan::{self, Var};

pub mod components;

/// A component of the system file.
pub struct Component {
    /// Its name in the system.
    pub name: String,
    /// The FMU file, `<modelIdentifier>.fmu`.
    pub fmu: String,
}

/// A connection as the file gives it: `size` elements from `[1]` on, or one scalar.
pub struct Wire {
    /// (component, variable) of the output.
    pub from: (String, String),
    /// (component, variable) of the input.
    pub to: (String, String),
    /// The element count of an array connection.
    pub size: Option<u64>,
}

/// One scalar connection.
pub struct Link {
    /// (component, variable) of the output.
    pub from: (String, String),
    /// (component, variable) of the input.
    pub to: (String, String),
}

impl Wire {
    /// The scalar connections: one, or one per element `[1]..[size]`.
    pub fn links(&self) -> Vec<Link> {
        let Some(n) = self.size else {
            return vec![Link { from: self.from.clone(), to: self.to.clone() }];
        };
        let at = |(c, v): &(String, String), i: u64| (c.clone(), format!("{v}[{i}]"));
        (1..=n).map(|i| Link { from: at(&self.from, i), to: at(&self.to, i) }).collect()
    }
}

/// The system file.
pub struct System {
    name: String,
    start_time: f64,
    stop_time: f64,
    /// The components, in the file's order.
    pub components: Vec<Component>,
    /// The connections as the file gives them.
    pub wires: Vec<Wire>,
    /// (component, variable) of each output the system exposes as its own connector.
    pub outputs: Vec<(String, String)>,
    /// The scenario files whose parameters become parameter sets, and the bound one's name.
    parameter_sets: Option<(Vec<PathBuf>, String)>,
}

/// The scenario files of a list file (`{"scenarios": [path, ...]}`, paths relative to it).
fn scenario_list(path: &Path) -> Result<Vec<PathBuf>, String> {
    let raw = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let v: Value = serde_json::from_str(&raw).map_err(|e| format!("{}: {e}", path.display()))?;
    let what = path.display().to_string();
    let list = field(&v, "scenarios", &what)?.as_array().ok_or(format!("{what}: `scenarios` must be a list"))?;
    let base = path.parent().unwrap_or(Path::new("."));
    list.iter()
        .map(|s| s.as_str().map(|s| base.join(s)).ok_or(format!("{what}: `scenarios` must hold paths")))
        .collect()
}

fn field<'a>(v: &'a Value, key: &str, what: &str) -> Result<&'a Value, String> {
    v.get(key).ok_or_else(|| format!("{what}: missing `{key}`"))
}

fn text(v: &Value, key: &str, what: &str) -> Result<String, String> {
    field(v, key, what)?.as_str().map(str::to_owned).ok_or_else(|| format!("{what}: `{key}` must be a string"))
}

fn end(v: &Value, key: &str, what: &str) -> Result<(String, String), String> {
    match field(v, key, what)?.as_array().map(Vec::as_slice) {
        Some([Value::String(c), Value::String(n)]) => Ok((c.clone(), n.clone())),
        _ => Err(format!("{what}: `{key}` must be [component, variable]")),
    }
}

impl System {
    /// Reads and expands the system file.
    pub fn load(path: &Path) -> Result<System, String> {
        let raw = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let v: Value = serde_json::from_str(&raw).map_err(|e| format!("{}: {e}", path.display()))?;
        let what = path.display().to_string();
        let num = |k: &str| field(&v, k, &what)?.as_f64().ok_or_else(|| format!("{what}: `{k}` must be a number"));
        let mut components = Vec::new();
        for c in field(&v, "components", &what)?.as_array().ok_or(format!("{what}: `components` must be a list"))? {
            components.push(Component { name: text(c, "name", &what)?, fmu: text(c, "fmu", &what)? });
        }
        let mut wires = Vec::new();
        for c in field(&v, "connections", &what)?.as_array().ok_or(format!("{what}: `connections` must be a list"))? {
            let (from, to) = (end(c, "from", &what)?, end(c, "to", &what)?);
            wires.push(Wire { from, to, size: c.get("size").and_then(Value::as_u64) });
        }
        let mut outputs = Vec::new();
        for o in v.get("outputs").and_then(Value::as_array).into_iter().flatten() {
            match o.as_array().map(Vec::as_slice) {
                Some([Value::String(c), Value::String(n)]) => outputs.push((c.clone(), n.clone())),
                _ => return Err(format!("{what}: each of `outputs` must be [component, variable]")),
            }
        }
        let parameter_sets = match v.get("parameter_sets") {
            None => None,
            Some(p) => {
                let base = path.parent().unwrap_or(Path::new("."));
                let list = scenario_list(&base.join(text(p, "scenarios", &what)?))?;
                Some((list, text(p, "default", &what)?))
            }
        };
        Ok(System {
            name: text(&v, "name", &what)?,
            start_time: num("start_time")?,
            stop_time: num("stop_time")?,
            components,
            wires,
            outputs,
            parameter_sets,
        })
    }

    /// Every scalar connection, arrays expanded.
    fn links(&self) -> Vec<Link> {
        self.wires.iter().flat_map(Wire::links).collect()
    }

    /// The FMU files the system needs, in `dir`.
    pub fn fmu_paths(&self, dir: &Path) -> Vec<PathBuf> {
        self.components.iter().map(|c| dir.join(&c.fmu)).collect()
    }
}

/// An FMU's modelDescription.xml.
fn model_description(fmu: &Path) -> Result<String, String> {
    let file = std::fs::File::open(fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("{}: {e}", fmu.display()))?;
    let mut xml = String::new();
    zip.by_name("modelDescription.xml")
        .map_err(|e| format!("{}: {e}", fmu.display()))?
        .read_to_string(&mut xml)
        .map_err(|e| format!("{}: {e}", fmu.display()))?;
    Ok(xml)
}

/// The variables of an FMU, from its modelDescription.xml.
fn variables(fmu: &Path) -> Result<BTreeMap<String, Var>, String> {
    xmlscan::variables(&model_description(fmu)?, &fmu.display().to_string())
}

/// The variable behind the system output `n` of component `c`: an output of that component.
pub fn system_output<'a>(
    vars: &'a BTreeMap<String, BTreeMap<String, Var>>,
    c: &str,
    n: &str,
) -> Result<&'a Var, String> {
    let var = vars
        .get(c)
        .and_then(|t| t.get(n))
        .ok_or_else(|| format!("system output: component `{c}` has no variable `{n}`"))?;
    if var.causality != "output" {
        return Err(format!("system output {c}.{n} is {}, not an output", var.causality));
    }
    Ok(var)
}

/// Checks one scalar connection against the components' variables: both ends exist, an output
/// drives an input, of the same type. Returns the two ends' variables.
pub fn check_link<'a>(
    vars: &'a BTreeMap<String, BTreeMap<String, Var>>,
    from: &(String, String),
    to: &(String, String),
) -> Result<(&'a Var, &'a Var), String> {
    let look = |(c, n): &(String, String)| -> Result<&'a Var, String> {
        let table = vars.get(c).ok_or_else(|| format!("connection names unknown component `{c}`"))?;
        table.get(n).ok_or_else(|| format!("component `{c}` has no variable `{n}`"))
    };
    let (a, b) = (look(from)?, look(to)?);
    if a.causality != "output" {
        return Err(format!("{}.{} is {}, not an output", from.0, from.1, a.causality));
    }
    if b.causality != "input" {
        return Err(format!("{}.{} is {}, not an input", to.0, to.1, b.causality));
    }
    if a.ty != b.ty {
        return Err(format!("{}.{} ({}) -> {}.{} ({})", from.0, from.1, a.ty, to.0, to.1, b.ty));
    }
    Ok((a, b))
}

fn escape(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The variables of every component's FMU in `dir`, by component name.
fn component_variables(system: &System, dir: &Path) -> Result<BTreeMap<String, BTreeMap<String, Var>>, String> {
    let mut vars = BTreeMap::new();
    for c in &system.components {
        vars.insert(c.name.clone(), variables(&dir.join(&c.fmu))?);
    }
    Ok(vars)
}

/// A parameter set: its file name under `resources/` and its SSV text.
pub struct ParameterSet {
    /// The scenario's name (the file is `<name>.ssv`).
    pub name: String,
    /// The SSV document.
    pub text: String,
}

/// One parameter of a scenario, typed as its FMU declares it.
pub struct Setting {
    /// The component.
    pub component: String,
    /// The variable of the component.
    pub variable: String,
    /// The SSV element: `Real`, `Integer` (an enumeration too: importers set it with
    /// `fmi2SetInteger`) or `Boolean`.
    pub ty: &'static str,
    /// The value as SSV writes it.
    pub value: String,
}

/// A scenario as parameters of the system's components.
pub struct Scenario {
    /// Its name.
    pub name: String,
    /// Every setting (includes and arrays expanded, as the runner reads it).
    pub settings: Vec<Setting>,
}

impl Scenario {
    /// `<ssv:Parameter>` lines of the settings `keep` selects, named by `name`.
    pub fn parameters(&self, indent: &str, keep: impl Fn(&Setting) -> Option<String>) -> String {
        let mut x = String::new();
        for s in &self.settings {
            if let Some(name) = keep(s) {
                x += &format!(
                    "{indent}<ssv:Parameter name=\"{}\"><ssv:{} value=\"{}\"/></ssv:Parameter>\n",
                    escape(&name),
                    s.ty,
                    s.value
                );
            }
        }
        x
    }
}

/// The settings of one scenario file, each checked to be a parameter of its component.
fn scenario(path: &Path, vars: &BTreeMap<String, BTreeMap<String, Var>>) -> Result<Scenario, String> {
    use cosim::Value as V;
    let s = cosim::Scenario::load(path).map_err(|e| e.to_string())?;
    let mut settings = Vec::new();
    for set in &s.settings {
        let what = format!("{}: {}.{}", path.display(), set.component, set.variable);
        let var = vars
            .get(&set.component)
            .and_then(|t| t.get(&set.variable))
            .ok_or_else(|| format!("{what}: the system has no such variable"))?;
        if var.causality != "parameter" {
            return Err(format!("{what} is {}, not a parameter", var.causality));
        }
        let (ty, value) = match (var.ty.as_str(), set.value) {
            ("Real", V::Real(r)) => ("Real", format!("{r:?}")),
            ("Real", V::Integer(i)) => ("Real", format!("{:?}", f64::from(i))),
            ("Integer" | "Enumeration", V::Integer(i)) => ("Integer", i.to_string()),
            ("Boolean", V::Boolean(b)) => ("Boolean", b.to_string()),
            (ty, v) => return Err(format!("{what}: {v:?} is not a value of a {ty}")),
        };
        settings.push(Setting { component: set.component.clone(), variable: set.variable.clone(), ty, value });
    }
    Ok(Scenario { name: s.name, settings })
}

/// The scenarios of the system's list, the default one first (none without a list).
pub fn scenarios(system: &System, dir: &Path) -> Result<Vec<Scenario>, String> {
    let Some((list, default)) = &system.parameter_sets else { return Ok(Vec::new()) };
    let vars = component_variables(system, dir)?;
    let mut all = list.iter().map(|p| scenario(p, &vars)).collect::<Result<Vec<_>, _>>()?;
    let Some(k) = all.iter().position(|s| &s.name == default) else {
        return Err(format!("the default parameter set `{default}` is not one of the scenarios listed"));
    };
    let first = all.remove(k);
    all.insert(0, first);
    Ok(all)
}

/// The SSV of one scenario, parameters named `component.variable`.
fn ssv(s: &Scenario) -> ParameterSet {
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x += &format!(
        "<ssv:ParameterSet xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\" \
         version=\"1.0\" name=\"{}\">\n  <ssv:Parameters>\n",
        escape(&s.name)
    );
    x += &s.parameters("    ", |p| Some(format!("{}.{}", p.component, p.variable)));
    x += "  </ssv:Parameters>\n</ssv:ParameterSet>\n";
    ParameterSet { name: s.name.clone(), text: x }
}

/// The parameter sets of the system's scenario list (none without one), in the list's order.
pub fn parameter_sets(system: &System, dir: &Path) -> Result<Vec<ParameterSet>, String> {
    let mut sets: Vec<ParameterSet> = scenarios(system, dir)?.iter().map(ssv).collect();
    if let Some((list, _)) = &system.parameter_sets {
        let stem = |p: &PathBuf| p.file_stem().map(|s| s.to_string_lossy().into_owned());
        let order: Vec<_> = list.iter().filter_map(stem).collect();
        sets.sort_by_key(|s| order.iter().position(|n| n == &s.name));
    }
    Ok(sets)
}

/// connectors[component] = {variable: (kind, SSC type)}
type Connectors<'a> = BTreeMap<&'a str, BTreeMap<&'a str, (&'static str, String)>>;

/// The components' connectors every link needs, each link checked against the FMUs.
fn link_connectors<'a>(
    links: &'a [Link],
    vars: &BTreeMap<String, BTreeMap<String, Var>>,
) -> Result<Connectors<'a>, String> {
    let mut connectors: Connectors = BTreeMap::new();
    for l in links {
        let (from, _) = check_link(vars, &l.from, &l.to)?;
        connectors.entry(&l.from.0).or_default().insert(&l.from.1, ("output", from.ty.clone()));
        connectors.entry(&l.to.0).or_default().insert(&l.to.1, ("input", from.ty.clone()));
    }
    Ok(connectors)
}

/// The SSD's opening up to `<ssd:System>`; `namespaces` adds declarations to the root.
fn ssd_head(system: &System, namespaces: &str) -> String {
    let mut x = String::from("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n");
    x += &format!(
        "<ssd:SystemStructureDescription xmlns:ssc=\"http://ssp-standard.org/SSP1/SystemStructureCommon\" \
         xmlns:ssd=\"http://ssp-standard.org/SSP1/SystemStructureDescription\" \
         xmlns:ssv=\"http://ssp-standard.org/SSP1/SystemStructureParameterValues\"{namespaces} version=\"1.0\" name=\"{}\">\n",
        escape(&system.name)
    );
    x += &format!("  <ssd:System name=\"{}\">\n", escape(&system.name));
    x
}

/// `<ssd:Elements>`: each component with its connectors and what `bindings` gives it.
fn elements(system: &System, connectors: &Connectors, bindings: impl Fn(&str) -> String) -> String {
    let mut x = String::from("    <ssd:Elements>\n");
    for c in &system.components {
        x += &format!(
            "      <ssd:Component name=\"{}\" type=\"application/x-fmu-sharedlibrary\" source=\"resources/{}\">\n",
            escape(&c.name),
            escape(&c.fmu)
        );
        x += "        <ssd:Connectors>\n";
        for (name, (kind, ty)) in connectors.get(c.name.as_str()).into_iter().flatten() {
            x += &format!(
                "          <ssd:Connector name=\"{}\" kind=\"{kind}\"><ssc:{ty}/></ssd:Connector>\n",
                escape(name)
            );
        }
        x += "        </ssd:Connectors>\n";
        x += &bindings(&c.name);
        x += "      </ssd:Component>\n";
    }
    x += "    </ssd:Elements>\n";
    x
}

/// `<ssd:Connections>` between components (the system's own outputs are the caller's).
fn connections(links: &[Link]) -> String {
    let mut x = String::from("    <ssd:Connections>\n");
    for l in links {
        x += &format!(
            "      <ssd:Connection startElement=\"{}\" startConnector=\"{}\" endElement=\"{}\" endConnector=\"{}\"/>\n",
            escape(&l.from.0),
            escape(&l.from.1),
            escape(&l.to.0),
            escape(&l.to.1)
        );
    }
    x
}

/// The SSD text, after checking every link against the FMUs in `dir`.
pub fn ssd(system: &System, dir: &Path) -> Result<String, String> {
    let vars = component_variables(system, dir)?;
    let links = system.links();
    let mut connectors = link_connectors(&links, &vars)?;
    // The system's own outputs, each the output of a component of the same name.
    let mut outputs = Vec::new();
    for (c, n) in &system.outputs {
        let var = system_output(&vars, c, n)?;
        if outputs.iter().any(|(_, o, _): &(&str, &str, String)| o == n) {
            return Err(format!("two system outputs are called `{n}`"));
        }
        connectors.entry(c).or_default().insert(n, ("output", var.ty.clone()));
        outputs.push((c.as_str(), n.as_str(), var.ty.clone()));
    }
    let mut x = ssd_head(system, "");
    if !outputs.is_empty() {
        x += "    <ssd:Connectors>\n";
        for (_, n, ty) in &outputs {
            x += &format!("      <ssd:Connector name=\"{}\" kind=\"output\"><ssc:{ty}/></ssd:Connector>\n", escape(n));
        }
        x += "    </ssd:Connectors>\n";
    }
    if let Some((_, default)) = &system.parameter_sets {
        x += &format!(
            "    <ssd:ParameterBindings>\n      <ssd:ParameterBinding source=\"resources/{}.ssv\"/>\n    </ssd:ParameterBindings>\n",
            escape(default)
        );
    }
    x += &elements(system, &connectors, |_| String::new());
    x += &connections(&links);
    for (c, n, _) in &outputs {
        x += &format!(
            "      <ssd:Connection startElement=\"{}\" startConnector=\"{}\" endConnector=\"{}\"/>\n",
            escape(c),
            escape(n),
            escape(n)
        );
    }
    x += "    </ssd:Connections>\n  </ssd:System>\n";
    x += &format!(
        "  <ssd:DefaultExperiment startTime=\"{}\" stopTime=\"{}\"/>\n</ssd:SystemStructureDescription>\n",
        system.start_time, system.stop_time
    );
    Ok(x)
}

/// Writes `dir/<name>.ssp` with the SSD and the FMUs, reproducibly (as the FMUs are).
pub fn write(system: &System, dir: &Path) -> Result<PathBuf, String> {
    let text = ssd(system, dir)?;
    let mut entries = vec![("SystemStructure.ssd".to_owned(), text.into_bytes())];
    for set in parameter_sets(system, dir)? {
        entries.push((format!("resources/{}.ssv", set.name), set.text.into_bytes()));
    }
    package(system, dir, entries)
}

/// Writes `dir/<name>.ssp`: `entries`, then the components' FMUs from `dir` under `resources/`.
fn package(system: &System, dir: &Path, mut entries: Vec<crate::archive::Entry>) -> Result<PathBuf, String> {
    for c in &system.components {
        let path = dir.join(&c.fmu);
        let bytes = std::fs::read(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        entries.push((format!("resources/{}", c.fmu), bytes));
    }
    let out = dir.join(format!("{}.ssp", system.name));
    crate::archive::write_zip(&out, &entries)?;
    Ok(out)
}
