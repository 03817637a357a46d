//! The paper's tracking errors from the plants' true poses: the master stick's pose as the
//! `master_arm` FMU outputs it (`x`, `R`), mapped as the controller maps it (its `G_p`, `G_r`,
//! orientation mode and mapping frames, anchored where it anchored), against the Chula III
//! tool's pose as the `chula3` FMU outputs it. The controller's own `err.pos`, `err.rot` come
//! from its encoder readings; these do not trust them.

use teleop_core::mapping::{Mapping, MappingFrame, MappingFrames, OrientationMode, PositionGain};
use teleop_core::math::{rot_from_row_major, rotation_angle, Pose, Vec3};
use teleop_core::params::defaults;
use teleop_core::tick::Mode;

use crate::component::Value;
use crate::error::{Error, Result};
use crate::scenario::Scenario;
use crate::trace::Trace;

/// Column names of the plants' outputs and the controller's mode.
pub mod signals {
    /// Master stick position, master base frame, m.
    pub const MASTER_X: &str = "master_arm.x";
    /// Master stick orientation, row-major.
    pub const MASTER_R: &str = "master_arm.R";
    /// Chula III tool position, slave base frame, m.
    pub const SLAVE_X: &str = "chula3.x";
    /// Chula III tool orientation, row-major.
    pub const SLAVE_R: &str = "chula3.R";
    /// The controller's teleoperation mode (its code).
    pub const MODE: &str = "controller.mode";
}

/// Tracking errors per row of a trace, from the true poses.
#[derive(Clone, Debug, PartialEq)]
pub struct Errors {
    /// Time of each row, s.
    pub time: Vec<f64>,
    /// `|x_sd - x_s|`, m (0 before the anchor).
    pub pos: Vec<f64>,
    /// Angle between `R_sd` and `R_s`, rad (0 before the anchor).
    pub rot: Vec<f64>,
    /// Time of the poses the mapping is anchored at, s.
    pub anchored_at: f64,
}

fn setting(s: &Scenario, name: &str) -> Option<Value> {
    s.setting("controller", name)
}

fn real_or(s: &Scenario, name: &str, default: f64) -> Result<f64> {
    match setting(s, name) {
        None => Ok(default),
        Some(_) => s.real("controller", name),
    }
}

fn frame(s: &Scenario, name: &str, default: &MappingFrame) -> Result<MappingFrame> {
    let start = teleop_core::math::rot_to_row_major(default.rotation());
    let mut r = [0.0; 9];
    for (i, x) in r.iter_mut().enumerate() {
        *x = real_or(s, &format!("{name}[{}]", i + 1), start[i])?;
    }
    MappingFrame::from_row_major(&r).map_err(|e| Error::Spec(format!("scenario `{}`: {name}: {e}", s.name)))
}

/// The controller's mapping as the scenario sets it: its parameters where the scenario sets
/// them, else the starts the controller FMU declares (those of the shipped `controller.json`,
/// `G_r` following `G_p`).
pub fn mapping(s: &Scenario) -> Result<Mapping> {
    let c = defaults::controller();
    let gp = real_or(s, "Gp", c.gp)?;
    let follows = match setting(s, "Gr_follows_Gp") {
        Some(Value::Boolean(b)) => b,
        _ => c.gr.is_none(),
    };
    let gr = if follows { gp } else { real_or(s, "Gr", c.gr.unwrap_or(gp))? };
    let code = real_or(s, "orientation_mode", f64::from(c.orientation_mode.code()))?;
    let mode = OrientationMode::from_code(code as i32)
        .ok_or_else(|| Error::Spec(format!("scenario `{}`: orientation_mode {code} is not a mode", s.name)))?;
    let frames = MappingFrames {
        frame_m: frame(s, "mapping.frame_m", &c.mapping.frame_m)?,
        frame_s: frame(s, "mapping.frame_s", &c.mapping.frame_s)?,
        ..c.mapping
    };
    let mut map = Mapping::new(PositionGain::scalar(gp), gr, mode);
    map.set_frames(&frames);
    Ok(map)
}

fn columns<const N: usize>(trace: &Trace, name: &str) -> Result<[Vec<f64>; N]> {
    let mut out: [Vec<f64>; N] = core::array::from_fn(|_| Vec::new());
    for (i, col) in out.iter_mut().enumerate() {
        *col = trace.column(&format!("{name}[{}]", i + 1))?;
    }
    Ok(out)
}

fn pose(x: &[Vec<f64>; 3], r: &[Vec<f64>; 9], k: usize) -> Pose {
    Pose { p: Vec3::new(x[0][k], x[1][k], x[2][k]), r: rot_from_row_major(&core::array::from_fn(|i| r[i][k])) }
}

/// The errors of a run. The controller anchors on the poses its first enabled tick reads: in
/// a Jacobi step those of the row before the first row showing `enabled` (row 0 when it
/// shows it already). A run whose controller leaves `enabled` afterwards is refused: it
/// re-anchors where these cannot follow.
pub fn errors(trace: &Trace, s: &Scenario) -> Result<Errors> {
    let time = trace.column("time")?;
    let mode = trace.column(signals::MODE)?;
    let enabled = f64::from(Mode::Enabled.code());
    let first = mode
        .iter()
        .position(|&m| m == enabled)
        .ok_or_else(|| Error::Spec(format!("scenario `{}`: the controller is never enabled", s.name)))?;
    if let Some(k) = mode[first..].iter().position(|&m| m != enabled) {
        return Err(Error::Spec(format!(
            "scenario `{}`: the controller leaves enabled mode at {} s (a re-anchor the true-pose errors do not follow)",
            s.name,
            time[first + k]
        )));
    }
    let (xm, rm) = (columns::<3>(trace, signals::MASTER_X)?, columns::<9>(trace, signals::MASTER_R)?);
    let (xs, rs) = (columns::<3>(trace, signals::SLAVE_X)?, columns::<9>(trace, signals::SLAVE_R)?);
    let anchor = first.saturating_sub(1);
    let mut map = mapping(s)?;
    map.anchor(&pose(&xm, &rm, anchor), &pose(&xs, &rs, anchor));
    let (mut pos, mut rot) = (vec![0.0; time.len()], vec![0.0; time.len()]);
    for k in first..time.len() {
        let target = map.map(&pose(&xm, &rm, k)).pose;
        let slave = pose(&xs, &rs, k);
        pos[k] = (target.p - slave.p).norm();
        rot[k] = rotation_angle(&target.r, &slave.r);
    }
    Ok(Errors { time, pos, rot, anchored_at: trace.column("time")?[anchor] })
}
