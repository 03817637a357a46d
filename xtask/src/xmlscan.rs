//! The variables of a `modelDescription.xml` written by this project's own emitter, which puts
//! one `<ScalarVariable ...>` start tag per variable followed by its type element: a small
//! scan is enough and keeps xtask free of an XML parser.

use std::collections::BTreeMap;

/// What the wiring needs to know of a variable.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Var {
    /// `causality` (the standard's default `local` when absent).
    pub causality: String,
    /// The type element: `Real`, `Integer`, `Boolean`, `String` or `Enumeration`.
    pub ty: String,
    /// `unit` of a Real.
    pub unit: Option<String>,
    /// `description`, unescaped.
    pub description: String,
}

/// The value of `name="..."` in the first element of `xml` that has it, unescaped.
pub fn attribute(xml: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let head = format!(" {xml}");
    let start = head.find(&key)? + key.len();
    let raw = head[start..].split('"').next()?;
    Some(
        raw.replace("&quot;", "\"")
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&#10;", "\n")
            .replace("&#9;", "\t")
            .replace("&amp;", "&"),
    )
}

/// Every scalar variable of `xml` by name; `what` names the file in errors.
pub fn variables(xml: &str, what: &str) -> Result<BTreeMap<String, Var>, String> {
    let mut out = BTreeMap::new();
    for chunk in xml.split("<ScalarVariable ").skip(1) {
        let name = attribute(chunk, "name").ok_or_else(|| format!("{what}: a ScalarVariable without name"))?;
        let ty = ["Real", "Integer", "Boolean", "String", "Enumeration"]
            .into_iter()
            .find(|t| chunk.contains(&format!("<{t}")))
            .ok_or_else(|| format!("{what}: {name} has no type element"))?;
        let var = Var {
            causality: attribute(chunk, "causality").unwrap_or_else(|| "local".into()),
            ty: ty.to_owned(),
            unit: attribute(chunk, "unit"),
            description: attribute(chunk, "description").unwrap_or_default(),
        };
        out.insert(name, var);
    }
    Ok(out)
}

/// The names of the scalar variables of `xml`, in `ModelVariables` order.
pub fn names_in_order(xml: &str) -> Vec<String> {
    xml.split("<ScalarVariable ").skip(1).filter_map(|chunk| attribute(chunk, "name")).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn attributes_are_read_from_the_first_element_that_has_them() {
        let xml = "<a guid=\"{1}\" x=\"2\"><b modelIdentifier=\"m\" guid=\"no\"/></a>";
        assert_eq!(attribute(xml, "guid").as_deref(), Some("{1}"));
        assert_eq!(attribute(xml, "modelIdentifier").as_deref(), Some("m"));
        assert_eq!(attribute(xml, "none"), None);
    }

    #[test]
    fn attributes_are_read_per_variable_and_unescaped() {
        let xml = r#"<fmiModelDescription>
  <ModelVariables>
    <ScalarVariable name="x[1]" valueReference="0" description="|a &amp; b|, &quot;c&quot; &lt;d&gt;" causality="output" variability="continuous">
      <Real unit="m" displayUnit="mm"/>
    </ScalarVariable>
    <ScalarVariable name="on" valueReference="1" variability="discrete">
      <Boolean start="true"/>
    </ScalarVariable>
  </ModelVariables>
</fmiModelDescription>"#;
        let vars = variables(xml, "t.xml").unwrap();
        assert_eq!(vars.len(), 2);
        assert_eq!(
            vars["x[1]"],
            Var {
                causality: "output".into(),
                ty: "Real".into(),
                unit: Some("m".into()),
                description: "|a & b|, \"c\" <d>".into()
            }
        );
        assert_eq!(
            vars["on"],
            Var { causality: "local".into(), ty: "Boolean".into(), unit: None, description: String::new() }
        );
        let broken = "<ScalarVariable name=\"y\"></ScalarVariable>";
        assert_eq!(variables(broken, "t.xml").unwrap_err(), "t.xml: y has no type element");
    }
}
