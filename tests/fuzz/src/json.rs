//! Mutations of JSON documents (settings, bus descriptions, scenarios, fixtures): a real file
//! of the project as the seed, then a few edits at random places — a number replaced by an
//! extreme, a value of the wrong type, a key removed or unknown, an array emptied or grown —
//! or the text itself cut or damaged. Structure-aware, so most mutants still parse and reach
//! the validation behind the parser.

use proptest::collection::vec;
use proptest::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{json, Number, Value};

/// Numbers that break settings: the integer extremes and their neighbours, huge and tiny
/// Reals, signs.
pub const SPECIAL_NUMBERS: [f64; 16] = [
    0.0,
    -1.0,
    0.5,
    1e-300,
    -1e300,
    1e300,
    1e4,
    4294967295.0,
    2e9,
    1.8446744073709552e19,
    4.611686018427388e18,
    2.305843009213694e18,
    -9.223372036854776e18,
    1e-9,
    3.0,
    1e15,
];

/// One edit.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Edit {
    /// The `at`-th node (pre-order, modulo the count) becomes special number `k`.
    Number {
        /// Node.
        at: u32,
        /// Index into [`SPECIAL_NUMBERS`].
        k: u8,
    },
    /// The node becomes the largest unsigned 64-bit integer (not representable as f64 exactly).
    U64Max {
        /// Node.
        at: u32,
    },
    /// A number node is multiplied by a factor (`k`: -1, 0, 10, 1e6, 1e-6).
    Scale {
        /// Node.
        at: u32,
        /// Which factor.
        k: u8,
    },
    /// The node becomes a value of another type (`k`: string, empty string, bool, null, [], {}).
    Retype {
        /// Node.
        at: u32,
        /// Which.
        k: u8,
    },
    /// The node, if it is an object member, is removed.
    Remove {
        /// Node.
        at: u32,
    },
    /// An object gains an unknown key.
    Unknown {
        /// Node.
        at: u32,
    },
    /// An array loses its elements.
    Empty {
        /// Node.
        at: u32,
    },
    /// An array's first element is repeated `n` times more.
    Grow {
        /// Node.
        at: u32,
        /// Extra elements.
        n: u8,
    },
}

/// A mutant: which seed document, the edits, and whether the text is then cut at a byte.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Mutant {
    /// Index of the seed (modulo the count).
    pub seed: u16,
    /// Edits in order.
    pub edits: Vec<Edit>,
    /// Cut the serialized text at this byte (modulo its length), if any.
    pub cut: Option<u32>,
}

/// Mutants of any of a list of seeds.
pub fn mutants() -> impl Strategy<Value = Mutant> {
    let at = any::<u32>();
    let edit = prop_oneof![
        4 => (at, any::<u8>()).prop_map(|(at, k)| Edit::Number { at, k }),
        1 => at.prop_map(|at| Edit::U64Max { at }),
        3 => (at, any::<u8>()).prop_map(|(at, k)| Edit::Scale { at, k }),
        2 => (at, any::<u8>()).prop_map(|(at, k)| Edit::Retype { at, k }),
        2 => at.prop_map(|at| Edit::Remove { at }),
        1 => at.prop_map(|at| Edit::Unknown { at }),
        1 => at.prop_map(|at| Edit::Empty { at }),
        1 => (at, 1u8..20).prop_map(|(at, n)| Edit::Grow { at, n }),
    ];
    (any::<u16>(), vec(edit, 1..5), proptest::option::weighted(0.05, any::<u32>()))
        .prop_map(|(seed, edits, cut)| Mutant { seed, edits, cut })
}

fn count(v: &Value) -> usize {
    1 + match v {
        Value::Array(a) => a.iter().map(count).sum(),
        Value::Object(o) => o.values().map(count).sum(),
        _ => 0,
    }
}

/// The `k`-th node in pre-order, with whether it is an object member (and its key).
fn visit<'a>(v: &'a mut Value, k: &mut usize, f: &mut dyn FnMut(&mut Value)) -> bool {
    if *k == 0 {
        f(v);
        return true;
    }
    *k -= 1;
    match v {
        Value::Array(a) => a.iter_mut().any(|x| visit(x, k, f)),
        Value::Object(o) => o.values_mut().any(|x| visit(x, k, f)),
        _ => false,
    }
}

/// Removes the member that is the `k`-th node, if it is one.
fn remove_member(v: &mut Value, k: &mut usize) -> bool {
    if *k == 0 {
        return false;
    }
    *k -= 1;
    match v {
        Value::Array(a) => a.iter_mut().any(|x| remove_member(x, k)),
        Value::Object(o) => {
            let keys: Vec<String> = o.keys().cloned().collect();
            for key in keys {
                if *k == 0 {
                    o.remove(&key);
                    return true;
                }
                if remove_member(o.get_mut(&key).expect("present"), k) {
                    return true;
                }
            }
            false
        }
        _ => false,
    }
}

fn number(x: f64) -> Value {
    if x.fract() == 0.0 && x.abs() < 9.0e15 {
        json!(x as i64)
    } else {
        Number::from_f64(x).map_or(Value::Null, Value::Number)
    }
}

fn apply(doc: &mut Value, e: &Edit) {
    let n = count(doc);
    let node = |at: u32| at as usize % n;
    let mut on = |at: u32, f: &mut dyn FnMut(&mut Value)| {
        let mut k = node(at);
        visit(doc, &mut k, f);
    };
    match *e {
        Edit::Number { at, k } => on(at, &mut |v| *v = number(SPECIAL_NUMBERS[k as usize % SPECIAL_NUMBERS.len()])),
        Edit::U64Max { at } => on(at, &mut |v| *v = json!(u64::MAX)),
        Edit::Scale { at, k } => on(at, &mut |v| {
            if let Some(x) = v.as_f64() {
                *v = number(x * [-1.0, 0.0, 10.0, 1e6, 1e-6][k as usize % 5]);
            }
        }),
        Edit::Retype { at, k } => on(at, &mut |v| {
            *v = [json!("x"), json!(""), json!(true), Value::Null, json!([]), json!({})][k as usize % 6].clone()
        }),
        Edit::Remove { at } => {
            let mut k = node(at);
            remove_member(doc, &mut k);
        }
        Edit::Unknown { at } => on(at, &mut |v| {
            if let Value::Object(o) = v {
                o.insert("no_such_setting".into(), json!(1));
            }
        }),
        Edit::Empty { at } => on(at, &mut |v| {
            if let Value::Array(a) = v {
                a.clear();
            }
        }),
        Edit::Grow { at, n } => on(at, &mut |v| {
            if let Value::Array(a) = v {
                if let Some(first) = a.first().cloned() {
                    a.extend(std::iter::repeat_n(first, n as usize));
                }
            }
        }),
    }
}

/// The mutant's text, from the seeds' texts.
pub fn render(seeds: &[String], m: &Mutant) -> String {
    let text = &seeds[m.seed as usize % seeds.len()];
    let mut doc: Value = serde_json::from_str(text).expect("the seeds are JSON");
    for e in &m.edits {
        apply(&mut doc, e);
    }
    let mut out = serde_json::to_string_pretty(&doc).expect("a Value serializes");
    if let Some(cut) = m.cut {
        let mut at = cut as usize % (out.len() + 1);
        while !out.is_char_boundary(at) {
            at -= 1;
        }
        out.truncate(at);
    }
    out
}
