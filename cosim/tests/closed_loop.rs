//! The closed loop of the four FMUs in `dist/` (`cargo xtask dist`) through the runner: the
//! paper's section 7 bounds on every scenario, agreement with the fmpy implementation
//! (`cosim/python/fmpy_cosim.py`, run by `.venv/bin/python`), and the SSP package read back.

use std::path::{Path, PathBuf};
use std::process::Command;

use cosim::metrics::{self, signals, Region};
use cosim::{paper, truth, Init, Record, Scenario, Simulation, System, Trace};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn dist() -> PathBuf {
    let d = root().join("dist");
    for f in ["teleop_controller", "master_arm", "chula3", "operator"] {
        assert!(d.join(format!("{f}.fmu")).exists(), "dist/{f}.fmu is missing: run `cargo xtask dist`");
    }
    d
}

fn scenarios() -> Vec<Scenario> {
    let files = paper::scenario_files(&root().join("cosim/data/paper.json")).unwrap();
    files.iter().map(|f| Scenario::load(f).unwrap()).collect()
}

#[test]
fn every_paper_scenario_meets_the_papers_bounds() {
    let dist = dist();
    // The general-motion runs at every G_p of the paper, in both orientation modes.
    let list = scenarios();
    for gp in [0.5, 1.0, 2.0, 3.0] {
        for mode in ["so3", "paper_zyz"] {
            let runs = list.iter().filter(|s| {
                let row =
                    paper::row(s, &cosim::Outcome { tracking: None, boundary: None, fixture: None, contact: None });
                s.metrics.tracking.is_some()
                    && s.metrics.boundary.is_none()
                    && row[2] == format!("{gp}")
                    && row[3] == mode
            });
            assert_eq!(runs.count(), 1, "G_p {gp}, {mode}");
        }
    }
    for s in list {
        let (trace, o) = paper::run(&s, &dist, false).unwrap_or_else(|e| panic!("{}: {e}", s.name));
        assert_eq!(trace.len(), s.grid.steps().unwrap() + 1);
        if let (Some(spec), Some(f)) = (s.metrics.fixture, o.fixture) {
            // Beyond the paper: the slave (the plant's true tool point) held to the region
            // while the stick's image goes where the hand takes it.
            eprintln!(
                "{}: slave off {:.3} mm, stick beyond {:.2} mm, progress {:.3}, reached {:?}",
                s.name,
                f.slave_outside * 1e3,
                f.master_penetration * 1e3,
                f.progress,
                f.reached_at
            );
            assert!(f.slave_outside <= spec.slave_within, "{}: slave {} m off", s.name, f.slave_outside);
            if let Some(p) = spec.penetration {
                let want = p.force / p.k1;
                assert!(
                    (f.master_penetration - want).abs() <= 0.1 * want,
                    "{}: {} m, not F/K1",
                    s.name,
                    f.master_penetration
                );
                // Without the constraint the slave follows the stick out (a check that can fail).
                let off = cosim::Setting {
                    component: "controller".into(),
                    variable: "wall.slave_constraint".into(),
                    value: cosim::Value::Boolean(false),
                };
                let free = s.with(&[off]);
                let (_, o) = paper::run(&free, &dist, false).unwrap();
                assert!(o.fixture.unwrap().slave_outside > 0.5 * want, "{}: unconstrained slave stays in", s.name);
            }
            assert!(o.pass(), "{}", s.name);
            continue;
        }
        // §7: "the maximum error in translation and orientation are less than 5 mm and 5 degrees".
        let t = o.tracking.expect("tracking");
        assert!(t.max_pos < 0.005, "{}: max err.pos {} m at {} s", s.name, t.max_pos, t.max_pos_at);
        assert!(t.max_rot < 5f64.to_radians(), "{}: max err.rot {} rad at {} s", s.name, t.max_rot, t.max_rot_at);
        // The errors are those of the plants' true poses. The controller computes its own
        // from its encoders through the geometry its calibration corrects (the scenarios
        // include cosim/data/calibration.json): they differ by what the calibration leaves (the
        // encoders' resolution, up to 0.07 mm at the stick, scaled by the gain) and by one tick
        // of motion (the controller's outputs are a tick older than the plants': 0.2 mm in the
        // boundary runs' fast pull-in). A mapping other than the controller's, a wrong gain,
        // mode or frame, would differ by far more; without the calibration they differ by up to
        // 1 mm at G_p = 3 (tests/calibration.rs).
        let true_errors = truth::errors(&trace, &s).unwrap();
        let own = [signals::ERR_POS, signals::ERR_ROT].map(|n| trace.column(n).unwrap());
        // Where a wall holds the slave's target back (x_sd is not the stick's image), the
        // controller's error is against that target, not the mapped stick: those rows are left out.
        let cols = |n: [&str; 3]| n.map(|c| trace.column(c).unwrap());
        let (xsd, image) = (cols(signals::X_SD), cols(signals::X_MAPPED));
        let free: Vec<bool> = (0..trace.len()).map(|k| (0..3).all(|i| xsd[i][k] == image[i][k])).collect();
        let worst = |a: &[f64], b: &[f64]| {
            a.iter().zip(b).zip(&free).filter(|(_, &f)| f).map(|((x, y), _)| (x - y).abs()).fold(0.0, f64::max)
        };
        let (dp, dr) = (worst(&true_errors.pos, &own[0]), worst(&true_errors.rot, &own[1]));
        let gp = s.real("controller", "Gp").expect("Gp");
        eprintln!("{}: true against own: {:.3} mm, {:.3} deg", s.name, dp * 1e3, dr.to_degrees());
        assert!(
            dp < (0.2 + 0.07 * gp) * 1e-3 && dr < (0.02 + 0.03 * gp).to_radians(),
            "{}: {dp} m, {dr} rad from the controller's own",
            s.name
        );
        // On the true rig, calibrated: the SO(3) mode within 1 mm and 1 deg at every gain.
        if s.metrics.boundary.is_none() && paper::row(&s, &o)[3] == "so3" {
            assert!(
                t.max_pos < 1e-3 && t.max_rot < 1f64.to_radians(),
                "{}: {} m, {} rad",
                s.name,
                t.max_pos,
                t.max_rot
            );
        }
        // err.pos is |x_sd - x_s| of the controller's own position outputs.
        let e = trace.column(signals::ERR_POS).unwrap();
        let d: Vec<Vec<f64>> = (0..3)
            .map(|i| {
                let a = trace.column(signals::X_SD[i]).unwrap();
                let b = trace.column(signals::X_S[i]).unwrap();
                a.iter().zip(&b).map(|(x, y)| x - y).collect()
            })
            .collect();
        for k in (0..trace.len()).step_by(97) {
            let norm = (d[0][k].powi(2) + d[1][k].powi(2) + d[2][k].powi(2)).sqrt();
            assert!((norm - e[k]).abs() < 1e-9, "{}: row {k}", s.name);
        }
        if let (Some(spec), Some(b)) = (s.metrics.boundary, o.boundary) {
            // §7: "the initial position is beyond the boundary ... the controller generates the
            // reaction force to bring the master arm inside the work area boundary".
            assert!(b.start_penetration >= spec.start_outside, "{}: starts {} m out", s.name, b.start_penetration);
            let reached = b.reached_at.unwrap_or_else(|| panic!("{}: never inside", s.name));
            assert!(reached <= spec.reach_within, "{}: inside only at {reached} s", s.name);
            assert!(b.kept, "{}: left again (max {} m)", s.name, b.max_after);
            // The slave's target stays inside (the slave-side constraint; within the entry from
            // the start outside).
            let region = Region::of(&s).unwrap();
            let xsd: Vec<Vec<f64>> = signals::X_SD.iter().map(|n| trace.column(n).unwrap()).collect();
            let inside_at = (0..trace.len()).find(|&k| region.outside([xsd[0][k], xsd[1][k], xsd[2][k]]) < 1e-8);
            let kept_in = inside_at
                .is_some_and(|k0| (k0..trace.len()).all(|k| region.outside([xsd[0][k], xsd[1][k], xsd[2][k]]) < 1e-6));
            assert!(kept_in, "{}: x_sd in from row {inside_at:?}, not kept", s.name);
            // The controller's penetration output and the geometry of the stick's image agree (a second
            // computation of the distance, from the wall parameters in the scenario).
            let pen = trace.column(signals::PENETRATION).unwrap();
            for k in (0..trace.len()).step_by(13) {
                let p = [0, 1, 2].map(|i| trace.row(k)[trace.index(signals::X_MAPPED[i]).unwrap()]);
                assert!(
                    (region.outside(p) - pen[k]).abs() < 1e-6,
                    "{}: row {k}: {} vs {}",
                    s.name,
                    region.outside(p),
                    pen[k]
                );
            }
        } else {
            assert!(o.boundary.is_none() && t.pass);
        }
        assert!(o.pass(), "{}", s.name);
    }
}

