//! Generators of FMI call sequences for one model: mostly what a real importer does (the
//! standard's life cycle, steps of the default size, parameters and inputs near their start
//! values, saved and restored states), mixed with everything it must not do.

use std::sync::Arc;

use proptest::collection::vec;
use proptest::prelude::*;

use crate::calls::{Call, Case, Edit, Guid, Resources, Time, Var, F};
use crate::fmu::{ModelInfo, Type};

/// Reals that break arithmetic: zeros, the extremes, the subnormals, NaN, the infinities.
pub const SPECIAL_REALS: [f64; 22] = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    0.5,
    1e-3,
    1e-9,
    1e-300,
    5e-324,
    1e3,
    1e6,
    1e77,
    1e300,
    7e307,
    1e308,
    f64::MAX,
    -1e300,
    -f64::MAX,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
    f64::MIN_POSITIVE,
];

const SPECIAL_INTEGERS: [i32; 10] = [0, 1, 2, 3, -1, 5, 9, 100, i32::MAX, i32::MIN];

/// A special Real.
pub fn special_real() -> impl Strategy<Value = f64> + Clone {
    (0..SPECIAL_REALS.len()).prop_map(|k| SPECIAL_REALS[k])
}

fn special_integer() -> impl Strategy<Value = i32> + Clone {
    prop_oneof![(0..SPECIAL_INTEGERS.len()).prop_map(|k| SPECIAL_INTEGERS[k]), any::<i32>()]
}

/// A Real near `start` (a plausible value an importer sets), or a special one.
fn real_near(start: f64) -> impl Strategy<Value = f64> + Clone {
    let scale = if start == 0.0 { 1.0 } else { start.abs() };
    prop_oneof![
        4 => (-1.0f64..1.0).prop_map(move |x| start + 0.2 * scale * x),
        1 => (-1.0f64..1.0).prop_map(move |x| start * 10f64.powf(3.0 * x)),
        2 => special_real(),
    ]
}

/// What the generators know of the model.
#[derive(Debug)]
struct Shape {
    id: String,
    step: f64,
    real_starts: Vec<f64>,
    integer_starts: Vec<i32>,
    strings: usize,
}

impl Shape {
    fn of(info: &ModelInfo) -> Shape {
        let start = |v: &crate::fmu::Variable| v.start.as_deref().and_then(|s| s.parse::<f64>().ok()).unwrap_or(0.0);
        Shape {
            id: info.id.clone(),
            step: info.step.unwrap_or(1e-3),
            real_starts: info.of_type(Type::Real).map(start).collect(),
            integer_starts: info.of_type(Type::Integer).map(|v| start(v) as i32).collect(),
            strings: info.of_type(Type::String).count(),
        }
    }
}

fn var(count: usize) -> impl Strategy<Value = Var> + Clone {
    let n = count.max(1) as u16;
    prop_oneof![20 => (0..n).prop_map(Var::Index), 1 => any::<u32>().prop_map(Var::Raw)]
}

fn set_real(shape: &Arc<Shape>) -> BoxedStrategy<Call> {
    let n = shape.real_starts.len().max(1);
    let s = Arc::clone(shape);
    vec(
        (0..n).prop_flat_map(move |k| {
            let start = s.real_starts.get(k).copied().unwrap_or(0.0);
            (Just(k), real_near(start))
        }),
        1..4,
    )
    .prop_map(|pairs| {
        let (vars, values): (Vec<Var>, Vec<F>) = pairs.into_iter().map(|(k, x)| (Var::Index(k as u16), F(x))).unzip();
        Call::SetReal(vars, values)
    })
    .boxed()
}

