//! A scenario file (`cosim/data/scenarios/*.json`): which system, the time grid, parameters
//! per component, the metrics to compute and the plots to draw.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use serde_json::Value as Json;

use crate::component::Value;
use crate::error::{Error, Result};
use crate::runner::{Grid, Init, Setting};

/// The paper's bounds on tracking (§7: "less than 5 mm and 5 degrees").
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct TrackingSpec {
    /// Bound on the max translation error `err.pos`, m.
    pub max_pos: f64,
    /// Bound on the max orientation error `err.rot`, degrees (as the paper states it).
    pub max_rot_deg: f64,
}

/// The virtual-boundary criteria.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct BoundarySpec {
    /// The mapped stick point must be inside (penetration <= `tolerance`) by this time, s.
    pub reach_within: f64,
    /// Penetration still counted as inside, m (a light grip rests on the wall).
    pub tolerance: f64,
    /// At the start the point must be at least this far beyond the boundary, m.
    pub start_outside: f64,
}

/// Where the slave must get to, and by when.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ReachSpec {
    /// By this time, s.
    pub within: f64,
    /// This close to the region, m.
    pub tolerance: f64,
}

/// The stick's image pressed beyond a wall by a known force: it goes about `force / k1` deep.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct PenetrationSpec {
    /// The hand's force, N.
    pub force: f64,
    /// The wall's stiffness, N/m.
    pub k1: f64,
    /// Allowed relative difference from `force / k1`.
    pub tolerance: f64,
}

/// The fixture criteria: the slave (the plant's true tool point) held to the region.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct FixtureSpec {
    /// The criteria hold from this time on, s.
    pub from: f64,
    /// The slave is never farther than this beyond the region (off a guide), m.
    pub slave_within: f64,
    /// The slave gets to the region in time.
    #[serde(default)]
    pub reach: Option<ReachSpec>,
    /// The stick's image goes about `force / k1` deep.
    #[serde(default)]
    pub penetration: Option<PenetrationSpec>,
    /// The slave's angle about the region's axis is at least this share of the stick image's.
    #[serde(default)]
    pub progress: Option<f64>,
}

/// The contact criteria: the tool on the object `env[1]` of the Chula III, pressed by the
/// hand (operator task 7).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ContactSpec {
    /// The steady window: from this time to the end of the run, s.
    pub from: f64,
    /// The contact force's mean is within this share of the hand's force over `Kf`.
    pub tolerance: f64,
    /// Its standard deviation is at most this share of its mean.
    pub oscillation: f64,
    /// The tool bounces no longer than this after its first touch, s (impact runs).
    #[serde(default)]
    pub bounce_within: Option<f64>,
}

/// Which metrics a scenario computes.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct MetricsSpec {
    /// Metrics ignore the first `settle` seconds (the start transient), s.
    pub settle: f64,
    /// Tracking error bounds, if checked.
    pub tracking: Option<TrackingSpec>,
    /// Boundary criteria, if checked.
    pub boundary: Option<BoundarySpec>,
    /// Fixture criteria, if checked.
    #[serde(default)]
    pub fixture: Option<FixtureSpec>,
    /// Contact criteria, if checked.
    #[serde(default)]
    pub contact: Option<ContactSpec>,
}

/// Plots a scenario asks for.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum PlotKind {
    /// Master (mapped) and slave positions x, y, z over time, mm (the paper's Figs. 11-13).
    Positions,
    /// The path in the x-y plane against the boundary.
    PathXy,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct File {
    #[allow(dead_code)]
    notes: Option<String>,
    name: String,
    title: String,
    figure: Option<String>,
    system: String,
    start_time: f64,
    stop_time: f64,
    step: f64,
    #[serde(default)]
    init: Init,
    /// Parameter sets (files of their own, relative to the scenario's folder) whose settings
    /// come before the scenario's own.
    #[serde(default)]
    include: Vec<String>,
    parameters: serde_json::Map<String, Json>,
    metrics: MetricsSpec,
    #[serde(default)]
    plots: Vec<PlotKind>,
}

/// A loaded scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct Scenario {
    /// Short name (file names of its outputs).
    pub name: String,
    /// One-line description.
    pub title: String,
    /// The paper's figure it corresponds to, if any.
    pub figure: Option<String>,
    /// The system file, resolved against the scenario's folder.
    pub system: PathBuf,
    /// The time grid.
    pub grid: Grid,
    /// How inputs start.
    pub init: Init,
    /// Parameters, arrays expanded to `name[i]`.
    pub settings: Vec<Setting>,
    /// Metrics to compute.
    pub metrics: MetricsSpec,
    /// Plots to draw.
    pub plots: Vec<PlotKind>,
}

