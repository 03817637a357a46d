//! Causality as a type: every variable's causality as the model description declares it, and
//! connections refused by causality with the causality named.

use std::io::Read;
use std::path::PathBuf;

use cosim::component::{Causality, Component};
use cosim::system::{Connection, End};
use cosim::{Error, Record, Simulation, System};

fn controller_fmu() -> PathBuf {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../dist/teleop_controller.fmu");
    assert!(p.exists(), "{} is missing: run `cargo xtask dist` first", p.display());
    p
}

/// `(name, causality attribute)` of every ScalarVariable, read from the FMU's XML directly.
fn declared(fmu: &PathBuf) -> Vec<(String, String)> {
    let mut zip = zip::ZipArchive::new(std::fs::File::open(fmu).unwrap()).unwrap();
    let mut xml = String::new();
    zip.by_name("modelDescription.xml").unwrap().read_to_string(&mut xml).unwrap();
    let doc = roxmltree::Document::parse(&xml).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("ScalarVariable"))
        .filter(|n| !n.children().any(|c| c.has_tag_name("String")))
        .map(|n| {
            // FMI 2.0: causality defaults to local.
            (n.attribute("name").unwrap().to_owned(), n.attribute("causality").unwrap_or("local").to_owned())
        })
        .collect()
}

#[test]
fn every_variable_has_the_causality_its_model_description_declares() {
    let fmu = controller_fmu();
    let c = Component::load("controller", &fmu).expect("load");
    let want = declared(&fmu);
    assert_eq!(c.variables().len(), want.len());
    for (name, causality) in &want {
        assert_eq!(&c.variable(name).unwrap().causality.to_string(), causality, "{name}");
    }
    // Each kind the runner tells apart is there.
    for k in [Causality::Input, Causality::Output, Causality::Parameter] {
        assert!(c.variables().iter().any(|v| v.causality == k), "{k:?}");
    }
}

fn wired(from: &str, to: &str) -> Error {
    let mut s = System::single("a", &controller_fmu());
    let mut b = s.components[0].clone();
    b.name = "b".into();
    s.components.push(b);
    let end = |c: &str, v: &str| End { component: c.into(), variable: v.into() };
    s.connections.push(Connection { from: end("a", from), to: end("b", to) });
    Simulation::new(&s, &Record::AllOutputs).err().expect("refused")
}

#[test]
fn connections_are_refused_by_causality_naming_it() {
    let inputs: Vec<String> = declared(&controller_fmu()).into_iter().filter(|d| d.1 == "input").map(|d| d.0).collect();
    let outputs: Vec<String> =
        declared(&controller_fmu()).into_iter().filter(|d| d.1 == "output").map(|d| d.0).collect();
    let e = wired(&inputs[0], &inputs[1]).to_string();
    assert!(e.contains("is input, not an output"), "{e}");
    let e = wired("Gp", &inputs[0]).to_string();
    assert!(e.contains("is parameter, not an output"), "{e}");
    let e = wired(&outputs[0], &outputs[1]).to_string();
    assert!(e.contains("is output, not an input"), "{e}");
}
