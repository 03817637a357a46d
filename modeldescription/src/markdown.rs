//! The variable table of a model as a Markdown section: the FMU's part of the repository's
//! interface contract (`docs/interface.md`, assembled by `cargo xtask docs`). One row per
//! declaration: an array `q[1..6]` is one row, with a list where its elements differ (a
//! prismatic joint's unit, per-joint start values).

use std::fmt::Write;

use crate::rules::{causality_name, type_name, variability_name};
use crate::variable::Value;
use crate::{Description, ScalarVariable};

/// A number as people read it: plain decimals in the usual range, exponent form outside it
/// (Rust's `Display` writes 1e300 with 300 zeros).
fn number(x: f64) -> String {
    let a = x.abs();
    if a != 0.0 && !(1e-4..1e6).contains(&a) {
        format!("{x:e}")
    } else {
        format!("{x}")
    }
}

fn value_text(v: &Value) -> String {
    match v {
        Value::Real(x) => number(*x),
        Value::Integer(i) => i.to_string(),
        Value::Boolean(b) => b.to_string(),
        Value::String(s) => format!("\"{s}\""),
    }
}

/// Text for a table cell: `|` would end the cell, `*`, `<`, `` ` `` and a word-initial `_`
/// would start markup.
fn cell(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    let mut prev: Option<char> = None;
    for c in s.chars() {
        let word_start = !prev.is_some_and(char::is_alphanumeric);
        if matches!(c, '\\' | '|' | '*' | '<' | '`') || (c == '_' && word_start) {
            out.push('\\');
        }
        out.push(c);
        prev = Some(c);
    }
    out
}

/// One text for all elements when they agree, else the list of each element's text.
fn per_element(vars: &[ScalarVariable], text: impl Fn(&ScalarVariable) -> String) -> String {
    let texts: Vec<String> = vars.iter().map(text).collect();
    if texts.iter().all(|t| *t == texts[0]) {
        texts[0].clone()
    } else {
        format!("[{}]", texts.join(", "))
    }
}

/// `base` and the element count when `vars` starts with `base[1]`, `base[2]`, ...; names
/// without `[` are scalars (the table refuses `[` in declared names, so an array's elements
/// are exactly the run of consecutive `base[k]`).
fn run(vars: &[ScalarVariable]) -> (String, usize) {
    let Some(base) = vars[0].name.strip_suffix("[1]") else {
        return (vars[0].name.clone(), 1);
    };
    let n = vars.iter().enumerate().take_while(|(k, v)| v.name == format!("{base}[{}]", k + 1)).count();
    (format!("{base}[1..{n}]"), n)
}

fn unit_text(v: &ScalarVariable) -> String {
    match (v.unit, v.display_unit) {
        (Some(u), Some(d)) => format!("{u} ({d})"),
        (Some(u), None) => u.to_owned(),
        (None, _) => String::new(),
    }
}

fn experiment_line<M: 'static>(d: &Description<M>) -> String {
    let e = &d.info.default_experiment;
    let mut s =
        format!("modelIdentifier `{}`; default experiment from {} s", d.info.model_identifier, number(e.start_time));
    if let Some(stop) = e.stop_time {
        let _ = write!(s, " to {} s", number(stop));
    }
    if let Some(h) = e.step_size {
        let _ = write!(s, " at a communication step of {} s", number(h));
    }
    if let Some(max) = d.info.max_internal_steps {
        let _ = write!(s, "; one `fmi2DoStep` takes at most {max} internal steps (a longer step is refused)");
    }
    s + "."
}

/// Names of the variables at 1-based `indices`, an array's whole run as `name[1..n]`.
fn names(vars: &[ScalarVariable], indices: &[usize]) -> Vec<String> {
    let mut out = Vec::new();
    let mut k = 0;
    while k < indices.len() {
        let (name, n) = run(&vars[indices[k] - 1..]);
        let whole = n > 1 && indices[k..].iter().take(n).copied().eq(indices[k]..indices[k] + n);
        if whole {
            out.push(format!("`{name}`"));
            k += n;
        } else {
            out.push(format!("`{}`", vars[indices[k] - 1].name));
            k += 1;
        }
    }
    out
}

