//! Our own `modelDescription.xml` emitter (FMI 2.0 schema order, deterministic output).

use std::fmt::Write;

use crate::logging::CATEGORIES;
use crate::model::ModelInfo;
use crate::rules::{causality_name, initial_name, type_name, variability_name};
use crate::units::{self, BASE_NAMES};
use crate::variable::{Causality, Initial, Value};
use crate::ScalarVariable;

/// Escapes text for a double-quoted attribute.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\n' => out.push_str("&#10;"),
            '\t' => out.push_str("&#9;"),
            c if (c as u32) < 0x20 => {}
            c => out.push(c),
        }
    }
    out
}

/// An f64 as an `xs:double` that reads back to the same bits (`1.0`, `0.001`, `1e-7`).
pub fn real(x: f64) -> String {
    format!("{x:?}")
}

/// 1-based indices of every output.
pub fn output_indices(vars: &[ScalarVariable]) -> Vec<usize> {
    let is_output = |v: &ScalarVariable| v.causality == Causality::Output;
    (1..=vars.len()).filter(|&i| is_output(&vars[i - 1])).collect()
}

/// 1-based indices of the initial unknowns (FMI 2.0, 2.2.8): outputs with initial approx or
/// calculated, and calculated parameters. (This layer declares no `Derivatives`.)
pub fn initial_unknown_indices(vars: &[ScalarVariable]) -> Vec<usize> {
    let unknown = |v: &ScalarVariable| match v.causality {
        Causality::Output => matches!(v.initial, Some(Initial::Approx | Initial::Calculated)),
        Causality::CalculatedParameter => true,
        _ => false,
    };
    (1..=vars.len()).filter(|&i| unknown(&vars[i - 1])).collect()
}

fn attr(out: &mut String, name: &str, value: &str) {
    let _ = write!(out, " {name}=\"{}\"", escape(value));
}

fn join(indices: &[usize]) -> String {
    indices.iter().map(|i| i.to_string()).collect::<Vec<_>>().join(" ")
}

/// How coded variables (those of an enumeration type) are declared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Codes {
    /// `<Enumeration declaredType=...>` with the types in `TypeDefinitions` (the standard way,
    /// which shows the items' names in a tool).
    Enumerations,
    /// Plain `<Integer>` with the same min, max and start, and no `TypeDefinitions`: for
    /// importers without FMI enumerations (libcosim ignores such variables altogether).
    Integers,
}

