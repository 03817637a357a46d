//! Writes the `.fmu` zip reproducibly: fixed entry order, timestamps and permissions.

use std::io::Write;
use std::path::{Path, PathBuf};

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, DateTime, ZipWriter};

use crate::library::Documents;

/// The entries of an FMU, in archive order: `(name inside the zip, bytes)`.
pub fn entries(
    id: &str,
    docs: &Documents,
    binary: &[u8],
    resources: &[(String, PathBuf)],
) -> Result<Vec<(String, Vec<u8>)>, String> {
    let mut out = vec![
        ("modelDescription.xml".to_owned(), docs.xml.clone().into_bytes()),
        (format!("binaries/linux64/{id}.so"), binary.to_vec()),
        ("documentation/index.html".to_owned(), docs.html.clone().into_bytes()),
    ];
    for (name, path) in resources {
        let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
        out.push((format!("resources/{name}"), bytes));
    }
    Ok(out)
}

/// Writes the FMU; the same inputs give the same bytes.
pub fn write_fmu(
    path: &Path,
    id: &str,
    docs: &Documents,
    binary: &[u8],
    resources: &[(String, PathBuf)],
) -> Result<(), String> {
    let mut zip = ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let options = SimpleFileOptions::default()
        .compression_method(CompressionMethod::Deflated)
        .last_modified_time(DateTime::default())
        .unix_permissions(0o644);
    let zerr = |e: zip::result::ZipError| format!("{}: {e}", path.display());
    for (name, bytes) in entries(id, docs, binary, resources)? {
        zip.start_file(name, options).map_err(zerr)?;
        zip.write_all(&bytes).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    let bytes = zip.finish().map_err(zerr)?.into_inner();
    std::fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}