fn scalar(component: &str, variable: &str, v: &Json) -> Result<Value> {
    match v {
        Json::Bool(b) => Ok(Value::Boolean(*b)),
        Json::Number(n) => match n.as_i64() {
            Some(i) if i32::try_from(i).is_ok() => Ok(Value::Integer(i as i32)),
            _ => n
                .as_f64()
                .map(Value::Real)
                .ok_or_else(|| Error::Spec(format!("{component}.{variable}: bad number {n}"))),
        },
        other => Err(Error::Spec(format!("{component}.{variable}: expected a number, Boolean or list, got {other}"))),
    }
}

/// The settings of one `component.variable = value` (a list sets `variable[1..n]`).
pub fn settings_of(component: &str, variable: &str, v: &Json) -> Result<Vec<Setting>> {
    let one = |name: String, x: &Json| -> Result<Setting> {
        Ok(Setting { component: component.to_owned(), value: scalar(component, &name, x)?, variable: name })
    };
    match v {
        Json::Array(items) => items.iter().enumerate().map(|(i, x)| one(format!("{variable}[{}]", i + 1), x)).collect(),
        x => Ok(vec![one(variable.to_owned(), x)?]),
    }
}

/// A file of parameters that scenarios include (`include`): a calibration, say.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ParameterSet {
    #[allow(dead_code)]
    notes: Option<String>,
    parameters: serde_json::Map<String, Json>,
}

/// The settings of a `parameters` object (`component: {variable: value}`) of the file `path`.
fn settings_from(path: &Path, parameters: &serde_json::Map<String, Json>) -> Result<Vec<Setting>> {
    let mut settings = Vec::new();
    for (component, vars) in parameters {
        let vars =
            vars.as_object().ok_or_else(|| Error::file(path, format!("parameters.{component} must be an object")))?;
        for (variable, v) in vars {
            settings.extend(settings_of(component, variable, v).map_err(|e| Error::file(path, e))?);
        }
    }
    Ok(settings)
}

impl Scenario {
    /// Reads a scenario file.
    pub fn load(path: &Path) -> Result<Scenario> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::file(path, e))?;
        let f: File = serde_json::from_str(&text).map_err(|e| Error::file(path, e))?;
        let base = path.parent().unwrap_or(Path::new("."));
        let mut settings = Vec::new();
        for set in &f.include {
            let set_path = base.join(set);
            let text = std::fs::read_to_string(&set_path).map_err(|e| Error::file(&set_path, e))?;
            let p: ParameterSet = serde_json::from_str(&text).map_err(|e| Error::file(&set_path, e))?;
            settings.extend(settings_from(&set_path, &p.parameters)?);
        }
        for s in settings_from(path, &f.parameters)? {
            // Each fact once: a scenario does not silently override what it includes.
            if settings.iter().any(|o: &Setting| o.component == s.component && o.variable == s.variable) {
                return Err(Error::file(
                    path,
                    format!("{}.{} is set here and in an included set", s.component, s.variable),
                ));
            }
            settings.push(s);
        }
        let grid = Grid { start: f.start_time, stop: f.stop_time, step: f.step };
        grid.steps().map_err(|e| Error::file(path, e))?;
        Ok(Scenario {
            name: f.name,
            title: f.title,
            figure: f.figure,
            system: base.join(f.system),
            grid,
            init: f.init,
            settings,
            metrics: f.metrics,
            plots: f.plots,
        })
    }

    /// The value set for `component.variable`, if the scenario sets it.
    pub fn setting(&self, component: &str, variable: &str) -> Option<Value> {
        self.settings.iter().rev().find(|s| s.component == component && s.variable == variable).map(|s| s.value)
    }

    /// A Real-valued setting (Integers convert), or an error naming it.
    pub fn real(&self, component: &str, variable: &str) -> Result<f64> {
        match self.setting(component, variable) {
            Some(Value::Real(x)) => Ok(x),
            Some(Value::Integer(i)) => Ok(f64::from(i)),
            _ => Err(Error::Spec(format!("scenario `{}` must set {component}.{variable} (a number)", self.name))),
        }
    }

    /// Replaces or adds settings (later ones win), e.g. a sweep's variation.
    pub fn with(&self, extra: &[Setting]) -> Scenario {
        let mut s = self.clone();
        s.settings.retain(|old| !extra.iter().any(|e| e.component == old.component && e.variable == old.variable));
        s.settings.extend_from_slice(extra);
        s
    }
}
