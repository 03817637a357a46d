//! The paper's experiments (§7): run every scenario of a list, check the paper's bounds,
//! and print the table and write the plots and CSVs.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{Error, Result};
use crate::metrics::{self, Outcome, Region};
use crate::plots;
use crate::progress::Progress;
use crate::runner::{Record, Simulation};
use crate::scenario::{PlotKind, Scenario};
use crate::system::System;
use crate::table;
use crate::trace::Trace;
use crate::truth;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[allow(dead_code)]
    notes: Option<String>,
    scenarios: Vec<String>,
    #[serde(default)]
    docs: Vec<String>,
}

fn list_file(list: &Path) -> Result<File> {
    let text = std::fs::read_to_string(list).map_err(|e| Error::file(list, e))?;
    serde_json::from_str(&text).map_err(|e| Error::file(list, e))
}

/// The scenario files of a list file (`cosim/data/paper.json`), resolved against it.
pub fn scenario_files(list: &Path) -> Result<Vec<PathBuf>> {
    let dir = list.parent().unwrap_or(Path::new("."));
    Ok(list_file(list)?.scenarios.iter().map(|s| dir.join(s)).collect())
}

/// The plot files (names in the output folder) the list says go into the docs.
pub fn doc_plots(list: &Path) -> Result<Vec<String>> {
    Ok(list_file(list)?.docs)
}

/// Runs one scenario with its FMUs from `fmu_dir`, recording every output; with `show`,
/// draws a progress line on stderr.
pub fn run(s: &Scenario, fmu_dir: &Path, show: bool) -> Result<(Trace, Outcome)> {
    let system = System::load(&s.system, fmu_dir)?;
    let mut sim = Simulation::new(&system, &Record::AllOutputs)?;
    let mut bar = show.then(|| Progress::new(&s.name));
    let trace = sim.run(s.grid, &s.settings, s.init, &mut |f| {
        if let Some(b) = bar.as_mut() {
            b.update(f)
        }
    });
    let trace = match trace {
        Ok(t) => t,
        Err(e) => {
            if let Some(b) = bar {
                b.finish("failed");
            }
            return Err(e);
        }
    };
    let outcome = metrics::evaluate(&trace, s)?;
    if let Some(b) = bar {
        b.finish(if outcome.pass() { "ok" } else { "FAILS the paper's bounds" });
    }
    Ok((trace, outcome))
}

/// Writes the scenario's plots into `dir`, and its errors against its bounds (`<name>_errors.svg`)
/// when it checks tracking or a boundary; returns the files.
pub fn write_plots(s: &Scenario, trace: &Trace, dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, e))?;
    let title = match &s.figure {
        Some(f) => format!("{} (cf. the paper's {f})", s.title),
        None => s.title.clone(),
    };
    let mut out = Vec::new();
    for kind in &s.plots {
        let (file, svg) = match kind {
            PlotKind::Positions => (format!("{}_positions.svg", s.name), plots::positions(trace, &title)?),
            PlotKind::PathXy => (format!("{}_path_xy.svg", s.name), plots::path_xy(trace, &Region::of(s)?, &title)?),
        };
        let path = dir.join(file);
        std::fs::write(&path, svg).map_err(|e| Error::file(&path, e))?;
        out.push(path);
    }
    if s.metrics.tracking.is_some() || s.metrics.boundary.is_some() {
        let path = dir.join(format!("{}_errors.svg", s.name));
        std::fs::write(&path, plots::errors(trace, s, &title)?).map_err(|e| Error::file(&path, e))?;
        out.push(path);
    }
    Ok(out)
}

/// The table's header.
pub fn header() -> Vec<String> {
    [
        "scenario",
        "paper",
        "G_p",
        "orientation",
        "max pos. error (mm)",
        "max rot. error (deg)",
        "bound",
        "boundary reached (s)",
        "kept",
        "max penetration after settle (mm)",
        "max wall energy (mJ)",
        "slave off region (mm)",
        "stick beyond (mm)",
        "progress",
        "result",
    ]
    .map(String::from)
    .to_vec()
}

/// One row of the table.
pub fn row(s: &Scenario, o: &Outcome) -> Vec<String> {
    let gp = s.real("controller", "Gp").map_or("1 (default)".into(), |g| format!("{g}"));
    // The orientation mapping by its name (so3, paper_zyz).
    let orientation = truth::mapping(s).map_or_else(|e| e.to_string(), |m| m.mode().name().to_owned());
    let (pos, rot, bound) = match (o.tracking, s.metrics.tracking) {
        (Some(t), Some(b)) => (
            format!("{:.2}", t.max_pos * 1e3),
            format!("{:.2}", t.max_rot.to_degrees()),
            format!("< {} mm, < {} deg", b.max_pos * 1e3, b.max_rot_deg),
        ),
        _ => (String::new(), String::new(), String::new()),
    };
    let (reached, kept, pen, energy) = match o.boundary {
        Some(b) => (
            b.reached_at.map_or("never".into(), |t| format!("{t:.3}")),
            if b.kept { "yes" } else { "no" }.to_owned(),
            format!("{:.3}", b.max_after_settle * 1e3),
            format!("{:.3}", b.energy_max * 1e3),
        ),
        None => (String::new(), String::new(), String::new(), String::new()),
    };
    let (off, beyond, progress) = match o.fixture {
        Some(f) => (
            format!("{:.3}", f.slave_outside * 1e3),
            format!("{:.2}", f.master_penetration * 1e3),
            s.metrics.fixture.and_then(|x| x.progress).map_or(String::new(), |_| format!("{:.3}", f.progress)),
        ),
        None => (String::new(), String::new(), String::new()),
    };
    vec![
        s.name.clone(),
        s.figure.clone().unwrap_or_default(),
        gp,
        orientation,
        pos,
        rot,
        bound,
        reached,
        kept,
        pen,
        energy,
        off,
        beyond,
        progress,
        if o.pass() { "ok" } else { "FAIL" }.into(),
    ]
}

/// The table of rows as text.
pub fn render(rows: &[Vec<String>]) -> String {
    table::text(&header(), rows)
}
