//! The JSON Schema (draft 2020-12) of every telemetry key's payload.
//!
//! The keys' fields come from `schema/keys.json`, the controller's outputs from the core's
//! output table ([`teleop_core::tick::OUTPUTS`]: names, lengths, units), so neither is written
//! twice. Every key's object is closed (`additionalProperties: false`): a field the binary sends
//! and the schema does not know fails the tests that check payloads against it.
//!
//! Versioning: [`VERSION`] is `major.minor`; a field added is a minor step, a field removed,
//! renamed or changed in meaning a major one (the major is in every `$id` and MCAP schema name).

use serde_json::{json, Map, Value};
use teleop_core::codes::Coded;
use teleop_core::tick::{Field, Mode, Units, OUTPUTS};

use crate::Key;

/// The schema's version.
pub const VERSION: &str = "1.0";
/// Its major version, in the `$id`s and MCAP schema names.
pub const MAJOR: u32 = 1;
/// Where `cargo xtask docs` writes the document, relative to the workspace root.
pub const DOCS_PATH: &str = "docs/telemetry/teleop-telemetry.schema.json";
/// The draft the document follows.
pub const DIALECT: &str = "https://json-schema.org/draft/2020-12/schema";

const SOURCE: &str = include_str!("../schema/keys.json");

fn source() -> Value {
    serde_json::from_str(SOURCE).expect("schema/keys.json is JSON (the tests read it)")
}

/// The `$defs` name of a key (JSON pointers make `/` awkward).
pub fn def_name(k: Key) -> String {
    k.suffix().replace('/', ".")
}

/// The MCAP schema name of a key's channel.
pub fn mcap_name(k: Key) -> String {
    format!("teleop.telemetry.v{MAJOR}.{}", def_name(k))
}

/// The schema of the `controller` key: one property per output of the core's table.
fn controller_def() -> Value {
    let mut props = Map::new();
    for o in OUTPUTS {
        let mut p = match o.field {
            Field::Reals(_) if o.len() == 1 => json!({ "$ref": "#/$defs/number" }),
            Field::Reals(_) => json!({ "type": "array", "items": { "type": ["number", "null"] },
                                       "minItems": o.len(), "maxItems": o.len() }),
            Field::Boolean(_) => json!({ "type": "boolean" }),
            Field::Mode(_) => json!({ "enum": Mode::TABLE.iter().map(|c| c.name).collect::<Vec<_>>() }),
            Field::Status(_) => json!({ "type": "integer", "minimum": 0 }),
        };
        p["description"] = json!(o.description().to_string());
        match o.units {
            Units::None => {}
            Units::All(u, _) => p["unit"] = json!(u),
            Units::Each(each) => p["unit"] = json!(each.iter().map(|(u, _)| *u).collect::<Vec<_>>().join(", ")),
        }
        props.insert(o.name.to_owned(), p);
    }
    json!({
        "description": "every output of the controller core this cycle, by the controller FMU's names (before the safety layer)",
        "properties": props,
    })
}

/// A key's object schema: the head's fields (all but the schema key's), a merged definition's,
/// and its own; every field required, no other allowed.
fn key_def(src: &Value, k: Key) -> Value {
    let body = if k == Key::Controller { controller_def() } else { src["keys"][k.suffix()].clone() };
    let mut props = Map::new();
    let mut take = |from: &Value| {
        if let Some(m) = from["properties"].as_object() {
            props.extend(m.iter().map(|(name, p)| (name.clone(), p.clone())));
        }
    };
    take(&src["head"]);
    if let Some(merged) = body["merge"].as_str() {
        take(&src["defs"][merged]);
    }
    take(&body);
    let required: Vec<&String> = props.keys().collect();
    json!({
        "type": "object",
        "description": body["description"],
        "additionalProperties": false,
        "required": required,
        "properties": props,
    })
}

/// The keys the document describes (the schema key's payload is the document itself).
pub fn described() -> impl Iterator<Item = Key> {
    Key::ALL.into_iter().filter(|&k| k != Key::Schema)
}