/// Which outputs follow an input at the same communication point (`dependencies`): what an
/// importer needs to know about algebraic loops.
fn feedthrough_line(vars: &[ScalarVariable]) -> String {
    let mut items = Vec::new();
    let mut rest = vars;
    while !rest.is_empty() {
        let (name, n) = run(rest);
        if let Some(deps) = rest[0].dependencies.as_deref().filter(|d| !d.is_empty()) {
            items.push(format!("`{name}` on {}", names(vars, deps).join(", ")));
        }
        rest = &rest[n..];
    }
    if items.is_empty() {
        "No output depends directly on an input (every output declares `dependencies=\"\"`): \
         outputs change only in `fmi2DoStep`."
            .to_owned()
    } else {
        format!(
            "Direct feedthrough (outputs that follow inputs at the same communication point): {}.",
            items.join("; ")
        )
    }
}

/// The model's section of the interface contract: its description, default experiment and
/// the table of every variable in declaration order.
pub fn interface_section<M: 'static>(d: &Description<M>) -> String {
    let mut md = format!("{}.\n\n{}\n\n", cell(d.info.description), experiment_line(d));
    md.push_str("| name | type | causality | variability | unit (display) | start | min | max | description |\n");
    md.push_str("|---|---|---|---|---|---|---|---|---|\n");
    let mut rest = &d.variables[..];
    while !rest.is_empty() {
        let (name, n) = run(rest);
        let (group, tail) = rest.split_at(n);
        let v = &group[0];
        let cells = [
            format!("`{name}`"),
            type_text(v),
            causality_name(v.causality).to_owned(),
            variability_name(v.variability).to_owned(),
            cell(&per_element(group, unit_text)),
            cell(&per_element(group, |v| v.start.as_ref().map(value_text).unwrap_or_default())),
            per_element(group, |v| v.min.map(number).unwrap_or_default()),
            per_element(group, |v| v.max.map(number).unwrap_or_default()),
            cell(&v.description),
        ];
        let _ = writeln!(md, "| {} |", cells.join(" | "));
        rest = tail;
    }
    md + "\n" + &feedthrough_line(&d.variables) + "\n" + &enumerations(&d.variables)
}

/// `Integer`, or `Enumeration Name` for a variable of an enumeration type.
fn type_text(v: &ScalarVariable) -> String {
    match &v.declared_type {
        Some(t) => format!("Enumeration `{}`", t.name),
        None => type_name(v.var_type).to_owned(),
    }
}

