//! The variable table: the standard's rules on causality/variability/initial and start
//! values, ModelStructure, units, GUID, and the XML read back by a real XML parser.

use modeldescription::{Causality, Declaration, Declarations, DefaultExperiment, Description};
use modeldescription::{Initial, ModelInfo, Value, Variability};
use quick_xml::events::Event;

#[derive(Default)]
struct T {
    r: f64,
    r2: f64,
    a: [f64; 3],
    i: i32,
    b: bool,
    s: String,
}

const INFO: ModelInfo = ModelInfo {
    model_name: "table test",
    model_identifier: "table_test",
    description: "a table built in a test",
    author: "",
    version: "1",
    default_experiment: DefaultExperiment {
        start_time: 0.0,
        stop_time: Some(2.0),
        step_size: Some(0.01),
        tolerance: None,
    },
    max_internal_steps: None,
};

fn build(f: impl FnOnce(&mut Declarations<T>)) -> Result<Description<T>, String> {
    let mut d = Declarations::default();
    f(&mut d);
    Description::build(INFO, d).map_err(|e| e.0)
}

const CAUSALITIES: [Causality; 6] = [
    Causality::Parameter,
    Causality::CalculatedParameter,
    Causality::Input,
    Causality::Output,
    Causality::Local,
    Causality::Independent,
];
const VARIABILITIES: [Variability; 5] =
    [Variability::Constant, Variability::Fixed, Variability::Tunable, Variability::Discrete, Variability::Continuous];

/// FMI 2.0, section 2.2.7, typed from the standard: rows constant, fixed, tunable, discrete,
/// continuous; columns parameter, calculatedParameter, input, output, local, independent.
/// '-' illegal; A, B exact; C calculated/approx; D, F no initial; E calculated/exact/approx.
const STANDARD: [&str; 5] = ["---AA-", "BC--C-", "BC--C-", "--DEE-", "--DEEF"];

fn standard(v: usize, c: usize) -> Option<char> {
    STANDARD[v].chars().nth(c).filter(|&x| x != '-')
}

fn declare(d: &mut Declaration<T>, c: Causality, v: Variability) {
    match c {
        Causality::Parameter => d.parameter(),
        Causality::CalculatedParameter => d.calculated_parameter(),
        Causality::Input => d.input(),
        Causality::Output => d.output().depends_on(&[]),
        Causality::Local => d.local(),
        Causality::Independent => d.independent(),
    };
    match v {
        Variability::Constant => d.constant(),
        Variability::Fixed => d.fixed(),
        Variability::Tunable => d.tunable(),
        Variability::Discrete => d.discrete(),
        Variability::Continuous => d.continuous(),
    };
}

#[test]
fn causality_variability_initial_combinations_follow_the_standard() {
    for (vi, &v) in VARIABILITIES.iter().enumerate() {
        for (ci, &c) in CAUSALITIES.iter().enumerate() {
            let legal = standard(vi, ci);
            let (allowed, default): (&[Initial], Option<Initial>) = match legal {
                Some('A' | 'B') => (&[Initial::Exact], Some(Initial::Exact)),
                Some('C') => (&[Initial::Calculated, Initial::Approx], Some(Initial::Calculated)),
                Some('E') => (&[Initial::Calculated, Initial::Exact, Initial::Approx], Some(Initial::Calculated)),
                _ => (&[], None),
            };
            // Default initial, with a start value exactly when it is required.
            let needs_start = matches!(legal, Some('A' | 'B' | 'D'));
            let r = build(|t| {
                let d = t.real("v", |m| &mut m.r);
                declare(d, c, v);
                if needs_start {
                    d.start(1.0);
                }
            });
            match legal {
                None => {
                    let e = r.err().unwrap_or_else(|| panic!("{c:?}/{v:?} accepted"));
                    assert!(e.starts_with("`v` (causality="), "{e}");
                }
                Some(_) => {
                    let desc = r.unwrap_or_else(|e| panic!("{c:?}/{v:?}: {e}"));
                    assert_eq!(desc.variables[0].initial, default, "{c:?}/{v:?}");
                }
            }
            // Every explicit initial: accepted exactly when the standard allows it.
            for i in [Initial::Exact, Initial::Approx, Initial::Calculated] {
                let r = build(|t| {
                    let d = t.real("v", |m| &mut m.r);
                    declare(d, c, v);
                    d.initial(i);
                    if i != Initial::Calculated {
                        d.start(1.0);
                    }
                });
                assert_eq!(r.is_ok(), allowed.contains(&i), "{c:?}/{v:?}/{i:?}: {r:?}", r = r.as_ref().err());
            }
        }
    }
}