fn set_integer(shape: &Arc<Shape>) -> BoxedStrategy<Call> {
    let n = shape.integer_starts.len().max(1);
    let s = Arc::clone(shape);
    vec(
        (0..n).prop_flat_map(move |k| {
            let start = s.integer_starts.get(k).copied().unwrap_or(0);
            (Just(k), prop_oneof![3 => start - 2..=start + 2, 1 => special_integer()])
        }),
        1..3,
    )
    .prop_map(|pairs| {
        let (vars, values): (Vec<Var>, Vec<i32>) = pairs.into_iter().map(|(k, x)| (Var::Index(k as u16), x)).unzip();
        Call::SetInteger(vars, values)
    })
    .boxed()
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        3 => (any::<u32>(), any::<u8>()).prop_map(|(at, bit)| Edit::Flip { at, bit }),
        4 => (any::<u32>(), special_real()).prop_map(|(at, v)| Edit::Real { at, value: F(v) }),
        2 => (any::<u32>(), special_integer()).prop_map(|(at, value)| Edit::Integer { at, value }),
        1 => any::<u32>().prop_map(|len| Edit::Truncate { len }),
    ]
}

fn step_size(step: f64) -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        6 => Just(step),
        2 => (1u32..100).prop_map(move |k| step * f64::from(k)),
        1 => prop_oneof![Just(step * 0.5), Just(step * 1e3), Just(10.0), Just(1e3), Just(-step)],
        2 => special_real(),
    ]
}

fn time() -> impl Strategy<Value = Time> {
    prop_oneof![
        12 => Just(Time::Current),
        1 => special_real().prop_map(|d| Time::Offset(F(d))),
        1 => special_real().prop_map(|t| Time::At(F(t))),
    ]
}

fn text() -> impl Strategy<Value = String> {
    prop_oneof![
        Just(String::new()),
        Just("logAll".to_owned()),
        Just("logStatusError".to_owned()),
        Just("file:///nonexistent/resources".to_owned()),
        "[ -~]{0,24}",
        "\\PC{0,12}",
    ]
}

fn instantiate() -> impl Strategy<Value = Call> {
    let resources = prop_oneof![
        8 => Just(Resources::Packaged),
        2 => Just(Resources::Null),
        1 => text().prop_map(Resources::Text),
    ];
    let guid = prop_oneof![10 => Just(Guid::Right), 1 => Just(Guid::Wrong), 1 => Just(Guid::Null)];
    let fmu_type = prop_oneof![10 => Just(1), 1 => Just(0), 1 => any::<i32>()];
    (guid, resources, fmu_type, any::<bool>(), proptest::bool::weighted(0.05)).prop_map(
        |(guid, resources, fmu_type, logging, empty_name)| Call::Instantiate {
            guid,
            resources,
            fmu_type,
            logging,
            empty_name,
        },
    )
}

