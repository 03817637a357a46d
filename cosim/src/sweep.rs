//! Parameter sweeps: a base scenario and lists of values for some `component.variable`s;
//! every combination runs, in parallel on worker threads. Each worker loads its own FMU
//! instances once (the FMUs allow many per process) and resets them between runs.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use serde::Deserialize;
use serde_json::Value as Json;

use crate::error::{Error, Result};
use crate::metrics::{self, Outcome};
use crate::runner::{Record, Setting, Simulation};
use crate::scenario::{settings_of, Scenario};
use crate::system::System;

/// One swept parameter.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// `component.variable`.
    pub name: String,
    /// The values it takes.
    pub values: Vec<Json>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[allow(dead_code)]
    notes: Option<String>,
    name: String,
    base: String,
    stop_time: Option<f64>,
    vary: Vec<Axis>,
}

/// A loaded sweep.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// Its name (output file names).
    pub name: String,
    /// The base scenario (with the sweep's stop time).
    pub base: Scenario,
    /// The swept parameters.
    pub axes: Vec<Axis>,
}

/// One finished variation.
#[derive(Clone, Debug)]
pub struct Run {
    /// The swept values, in axis order.
    pub values: Vec<Json>,
    /// Its metrics, or why it failed.
    pub outcome: std::result::Result<Outcome, String>,
}

impl Sweep {
    /// Reads a sweep file; `base` is relative to it.
    pub fn load(path: &Path) -> Result<Sweep> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, e))?;
        let f: File = serde_json::from_str(&text).map_err(|e| Error::file(path, e))?;
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut base = Scenario::load(&dir.join(&f.base))?;
        if let Some(stop) = f.stop_time {
            base.grid.stop = stop;
            base.grid.steps().map_err(|e| Error::file(path, e))?;
        }
        for a in &f.vary {
            split(&a.name).map_err(|e| Error::file(path, e))?;
            if a.values.is_empty() {
                return Err(Error::file(path, format!("`{}` has no values", a.name)));
            }
        }
        Ok(Sweep { name: f.name, base, axes: f.vary })
    }

    /// Every combination of the axes' values (the last axis varies fastest).
    pub fn combinations(&self) -> Vec<Vec<Json>> {
        let mut out = vec![Vec::new()];
        for a in &self.axes {
            out = out
                .into_iter()
                .flat_map(|prefix| a.values.iter().map(move |v| [prefix.clone(), vec![v.clone()]].concat()))
                .collect();
        }
        out
    }

    /// The scenario of one combination.
    pub fn scenario(&self, values: &[Json]) -> Result<Scenario> {
        let mut extra: Vec<Setting> = Vec::new();
        for (a, v) in self.axes.iter().zip(values) {
            let (c, var) = split(&a.name)?;
            extra.extend(settings_of(c, var, v)?);
        }
        Ok(self.base.with(&extra))
    }

    /// Runs every combination on `jobs` threads; `done` is called after each run with the
    /// number finished so far.
    pub fn run(&self, fmu_dir: &Path, jobs: usize, done: &(dyn Fn(usize, usize) + Sync)) -> Result<Vec<Run>> {
        let combos = self.combinations();
        let scenarios: Vec<Scenario> = combos.iter().map(|v| self.scenario(v)).collect::<Result<_>>()?;
        let next = AtomicUsize::new(0);
        let finished = AtomicUsize::new(0);
        let results: Mutex<Vec<Option<std::result::Result<Outcome, String>>>> = Mutex::new(vec![None; combos.len()]);
        let system_file: PathBuf = self.base.system.clone();
        let workers = jobs.clamp(1, combos.len().max(1));
        let worker = || -> Result<()> {
            let system = System::load(&system_file, fmu_dir)?;
            let mut sim = Simulation::new(&system, &Record::AllOutputs)?;
            loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(s) = scenarios.get(k) else { return Ok(()) };
                let outcome = sim
                    .run(s.grid, &s.settings, s.init, &mut |_| {})
                    .and_then(|trace| metrics::evaluate(&trace, s))
                    .map_err(|e| e.to_string());
                results.lock().expect("no worker panics holding the lock")[k] = Some(outcome);
                done(finished.fetch_add(1, Ordering::Relaxed) + 1, combos.len());
            }
        };
        let errors: Vec<Error> = std::thread::scope(|scope| {
            let handles: Vec<_> = (0..workers).map(|_| scope.spawn(worker)).collect();
            handles.into_iter().filter_map(|h| h.join().expect("worker thread").err()).collect()
        });
        if let Some(e) = errors.into_iter().next() {
            return Err(e);
        }
        let results = results.into_inner().expect("lock");
        Ok(combos
            .into_iter()
            .zip(results)
            .map(|(values, r)| Run { values, outcome: r.unwrap_or_else(|| Err("not run".into())) })
            .collect())
    }
}

fn split(name: &str) -> Result<(&str, &str)> {
    name.split_once('.').ok_or_else(|| Error::Spec(format!("`{name}`: expected component.variable")))
}

/// Column names of the sweep table.
pub fn header(sweep: &Sweep) -> Vec<String> {
    let mut h: Vec<String> = sweep.axes.iter().map(|a| a.name.clone()).collect();
    h.extend(
        ["max_err_pos_mm", "max_err_rot_deg", "reached_s", "kept", "max_penetration_after_settle_mm", "pass", "error"]
            .map(String::from),
    );
    h
}

/// The cells of one run's row (numbers in mm, degrees, s).
pub fn cells(run: &Run) -> Vec<String> {
    let num = |x: Option<f64>, k: f64| x.filter(|v| v.is_finite()).map_or(String::new(), |v| format!("{:.3}", v * k));
    let mut c: Vec<String> = run.values.iter().map(|v| v.to_string()).collect();
    match &run.outcome {
        Ok(o) => {
            let t = o.tracking;
            let b = o.boundary;
            c.push(num(t.map(|t| t.max_pos), 1e3));
            c.push(num(t.map(|t| t.max_rot), 180.0 / std::f64::consts::PI));
            c.push(num(b.and_then(|b| b.reached_at), 1.0));
            c.push(b.map_or(String::new(), |b| b.kept.to_string()));
            c.push(num(b.map(|b| b.max_after_settle), 1e3));
            c.push(o.pass().to_string());
            c.push(String::new());
        }
        Err(e) => {
            c.extend(std::iter::repeat_n(String::new(), 5));
            c.push("false".into());
            c.push(e.replace(['\n', ','], " "));
        }
    }
    c
}
