//! Kinematic calibration of the rig, as it is done on a real one: each arm is posed at
//! configurations spread over its joint ranges, an external instrument measures where its
//! stick or tool really is, and the controller's nominal geometry is fitted to the
//! measurements ([`teleop_core::kinematics::calibration`]).
//!
//! Here the arms are the plant FMUs, posed through their start parameters (`q0`, `theta0`),
//! and the instrument is their true pose outputs (`x`, `R`); the joints are what their
//! encoders read (`q`, `theta`, quantized). The result is a parameter set of the controller's
//! calibration parameters, which scenarios include.

use std::path::Path;

use serde_json::json;
use teleop_core::kinematics::calibration::{
    Calibration, Chula3Calibration, Fit, MasterCalibration, PoseSample, Residuals,
};
use teleop_core::kinematics::{Chula3, MasterArm};
use teleop_core::math::{rot_from_row_major, Pose, Vec3};
use teleop_core::params::defaults;

use crate::component::{Component, Value};
use crate::error::{Error, Result};

/// One arm's calibration: how far the nominal model was, the fit, and the check on poses the
/// fit did not see.
#[derive(Clone, Debug)]
pub struct ArmReport {
    /// The nominal geometry's residuals at the check poses.
    pub nominal: Residuals,
    /// The fit at the poses it was fitted to.
    pub fit: Fit,
    /// The calibrated geometry's residuals at the check poses.
    pub check: Residuals,
}

/// Both arms' calibration.
#[derive(Clone, Debug)]
pub struct Calibrated {
    /// The corrections found.
    pub calibration: Calibration,
    /// The master arm's report.
    pub master: ArmReport,
    /// The Chula III's report.
    pub slave: ArmReport,
}

/// The `index`-th point of the Halton sequence in `base` (0..1): poses that cover the joint
/// ranges evenly, the same on every run.
fn halton(mut index: usize, base: usize) -> f64 {
    let (mut f, mut r) = (1.0, 0.0);
    while index > 0 {
        f /= base as f64;
        r += f * (index % base) as f64;
        index /= base;
    }
    r
}

/// `n` configurations within the middle 80 % of each joint's range, from the Halton point
/// `first` on (disjoint `first` give disjoint sets).
fn configurations(min: &[f64; 6], max: &[f64; 6], first: usize, n: usize) -> Vec<[f64; 6]> {
    const BASES: [usize; 6] = [2, 3, 5, 7, 11, 13];
    (first..first + n)
        .map(|k| core::array::from_fn(|i| min[i] + (max[i] - min[i]) * (0.1 + 0.8 * halton(k + 1, BASES[i]))))
        .collect()
}

/// Poses `plant` at each start value of `start` (6 values) and reads its encoders `joints`
/// and its true pose (`x`, `R`).
fn measure(plant: &mut Component, start: &str, joints: &str, at: &[[f64; 6]]) -> Result<Vec<([f64; 6], Pose)>> {
    let vr = |c: &Component, name: String| c.variable(&name).map(|v| v.vr);
    let read: Vec<u32> = (1..=6)
        .map(|i| format!("{joints}[{i}]"))
        .chain((1..=3).map(|i| format!("x[{i}]")))
        .chain((1..=9).map(|i| format!("R[{i}]")))
        .map(|n| vr(plant, n))
        .collect::<Result<_>>()?;
    let mut out = Vec::with_capacity(at.len());
    for q in at {
        plant.reset()?;
        for (i, v) in q.iter().enumerate() {
            plant.set(&format!("{start}[{}]", i + 1), Value::Real(*v))?;
        }
        plant.enter_initialization(0.0, None)?;
        plant.exit_initialization()?;
        let mut y = [0.0; 18];
        plant.get_reals(&read, &mut y)?;
        let joints: [f64; 6] = core::array::from_fn(|i| y[i]);
        let r: [f64; 9] = core::array::from_fn(|i| y[9 + i]);
        out.push((joints, Pose { p: Vec3::new(y[6], y[7], y[8]), r: rot_from_row_major(&r) }));
    }
    Ok(out)
}

/// The measured poses of one arm: `samples` to fit, then as many others to check. The arm is
/// the plant FMU `fmu` posed through its `start` parameter at DH joints within `lo..hi`
/// (`to_start` converts them), its encoders `joints` read back as DH joints (`to_dh`).
struct Arm<'a> {
    fmu: &'a str,
    start: &'a str,
    joints: &'a str,
    limits: (&'a [f64; 6], &'a [f64; 6]),
    to_start: &'a dyn Fn(&[f64; 6]) -> [f64; 6],
    to_dh: &'a dyn Fn(&[f64; 6]) -> [f64; 6],
}

