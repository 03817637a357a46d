//! `documentation/index.html`: the variable table as a person reads it.

use std::fmt::Write;

use crate::logging::CATEGORIES;
use crate::rules::{causality_name, initial_name, type_name, variability_name};
use crate::variable::Value;
use crate::xml::escape;
use crate::Description;

fn start_text(v: &Option<Value>) -> String {
    match v {
        None => String::new(),
        Some(Value::Real(x)) => format!("{x}"),
        Some(Value::Integer(i)) => i.to_string(),
        Some(Value::Boolean(b)) => b.to_string(),
        Some(Value::String(s)) => format!("\"{s}\""),
    }
}

/// The documentation page of a model.
pub fn html<M: 'static>(d: &Description<M>) -> String {
    let info = &d.info;
    let mut h = String::new();
    let _ = write!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>{id}</title>\n\
         <style>body{{font-family:sans-serif}}table{{border-collapse:collapse}}\
         td,th{{border:1px solid #aaa;padding:2px 6px;text-align:left}}</style>\n</head>\n<body>\n\
         <h1>{name}</h1>\n<p>{desc}</p>\n<p>modelIdentifier <code>{id}</code>, GUID <code>{guid}</code>, \
         FMI 2.0 co-simulation, version {ver}.</p>\n",
        id = escape(info.model_identifier),
        name = escape(info.model_name),
        desc = escape(info.description),
        guid = escape(d.guid()),
        ver = escape(info.version),
    );
    if let Some(max) = info.max_internal_steps {
        let _ = writeln!(
            h,
            "<p>Cost bound: one <code>fmi2DoStep</code> takes at most {max} internal steps (see the \
             model's internal step below); a longer communication step is refused with fmi2Error and a log \
             line, and changes nothing.</p>"
        );
    }
    h.push_str("<h2>Variables</h2>\n<p>Values are SI; the display unit is what tools may show.</p>\n<table>\n");
    h.push_str(
        "<tr><th>name</th><th>vr</th><th>type</th><th>causality</th><th>variability</th>\
                <th>initial</th><th>start</th><th>unit</th><th>display</th><th>min</th><th>max</th>\
                <th>depends on</th><th>description</th></tr>\n",
    );
    for v in &d.variables {
        let deps = v
            .dependencies
            .as_ref()
            .map(|ix| ix.iter().map(|&i| d.variables[i - 1].name.as_str()).collect::<Vec<_>>().join(", "));
        let cells = [
            format!("<code>{}</code>", escape(&v.name)),
            v.value_reference.to_string(),
            match &v.declared_type {
                Some(t) => format!("Enumeration <a href=\"#type-{0}\">{0}</a>", escape(t.name)),
                None => type_name(v.var_type).into(),
            },
            causality_name(v.causality).into(),
            variability_name(v.variability).into(),
            v.initial.map(initial_name).unwrap_or("").into(),
            escape(&start_text(&v.start)),
            v.unit.unwrap_or("").into(),
            v.display_unit.unwrap_or("").into(),
            v.min.map(|x| x.to_string()).unwrap_or_default(),
            v.max.map(|x| x.to_string()).unwrap_or_default(),
            escape(&deps.unwrap_or_default()),
            escape(&v.description),
        ];
        let _ = writeln!(h, "<tr><td>{}</td></tr>", cells.join("</td><td>"));
    }
    h.push_str("</table>\n");
    let types = crate::description::enum_types(&d.variables).unwrap_or_default();
    if !types.is_empty() {
        h.push_str(
            "<h2>Enumerations</h2>\n<p>Variables of these types are exchanged as Integers \
             (<code>fmi2GetInteger</code>, <code>fmi2SetInteger</code>): the item's value.</p>\n",
        );
        for t in types {
            let _ = writeln!(
                h,
                "<h3 id=\"type-{0}\">{0}</h3>\n<table>\n<tr><th>value</th><th>name</th><th>meaning</th></tr>",
                escape(t.name)
            );
            for i in &t.items {
                let _ = writeln!(
                    h,
                    "<tr><td>{}</td><td><code>{}</code></td><td>{}</td></tr>",
                    i.value,
                    escape(i.name),
                    escape(i.description)
                );
            }
            h.push_str("</table>\n");
        }
    }
    h.push_str("<h2>Log categories</h2>\n<ul>\n");
    for c in CATEGORIES {
        let _ = writeln!(h, "<li><code>{}</code>: {}</li>", c.name, escape(c.description));
    }
    h.push_str("</ul>\n</body>\n</html>\n");
    h
}