fn body_call(shape: &Arc<Shape>) -> BoxedStrategy<Call> {
    let reals = shape.real_starts.len();
    let booleans = 8; // indices are taken modulo the count by the driver
    let step = shape.step;
    let strings = shape.strings;
    let slot = 0u8..4;
    prop_oneof![
        20 => (1u16..60).prop_map(|n| Call::Run { n }),
        8 => (time(), step_size(step)).prop_map(|(t, h)| Call::DoStep { t, h: F(h) }),
        10 => set_real(shape),
        4 => set_integer(shape),
        2 => (vec(var(booleans), 1..3), vec(prop_oneof![Just(0), Just(1), any::<i32>()], 1..3)).prop_map(|(v, x)| Call::SetBoolean(v, x)),
        1 => (vec(var(strings), 1..2), vec(text(), 1..2)).prop_map(|(v, x)| Call::SetString(v, x)),
        3 => vec(var(reals), 0..6).prop_map(Call::GetReal),
        1 => vec(var(4), 0..3).prop_map(Call::GetInteger),
        1 => vec(var(4), 0..3).prop_map(Call::GetBoolean),
        1 => vec(var(strings), 0..2).prop_map(Call::GetString),
        1 => (any::<u8>(), prop_oneof![Just(1u32), Just(3), any::<u32>()]).prop_map(|(which, n)| Call::NullArrays { which, n }),
        2 => (proptest::option::of(special_real()), prop_oneof![4 => Just(0.0), 1 => special_real()], proptest::option::of(special_real()))
            .prop_map(|(t, s, e)| Call::Setup { tolerance: t.map(F), start: F(s), stop: e.map(F) }),
        2 => Just(Call::EnterInit),
        2 => Just(Call::ExitInit),
        1 => Just(Call::Terminate),
        2 => Just(Call::Reset),
        1 => Just(Call::Free),
        1 => instantiate(),
        3 => slot.clone().prop_map(|slot| Call::GetState { slot }),
        3 => slot.clone().prop_map(|slot| Call::SetState { slot }),
        1 => slot.clone().prop_map(|slot| Call::FreeState { slot }),
        3 => slot.clone().prop_map(|slot| Call::Serialize { slot }),
        5 => (slot, vec(edit(), 0..4), proptest::bool::weighted(0.8)).prop_map(|(slot, edits, reseal)| Call::Deserialize { slot, edits, reseal }),
        1 => (any::<u8>(), prop_oneof![0..5i32, any::<i32>()]).prop_map(|(which, kind)| Call::Status { which, kind }),
        1 => (any::<bool>(), vec(text(), 0..3)).prop_map(|(on, categories)| Call::DebugLogging { on, categories }),
        1 => Just(Call::Cancel),
    ]
    .boxed()
}

/// Random cases for `info`: a life-cycle prefix (most of the time), then up to `max_body`
/// calls of any kind.
pub fn cases(info: &ModelInfo, max_body: usize) -> BoxedStrategy<Case> {
    let shape = Arc::new(Shape::of(info));
    let id = shape.id.clone();
    let ready = prop_oneof![
        8 => (vec(set_real(&shape), 0..3), vec(set_integer(&shape), 0..2)).prop_map(|(reals, ints)| {
            let mut calls = vec![Call::Instantiate {
                guid: Guid::Right,
                resources: Resources::Packaged,
                fmu_type: 1,
                logging: false,
                empty_name: false,
            }];
            calls.extend(reals);
            calls.extend(ints);
            calls.extend([Call::Setup { tolerance: None, start: F(0.0), stop: None }, Call::EnterInit, Call::ExitInit]);
            calls
        }),
        1 => instantiate().prop_map(|c| vec![c]),
    ];
    (ready, vec(body_call(&shape), 0..max_body))
        .prop_map(move |(mut calls, body)| {
            calls.extend(body);
            Case { fmu: id.clone(), calls }
        })
        .boxed()
}

/// Cases that save a state after a short run, edit its bytes (re-sealing most of them, as a
/// deliberate forger would), read it back, restore it and step on.
pub fn state_cases(info: &ModelInfo) -> BoxedStrategy<Case> {
    let id = info.id.clone();
    let shape = Arc::new(Shape::of(info));
    (1u16..40, vec(edit(), 1..4), proptest::bool::weighted(0.85), 1u16..30, vec(set_real(&shape), 0..2))
        .prop_map(move |(warmup, edits, reseal, after, sets)| {
            let mut calls = vec![Call::Instantiate {
                guid: Guid::Right,
                resources: Resources::Packaged,
                fmu_type: 1,
                logging: false,
                empty_name: false,
            }];
            calls.extend(sets);
            calls.extend([
                Call::Setup { tolerance: None, start: F(0.0), stop: None },
                Call::EnterInit,
                Call::ExitInit,
                Call::Run { n: warmup },
                Call::GetState { slot: 0 },
                Call::Serialize { slot: 0 },
                Call::Deserialize { slot: 1, edits, reseal },
                Call::SetState { slot: 1 },
                Call::Run { n: after },
            ]);
            Case { fmu: id.clone(), calls }
        })
        .boxed()
}