/// The enumeration types of `TypeDefinitions`, one list of items each (empty without any).
fn enumerations(vars: &[ScalarVariable]) -> String {
    let types = crate::description::enum_types(vars).unwrap_or_default();
    if types.is_empty() {
        return String::new();
    }
    let mut md = String::from(
        "\nEnumeration types (the variables exchange the items' values through `fmi2GetInteger`/`fmi2SetInteger`):\n\n",
    );
    for t in types {
        let items: Vec<String> =
            t.items.iter().map(|i| format!("{} `{}` ({})", i.value, i.name, cell(i.description))).collect();
        let _ = writeln!(md, "- `{}`: {}", t.name, items.join(", "));
    }
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Declarations, DefaultExperiment, ModelInfo};

    #[derive(Default)]
    struct Arm {
        t: f64,
        q: [f64; 3],
        k: f64,
        mode: i32,
        on: bool,
        err: f64,
        force: f64,
    }

    fn table() -> Description<Arm> {
        let mut t = Declarations::<Arm>::default();
        t.real("time", |m| &mut m.t).independent().unit("s").describe("simulation time");
        t.real_array("q", |m| &mut m.q)
            .input()
            .unit_each(&[("rad", "deg"), ("m", ""), ("rad", "deg")])
            .start_each(&[0.0, 0.425, 1e-7])
            .describe("joints (2: prismatic)");
        t.real("k", |m| &mut m.k)
            .parameter()
            .tunable()
            .start(1000.0)
            .min(0.0)
            .max(1e8)
            .unit("N/m")
            .display_unit("N/mm");
        t.integer("mode", |m| &mut m.mode).parameter().start(2).min(1.0).max(2.0).describe("1 a, 2 b");
        t.boolean("on", |m| &mut m.on).input().start(true).describe("*on* or _off_");
        t.real("err", |m| &mut m.err).output().unit("m").depends_on(&[]).describe("|x - y|");
        t.real("force", |m| &mut m.force).output().unit("N").depends_on(&["on", "q"]);
        let info = ModelInfo {
            model_name: "arm",
            model_identifier: "arm",
            description: "An arm",
            author: "",
            version: "1",
            default_experiment: DefaultExperiment::fixed_step(10.0, 0.001),
            max_internal_steps: Some(100),
        };
        Description::build(info, t).unwrap()
    }

    #[test]
    fn one_row_per_declaration_with_lists_where_elements_differ() {
        let md = interface_section(&table());
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines[0], "An arm.");
        assert_eq!(
            lines[2],
            "modelIdentifier `arm`; default experiment from 0 s to 10 s at a communication step of 0.001 s; \
             one `fmi2DoStep` takes at most 100 internal steps (a longer step is refused)."
        );
        // Written out by hand from the declarations above.
        assert_eq!(
            &lines[4..],
            [
                "| name | type | causality | variability | unit (display) | start | min | max | description |",
                "|---|---|---|---|---|---|---|---|---|",
                "| `time` | Real | independent | continuous | s |  |  |  | simulation time |",
                "| `q[1..3]` | Real | input | continuous | [rad (deg), m, rad (deg)] | [0, 0.425, 1e-7] |  |  | joints (2: prismatic) |",
                "| `k` | Real | parameter | tunable | N/m (N/mm) | 1000 | 0 | 1e8 |  |",
                "| `mode` | Integer | parameter | fixed |  | 2 | 1 | 2 | 1 a, 2 b |",
                "| `on` | Boolean | input | discrete |  | true |  |  | \\*on\\* or \\_off_ |",
                "| `err` | Real | output | continuous | m |  |  |  | \\|x - y\\| |",
                "| `force` | Real | output | continuous | N |  |  |  |  |",
                "",
                "Direct feedthrough (outputs that follow inputs at the same communication point): \
                 `force` on `q[1..3]`, `on`.",
            ]
        );
    }

    #[test]
    fn dependencies_on_part_of_an_array_name_the_elements() {
        let d = table();
        // q[1] = 2, q[2] = 3, q[3] = 4 (1-based); on = 7.
        assert_eq!(names(&d.variables, &[2, 3, 4, 7]), ["`q[1..3]`", "`on`"]);
        assert_eq!(names(&d.variables, &[3, 4]), ["`q[2]`", "`q[3]`"]);
        assert_eq!(names(&d.variables, &[2, 4]), ["`q[1]`", "`q[3]`"]);
        let none: Vec<ScalarVariable> = d.variables.iter().filter(|v| v.name != "force").cloned().collect();
        assert!(feedthrough_line(&none).starts_with("No output depends directly on an input"));
    }

    #[test]
    fn an_array_is_the_run_of_its_own_elements_only() {
        let mk = |name: &str| ScalarVariable { name: name.into(), ..table().variables[0].clone() };
        let vars = [mk("a[1]"), mk("a[2]"), mk("b[1]"), mk("a")];
        assert_eq!(run(&vars), ("a[1..2]".into(), 2));
        assert_eq!(run(&vars[2..]), ("b[1..1]".into(), 1));
        assert_eq!(run(&vars[3..]), ("a".into(), 1));
    }

    #[test]
    fn numbers_switch_to_exponent_form_outside_the_usual_range() {
        assert_eq!(number(0.0), "0");
        assert_eq!(number(-2.5), "-2.5");
        assert_eq!(number(999999.0), "999999");
        assert_eq!(number(1e6), "1e6");
        assert_eq!(number(1e300), "1e300");
        assert_eq!(number(1e-4), "0.0001");
        assert_eq!(number(-3e-5), "-3e-5");
    }
}