#[test]
fn start_values_exactly_where_the_standard_wants_them() {
    let e = build(|t| {
        t.real("p", |m| &mut m.r).parameter();
    });
    assert_eq!(e.err().unwrap(), "`p` (causality=parameter, variability=fixed): a start value is required");
    let e = build(|t| {
        t.real("u", |m| &mut m.r).input();
    });
    assert!(e.err().unwrap().ends_with("a start value is required"));
    let e = build(|t| {
        t.real("y", |m| &mut m.r).output().depends_on(&[]).start(1.0);
    });
    assert!(e.err().unwrap().ends_with("a start value is not allowed: initial=calculated forbids it"));
    let e = build(|t| {
        t.real("time", |m| &mut m.r).independent().start(0.0);
    });
    assert!(e.err().unwrap().ends_with("the independent variable has none"));
    let e = build(|t| {
        t.real_array("a", |m| &mut m.a).input().start_each(&[1.0, 2.0]);
    });
    assert!(e.err().unwrap().ends_with("2 start values for 3 elements"));
    let ok = build(|t| {
        t.real("y", |m| &mut m.r).output().depends_on(&[]).initial(Initial::Exact).start(1.0);
    })
    .unwrap();
    assert_eq!(ok.variables[0].start, Some(Value::Real(1.0)));
}

/// A closure that fills a table.
type Declare = dyn Fn(&mut Declarations<T>);

#[test]
fn other_illegal_tables_are_refused_with_a_clear_error() {
    let cases: Vec<(Box<Declare>, &str)> = vec![
        (
            Box::new(|t| {
                t.integer("n", |m| &mut m.i).input().continuous().start(1);
            }),
            "a Integer cannot be continuous",
        ),
        (
            Box::new(|t| {
                t.integer("n", |m| &mut m.i).input().start(1).unit("m");
            }),
            "a Integer has no unit",
        ),
        (
            Box::new(|t| {
                t.real("x", |m| &mut m.r).input().start(1.0).unit("furlong");
            }),
            "unit `furlong` is not in",
        ),
        (
            Box::new(|t| {
                t.real("x", |m| &mut m.r).input().start(1.0).unit("m").display_unit("deg");
            }),
            "`deg` is not a display unit of `m`",
        ),
        (
            Box::new(|t| {
                t.real("x", |m| &mut m.r).input().start(1.0).display_unit("mm");
            }),
            "a displayUnit needs a unit",
        ),
        (
            Box::new(|t| {
                t.real("x", |m| &mut m.r).input().start(f64::NAN);
            }),
            "start value NaN is not finite",
        ),
        (
            Box::new(|t| {
                t.real("x", |m| &mut m.r).input().start(5.0).max(1.0);
            }),
            "start value 5 is outside [min, max]",
        ),
        (
            Box::new(|t| {
                t.real("x", |m| &mut m.r).input().start(0.0).min(1.0).max(-1.0);
            }),
            "min 1 > max -1",
        ),
        (
            Box::new(|t| {
                t.real("x", |m| &mut m.r).input().start(1);
            }),
            "start value Integer(1) is not a Real",
        ),
        (
            Box::new(|t| {
                t.boolean("b", |m| &mut m.b).input().start(true).max(1.0);
            }),
            "a Boolean has no min/max",
        ),
        (
            Box::new(|t| {
                t.real("y", |m| &mut m.r).output();
            }),
            "an output must declare depends_on",
        ),
        (
            Box::new(|t| {
                t.real("u", |m| &mut m.r).input().start(0.0).depends_on(&[]);
            }),
            "only outputs declare dependencies",
        ),
        (
            Box::new(|t| {
                t.real("x y", |m| &mut m.r).input().start(0.0);
            }),
            "is not a structured name",
        ),
        (
            Box::new(|t| {
                t.real("a[1]", |m| &mut m.r).input().start(0.0);
            }),
            "is not a structured name",
        ),
        (
            Box::new(|t| {
                t.real("a[0].b", |m| &mut m.r).input().start(0.0);
            }),
            "is not a structured name",
        ),
        (
            Box::new(|t| {
                t.real("u", |m| &mut m.r).input().initial(Initial::Exact).start(0.0);
            }),
            "has no initial attribute",
        ),
        (
            Box::new(|t| {
                t.real("x", |m| &mut m.r).input().start(0.0);
                t.real("x", |m| &mut m.r2).input().start(0.0);
            }),
            "two variables are named `x`",
        ),
        (
            Box::new(|t| {
                t.real("p", |m| &mut m.r).parameter().start(0.0);
                t.real("y", |m| &mut m.r2).output().depends_on(&["p"]);
            }),
            "`y` depends on `p`, which is no input",
        ),
        (
            Box::new(|t| {
                t.real("y", |m| &mut m.r2).output().depends_on(&["nothing"]);
            }),
            "depends on unknown variable `nothing`",
        ),
        (
            Box::new(|t| {
                t.real("t1", |m| &mut m.r).independent();
                t.real("t2", |m| &mut m.r2).independent();
            }),
            "more than one variable keeps the time",
        ),
    ];
    for (i, (f, want)) in cases.iter().enumerate() {
        let e = build(|t| f(t)).err().unwrap_or_else(|| panic!("case {i} ({want}) accepted"));
        assert!(e.contains(want), "case {i}: `{e}` lacks `{want}`");
    }
    let bad_id = ModelInfo { model_identifier: "no-dashes", ..INFO };
    assert!(Description::<T>::build(bad_id, Declarations::default()).is_err());
}