fn python() -> PathBuf {
    let p = root().join(".venv/bin/python");
    assert!(p.exists(), "{} is missing: run `bash scripts/setup.sh`", p.display());
    p
}

#[test]
fn runner_and_fmpy_agree_on_every_signal() {
    // Both are Jacobi on the same FMUs with the same initialization, so they give the same
    // numbers; the scenario moves the stick and the slave along a 3-D path with a 2 kg load.
    let dist = dist();
    let file = root().join("cosim/data/scenarios/general_gp0_5.json");
    let mut s = Scenario::load(&file).unwrap();
    s.grid.stop = 1.5;
    let system = System::load(&s.system, &dist).unwrap();
    let mut sim = Simulation::new(&system, &Record::AllOutputs).unwrap();
    let ours = sim.run(s.grid, &s.settings, s.init, &mut |_| {}).unwrap();
    let csv = std::env::temp_dir().join(format!("cosim_fmpy_{}.csv", std::process::id()));
    let out = Command::new(python())
        .arg(root().join("cosim/python/fmpy_cosim.py"))
        .arg(&file)
        .args(["--stop", "1.5", "--fmu-dir"])
        .arg(&dist)
        .arg("--out")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let theirs = Trace::from_csv(&std::fs::read_to_string(&csv).unwrap()).unwrap();
    let _ = std::fs::remove_file(&csv);
    assert_eq!(ours.names(), theirs.names());
    assert_eq!(ours.len(), theirs.len());
    let mut worst = (0.0f64, String::new());
    for k in 0..ours.len() {
        for (i, (a, b)) in ours.row(k).iter().zip(theirs.row(k)).enumerate() {
            if (a - b).abs() > worst.0 {
                worst = ((a - b).abs(), format!("{} at row {k}", ours.names()[i]));
            }
        }
    }
    assert!(worst.0 <= 1e-9, "largest difference {} in {}", worst.0, worst.1);
    let x = ours.column(signals::X_SD[0]).unwrap();
    assert!(
        x.iter().copied().fold(f64::NEG_INFINITY, f64::max) - x.iter().copied().fold(f64::INFINITY, f64::min) > 0.004
    );
}

