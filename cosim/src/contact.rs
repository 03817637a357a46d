//! The contact experiments: the Chula III's tool lowered onto a table (its environment's
//! object `env[1]`) and pressed by the hand (operator task 7), with force feedback from its
//! wrist sensor. What they measure, from the plants' true signals: the steady contact force
//! against the hand's force over `Kf`, its oscillation, time off the table, the first touch's
//! speed and peak force, how long the tool bounces, and the passivity observer's least energy.

use crate::error::{Error, Result};
use crate::scenario::{ContactSpec, Scenario};
use crate::table;
use crate::trace::Trace;

/// Column names the contact metrics read.
pub mod signals {
    /// The environment's true force on the tool, N (base frame).
    pub const CONTACT_F: [&str; 3] = ["chula3.contact.F[1]", "chula3.contact.F[2]", "chula3.contact.F[3]"];
    /// The tool touches an object.
    pub const CONTACT: &str = "chula3.contact.active";
    /// The hand's force on the stick, N (master base frame).
    pub const HAND_F: [&str; 3] = ["operator.hand.F[1]", "operator.hand.F[2]", "operator.hand.F[3]"];
    /// The tool's true position, m.
    pub const TOOL: [&str; 3] = ["chula3.x[1]", "chula3.x[2]", "chula3.x[3]"];
    /// The force-feedback channel's observed energy, J.
    pub const ENERGY: &str = "controller.passivity.energy";
}

/// A contact run's measures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Mean contact force along the table's normal over the steady window, N.
    pub force: f64,
    /// Its standard deviation, N.
    pub sd: f64,
    /// Mean hand force into the table (along minus the normal) over the window, N.
    pub hand: f64,
    /// The force scale the run used.
    pub kf: f64,
    /// `force / (hand / Kf) - 1`.
    pub error: f64,
    /// Time off the table within the window, s.
    pub off: f64,
    /// First touch, s (None: never touched).
    pub first_touch: Option<f64>,
    /// The tool's speed into the table over the step before the first touch, m/s.
    pub impact_speed: f64,
    /// Largest contact force along the normal, N.
    pub peak: f64,
    /// From the first touch to the last time the tool left the table, s (0: never left).
    pub bouncing: f64,
    /// Least energy of the passivity observer over the run, J.
    pub least_energy: f64,
    /// Every criterion holds.
    pub pass: bool,
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// The table's unit normal (`env[1].axis`).
fn normal(s: &Scenario) -> Result<[f64; 3]> {
    let mut a = [0.0; 3];
    for (k, x) in a.iter_mut().enumerate() {
        *x = s.real("chula3", &format!("env[1].axis[{}]", k + 1))?;
    }
    let n = dot(a, a).sqrt();
    if n.is_nan() || n <= 0.0 {
        return Err(Error::Spec(format!("scenario `{}`: env[1].axis is zero", s.name)));
    }
    Ok(a.map(|x| x / n))
}

/// The contact metrics of a run of `s`.
pub fn evaluate(trace: &Trace, s: &Scenario, spec: &ContactSpec) -> Result<Contact> {
    let n = normal(s)?;
    let kf = s.real("controller", "Kf").unwrap_or(1.0);
    let time = trace.column("time")?;
    let cols = |names: [&str; 3]| -> Result<Vec<Vec<f64>>> { names.iter().map(|c| trace.column(c)).collect() };
    let (force, hand, tool) = (cols(signals::CONTACT_F)?, cols(signals::HAND_F)?, cols(signals::TOOL)?);
    let at = |c: &Vec<Vec<f64>>, i: usize| [c[0][i], c[1][i], c[2][i]];
    let active = trace.column(signals::CONTACT)?;
    let energy = trace.column(signals::ENERGY)?;
    let t0 = time.first().copied().unwrap_or(0.0);
    let from = time.iter().position(|&t| t >= t0 + spec.from).unwrap_or(time.len());
    if from + 1 >= time.len() {
        return Err(Error::Spec(format!("scenario `{}` ends before its contact window at {} s", s.name, spec.from)));
    }
    let normal_force: Vec<f64> = (0..time.len()).map(|i| dot(at(&force, i), n)).collect();
    let window = &normal_force[from..];
    let count = window.len() as f64;
    let mean = window.iter().sum::<f64>() / count;
    let sd = (window.iter().map(|f| (f - mean) * (f - mean)).sum::<f64>() / count).sqrt();
    let pressed = (from..time.len()).map(|i| -dot(at(&hand, i), n)).sum::<f64>() / count;
    let step = time[1] - time[0];
    let off = active[from..].iter().filter(|&&a| a < 0.5).count() as f64 * step;
    let first = active.iter().position(|&a| a >= 0.5);
    let impact_speed = match first {
        Some(i) if i > 0 => -dot([0, 1, 2].map(|k| tool[k][i] - tool[k][i - 1]), n) / (time[i] - time[i - 1]),
        _ => 0.0,
    };
    let last_off = first.and_then(|i| (i..time.len()).rev().find(|&k| active[k] < 0.5));
    let bouncing = match (first, last_off) {
        (Some(i), Some(k)) => time[k] - time[i],
        _ => 0.0,
    };
    let want = pressed / kf;
    let error = mean / want - 1.0;
    let pass = first.is_some()
        && error.abs() <= spec.tolerance
        && sd <= spec.oscillation * mean
        && off == 0.0
        && spec.bounce_within.is_none_or(|b| bouncing <= b);
    Ok(Contact {
        force: mean,
        sd,
        hand: pressed,
        kf,
        error,
        off,
        first_touch: first.map(|i| time[i]),
        impact_speed,
        peak: normal_force.iter().copied().fold(0.0, f64::max),
        bouncing,
        least_energy: energy.iter().copied().fold(f64::INFINITY, f64::min),
        pass,
    })
}

/// The contact table's header.
pub fn header() -> Vec<String> {
    [
        "scenario",
        "k (N/m)",
        "G_p",
        "Kf",
        "mode",
        "hand (N)",
        "contact (N)",
        "error (%)",
        "oscillation (% of mean)",
        "off the table (ms)",
        "touch speed (m/s)",
        "peak (N)",
        "bouncing (s)",
        "least energy (mJ)",
        "result",
    ]
    .map(String::from)
    .to_vec()
}

/// One row of the contact table.
pub fn row(s: &Scenario, c: &Contact) -> Vec<String> {
    let setting = |component: &str, name: &str, default: &str| {
        s.real(component, name).map_or(default.to_owned(), |v| format!("{v}"))
    };
    vec![
        s.name.clone(),
        setting("chula3", "env[1].stiffness", "?"),
        setting("controller", "Gp", "1"),
        setting("controller", "Kf", "1"),
        setting("controller", "force_feedback", "0"),
        format!("{:.2}", c.hand),
        format!("{:.2}", c.force),
        format!("{:+.1}", c.error * 100.0),
        format!("{:.1}", c.sd / c.force.abs().max(f64::MIN_POSITIVE) * 100.0),
        format!("{:.0}", c.off * 1e3),
        format!("{:.3}", c.impact_speed),
        format!("{:.1}", c.peak),
        format!("{:.3}", c.bouncing),
        format!("{:.2}", c.least_energy * 1e3),
        if c.pass { "ok" } else { "FAIL" }.into(),
    ]
}

/// The table of rows as text.
pub fn render(rows: &[Vec<String>]) -> String {
    table::text(&header(), rows)
}