/// A table with every kind of unknown: 1 u, 2..4 w[1..3], 5 p, 6 cp, 7 y1, 8 y2, 9 y3, 10 loc, 11 n, 12 s.
fn structure_table() -> Description<T> {
    build(|t| {
        t.real("u", |m| &mut m.r).input().start(0.0).unit("N");
        t.real_array("w", |m| &mut m.a).input().start_each(&[1.0, 2.0, 3.0]).unit("rad").display_unit("deg");
        t.real("p", |m| &mut m.r2)
            .parameter()
            .start(0.25)
            .unit("m")
            .display_unit("mm")
            .describe("a <length> & \"more\"");
        t.real("cp", |m| &mut m.r2).calculated_parameter();
        t.real("y1", |m| &mut m.r).output().depends_on(&["w", "u"]);
        t.real("y2", |m| &mut m.r).output().initial(Initial::Exact).start(0.1).depends_on(&[]);
        t.real("y3", |m| &mut m.r).output().initial(Initial::Approx).start(1e-7).depends_on(&["w[2]"]);
        t.real("loc", |m| &mut m.r).local();
        t.integer("n", |m| &mut m.i).output().depends_on(&["u"]);
        t.string("s", |m| &mut m.s).parameter().start("a&b");
    })
    .unwrap()
}

#[test]
fn model_structure_lists_outputs_and_initial_unknowns_as_the_standard_defines() {
    let d = structure_table();
    let names: Vec<_> = d.variables.iter().map(|v| v.name.as_str()).collect();
    assert_eq!(names, ["u", "w[1]", "w[2]", "w[3]", "p", "cp", "y1", "y2", "y3", "loc", "n", "s"]);
    let vrs: Vec<_> = d.variables.iter().map(|v| v.value_reference).collect();
    assert_eq!(vrs, (0..12).collect::<Vec<u32>>());
    // Outputs: every output, with its direct input dependencies (1-based indices).
    assert_eq!(d.outputs(), vec![7, 8, 9, 11]);
    assert_eq!(d.variables[6].dependencies, Some(vec![1, 2, 3, 4]));
    assert_eq!(d.variables[7].dependencies, Some(vec![]));
    assert_eq!(d.variables[8].dependencies, Some(vec![3]));
    assert_eq!(d.variables[10].dependencies, Some(vec![1]));
    // InitialUnknowns: outputs with initial approx/calculated (y1, y3, n) and the calculated
    // parameter cp; not y2 (exact), not the local.
    assert_eq!(d.initial_unknowns(), vec![6, 7, 9, 11]);
}

