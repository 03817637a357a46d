//! What `teleop-cosim paper` and `contact` keep of a run: a CSV of the selected signals (those
//! the table and the plots read, [`SELECTED`], and the true-pose errors) by default, and on request every output in a
//! compact columnar file, NumPy's `.npz` (a zip of one `.npy` array per signal, `time` first:
//! `numpy.load("out/general_gp1.npz")["controller.x_sd[1]"]`), written with a progress line.
//!
//! `.npz` and not Parquet: the zip crate is here already (the SSP reader), numpy reads it in one
//! call, and the values are the f64 bytes (exact, no number formatting, which is most of what a
//! CSV of every output costs); arrow and parquet would add dozens of crates to every build.

use std::io::Write as _;
use std::path::Path;

use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

use crate::error::{Error, Result};
use crate::metrics::signals;
use crate::progress::Progress;
use crate::scenario::Scenario;
use crate::trace::Trace;
use crate::truth;

/// The signals of the default CSV (arrays by their name: every element), with time first: the
/// controller's outputs the plots and the table read; the tracking errors from the plants' true
/// poses are added as [`TRUE_ERR_POS`] and [`TRUE_ERR_ROT`].
pub const SELECTED: &[&str] = &[
    "time",
    truth::signals::MODE,
    "controller.status",
    "controller.x_m",
    "controller.x_mapped",
    "controller.x_sd",
    "controller.x_s",
    signals::ERR_POS,
    signals::ERR_ROT,
    signals::PENETRATION,
    signals::CONTACT,
    signals::ENERGY,
    "controller.wall.F",
];

/// The column of the translation error from the plants' true poses (the table's), m.
pub const TRUE_ERR_POS: &str = "true.err.pos";
/// The column of the orientation error from the plants' true poses, rad.
pub const TRUE_ERR_ROT: &str = "true.err.rot";

/// The default CSV's trace: the [`SELECTED`] signals and, where the run has them (one anchor),
/// the errors from the true poses.
pub fn default_csv(trace: &Trace, s: &Scenario) -> Trace {
    let kept = selected(trace, SELECTED);
    let Ok(e) = truth::errors(trace, s) else { return kept };
    let mut names = kept.names().to_vec();
    names.extend([TRUE_ERR_POS.to_owned(), TRUE_ERR_ROT.to_owned()]);
    let mut out = Trace::with_capacity(names, kept.len());
    for k in 0..kept.len() {
        out.push(kept.row(k).iter().copied().chain([e.pos[k], e.rot[k]]));
    }
    out
}

/// Whether column `column` is signal `name` or one of its elements (`name[i]`).
fn is_signal(column: &str, name: &str) -> bool {
    column == name || column.strip_prefix(name).is_some_and(|rest| rest.starts_with('['))
}

/// The columns of `trace` that are `names` (arrays: every element), in the trace's order.
pub fn selected(trace: &Trace, names: &[&str]) -> Trace {
    let keep: Vec<usize> =
        (0..trace.names().len()).filter(|&i| names.iter().any(|n| is_signal(&trace.names()[i], n))).collect();
    let mut out = Trace::with_capacity(keep.iter().map(|&i| trace.names()[i].clone()).collect(), trace.len());
    for k in 0..trace.len() {
        let row = trace.row(k);
        out.push(keep.iter().map(|&i| row[i]));
    }
    out
}

/// One `.npy` file (format 1.0) of a little-endian f64 vector.
fn npy(values: impl ExactSizeIterator<Item = f64>) -> Vec<u8> {
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({},), }}", values.len());
    // Magic (6), version (2), header length (2), then the header padded with spaces and ended
    // by a newline so that the data starts at a multiple of 64 bytes.
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * values.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for v in values {
        out.extend_from_slice(&v.to_le_bytes());
    }
    out
}

/// Writes every column of `trace` to `path` as `.npz`, with a progress line labelled `label`.
pub fn write_npz(trace: &Trace, path: &Path, label: &str) -> Result<()> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, e))?;
    }
    let file = std::fs::File::create(path).map_err(|e| Error::file(path, e))?;
    let mut zip = ZipWriter::new(std::io::BufWriter::new(file));
    // Deflate at its fastest level: constant columns (parameters, flags) shrink to nothing.
    let options =
        SimpleFileOptions::default().compression_method(CompressionMethod::Deflated).compression_level(Some(1));
    let zerr = |e: zip::result::ZipError| Error::file(path, e);
    let mut bar = Progress::new(label);
    let n = trace.names().len();
    for (i, name) in trace.names().iter().enumerate() {
        zip.start_file(format!("{name}.npy"), options).map_err(zerr)?;
        let column = (0..trace.len()).map(|k| trace.row(k)[i]);
        zip.write_all(&npy(column)).map_err(|e| Error::file(path, e))?;
        bar.update((i + 1) as f64 / n as f64);
    }
    zip.finish().map_err(zerr)?.flush().map_err(|e| Error::file(path, e))?;
    bar.finish(&format!("{}", path.display()));
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_npy_header_is_aligned_and_the_data_exact() {
        let b = npy([1.5, -0.0, f64::MAX].into_iter());
        let len = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!((10 + len) % 64, 0);
        assert!(std::str::from_utf8(&b[10..10 + len]).unwrap().contains("'shape': (3,)"));
        assert_eq!(&b[10 + len..10 + len + 8], &1.5f64.to_le_bytes());
        assert_eq!(b.len(), 10 + len + 24);
    }

    #[test]
    fn arrays_are_selected_by_their_name() {
        assert!(is_signal("controller.x_sd[2]", "controller.x_sd"));
        assert!(is_signal("time", "time"));
        assert!(!is_signal("controller.x_sd_extra", "controller.x_sd"));
        assert!(!is_signal("controller.x_s[1]", "controller.x_sd"));
    }
}
