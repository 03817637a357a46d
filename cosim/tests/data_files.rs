//! The data files: the system wiring, the paper's scenarios (against the paper's §7 numbers),
//! the sweep, and the SSD reader.

use std::path::{Path, PathBuf};

use cosim::metrics::Region;
use cosim::sweep::Sweep;
use cosim::{paper, Scenario, System, Value};

fn data(p: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data").join(p)
}

#[test]
fn the_system_wires_the_design_loop() {
    let s = System::load(&data("system.json"), Path::new("/fmus")).unwrap();
    let names: Vec<_> = s.components.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["operator", "master_arm", "controller", "chula3"]);
    assert_eq!(s.components[2].fmu, Path::new("/fmus/teleop_controller.fmu"));
    // docs/interface.md: hand wrench 3 + 3, stick state 3 + 3 + 9 + 3, q/qd 6 + 6, torques 6 + 6,
    // slave state 6 + 6, wrist sensor 3 + 3 scalar connections; and the operator's deadman to
    // the controller's enable.
    assert_eq!(s.connections.len(), 6 + 18 + 12 + 12 + 12 + 6 + 1);
    let c = s.connections.iter().find(|c| c.to.variable == "master.q[6]").unwrap();
    assert_eq!((c.from.component.as_str(), c.from.variable.as_str()), ("master_arm", "q[6]"));
    let c = s.connections.iter().find(|c| c.to.variable == "slave.ft.M[3]").unwrap();
    assert_eq!((c.from.component.as_str(), c.from.variable.as_str()), ("chula3", "ft.M[3]"));
    let c = s.connections.iter().find(|c| c.to.variable == "enable").unwrap();
    assert_eq!((c.from.component.as_str(), c.from.variable.as_str()), ("operator", "deadman"));
}

#[test]
fn an_ssd_reads_like_the_json() {
    let ssd = r#"<?xml version="1.0" encoding="UTF-8"?>
<ssd:SystemStructureDescription xmlns:ssc="http://ssp-standard.org/SSP1/SystemStructureCommon"
    xmlns:ssd="http://ssp-standard.org/SSP1/SystemStructureDescription" version="1.0" name="pair">
  <ssd:System name="pair">
    <ssd:Elements>
      <ssd:Component name="a" type="application/x-fmu-sharedlibrary" source="resources/a.fmu"/>
      <ssd:Component name="b" type="application/x-fmu-sharedlibrary" source="resources/b.fmu"/>
    </ssd:Elements>
    <ssd:Connections>
      <ssd:Connection startElement="a" startConnector="y[1]" endElement="b" endConnector="u"/>
    </ssd:Connections>
  </ssd:System>
  <ssd:DefaultExperiment startTime="0.5" stopTime="2"/>
</ssd:SystemStructureDescription>"#;
    let s = System::from_ssd(ssd, Path::new("/x"), Path::new("pair.ssd")).unwrap();
    assert_eq!(s.name, "pair");
    assert_eq!((s.start_time, s.stop_time), (0.5, 2.0));
    assert_eq!(s.components[1].fmu, Path::new("/x/resources/b.fmu"));
    assert_eq!(s.connections.len(), 1);
    assert_eq!(s.connections[0].from.variable, "y[1]");
    let twice = ssd.replace(
        "</ssd:Connections>",
        "<ssd:Connection startElement=\"a\" startConnector=\"y[2]\" endElement=\"b\" endConnector=\"u\"/></ssd:Connections>",
    );
    let e = System::from_ssd(&twice, Path::new("/x"), Path::new("pair.ssd")).unwrap_err().to_string();
    assert!(e.contains("b.u is driven by two connections"), "{e}");
    let unknown = ssd.replace("endElement=\"b\"", "endElement=\"c\"");
    let e = System::from_ssd(&unknown, Path::new("/x"), Path::new("pair.ssd")).unwrap_err().to_string();
    assert!(e.contains("unknown component `c`"), "{e}");
}