fn attributes(e: &quick_xml::events::BytesStart) -> Vec<(String, String)> {
    e.attributes()
        .map(|a| {
            let a = a.unwrap();
            (
                a.key.into_inner().to_owned(),
                a.normalized_value(quick_xml::XmlVersion::Implicit1_0).unwrap().into_owned(),
            )
        })
        .collect()
}

/// Every element as (path, attributes), in document order.
fn parse(xml: &str) -> Vec<(String, Vec<(String, String)>)> {
    let mut reader = quick_xml::Reader::from_str(xml);
    let mut path: Vec<String> = Vec::new();
    let mut out = Vec::new();
    loop {
        match reader.read_event().expect("well-formed XML") {
            Event::Start(e) => {
                path.push(e.name().into_inner().to_owned());
                out.push((path.join("/"), attributes(&e)));
            }
            Event::Empty(e) => {
                let name = e.name().into_inner().to_owned();
                out.push((format!("{}/{name}", path.join("/")), attributes(&e)));
            }
            Event::End(_) => {
                path.pop();
            }
            Event::Eof => break,
            _ => {}
        }
    }
    out
}

fn get<'a>(attrs: &'a [(String, String)], key: &str) -> Option<&'a str> {
    attrs.iter().find(|(k, _)| k == key).map(|(_, v)| v.as_str())
}

#[test]
fn the_xml_round_trips_through_an_xml_parser() {
    let d = structure_table();
    let elements = parse(d.xml());
    let root = &elements[0];
    assert_eq!(root.0, "fmiModelDescription");
    assert_eq!(get(&root.1, "fmiVersion"), Some("2.0"));
    assert_eq!(get(&root.1, "variableNamingConvention"), Some("structured"));
    assert_eq!(get(&root.1, "guid"), Some(d.guid()));
    // Children of the root in the schema's sequence order.
    let top: Vec<_> = elements.iter().filter(|(p, _)| p.matches('/').count() == 1).map(|(p, _)| p.as_str()).collect();
    assert_eq!(
        top,
        [
            "fmiModelDescription/CoSimulation",
            "fmiModelDescription/UnitDefinitions",
            "fmiModelDescription/LogCategories",
            "fmiModelDescription/DefaultExperiment",
            "fmiModelDescription/ModelVariables",
            "fmiModelDescription/ModelStructure",
        ]
    );
    let cs = &elements.iter().find(|(p, _)| p.ends_with("/CoSimulation")).unwrap().1;
    for (k, v) in [
        ("modelIdentifier", "table_test"),
        ("canHandleVariableCommunicationStepSize", "true"),
        ("canGetAndSetFMUstate", "true"),
        ("canSerializeFMUstate", "true"),
        ("canBeInstantiatedOnlyOncePerProcess", "false"),
        ("needsExecutionTool", "false"),
    ] {
        assert_eq!(get(cs, k), Some(v), "{k}");
    }
    let de = &elements.iter().find(|(p, _)| p.ends_with("/DefaultExperiment")).unwrap().1;
    assert_eq!(de.iter().map(|(_, v)| v.parse::<f64>().unwrap()).collect::<Vec<_>>(), [0.0, 2.0, 0.01]);

    // ScalarVariables read back equal the table, with attribute values unescaped.
    let svs: Vec<_> = elements.iter().filter(|(p, _)| p.ends_with("ModelVariables/ScalarVariable")).collect();
    assert_eq!(svs.len(), d.variables.len());
    for (sv, v) in svs.iter().zip(&d.variables) {
        assert_eq!(get(&sv.1, "name"), Some(v.name.as_str()));
        assert_eq!(get(&sv.1, "valueReference").unwrap().parse::<u32>().unwrap(), v.value_reference);
    }
    assert_eq!(get(&svs[4].1, "description"), Some("a <length> & \"more\""));
    let types: Vec<_> = elements.iter().filter(|(p, _)| p.contains("/ScalarVariable/")).collect();
    assert_eq!(get(&types[8].1, "start").unwrap().parse::<f64>().unwrap(), 1e-7, "y3 start reads back exactly");
    assert_eq!(get(&types[4].1, "start").unwrap().parse::<f64>().unwrap(), 0.25);
    assert_eq!(get(&types[11].1, "start"), Some("a&b"));
    assert_eq!(get(&types[5].1, "start"), None, "calculated parameter has no start");
    assert_eq!(get(&svs[0].1, "initial"), None, "inputs have no initial");

    let outputs: Vec<_> = elements.iter().filter(|(p, _)| p.ends_with("Outputs/Unknown")).collect();
    let deps: Vec<_> =
        outputs.iter().map(|(_, a)| (get(a, "index").unwrap(), get(a, "dependencies").unwrap())).collect();
    assert_eq!(deps, [("7", "1 2 3 4"), ("8", ""), ("9", "3"), ("11", "1")]);
    let initial: Vec<_> = elements
        .iter()
        .filter(|(p, _)| p.ends_with("InitialUnknowns/Unknown"))
        .map(|(_, a)| get(a, "index").unwrap())
        .collect();
    assert_eq!(initial, ["6", "7", "9", "11"]);
}

