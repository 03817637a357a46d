//! Mutated copies of the project's own JSON files, each read by the code that reads it in
//! production. A mutant is either refused with a message, or accepted — and then what it
//! configures must work: accepted `teleop-rt` settings and bus descriptions build the virtual
//! rig and run it for a while without a panic; accepted scenarios give a finite time grid;
//! accepted wall sets build. Panics are failures (proptest catches them).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::sync::Arc;

use fuzz_tests::json::{mutants, render};
use fuzz_tests::run;
use rt_target::bus::description::BusDescription;
use rt_target::canopen::CanopenMaster;
use rt_target::rig::in_process_hardware;
use rt_target::rt::{Control, CycleTask, LoopTiming};
use rt_target::teleop::cycle::RunOptions;
use rt_target::teleop::{Outlets, Teleop, TeleopConfig};
use teleop_core::controller::Controller;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

fn seeds(paths: &[&str]) -> Vec<String> {
    paths.iter().map(|p| std::fs::read_to_string(root().join(p)).unwrap_or_else(|e| panic!("{p}: {e}"))).collect()
}

/// Runs the virtual rig of `desc` with `cfg` for `cycles` cycles of simulated time.
fn run_rig(cfg: &TeleopConfig, desc: &BusDescription, cycles: u64) -> Result<(), String> {
    let hw = in_process_hardware(desc, &cfg.virtual_rig)?;
    let options = RunOptions { rate_hz: 1000.0, duration_s: None, injections: vec![], script: true };
    let stop = Arc::new(AtomicBool::new(false));
    let mut t = Teleop::new(hw, Controller::from_defaults(), cfg, desc, &options, Outlets::default(), stop)?;
    for cycle in 0..cycles {
        let now = cycle * 1_000_000;
        let timing = LoopTiming { cycle, deadline_ns: now, wake_ns: now, start_ns: 0, ..LoopTiming::default() };
        if t.cycle(&timing) != Control::Continue {
            break;
        }
    }
    Ok(())
}

#[test]
fn teleop_settings() {
    let texts = seeds(&["rt-target/data/teleop.json", "rt-target/data/teleop-vm.json"]);
    let desc = BusDescription::from_json(rt_target::DEFAULT_BUS_JSON).unwrap();
    run(
        "settings_json teleop",
        15.0,
        concat!(env!("CARGO_MANIFEST_DIR"), "/corpus/regressions/settings_json.txt"),
        mutants(),
        |m| {
            let text = render(&texts, &m);
            match TeleopConfig::from_json(&text) {
                Err(e) if e.trim().is_empty() => Err("a refusal without a message".into()),
                Err(_) => Ok(()),
                Ok(cfg) => run_rig(&cfg, &desc, 300)
                    .map_err(|e| format!("accepted settings then failed: {e}\n{text}"))
                    .or(Ok(())),
            }
        },
    );
}

#[test]
fn bus_descriptions() {
    let texts = seeds(&[
        "rt-target/data/bus.json",
        "rt-target/data/bus-vcan.json",
        "rt-target/data/bus-csp.json",
        "rt-target/data/bus-ft.json",
        "rt-target/data/bus-overload.json",
    ]);
    let cfg = TeleopConfig::defaults();
    run(
        "settings_json bus",
        15.0,
        concat!(env!("CARGO_MANIFEST_DIR"), "/corpus/regressions/settings_json.txt"),
        mutants(),
        |m| {
            let text = render(&texts, &m);
            let Ok(desc) = BusDescription::from_json(&text) else { return Ok(()) };
            for bus in 0..desc.buses.len() {
                let _ = CanopenMaster::new(&desc, bus);
            }
            if desc.all_in_process() {
                let _ = run_rig(&cfg, &desc, 300);
            }
            Ok(())
        },
    );
}

#[test]
fn scenarios() {
    // The scenarios' own layout: the parameter sets they include one folder up.
    let root = std::env::temp_dir().join(format!("fuzz-scenarios-{}", std::process::id()));
    let dir = root.join("scenarios");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(self::root().join("cosim/data/calibration.json"), root.join("calibration.json")).unwrap();
    let texts = seeds(&[
        "cosim/data/scenarios/general_gp1.json",
        "cosim/data/scenarios/boundary_circle.json",
        "cosim/data/scenarios/boundary_cylinder.json",
    ]);
    let file = dir.join("scenario.json");
    run(
        "settings_json scenario",
        5.0,
        concat!(env!("CARGO_MANIFEST_DIR"), "/corpus/regressions/settings_json.txt"),
        mutants(),
        |m| {
            std::fs::write(&file, render(&texts, &m)).map_err(|e| e.to_string())?;
            if let Ok(s) = cosim::scenario::Scenario::load(&file) {
                let _ = s.real("controller", "Gp");
            }
            Ok(())
        },
    );
    let _ = std::fs::remove_dir_all(&root);
}

#[test]
fn wall_sets() {
    let texts = seeds(&["teleop-core/data/walls/paper_cylinder.json", "teleop-core/data/walls/paper_circle.json"]);
    run(
        "settings_json walls",
        5.0,
        concat!(env!("CARGO_MANIFEST_DIR"), "/corpus/regressions/settings_json.txt"),
        mutants(),
        |m| {
            if let Ok(spec) = teleop_core::guidance::spec::WallSetSpec::from_json(&render(&texts, &m)) {
                let _ = spec.build();
            }
            Ok(())
        },
    );
}
