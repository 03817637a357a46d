//! The recorded signals of a run: one row per communication point, `time` first, then one
//! column per signal (`component.variable`); CSV out and in.

use std::fmt::Write as _;
use std::path::Path;

use crate::error::{Error, Result};

/// Recorded signals, row-major. Integers and Booleans are stored as f64 (0/1 for Booleans).
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    names: Vec<String>,
    data: Vec<f64>,
}

impl Trace {
    /// An empty trace with these column names (the first should be `time`), with room for
    /// `rows` rows so that recording does not allocate.
    pub fn with_capacity(names: Vec<String>, rows: usize) -> Trace {
        let data = Vec::with_capacity(rows * names.len());
        Trace { names, data }
    }

    /// Column names.
    pub fn names(&self) -> &[String] {
        &self.names
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.data.len().checked_div(self.names.len()).unwrap_or(0)
    }

    /// No rows.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Appends a row; `row.len()` must equal the number of columns.
    pub fn push(&mut self, row: impl IntoIterator<Item = f64>) {
        let before = self.data.len();
        self.data.extend(row);
        debug_assert_eq!(self.data.len() - before, self.names.len());
    }

    /// The index of a column.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// A column by name, or an error naming it.
    pub fn column(&self, name: &str) -> Result<Vec<f64>> {
        let i = self.index(name).ok_or_else(|| Error::Spec(format!("the trace has no signal `{name}`")))?;
        Ok(self.data.chunks_exact(self.names.len()).map(|r| r[i]).collect())
    }

    /// Row `k`.
    pub fn row(&self, k: usize) -> &[f64] {
        let n = self.names.len();
        &self.data[k * n..(k + 1) * n]
    }

    /// The CSV text: a header line, then rows; numbers in Rust's shortest exact form, plain or
    /// with an exponent, whichever is shorter (`1e-10`, not `0.0000000001`).
    pub fn to_csv(&self) -> String {
        let mut s = self.names.join(",");
        s.push('\n');
        let mut sci = String::new();
        for row in self.data.chunks_exact(self.names.len()) {
            for (i, v) in row.iter().enumerate() {
                if i > 0 {
                    s.push(',');
                }
                let start = s.len();
                let _ = write!(s, "{v}");
                if s.len() - start > 8 {
                    sci.clear();
                    let _ = write!(sci, "{v:e}");
                    if sci.len() < s.len() - start {
                        s.truncate(start);
                        s.push_str(&sci);
                    }
                }
            }
            s.push('\n');
        }
        s
    }

    /// Writes [`Trace::to_csv`] to `path` (creating its folder).
    pub fn write_csv(&self, path: &Path) -> Result<()> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, e))?;
        }
        std::fs::write(path, self.to_csv()).map_err(|e| Error::file(path, e))
    }

    /// Parses CSV text as written by [`Trace::to_csv`].
    pub fn from_csv(text: &str) -> Result<Trace> {
        let mut lines = text.lines();
        let header = lines.next().ok_or_else(|| Error::Spec("empty CSV".into()))?;
        let names: Vec<String> = header.split(',').map(str::to_owned).collect();
        let mut data = Vec::new();
        for (k, line) in lines.enumerate() {
            let before = data.len();
            for cell in line.split(',') {
                data.push(cell.trim().parse::<f64>().map_err(|_| Error::Spec(format!("CSV row {}: `{cell}`", k + 2)))?);
            }
            if data.len() - before != names.len() {
                return Err(Error::Spec(format!(
                    "CSV row {} has {} cells, the header {}",
                    k + 2,
                    data.len() - before,
                    names.len()
                )));
            }
        }
        Ok(Trace { names, data })
    }
}