#[test]
fn unit_definitions_give_base_units_and_display_factors() {
    let d = structure_table();
    let elements = parse(d.xml());
    let mut units = Vec::new();
    let mut current = String::new();
    for (p, a) in &elements {
        if p.ends_with("UnitDefinitions/Unit") {
            current = get(a, "name").unwrap().to_owned();
        } else if p.ends_with("Unit/BaseUnit") || p.ends_with("Unit/DisplayUnit") {
            units.push((current.clone(), p.rsplit('/').next().unwrap().to_owned(), a.clone()));
        }
    }
    let find = |unit: &str, kind: &str| {
        units.iter().find(|(u, k, _)| u == unit && k == kind).map(|(_, _, a)| a.clone()).unwrap()
    };
    assert_eq!(
        find("N", "BaseUnit"),
        vec![("kg".into(), "1".into()), ("m".into(), "1".into()), ("s".into(), "-2".into())]
    );
    // FMI 2.0: value_display = factor * value_unit. 0.25 m is 250 mm; pi rad is 180 deg.
    let mm: f64 = get(&find("m", "DisplayUnit"), "factor").unwrap().parse().unwrap();
    assert_eq!(get(&find("m", "DisplayUnit"), "name"), Some("mm"));
    assert_eq!(mm * 0.25, 250.0);
    let deg: f64 = get(&find("rad", "DisplayUnit"), "factor").unwrap().parse().unwrap();
    assert!((deg * std::f64::consts::PI - 180.0).abs() < 1e-12);
    assert_eq!(units.iter().filter(|(u, k, _)| k == "BaseUnit" && u == "rad").count(), 1, "each used unit once");
}

#[test]
fn guid_is_a_hash_of_the_content() {
    let a = structure_table();
    let b = structure_table();
    assert_eq!(a.guid(), b.guid(), "stable for the same table");
    assert_eq!(a.xml(), b.xml());
    let g = a.guid();
    assert_eq!(g.len(), 38);
    assert!(g.starts_with('{') && g.ends_with('}'));
    assert_eq!(g.split('-').map(str::len).collect::<Vec<_>>(), [9, 4, 4, 4, 13]);
    // The GUID is the FNV-1a 128 hash of the same document with guid="".
    let unsigned = a.xml().replace(&format!("guid=\"{g}\""), "guid=\"\"");
    assert_eq!(modeldescription::guid::guid_of(&unsigned), g);
    let changed = |f: &dyn Fn(&mut Declarations<T>)| build(|t| f(t)).unwrap().guid().to_owned();
    let one = |start: f64| {
        move |t: &mut Declarations<T>| {
            t.real("u", |m| &mut m.r).input().start(start);
        }
    };
    assert_eq!(changed(&one(0.0)), changed(&one(0.0)));
    assert_ne!(changed(&one(0.0)), changed(&one(1.0)), "a start value changes it");
    assert_ne!(
        changed(&one(0.0)),
        changed(&|t| {
            t.real("u", |m| &mut m.r).input().start(0.0).unit("m");
        }),
        "a unit changes it"
    );
    assert_ne!(
        changed(&one(0.0)),
        changed(&|t| {
            t.real("v", |m| &mut m.r).input().start(0.0);
        }),
        "a name changes it"
    );
}