impl Arm<'_> {
    fn measure(&self, fmu_dir: &Path, samples: usize) -> Result<(Vec<PoseSample>, Vec<PoseSample>)> {
        let mut plant = Component::load(self.fmu, &fmu_dir.join(format!("{}.fmu", self.fmu)))?;
        let (lo, hi) = self.limits;
        let mut set = |first| -> Result<Vec<PoseSample>> {
            let at: Vec<_> = configurations(lo, hi, first, samples).iter().map(|q| (self.to_start)(q)).collect();
            let poses = measure(&mut plant, self.start, self.joints, &at)?;
            Ok(poses.into_iter().map(|(j, pose)| PoseSample { q: (self.to_dh)(&j), pose }).collect())
        };
        Ok((set(0)?, set(samples)?))
    }
}

/// Calibrates both plant FMUs of `fmu_dir` (`master_arm.fmu`, `chula3.fmu`) against the
/// controller's nominal data: `samples` poses per arm fitted, as many others checked.
pub fn calibrate(fmu_dir: &Path, samples: usize) -> Result<Calibrated> {
    if samples < 4 {
        return Err(Error::Spec(format!("calibration needs at least 4 poses per arm, got {samples}")));
    }
    let master = MasterArm::new(defaults::master_arm());
    let slave = Chula3::new(defaults::chula3());
    let same = |q: &[f64; 6]| *q;
    let (fit_set, check_set) = Arm {
        fmu: "master_arm",
        start: "q0",
        joints: "q",
        limits: (&master.params.joint_min, &master.params.joint_max),
        to_start: &same,
        to_dh: &same,
    }
    .measure(fmu_dir, samples)?;
    let (master_cal, fit) = MasterCalibration::identify(&master, &fit_set);
    let master_report = ArmReport {
        nominal: Residuals::of(&check_set, |q| master.forward(q)),
        check: Residuals::of(&check_set, |q| master.calibrated(&master_cal).forward(q)),
        fit,
    };

    // The Chula III is posed by its actuators; its model takes DH joints (the five-bar's).
    let five_bar = *slave.five_bar();
    let (fit_set, check_set) = Arm {
        fmu: "chula3",
        start: "theta0",
        joints: "theta",
        limits: (&slave.params.joint_min, &slave.params.joint_max),
        to_start: &|q| five_bar.actuators_from_joints(q),
        to_dh: &|theta| five_bar.joints_from_actuators(theta),
    }
    .measure(fmu_dir, samples)?;
    let (slave_cal, fit) = Chula3Calibration::identify(&slave, &fit_set);
    let slave_report = ArmReport {
        nominal: Residuals::of(&check_set, |q| slave.forward(q)),
        check: Residuals::of(&check_set, |q| slave.calibrated(&slave_cal).forward(q)),
        fit,
    };
    Ok(Calibrated {
        calibration: Calibration { master: master_cal, slave: slave_cal },
        master: master_report,
        slave: slave_report,
    })
}

/// The calibration as a parameter set of the controller FMU (the file scenarios `include`).
pub fn parameter_set(c: &Calibration, notes: &str) -> serde_json::Value {
    json!({
        "notes": notes,
        "parameters": {
            "controller": {
                "master.calibration.d_error": c.master.d_error,
                "master.calibration.zero_offset": c.master.zero_offset,
                "slave.calibration.length_error": c.slave.length_error.to_array(),
                "slave.calibration.zero_offset": c.slave.zero_offset,
            }
        }
    })
}

/// The report's lines: per arm the nominal and the calibrated residuals (mm, degrees).
pub fn report(c: &Calibrated, samples: usize) -> String {
    let row = |arm: &str, what: &str, r: &Residuals| {
        format!(
            "{arm:<10} {what:<28} {:>8.3} {:>8.3} {:>9.4} {:>9.4}\n",
            r.rms_position * 1e3,
            r.max_position * 1e3,
            r.rms_rotation.to_degrees(),
            r.max_rotation.to_degrees()
        )
    };
    let mut s = format!(
        "{:<10} {:<28} {:>8} {:>8} {:>9} {:>9}\n",
        "arm", "residuals", "rms mm", "max mm", "rms deg", "max deg"
    );
    for (arm, r) in [("master", &c.master), ("chula3", &c.slave)] {
        s += &row(arm, &format!("nominal, {samples} check poses"), &r.nominal);
        s += &row(arm, &format!("fit, {samples} poses (rank {})", r.fit.rank), &r.fit.residuals);
        s += &row(arm, &format!("calibrated, {samples} check"), &r.check);
    }
    s
}