#[test]
fn the_ssp_package_wires_what_system_json_wires() {
    let dist = dist();
    let ssp = dist.join("teleop.ssp");
    assert!(ssp.exists(), "dist/teleop.ssp is missing: run `cargo xtask dist`");
    let from_ssp = System::load(&ssp, &dist).unwrap();
    let from_json = System::load(&root().join("cosim/data/system.json"), &dist).unwrap();
    let names = |s: &System| s.components.iter().map(|c| c.name.clone()).collect::<Vec<_>>();
    assert_eq!(names(&from_ssp), names(&from_json));
    let mut a = from_ssp.connections.clone();
    let mut b = from_json.connections.clone();
    let key = |c: &cosim::system::Connection| {
        format!("{}.{}>{}.{}", c.from.component, c.from.variable, c.to.component, c.to.variable)
    };
    a.sort_by_key(key);
    b.sort_by_key(key);
    assert_eq!(a, b);
    // The system's own outputs, the controller's errors and status, drive nothing.
    assert_eq!(from_ssp.outputs, from_json.outputs);
    let exposed: Vec<_> = from_ssp.outputs.iter().map(|o| o.variable.as_str()).collect();
    assert_eq!(exposed, ["err.pos", "err.rot", "status", "wall.penetration"]);
    // And it runs: the same trace as from system.json.
    let s = Scenario::load(&root().join("cosim/data/scenarios/boundary_cylinder.json")).unwrap();
    let mut grid = s.grid;
    grid.stop = 0.2;
    let rec = Record::Signals(vec!["controller.x_sd".into(), "chula3.x".into()]);
    let t1 = Simulation::new(&from_ssp, &rec).unwrap().run(grid, &s.settings, Init::Propagate, &mut |_| {}).unwrap();
    let t2 = Simulation::new(&from_json, &rec).unwrap().run(grid, &s.settings, Init::Propagate, &mut |_| {}).unwrap();
    assert_eq!(t1, t2);
    assert!(metrics::signals::X_SD.iter().all(|n| t1.index(n).is_some()));
}

#[test]
fn in_the_contact_runs_the_controller_estimates_the_tables_force_through_the_wrist_sensor() {
    // The chain chula3 ft.F/ft.M -> controller slave.ft.F/M -> force.estimate, through the FMUs
    // and the system's wiring: on the soft table the estimate is the true contact force (the
    // sensor's noise and counts, the payload's weight and inertia removed) to 0.2 N.
    let dist = dist();
    let files = paper::scenario_files(&root().join("cosim/data/contact.json")).unwrap();
    assert_eq!(files.len(), 8, "{files:?}");
    for f in &files {
        let s = Scenario::load(f).unwrap();
        let (trace, outcome) = paper::run(&s, &dist, false).unwrap();
        let c = outcome.contact.expect("contact metrics");
        assert!(c.first_touch.is_some() && c.force > 0.0 && c.peak.is_finite(), "{}: {c:?}", s.name);
        if s.name == "contact_k1e3_gp1" {
            let truth = trace.column("chula3.contact.F[3]").unwrap();
            let estimate = trace.column("controller.force.estimate[3]").unwrap();
            let from = truth.len() - 1000;
            let mean = |v: &[f64]| v[from..].iter().sum::<f64>() / 1000.0;
            assert!((mean(&truth) - mean(&estimate)).abs() < 0.2, "{} vs {}", mean(&truth), mean(&estimate));
        }
    }
}
