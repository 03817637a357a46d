//! The runner on the controller FMU alone (`dist/teleop_controller.fmu`, from
//! `cargo xtask dist`): import, parameters, stepping, recording, CSV, and the error messages.

use std::path::PathBuf;

use cosim::{Error, Grid, Init, Record, Setting, Simulation, System, Trace, Value};

fn controller_fmu() -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../dist/teleop_controller.fmu");
    assert!(p.exists(), "{} is missing: run `cargo xtask dist` first", p.display());
    p
}

fn alone() -> System {
    System::single("controller", &controller_fmu())
}

fn run(sim: &mut Simulation, grid: Grid, settings: &[Setting]) -> Trace {
    sim.run(grid, settings, Init::Propagate, &mut |_| {}).expect("run")
}

fn last(trace: &Trace, name: &str) -> f64 {
    *trace.column(name).expect(name).last().expect("rows")
}

#[test]
fn home_inputs_give_the_design_home_poses() {
    // Inputs at their start values (the arms at home): docs/interface.md gives the homes.
    let mut sim = Simulation::new(&alone(), &Record::AllOutputs).expect("load");
    let trace = run(&mut sim, Grid { start: 0.0, stop: 0.05, step: 0.001 }, &[]);
    assert_eq!(trace.len(), 51);
    for (i, want) in [0.425, 0.010, 0.0].iter().enumerate() {
        assert!((last(&trace, &format!("controller.x_m[{}]", i + 1)) - want).abs() < 1e-9);
    }
    for (i, want) in [0.357, 0.0, 0.182].iter().enumerate() {
        assert!((last(&trace, &format!("controller.x_sd[{}]", i + 1)) - want).abs() < 1e-6);
        assert!((last(&trace, &format!("controller.x_s[{}]", i + 1)) - want).abs() < 1e-6);
    }
    assert!(last(&trace, "controller.err.pos") < 1e-6);
    assert_eq!(last(&trace, "controller.status"), 0.0);
}

#[test]
fn time_column_and_ticks_follow_the_grid() {
    // The controller ticks once per Ts = 1 ms: with a 2 ms communication step, two ticks per
    // step (its documented sampling semantics); the time column is t0 + k h.
    let mut sim = Simulation::new(&alone(), &Record::Signals(vec!["controller.ticks".into()])).expect("load");
    let trace = run(&mut sim, Grid { start: 0.5, stop: 0.6, step: 0.002 }, &[]);
    assert_eq!(trace.names(), ["time", "controller.ticks"]);
    assert_eq!(trace.len(), 51);
    for k in 0..trace.len() {
        let row = trace.row(k);
        assert!((row[0] - (0.5 + 0.002 * k as f64)).abs() < 1e-12);
        assert_eq!(row[1], 2.0 * k as f64);
    }
}

#[test]
fn parameters_reach_the_fmu_and_runs_repeat_after_reset() {
    // Ts = 2 ms with 1 ms steps: a tick at every other communication point (ticks at
    // t = 0, 2, 4... ms), so after k steps ceil(k / 2) ticks have run.
    let mut sim = Simulation::new(&alone(), &Record::Signals(vec!["controller.ticks".into()])).expect("load");
    let grid = Grid { start: 0.0, stop: 0.01, step: 0.001 };
    let ts = |v: f64| Setting { component: "controller".into(), variable: "Ts".into(), value: Value::Real(v) };
    let slow = run(&mut sim, grid, &[ts(0.002)]);
    let ticks = slow.column("controller.ticks").expect("ticks");
    for (k, n) in ticks.iter().enumerate() {
        assert_eq!(*n, k.div_ceil(2) as f64, "after {k} steps");
    }
    let again = run(&mut sim, grid, &[ts(0.002)]);
    assert_eq!(slow, again, "a second run after fmi2Reset repeats the first");
    let fast = run(&mut sim, grid, &[]);
    assert_eq!(*fast.column("controller.ticks").expect("ticks").last().expect("rows"), 10.0, "reset restores Ts");
}

#[test]
fn csv_round_trips_exactly() {
    let mut sim = Simulation::new(&alone(), &Record::AllOutputs).expect("load");
    let trace = run(&mut sim, Grid { start: 0.0, stop: 0.02, step: 0.001 }, &[]);
    let back = Trace::from_csv(&trace.to_csv()).expect("parse");
    assert_eq!(back, trace);
    assert!(trace.names().iter().any(|n| n == "controller.wall.contact"));
}

#[test]
fn unknown_names_are_reported_with_component_and_variable() {
    let e = Simulation::new(&alone(), &Record::Signals(vec!["controller.no_such".into()])).err().expect("refused");
    assert_eq!(e, Error::UnknownVariable { component: "controller".into(), variable: "no_such".into() });
    assert!(e.to_string().contains("`controller`") && e.to_string().contains("`no_such`"));
    let e = Simulation::new(&alone(), &Record::Signals(vec!["plant.x".into()])).err().expect("refused");
    assert!(e.to_string().contains("plant.x"), "{e}");
    let mut sim = Simulation::new(&alone(), &Record::AllOutputs).expect("load");
    let bad = Setting { component: "controller".into(), variable: "Gq".into(), value: Value::Real(1.0) };
    let e = sim.run(Grid { start: 0.0, stop: 0.01, step: 0.001 }, &[bad], Init::Propagate, &mut |_| {}).unwrap_err();
    assert_eq!(e, Error::UnknownVariable { component: "controller".into(), variable: "Gq".into() });
}

#[test]
fn a_refused_value_quotes_the_fmu() {
    // Gp has min 0.01 in the model description; the FMU refuses 0 and logs why.
    let mut sim = Simulation::new(&alone(), &Record::AllOutputs).expect("load");
    let bad = Setting { component: "controller".into(), variable: "Gp".into(), value: Value::Real(0.0) };
    let e = sim.run(Grid { start: 0.0, stop: 0.01, step: 0.001 }, &[bad], Init::Propagate, &mut |_| {}).unwrap_err();
    let text = e.to_string();
    assert!(matches!(e, Error::Variable { .. }), "{text}");
    assert!(text.starts_with("controller.Gp:"), "{text}");
    assert!(text.contains("fmi2Error"), "{text}");
    assert!(text.contains("Gp"), "the FMU's own message is quoted: {text}");
    eprintln!("{text}");
}
