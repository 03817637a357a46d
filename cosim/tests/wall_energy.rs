//! The walls' passivity observer (`controller.wall.energy`) in the closed loop of the FMUs in
//! `dist/` (`cargo xtask dist`): the paper's cylinder run with a wall that fails the passivity
//! check (stiff, undamped) and with one that passes it (soft, on the uncompensated master),
//! both starting beyond the wall as in the paper.

use std::path::{Path, PathBuf};

use cosim::metrics::signals;
use cosim::scenario::settings_of;
use cosim::{paper, Scenario, Setting, Trace, Value};
use serde_json::json;
use teleop_core::params::defaults;

/// Status bit of the walls' failed passivity check.
const WALL_NOT_PASSIVE: f64 = 16.0;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The paper's cylinder with the controller's `settings` changed, on the nominal master
/// (`rig = false`, fully counterbalanced: the energy account below knows the controller's
/// friction model and no gravity) and without the master's static-friction hold (a virtual
/// spring of its own, not a wall's); the nominal master needs no calibration, so the
/// controller's is zeroed.
fn cylinder(settings: &[(&str, serde_json::Value)]) -> Scenario {
    let base = Scenario::load(&root().join("cosim/data/scenarios/boundary_cylinder.json")).unwrap();
    let uncalibrated = base
        .settings
        .iter()
        .filter(|s| s.component == "controller" && s.variable.contains(".calibration."))
        .map(|s| Setting { value: Value::Real(0.0), ..s.clone() });
    let nominal = [("master_arm", "rig", json!(false)), ("master_arm", "counterbalance", json!(1.0))];
    let controller = [("master.counterbalance", json!(1.0)), ("master.stiction", json!(false))];
    let extra: Vec<_> = nominal
        .iter()
        .flat_map(|(c, name, v)| settings_of(c, name, v).unwrap())
        .chain(controller.iter().chain(settings).flat_map(|(name, v)| settings_of("controller", name, v).unwrap()))
        .chain(uncalibrated)
        .collect();
    base.with(&extra)
}

fn flagged(trace: &Trace) -> (usize, usize) {
    let status = trace.column("controller.status").unwrap();
    let n = status.iter().filter(|&&s| (s as i64) & (WALL_NOT_PASSIVE as i64) != 0).count();
    (n, status.len())
}

/// The energy the walls generated beyond what the master's friction took, J, tick by tick:
/// what they gave the stick (`wall.energy`), less what they held at the start, plus what they
/// hold now, `K1 dr^2 / 2` (one penalty wall, `G_p = 1`: the master-side `dr` is the
/// slave-side penetration; the paper's runs start beyond the wall), less what the joints'
/// friction left after compensating `fraction` of it dissipated, `(1 - fraction) tau_f(qd) qd T`
/// (the controller's model, which is the plant's). Passivity is that this never exceeds 0.
/// The friction's Coulomb part counts here: it is what absorbs the spring's staircase over the
/// encoder counts (Colgate & Schenkel: a quantum `q` needs Coulomb friction above `K1 q / 2`).
fn generated_beyond_friction(trace: &Trace, k1: f64, fraction: f64) -> Vec<f64> {
    let col = |n: &str| trace.column(n).unwrap();
    let (e, pen, time) = (col(signals::ENERGY), col(signals::PENETRATION), col("time"));
    let qd: Vec<Vec<f64>> = (1..=6).map(|i| col(&format!("master_arm.qd[{i}]"))).collect();
    let joints = defaults::controller().master_friction.joints;
    let held = |d: f64| 0.5 * k1 * d * d;
    let mut dissipated = 0.0;
    (0..trace.len())
        .map(|k| {
            if k > 0 {
                let power: f64 = (0..6).map(|i| joints[i].torque(qd[i][k - 1]) * qd[i][k - 1]).sum();
                dissipated += (1.0 - fraction) * power * (time[k] - time[k - 1]);
            }
            e[k] + held(pen[k]) - held(pen[0]) - dissipated
        })
        .collect()
}

#[test]
fn a_wall_that_fails_the_check_generates_energy_and_a_passing_one_does_not() {
    let dist = root().join("dist");
    assert!(dist.join("teleop_controller.fmu").exists(), "dist/ is missing: run `cargo xtask dist`");
    let fraction = defaults::controller().master_friction.fraction;
    // 100 kN/m undamped: K1 T / 2 = 50 N.s/m against the stick's few mN.s/m.
    let k1 = 1.0e5;
    let stiff = cylinder(&[("wall.K1", json!(k1)), ("wall.K2", json!(0.0))]);
    let (trace, o) = paper::run(&stiff, &dist, false).unwrap();
    let b = o.boundary.unwrap();
    assert_eq!(flagged(&trace), (trace.len(), trace.len()), "every tick of the stiff wall fails the check");
    let net = generated_beyond_friction(&trace, k1, fraction);
    let held = 0.5 * k1 * b.start_penetration * b.start_penetration;
    println!(
        "stiff wall: held {held} J, max wall.energy {} J, generated beyond friction {} J",
        b.energy_max,
        net.last().unwrap()
    );
    // It gave the stick more than it held, and more than the damping could take.
    assert!(b.energy_max > held * 1.03, "{} J given, {held} J held", b.energy_max);
    assert!(*net.last().unwrap() > 0.03, "{} J", net.last().unwrap());

    // 20 N/m undamped on the master without friction compensation or free-space damping:
    // K1 T / 2 = 0.01 N.s/m, below the joints' whole viscous damping at the stick (about
    // 0.028 N.s/m at home).
    let k1 = 20.0;
    let soft = cylinder(&[
        ("wall.K1", json!(k1)),
        ("wall.K2", json!(0.0)),
        ("master.friction_fraction", json!(0.0)),
        ("master.damping", json!(0.0)),
    ]);
    let (trace, o) = paper::run(&soft, &dist, false).unwrap();
    let p = o.boundary.unwrap();
    assert_eq!(flagged(&trace).0, 0, "the soft wall passes the check at every tick");
    let net = generated_beyond_friction(&trace, k1, 0.0);
    let held = 0.5 * k1 * p.start_penetration * p.start_penetration;
    let worst = net.iter().copied().fold(f64::MIN, f64::max);
    println!(
        "soft wall: held {held} J, max wall.energy {} J, generated beyond friction: at most {worst} J, at the end {} J",
        p.energy_max,
        net.last().unwrap()
    );
    assert!(p.energy_max < held, "{} J given, {held} J held", p.energy_max);
    assert!(worst <= 1e-12, "{worst} J");

    // The paper's wall (1000 N/m, one-sided 1 N.s/m, 5 mm beyond at the start) fails the check
    // on the modelled master too, and it generates energy as well, if far less.
    let (trace, o) = paper::run(&cylinder(&[]), &dist, false).unwrap();
    let w = o.boundary.unwrap();
    assert_eq!(flagged(&trace), (trace.len(), trace.len()));
    let net = generated_beyond_friction(&trace, 1000.0, fraction);
    println!("paper's wall: max wall.energy {} J, generated beyond friction {} J", w.energy_max, net.last().unwrap());
    assert!(*net.last().unwrap() > 0.0);
}
