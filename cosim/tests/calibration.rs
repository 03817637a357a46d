//! The kinematic calibration (`teleop-cosim calibrate`, cosim/src/calibrate.rs) against the
//! plant FMUs in `dist/`: it finds the true rig's geometry errors (the plants' own data files,
//! read here as JSON: an independent account of the truth), the shipped parameter set is what
//! it finds, and on the rig the calibration is what brings the paper's table under 1 mm.

use std::path::{Path, PathBuf};

use cosim::calibrate::{calibrate, parameter_set};
use cosim::{paper, truth, Scenario, Setting, Value};
use serde_json::Value as Json;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn dist() -> PathBuf {
    let d = root().join("dist");
    for f in ["master_arm", "chula3", "teleop_controller", "operator"] {
        assert!(d.join(format!("{f}.fmu")).exists(), "dist/{f}.fmu is missing: run `cargo xtask dist`");
    }
    d
}

fn json(path: &str) -> Json {
    serde_json::from_str(&std::fs::read_to_string(root().join(path)).unwrap()).unwrap()
}

fn numbers(v: &Json) -> Vec<f64> {
    v.as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect()
}

#[test]
fn calibration_finds_the_true_rigs_geometry_and_the_shipped_set_is_current() {
    let c = calibrate(&dist(), 60).unwrap();
    for (arm, r) in [("master", &c.master), ("chula3", &c.slave)] {
        eprintln!(
            "{arm}: nominal {:.3} mm / {:.4} deg, calibrated {:.3} mm / {:.4} deg at the check poses (max)",
            r.nominal.max_position * 1e3,
            r.nominal.max_rotation.to_degrees(),
            r.check.max_position * 1e3,
            r.check.max_rotation.to_degrees()
        );
        // The rig's geometry is off by about a millimetre; calibrated, what is left is the
        // encoders' resolution (the master's 30000 counts per turn: 0.04 mm at 0.4 m).
        assert!(r.nominal.max_position > 1e-3, "{arm}: the nominal model already fits?");
        assert!(r.check.max_position < 0.1e-3 && r.check.max_rotation < 0.03f64.to_radians(), "{arm}: {:?}", r.check);
    }

    // The master: the rod's twist and joint 4's zero turn about one axis, as do the slider's
    // zero and d4 along it, so only their sums are seen (rank 10 of 12).
    let rig = &json("plant-fmus/data/master_arm_dynamics.json")["rig"];
    let (d, z) = (numbers(&rig["d_error"]), numbers(&rig["zero_offset"]));
    let m = &c.calibration.master;
    assert_eq!(c.master.fit.rank, 10);
    for i in [0, 1, 4, 5] {
        assert!((m.d_error[i] - d[i]).abs() < 10e-6, "master d_error[{i}] {} vs {}", m.d_error[i], d[i]);
        assert!((m.zero_offset[i] - z[i]).abs() < 0.05e-3, "master zero_offset[{i}] {} vs {}", m.zero_offset[i], z[i]);
    }
    assert!((m.d_error[2] + m.d_error[3] - d[2] - d[3]).abs() < 10e-6);
    assert!((m.zero_offset[2] + m.zero_offset[3] - z[2] - z[3]).abs() < 0.05e-3);

    // The Chula III: every correction seen.
    let rig = &json("plant-fmus/data/chula3_dynamics.json")["rig"];
    let s = &c.calibration.slave;
    assert_eq!(c.slave.fit.rank, 10);
    let e = &rig["length_error"];
    let lengths = ["shoulder_height", "upper_arm", "forearm", "tool"].map(|k| e[k].as_f64().unwrap());
    for (i, want) in lengths.iter().enumerate() {
        assert!((s.length_error.to_array()[i] - want).abs() < 2e-6, "chula3 length_error[{i}]");
    }
    for (i, want) in numbers(&rig["zero_offset"]).iter().enumerate() {
        assert!((s.zero_offset[i] - want).abs() < 0.01e-3, "chula3 zero_offset[{i}]");
    }

    // cosim/data/calibration.json is what the command writes (regenerate it with
    // `teleop-cosim calibrate --out cosim/data/calibration.json` after changing a rig).
    let shipped = json("cosim/data/calibration.json")["parameters"].clone();
    let now = parameter_set(&c.calibration, "")["parameters"].clone();
    for (name, v) in now["controller"].as_object().unwrap() {
        let (a, b) = (numbers(v), numbers(&shipped["controller"][name]));
        assert_eq!(a.len(), b.len(), "{name}");
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-9), "{name}: {a:?} vs shipped {b:?}");
    }
}

#[test]
fn calibration_removes_the_rigs_geometry_error() {
    // The paper's hardest general-motion run, G_p = 3, on the true rig with and without the
    // controller's calibration.
    let s = Scenario::load(&root().join("cosim/data/scenarios/general_gp3.json")).unwrap();
    let zeros: Vec<Setting> = s
        .settings
        .iter()
        .filter(|x| x.component == "controller" && x.variable.contains(".calibration."))
        .map(|x| Setting { value: Value::Real(0.0), ..x.clone() })
        .collect();
    assert_eq!(zeros.len(), 22, "the scenario includes the calibration");
    let uncalibrated = s.with(&zeros);
    let mut max_pos = Vec::new();
    for (what, run) in [("calibrated", &s), ("uncalibrated", &uncalibrated)] {
        let (trace, o) = paper::run(run, &dist(), false).unwrap();
        let t = o.tracking.unwrap();
        let own = trace.column(cosim::metrics::signals::ERR_POS).unwrap();
        let true_pos = truth::errors(&trace, run).unwrap().pos;
        let gap = true_pos.iter().zip(&own).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        eprintln!(
            "{what}: max error {:.3} mm from the true poses, {:.3} mm from the controller's own",
            t.max_pos * 1e3,
            gap * 1e3
        );
        max_pos.push((t.max_pos, gap));
    }
    let ((cal, cal_gap), (raw, raw_gap)) = (max_pos[0], max_pos[1]);
    assert!(cal < 1e-3 && raw > 1.2e-3, "calibrated {cal} m, uncalibrated {raw} m");
    // Uncalibrated, the controller believes it does better than it does.
    assert!(raw_gap > 0.5e-3 && cal_gap < 0.3e-3, "gaps {cal_gap} m, {raw_gap} m");
}