/// An array whose elements have different units (an arm with one prismatic joint): each
/// element carries its own; a wrong count or an unknown unit is refused.
#[test]
fn arrays_may_give_one_unit_per_element() {
    let d = build(|t| {
        t.real_array("a", |m| &mut m.a).input().start(0.0).unit_each(&[("rad", "deg"), ("m", ""), ("rad", "")]);
    })
    .unwrap();
    let units: Vec<_> = (0..3).map(|vr| d.variable(vr).map(|v| (v.unit, v.display_unit))).collect();
    assert_eq!(units, vec![Some((Some("rad"), Some("deg"))), Some((Some("m"), None)), Some((Some("rad"), None))]);
    let xml = d.xml();
    assert!(xml.contains("name=\"a[2]\"") && xml.contains("unit=\"m\""));
    for bad in [&[("rad", ""), ("m", "")][..], &[("rad", ""), ("furlong", ""), ("m", "")][..]] {
        let e = build(|t| {
            t.real_array("a", |m| &mut m.a).input().start(0.0).unit_each(bad);
        })
        .err()
        .expect("refused");
        assert!(e.contains("unit"), "{e}");
    }
}

#[test]
fn enumerations_are_type_definitions_and_their_variables_declare_them() {
    use modeldescription::EnumType;
    let light = || EnumType::new("Light", [(0, "off", "dark"), (1, "on", "lit"), (3, "blink", "on & off")]);
    let d = build(|t| {
        t.integer("i", |m| &mut m.i).parameter().start(1).min(0.0).max(3.0).enumeration(light());
        t.real("r", |m| &mut m.r).parameter().start(0.5);
    })
    .unwrap();
    let elements = parse(d.xml());
    let top: Vec<_> = elements.iter().filter(|(p, _)| p.matches('/').count() == 1).map(|(p, _)| p.as_str()).collect();
    assert_eq!(
        top[..3],
        [
            "fmiModelDescription/CoSimulation",
            "fmiModelDescription/TypeDefinitions",
            "fmiModelDescription/LogCategories"
        ]
    );
    let simple: Vec<_> = elements.iter().filter(|(p, _)| p.ends_with("TypeDefinitions/SimpleType")).collect();
    assert_eq!(simple.len(), 1);
    assert_eq!(get(&simple[0].1, "name"), Some("Light"));
    let items: Vec<_> = elements
        .iter()
        .filter(|(p, _)| p.ends_with("SimpleType/Enumeration/Item"))
        .map(|(_, a)| (get(a, "name").unwrap(), get(a, "value").unwrap(), get(a, "description").unwrap()))
        .collect();
    assert_eq!(items, [("off", "0", "dark"), ("on", "1", "lit"), ("blink", "3", "on & off")]);
    let e = &elements.iter().find(|(p, _)| p.ends_with("ScalarVariable/Enumeration")).unwrap().1;
    assert_eq!(get(e, "declaredType"), Some("Light"));
    assert_eq!((get(e, "start"), get(e, "min"), get(e, "max")), (Some("1"), Some("0"), Some("3")));
    assert!(!elements.iter().any(|(p, _)| p.ends_with("ScalarVariable/Integer")), "declared once, as Enumeration");
    // Still an Integer for the C API and the checks.
    assert_eq!(d.variables[0].var_type, modeldescription::VarType::Integer);

    // A start value or bound that is no item, an enumeration of a Real, two types of one name.
    let e = build(|t| {
        t.integer("i", |m| &mut m.i).parameter().start(2).enumeration(light());
    })
    .err()
    .expect("refused");
    assert!(e.contains("is not an item of enumeration type Light"), "{e}");
    let e = build(|t| {
        t.real("r", |m| &mut m.r).parameter().start(0.0).enumeration(light());
    })
    .err()
    .expect("refused");
    assert!(e.contains("cannot be of enumeration type Light"), "{e}");
    let e = build(|t| {
        t.integer("i", |m| &mut m.i).parameter().start(1).enumeration(light());
        t.integer_with("j", |m| &mut m.i).parameter().start(1).enumeration(EnumType::new("Light", [(1, "on", "")]));
    })
    .err()
    .expect("refused");
    assert!(e.contains("two enumeration types are called Light"), "{e}");
    let e = build(|t| {
        t.integer("i", |m| &mut m.i).parameter().start(1).enumeration(EnumType::new("L", [(1, "a", ""), (1, "b", "")]));
    })
    .err()
    .expect("refused");
    assert!(e.contains("is not unique"), "{e}");
}

