//! Writes the `.fmu` zip reproducibly: fixed entry order, timestamps and permissions.

use std::io::Write;
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

use crate::library::Documents;

/// A file of an FMU: `(name inside the zip, bytes)`.
pub type Entry = (String, Vec<u8>);

/// The entries of an FMU, in archive order: the XML, the `binaries` (each already named by
/// its platform, see [`crate::platform::Platform::entry`]), the icon, the documentation, the
/// resources.
pub fn entries(docs: &Documents, binaries: &[Entry], resources: &[(String, PathBuf)]) -> Result<Vec<Entry>, String> {
    let mut out = vec![("modelDescription.xml".to_owned(), docs.xml.clone().into_bytes())];
    out.extend(binaries.iter().cloned());
    if !docs.icon.is_empty() {
        out.push(("model.png".to_owned(), docs.icon.clone()));
    }
    out.push(("documentation/index.html".to_owned(), docs.html.clone().into_bytes()));
    for (name, path) in resources {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        out.push((format!("resources/{name}"), bytes));
    }
    Ok(out)
}

/// Writes the FMU; the same inputs give the same bytes.
pub fn write_fmu(
    path: &Path,
    docs: &Documents,
    binaries: &[Entry],
    resources: &[(String, PathBuf)],
) -> Result<(), String> {
    write_zip(path, &entries(docs, binaries, resources)?)
}

/// Writes a zip of `entries` in their order, with fixed timestamps and permissions.
pub fn write_zip(path: &Path, entries: &[Entry]) -> Result<(), String> {
    let mut zip = ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644);
    let zerr = |e: zip::result::ZipError| format!("{}: {e}", path.display());
    for (name, bytes) in entries {
        zip.start_file(name, options).map_err(zerr)?;
        zip.write_all(bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let bytes = zip.finish().map_err(zerr)?.into_inner();
    std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Read;

    fn docs() -> Documents {
        Documents {
            xml_integer_codes: String::new(),
            xml: "<x guid=\"{g}\"/>".into(),
            html: "<html/>".into(),
            guid: "{g}".into(),
            interface: String::new(),
            icon: b"\x89PNG icon".to_vec(),
        }
    }

    #[test]
    fn the_same_inputs_give_the_same_bytes_and_read_back() {
        let dir = std::env::temp_dir().join(format!("xtask-archive-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let res = dir.join("table.json");
        std::fs::write(&res, b"{\"a\": 1}").unwrap();
        let resources = vec![("data/table.json".to_owned(), res.clone())];
        let (a, b) = (dir.join("a.fmu"), dir.join("b.fmu"));
        let binaries = [
            ("binaries/linux64/m.so".to_owned(), b"\x7fELF binary".to_vec()),
            ("binaries/win64/m.dll".to_owned(), b"MZ binary".to_vec()),
        ];
        write_fmu(&a, &docs(), &binaries, &resources).unwrap();
        std::thread::sleep(std::time::Duration::from_millis(1100)); // a later clock changes nothing
        write_fmu(&b, &docs(), &binaries, &resources).unwrap();
        let bytes = std::fs::read(&a).unwrap();
        assert_eq!(bytes, std::fs::read(&b).unwrap());

        let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
        assert_eq!(zip.len(), 6);
        let mut found = Vec::new();
        for i in 0..zip.len() {
            let mut f = zip.by_index(i).unwrap();
            let name = f.name().unwrap().into_owned();
            assert_eq!(f.last_modified(), Some(DateTime::default()), "{name}");
            let mut content = Vec::new();
            f.read_to_end(&mut content).unwrap();
            found.push((name, content));
        }
        assert_eq!(
            found,
            vec![
                ("modelDescription.xml".to_owned(), b"<x guid=\"{g}\"/>".to_vec()),
                ("binaries/linux64/m.so".to_owned(), b"\x7fELF binary".to_vec()),
                ("binaries/win64/m.dll".to_owned(), b"MZ binary".to_vec()),
                ("model.png".to_owned(), b"\x89PNG icon".to_vec()),
                ("documentation/index.html".to_owned(), b"<html/>".to_vec()),
                ("resources/data/table.json".to_owned(), b"{\"a\": 1}".to_vec()),
            ]
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