/// Renders the whole description; `guid` is empty when computing the GUID itself.
pub fn emit(info: &ModelInfo, vars: &[ScalarVariable], guid: &str, codes: Codes) -> String {
    let mut x = String::with_capacity(512 + 400 * vars.len());
    x.push_str("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<fmiModelDescription");
    attr(&mut x, "fmiVersion", "2.0");
    attr(&mut x, "modelName", info.model_name);
    attr(&mut x, "guid", guid);
    attr(&mut x, "description", info.description);
    attr(&mut x, "author", info.author);
    attr(&mut x, "version", info.version);
    attr(&mut x, "generationTool", concat!("modeldescription ", env!("CARGO_PKG_VERSION")));
    attr(&mut x, "variableNamingConvention", "structured");
    attr(&mut x, "numberOfEventIndicators", "0");
    x.push_str(">\n  <CoSimulation");
    for (k, v) in [
        ("modelIdentifier", info.model_identifier),
        ("needsExecutionTool", "false"),
        ("canHandleVariableCommunicationStepSize", "true"),
        ("canInterpolateInputs", "false"),
        ("maxOutputDerivativeOrder", "0"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
        ("canNotUseMemoryManagementFunctions", "true"),
        ("canGetAndSetFMUstate", "true"),
        ("canSerializeFMUstate", "true"),
        ("providesDirectionalDerivative", "false"),
    ] {
        attr(&mut x, k, v);
    }
    x.push_str("/>\n");
    emit_units(&mut x, vars);
    if codes == Codes::Enumerations {
        emit_types(&mut x, vars);
    }
    x.push_str("  <LogCategories>\n");
    for c in CATEGORIES {
        x.push_str("    <Category");
        attr(&mut x, "name", c.name);
        attr(&mut x, "description", c.description);
        x.push_str("/>\n");
    }
    x.push_str("  </LogCategories>\n  <DefaultExperiment");
    let e = &info.default_experiment;
    attr(&mut x, "startTime", &real(e.start_time));
    for (k, v) in [("stopTime", e.stop_time), ("tolerance", e.tolerance), ("stepSize", e.step_size)] {
        if let Some(v) = v {
            attr(&mut x, k, &real(v));
        }
    }
    x.push_str("/>\n  <ModelVariables>\n");
    for (i, v) in vars.iter().enumerate() {
        emit_variable(&mut x, i + 1, v, codes);
    }
    x.push_str("  </ModelVariables>\n  <ModelStructure>\n");
    let outputs = output_indices(vars);
    if !outputs.is_empty() {
        x.push_str("    <Outputs>\n");
        for i in outputs {
            let deps = vars[i - 1].dependencies.as_deref().unwrap_or(&[]);
            let _ = writeln!(x, "      <Unknown index=\"{i}\" dependencies=\"{}\"/>", join(deps));
        }
        x.push_str("    </Outputs>\n");
    }
    let unknowns = initial_unknown_indices(vars);
    if !unknowns.is_empty() {
        // No `dependencies` attribute: "depends on all knowns", the conservative statement.
        x.push_str("    <InitialUnknowns>\n");
        for i in unknowns {
            let _ = writeln!(x, "      <Unknown index=\"{i}\"/>");
        }
        x.push_str("    </InitialUnknowns>\n");
    }
    x.push_str("  </ModelStructure>\n</fmiModelDescription>\n");
    x
}

fn emit_units(x: &mut String, vars: &[ScalarVariable]) {
    let mut used: Vec<&str> = vars.iter().filter_map(|v| v.unit).collect();
    used.sort_unstable();
    used.dedup();
    if used.is_empty() {
        return;
    }
    x.push_str("  <UnitDefinitions>\n");
    for name in used {
        let def = units::find(name).expect("units are checked when the table is built");
        x.push_str("    <Unit");
        attr(x, "name", def.name);
        x.push_str(">\n      <BaseUnit");
        for (exp, base) in def.base.iter().zip(BASE_NAMES) {
            if *exp != 0 {
                attr(x, base, &exp.to_string());
            }
        }
        x.push_str("/>\n");
        for d in def.display {
            x.push_str("      <DisplayUnit");
            attr(x, "name", d.name);
            attr(x, "factor", &real(d.factor));
            x.push_str("/>\n");
        }
        x.push_str("    </Unit>\n");
    }
    x.push_str("  </UnitDefinitions>\n");
}

fn emit_types(x: &mut String, vars: &[ScalarVariable]) {
    let types = crate::description::enum_types(vars).expect("types are checked when the table is built");
    if types.is_empty() {
        return;
    }
    x.push_str("  <TypeDefinitions>\n");
    for t in types {
        x.push_str("    <SimpleType");
        attr(x, "name", t.name);
        x.push_str(">\n      <Enumeration>\n");
        for i in &t.items {
            x.push_str("        <Item");
            attr(x, "name", i.name);
            attr(x, "value", &i.value.to_string());
            if !i.description.is_empty() {
                attr(x, "description", i.description);
            }
            x.push_str("/>\n");
        }
        x.push_str("      </Enumeration>\n    </SimpleType>\n");
    }
    x.push_str("  </TypeDefinitions>\n");
}

fn emit_variable(x: &mut String, index: usize, v: &ScalarVariable, codes: Codes) {
    let _ = write!(x, "    <!-- index {index} -->\n    <ScalarVariable");
    attr(x, "name", &v.name);
    attr(x, "valueReference", &v.value_reference.to_string());
    if !v.description.is_empty() {
        attr(x, "description", &v.description);
    }
    attr(x, "causality", causality_name(v.causality));
    attr(x, "variability", variability_name(v.variability));
    if let Some(i) = v.initial {
        attr(x, "initial", initial_name(i));
    }
    match v.declared_type.as_ref().filter(|_| codes == Codes::Enumerations) {
        Some(t) => {
            x.push_str(">\n      <Enumeration");
            attr(x, "declaredType", t.name);
        }
        None => {
            let _ = write!(x, ">\n      <{}", type_name(v.var_type));
        }
    }
    if let Some(u) = v.unit {
        attr(x, "unit", u);
    }
    if let Some(u) = v.display_unit {
        attr(x, "displayUnit", u);
    }
    let bound = |b: f64| match v.var_type {
        crate::VarType::Integer => (b as i64).to_string(),
        _ => real(b),
    };
    if let Some(b) = v.min {
        attr(x, "min", &bound(b));
    }
    if let Some(b) = v.max {
        attr(x, "max", &bound(b));
    }
    match &v.start {
        Some(Value::Real(r)) => attr(x, "start", &real(*r)),
        Some(Value::Integer(i)) => attr(x, "start", &i.to_string()),
        Some(Value::Boolean(b)) => attr(x, "start", if *b { "true" } else { "false" }),
        Some(Value::String(s)) => attr(x, "start", s),
        None => {}
    }
    x.push_str("/>\n    </ScalarVariable>\n");
}
