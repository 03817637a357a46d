//! `dist/integer-codes/<system>.ssp`: the closed loop for importers that read only an SSD's
//! component-level parameter sets and its connections between components. libcosim is one:
//! it refuses a connection to the system's own connectors, ignores a system-level binding, and
//! drops every FMI Enumeration variable (hence the FMUs of `dist/integer-codes/`, whose coded
//! variables are plain Integers).
//!
//! One SSD per scenario, `<scenario>.ssd`, each component's parameters bound inline (SSV inside
//! the SSD, named relative to the component); `SystemStructure.ssd` is the default scenario's.
//! The default experiment carries the Open Simulation Platform's fixed-step annotation, its
//! step the smallest of the FMUs' own default steps.

use std::path::{Path, PathBuf};

use super::{
    connections, elements, escape, link_connectors, model_description, scenarios, Connectors, Scenario, System,
};
use crate::xmlscan::attribute;

/// The namespace of the Open Simulation Platform's SSP annotations.
const OSP: &str = "http://opensimulationplatform.com/SSP/OSPAnnotations";

/// The smallest `DefaultExperiment stepSize` of the components' FMUs in `dir`.
fn step_size(system: &System, dir: &Path) -> Result<f64, String> {
    let mut step = f64::INFINITY;
    for c in &system.components {
        let xml = model_description(&dir.join(&c.fmu))?;
        let experiment = xml.find("<DefaultExperiment").map(|k| &xml[k..]).unwrap_or("");
        if let Some(h) = attribute(experiment, "stepSize").and_then(|s| s.parse::<f64>().ok()) {
            step = step.min(h);
        }
    }
    if step.is_finite() {
        Ok(step)
    } else {
        Err("no component declares a default step size".into())
    }
}

/// The SSD of one scenario.
fn ssd(system: &System, connectors: &Connectors, scenario: &Scenario, step: f64) -> String {
    let links = system.links();
    let mut x = super::ssd_head(system, &format!(" xmlns:osp=\"{OSP}\""));
    x += &elements(system, connectors, |component| {
        let own = scenario.parameters("                ", |s| (s.component == component).then(|| s.variable.clone()));
        if own.is_empty() {
            return String::new();
        }
        format!(
            "        <ssd:ParameterBindings>\n          <ssd:ParameterBinding>\n            <ssd:ParameterValues>\n              \
             <ssv:ParameterSet version=\"1.0\" name=\"{}\">\n              <ssv:Parameters>\n{own}              </ssv:Parameters>\n              \
             </ssv:ParameterSet>\n            </ssd:ParameterValues>\n          </ssd:ParameterBinding>\n        </ssd:ParameterBindings>\n",
            escape(&scenario.name)
        )
    });
    x += &connections(&links);
    x += "    </ssd:Connections>\n  </ssd:System>\n";
    x += &format!(
        "  <ssd:DefaultExperiment startTime=\"{}\" stopTime=\"{}\">\n    <ssd:Annotations>\n      \
         <ssc:Annotation type=\"com.opensimulationplatform\">\n        <osp:Algorithm>\n          \
         <osp:FixedStepAlgorithm baseStepSize=\"{step:?}\"/>\n        </osp:Algorithm>\n      </ssc:Annotation>\n    \
         </ssd:Annotations>\n  </ssd:DefaultExperiment>\n</ssd:SystemStructureDescription>\n",
        system.start_time, system.stop_time
    );
    x
}

/// Writes `dir/<name>.ssp` from the FMUs in `dir`: `SystemStructure.ssd` (the default
/// scenario), `<scenario>.ssd` for each scenario, the FMUs under `resources/`.
pub fn write(system: &System, dir: &Path) -> Result<PathBuf, String> {
    let step = step_size(system, dir)?;
    let all = scenarios(system, dir)?;
    let default = all.first().ok_or("the system file lists no scenarios (parameter_sets)")?;
    // The FMUs' variables are read once: every scenario has the same connectors.
    let vars = super::component_variables(system, dir)?;
    let links = system.links();
    let connectors = link_connectors(&links, &vars)?;
    let mut entries = vec![("SystemStructure.ssd".to_owned(), ssd(system, &connectors, default, step).into_bytes())];
    for s in &all {
        entries.push((format!("{}.ssd", s.name), ssd(system, &connectors, s, step).into_bytes()));
    }
    super::package(system, dir, entries)
}