#[test]
fn the_integer_codes_rendering_declares_the_same_variables_as_plain_integers() {
    use modeldescription::{Codes, EnumType};
    let d = build(|t| {
        t.integer("i", |m| &mut m.i)
            .parameter()
            .start(1)
            .min(0.0)
            .max(3.0)
            .enumeration(EnumType::new("Light", [(0, "off", ""), (1, "on", ""), (3, "blink", "")]));
        t.real("r", |m| &mut m.r).parameter().start(0.5);
    })
    .unwrap();
    let (guid, xml) = d.rendered(Codes::Integers);
    assert_eq!(d.rendered(Codes::Enumerations), (d.guid(), d.xml()));
    assert_ne!(guid, d.guid(), "another description, another GUID");
    assert!(d.accepts_guid(guid) && d.accepts_guid(d.guid()) && !d.accepts_guid("{0}"));
    let elements = parse(xml);
    assert!(!elements.iter().any(|(p, _)| p.contains("TypeDefinitions") || p.ends_with("ScalarVariable/Enumeration")));
    let i = &elements.iter().find(|(p, _)| p.ends_with("ScalarVariable/Integer")).unwrap().1;
    assert_eq!((get(i, "start"), get(i, "min"), get(i, "max")), (Some("1"), Some("0"), Some("3")));
    assert_eq!(get(i, "declaredType"), None);
    // Everything else is the same text.
    let strip = |x: &str| x.lines().filter(|l| !l.contains("guid=")).map(str::to_owned).collect::<Vec<_>>();
    let (a, b) = (strip(d.xml()), strip(xml));
    let differ: Vec<_> = a.iter().filter(|l| !b.contains(l)).collect();
    let types = |l: &&String| ["TypeDefinitions", "SimpleType", "Enumeration", "<Item"].iter().any(|k| l.contains(k));
    assert!(differ.iter().all(types), "{differ:?}");
    assert_eq!(a.len() - differ.len(), b.len() - 1, "one line replaced: the variable's type element");
}

#[test]
fn a_clock_is_a_local_continuous_variable_that_keeps_the_time() {
    let d = build(|t| {
        t.real("time", |m| &mut m.r).clock().unit("s");
    })
    .unwrap();
    let v = &d.variables[0];
    assert_eq!(
        (v.causality, v.variability, v.initial),
        (Causality::Local, Variability::Continuous, Some(Initial::Calculated))
    );
    assert!(v.keeps_time && v.start.is_none());
    let elements = parse(d.xml());
    let sv = &elements.iter().find(|(p, _)| p.ends_with("ModelVariables/ScalarVariable")).unwrap().1;
    assert_eq!((get(sv, "causality"), get(sv, "initial")), (Some("local"), Some("calculated")));
    assert!(!d.xml().contains("independent"));
    let e = build(|t| {
        t.real("time", |m| &mut m.r).clock();
        t.real("t", |m| &mut m.r2).independent();
    })
    .err()
    .expect("two time variables");
    assert!(e.contains("more than one variable keeps the time"), "{e}");
}
