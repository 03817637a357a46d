//! The packaged FMUs as an importer sees them: `dist/<id>.fmu` unpacked once into
//! `target/fuzz-fmus/<id>/`, and what the fuzzer needs of `modelDescription.xml`.

use std::fs;
use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use quick_xml::events::Event;
use quick_xml::Reader;

/// The four FMUs of the system, by model identifier.
pub const MODELS: [&str; 4] = ["teleop_controller", "master_arm", "chula3", "operator"];

/// The FMI base type of a variable.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Type {
    /// `Real`.
    Real,
    /// `Integer` (and `Enumeration`).
    Integer,
    /// `Boolean`.
    Boolean,
    /// `String`.
    String,
}

/// One scalar variable.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// Its name.
    pub name: String,
    /// Its value reference.
    pub vr: u32,
    /// Its type.
    pub ty: Type,
    /// `parameter`, `input`, `output`, `local`, `independent`, `calculatedParameter`.
    pub causality: String,
    /// `constant`, `fixed`, `tunable`, `discrete`, `continuous`.
    pub variability: String,
    /// Its start value as written (none where the standard forbids one).
    pub start: Option<String>,
}

/// What the fuzzer needs of one FMU.
#[derive(Clone, Debug)]
pub struct ModelInfo {
    /// The model identifier (the library's file name).
    pub id: String,
    /// The GUID the binary checks at instantiation.
    pub guid: String,
    /// `DefaultExperiment/@stepSize`, if given.
    pub step: Option<f64>,
    /// Every variable, in document order.
    pub variables: Vec<Variable>,
    /// The unpacked FMU.
    pub dir: PathBuf,
}

impl ModelInfo {
    /// Parses `modelDescription.xml` of the FMU unpacked in `dir`.
    pub fn read(dir: &Path) -> Result<ModelInfo, String> {
        let path = dir.join("modelDescription.xml");
        let xml = fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        parse(&xml, dir).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The shared library of this platform.
    pub fn library(&self) -> PathBuf {
        self.dir.join("binaries").join("linux64").join(format!("{}.so", self.id))
    }

    /// The `file:` URI of the resources folder.
    pub fn resource_uri(&self) -> String {
        format!("file://{}", self.dir.join("resources").display())
    }

    /// The variables of type `ty`.
    pub fn of_type(&self, ty: Type) -> impl Iterator<Item = &Variable> {
        self.variables.iter().filter(move |v| v.ty == ty)
    }
}

fn attrs(e: &quick_xml::events::BytesStart<'_>) -> Result<Vec<(String, String)>, String> {
    e.attributes()
        .map(|a| {
            let a = a.map_err(|e| e.to_string())?;
            let key = a.key.as_ref().to_owned();
            let value = a.normalized_value(quick_xml::XmlVersion::Explicit1_0).map_err(|e| e.to_string())?.into_owned();
            Ok((key, value))
        })
        .collect()
}

fn get<'a>(a: &'a [(String, String)], key: &str) -> Option<&'a str> {
    a.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

fn parse(xml: &str, dir: &Path) -> Result<ModelInfo, String> {
    let mut reader = Reader::from_str(xml);
    let mut info =
        ModelInfo { id: String::new(), guid: String::new(), step: None, variables: Vec::new(), dir: dir.into() };
    let mut current: Option<Variable> = None;
    loop {
        match reader.read_event().map_err(|e| e.to_string())? {
            Event::Eof => break,
            Event::Start(e) | Event::Empty(e) => {
                let a = attrs(&e)?;
                match e.name().as_ref() {
                    "fmiModelDescription" => info.guid = get(&a, "guid").unwrap_or_default().to_owned(),
                    "CoSimulation" => info.id = get(&a, "modelIdentifier").unwrap_or_default().to_owned(),
                    "DefaultExperiment" => info.step = get(&a, "stepSize").and_then(|s| s.parse().ok()),
                    "ScalarVariable" => {
                        current = Some(Variable {
                            name: get(&a, "name").unwrap_or_default().to_owned(),
                            vr: get(&a, "valueReference")
                                .and_then(|s| s.parse().ok())
                                .ok_or("a variable without valueReference")?,
                            ty: Type::Real,
                            causality: get(&a, "causality").unwrap_or("local").to_owned(),
                            variability: get(&a, "variability").unwrap_or("continuous").to_owned(),
                            start: None,
                        })
                    }
                    tag @ ("Real" | "Integer" | "Enumeration" | "Boolean" | "String") => {
                        if let Some(v) = current.as_mut() {
                            v.ty = match tag {
                                "Real" => Type::Real,
                                "Integer" | "Enumeration" => Type::Integer,
                                "Boolean" => Type::Boolean,
                                _ => Type::String,
                            };
                            v.start = get(&a, "start").map(str::to_owned);
                        }
                    }
                    _ => {}
                }
            }
            Event::End(e) if e.name().as_ref() == "ScalarVariable" => {
                info.variables.extend(current.take());
            }
            _ => {}
        }
    }
    if info.id.is_empty() || info.guid.is_empty() || info.variables.is_empty() {
        return Err("no CoSimulation modelIdentifier, GUID or variables".into());
    }
    Ok(info)
}

/// The workspace root (this crate is `tests/fuzz`).
pub fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

static UNPACK: Mutex<()> = Mutex::new(());

/// `dist/<id>.fmu` unpacked (again, if the archive is newer) into `target/fuzz-fmus/<id>/`.
pub fn unpacked(id: &str) -> Result<ModelInfo, String> {
    let _guard = UNPACK.lock().unwrap_or_else(|e| e.into_inner());
    let root = workspace_root();
    let fmu = root.join("dist").join(format!("{id}.fmu"));
    let meta =
        fs::metadata(&fmu).map_err(|e| format!("{}: {e} (package the FMUs first: cargo xtask dist)", fmu.display()))?;
    let dir = root.join("target").join("fuzz-fmus").join(id);
    let stamp = dir.join(".unpacked-from");
    let want = format!("{:?} {}", meta.modified().ok(), meta.len());
    if fs::read_to_string(&stamp).ok().as_deref() != Some(want.as_str()) {
        let _ = fs::remove_dir_all(&dir);
        let file = fs::File::open(&fmu).map_err(|e| format!("{}: {e}", fmu.display()))?;
        let mut zip = zip::ZipArchive::new(file).map_err(|e| format!("{}: {e}", fmu.display()))?;
        for i in 0..zip.len() {
            let mut entry = zip.by_index(i).map_err(|e| e.to_string())?;
            let Some(rel) = entry.enclosed_name() else {
                return Err(format!("{}: unsafe path in archive", fmu.display()));
            };
            let out = dir.join(rel);
            if entry.is_dir() {
                fs::create_dir_all(&out).map_err(|e| e.to_string())?;
                continue;
            }
            if let Some(parent) = out.parent() {
                fs::create_dir_all(parent).map_err(|e| e.to_string())?;
            }
            let mut bytes = Vec::new();
            entry.read_to_end(&mut bytes).map_err(|e| e.to_string())?;
            fs::write(&out, bytes).map_err(|e| format!("{}: {e}", out.display()))?;
        }
        fs::write(&stamp, want).map_err(|e| e.to_string())?;
    }
    ModelInfo::read(&dir)
}