fn real(s: &Scenario, c: &str, v: &str) -> f64 {
    s.real(c, v).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_paper_scenarios_carry_the_papers_numbers() {
    let files = paper::scenario_files(&data("paper.json")).unwrap();
    let every: Vec<Scenario> = files.iter().map(|f| Scenario::load(f).unwrap()).collect();
    assert_eq!(every.len(), 16);
    // The paper's own ten (tracking bounds); then the fixture experiments beyond it.
    let (all, beyond): (Vec<Scenario>, Vec<Scenario>) = every.into_iter().partition(|s| s.metrics.fixture.is_none());
    assert_eq!(all.len(), 10);
    // §7: general motion at G_p = 0.5, 1, 2, 3 with a 2 kg object; bounds 5 mm and 5 deg. Each
    // in the SO(3) mode (the controller's default) and in the paper's Z-Y-Z mode.
    let general: Vec<&Scenario> = all.iter().filter(|s| s.metrics.boundary.is_none()).collect();
    let gains: Vec<f64> = general.iter().map(|s| real(s, "controller", "Gp")).collect();
    assert_eq!(gains, [0.5, 1.0, 2.0, 3.0, 0.5, 1.0, 2.0, 3.0]);
    let modes: Vec<Option<Value>> = general.iter().map(|s| s.setting("controller", "orientation_mode")).collect();
    assert_eq!(modes, [[None; 4], [Some(Value::Integer(1)); 4]].concat());
    // The Z-Y-Z runs are the SO(3) runs with the mode alone changed.
    for (so3, zyz) in general[..4].iter().zip(&general[4..]) {
        let others = |s: &Scenario| {
            let mut v: Vec<String> = s
                .settings
                .iter()
                .filter(|x| x.variable != "orientation_mode")
                .map(|x| format!("{}.{}={:?}", x.component, x.variable, x.value))
                .collect();
            v.sort();
            v
        };
        assert_eq!(others(so3), others(zyz), "{}", zyz.name);
        assert_eq!((so3.grid, so3.init, so3.metrics), (zyz.grid, zyz.init, zyz.metrics), "{}", zyz.name);
    }
    // The controller is told the counterweights the rig's master really has (the plant's
    // default), as a user configures it for their arm.
    let plant =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../plant-fmus/data/master_arm_dynamics.json"))
            .expect("the master plant's data");
    let plant: serde_json::Value = serde_json::from_str(&plant).expect("JSON");
    let counterweights = plant["counterbalance"].as_f64().expect("counterbalance");
    assert!(counterweights < 1.0, "the rig's master is not fully balanced");
    for s in &all {
        assert_eq!(real(s, "controller", "master.counterbalance"), counterweights, "{}", s.name);
        assert_eq!(real(s, "chula3", "payload"), 2.0, "{}", s.name);
        let t = s.metrics.tracking.expect("tracking bounds");
        assert_eq!((t.max_pos, t.max_rot_deg), (0.005, 5.0));
        assert_eq!(s.grid.step, 0.001);
        assert!(s.system.exists());
    }
    for s in &general {
        assert_eq!(s.setting("operator", "task"), Some(Value::Integer(1)));
        assert_eq!(s.grid.stop - s.grid.start, 10.0);
    }
    // §7: boundaries at G_p = 1: a cylinder of 20 mm diameter, a circle of 40 mm at z = 160 mm.
    let walls: Vec<(&Scenario, Region)> =
        all.iter().filter(|s| s.metrics.boundary.is_some()).map(|s| (s, Region::of(s).unwrap())).collect();
    assert_eq!(walls.len(), 2);
    let (cyl, cr) = &walls[0];
    assert_eq!(real(cyl, "controller", "Gp"), 1.0);
    assert_eq!((cr.shape, cr.radius), (1, 0.010));
    assert_eq!((cr.center[0], cr.center[1]), (0.357, 0.0), "through the slave's home x, y");
    let (circ, r) = &walls[1];
    assert_eq!(real(circ, "controller", "Gp"), 1.0);
    assert_eq!((r.shape, r.radius, r.center, r.axis), (2, 0.020, [0.357, 0.0, 0.160], [0.0, 0.0, 1.0]));
    // Beyond it: the pushes of 5, 10, 20 N against that cylinder, the slide round it, the circle
    // as a guidance disc (the same circle, shape 9), the line; all on the rig the paper's runs use.
    let names: Vec<&str> = beyond.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(
        names,
        [
            "boundary_circle_disc",
            "boundary_cylinder_push5",
            "boundary_cylinder_push10",
            "boundary_cylinder_push20",
            "boundary_cylinder_slide",
            "path_line"
        ]
    );
    for s in &beyond {
        assert_eq!(real(s, "controller", "Gp"), 1.0, "{}", s.name);
        assert_eq!(real(s, "controller", "master.counterbalance"), counterweights, "{}", s.name);
        assert_eq!(real(s, "chula3", "payload"), 2.0, "{}", s.name);
        let region = Region::of(s).unwrap();
        if s.name.starts_with("boundary_cylinder") {
            assert_eq!((region.shape, region.radius, region.center), (cr.shape, cr.radius, cr.center), "{}", s.name);
        }
    }
    let disc = Region::of(&beyond[0]).unwrap();
    assert_eq!((disc.shape, disc.radius, disc.center, disc.axis), (9, r.radius, r.center, r.axis));
    for (s, f) in beyond[1..4].iter().zip([5.0, 10.0, 20.0]) {
        assert_eq!(real(s, "operator", "force"), f);
        assert_eq!(s.metrics.fixture.unwrap().penetration.unwrap().force, f);
    }
}

#[test]
fn the_sweep_spans_every_combination() {
    let sw = Sweep::load(&data("sweeps/grid.json")).unwrap();
    let combos = sw.combinations();
    let sizes: usize = sw.axes.iter().map(|a| a.values.len()).product();
    assert_eq!(combos.len(), sizes);
    let mut seen = std::collections::HashSet::new();
    for c in &combos {
        assert!(seen.insert(c.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(" ")));
    }
    // The last axis varies fastest; a combination overrides the base scenario's values.
    assert_ne!(combos[0][2], combos[1][2]);
    assert_eq!(combos[0][0], combos[1][0]);
    let s = sw.scenario(&combos[combos.len() - 1]).unwrap();
    for (a, v) in sw.axes.iter().zip(&combos[combos.len() - 1]) {
        let (c, var) = a.name.split_once('.').unwrap();
        assert_eq!(s.real(c, var).unwrap(), v.as_f64().unwrap());
    }
    assert_eq!(s.settings.iter().filter(|x| x.component == "controller" && x.variable == "Gp").count(), 1);
    assert_eq!(s.grid.stop, 3.0);
}