/// The whole schema: shared definitions and one definition per key under `$defs`, and
/// `keys`, the definition of each key suffix.
pub fn document() -> Value {
    let src = source();
    let mut defs = src["defs"].as_object().cloned().unwrap_or_default();
    let mut keys = Map::new();
    for k in described() {
        defs.insert(def_name(k), key_def(&src, k));
        keys.insert(k.suffix().to_owned(), json!(format!("#/$defs/{}", def_name(k))));
    }
    json!({
        "$schema": DIALECT,
        "$id": format!("urn:teleop:telemetry:{MAJOR}"),
        "title": "Telemetry of the teleoperation rig",
        "description": "The JSON payload of every key teleop/<rig>/<suffix>: `keys` names each suffix's definition. SI units (`unit` annotations); time since the start in `t` (s), wall clock in `t_wall_ns` (ns since the Unix epoch).",
        "version": VERSION,
        "keys": keys,
        "$defs": defs,
    })
}

/// The document as `cargo xtask docs` writes it.
pub fn document_text() -> String {
    serde_json::to_string_pretty(&document()).expect("a Value serialises") + "\n"
}

/// Replaces every `{"$ref": "#/$defs/NAME", ...}` in `v` by the definition, its other keywords
/// kept (definitions are not recursive).
fn inline(v: &mut Value, defs: &Map<String, Value>) {
    match v {
        Value::Object(m) => {
            if let Some(name) = m.get("$ref").and_then(Value::as_str).and_then(|r| r.strip_prefix("#/$defs/")) {
                let mut def = defs.get(name).cloned().unwrap_or(Value::Null);
                inline(&mut def, defs);
                m.remove("$ref");
                if let Value::Object(d) = def {
                    for (k, x) in d {
                        m.entry(k).or_insert(x);
                    }
                }
            }
            for x in m.values_mut() {
                inline(x, defs);
            }
        }
        Value::Array(a) => a.iter_mut().for_each(|x| inline(x, defs)),
        _ => {}
    }
}

/// The self-contained schema of one key (no `$ref`: what an MCAP channel carries, so readers
/// that do not resolve references still see every field). The schema key's is the metaschema's.
pub fn channel_schema(k: Key) -> Value {
    if k == Key::Schema {
        return json!({ "$ref": DIALECT });
    }
    let doc = document();
    let defs = doc["$defs"].as_object().cloned().unwrap_or_default();
    let mut s = defs[&def_name(k)].clone();
    inline(&mut s, &defs);
    let m = s.as_object_mut().expect("a key's schema is an object");
    m.insert("$schema".into(), json!(DIALECT));
    m.insert("$id".into(), json!(format!("urn:teleop:telemetry:{MAJOR}:{}", def_name(k))));
    m.insert("title".into(), json!(format!("teleop/<rig>/{}", k.suffix())));
    m.insert("version".into(), json!(VERSION));
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_key_but_the_schema_has_a_definition_with_the_head() {
        let doc = document();
        for k in described() {
            let d = &doc["$defs"][def_name(k)];
            for f in ["seq", "cycle", "t", "t_wall_ns"] {
                assert!(d["properties"][f].is_object(), "{k:?} lacks {f}");
            }
            assert_eq!(d["additionalProperties"], false);
        }
    }

    #[test]
    fn the_controller_schema_has_every_output_with_its_length() {
        let s = channel_schema(Key::Controller);
        for o in OUTPUTS {
            let p = &s["properties"][o.name];
            assert!(p.is_object(), "{}", o.name);
            if o.len() > 1 {
                assert_eq!(p["maxItems"], o.len(), "{}", o.name);
            }
        }
        assert_eq!(s["properties"]["err.pos"]["unit"], "m");
        assert_eq!(s["properties"]["master.tau"]["unit"], "N.m, N.m, N, N.m, N.m, N.m");
    }

    #[test]
    fn channel_schemas_have_no_reference_left() {
        for k in described() {
            let text = channel_schema(k).to_string();
            assert!(!text.contains("$ref"), "{k:?}: {text}");
        }
        // A merged definition: the fault key has the fault's fields and the event's.
        let f = channel_schema(Key::Fault);
        assert!(f["properties"]["kind"].is_object() && f["properties"]["event"].is_object());
    }

    #[test]
    fn the_shipped_document_is_what_the_sources_give() {
        let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let shipped = std::fs::read_to_string(root.join(DOCS_PATH)).unwrap_or_default();
        assert!(shipped == document_text(), "{DOCS_PATH} is not current: run `cargo xtask docs`");
    }
}
