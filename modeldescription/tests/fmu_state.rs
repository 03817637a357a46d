//! FMU state through the generated entry points: get/set, (de)serialization, and refusal of
//! states from another build, truncated or corrupted buffers.

mod common;
#[path = "../examples/dahlquist.rs"]
#[allow(dead_code)]
mod dahlquist;

use common::{vr, Fmu};
use modeldescription::ffi::*;
use modeldescription::fmustate::{self, LayerState};
use modeldescription::{State, Value};

/// Steps `n` times from `t0` with a varying input, returning every output after every step.
fn run(f: &Fmu, t0: f64, n: usize) -> Vec<Vec<u64>> {
    let h = 0.05;
    (0..n)
        .map(|i| {
            let t = t0 + i as f64 * h;
            assert_eq!(f.set_real(&[vr("u")], &[(3.0 * t).cos()]), FMI2_OK);
            assert_eq!(f.step(t, h), FMI2_OK, "{}", f.last());
            f.outputs()
        })
        .collect()
}

fn ready_at_half(name: &str) -> Fmu {
    let f = Fmu::ready(name);
    assert_eq!(f.set_real(&[vr("k")], &[0.7]), FMI2_OK);
    run(&f, 0.0, 10);
    f
}

#[test]
fn restoring_a_state_gives_an_identical_continuation() {
    let f = ready_at_half("a");
    let s = f.get_state();
    let first = run(&f, 0.5, 10);
    assert_eq!(f.set_real(&[vr("k")], &[5.0]), FMI2_OK, "changed after the snapshot");
    assert_eq!(f.set_state(s), FMI2_OK);
    assert_eq!(f.get_real(&[vr("k")]).1, vec![0.7], "parameters come back too");
    assert_eq!(run(&f, 0.5, 10), first, "bit-identical, including mean_x from the model's own bytes");
    // fmi2GetFMUstate with a non-NULL state overwrites it in place.
    let mut again = s;
    assert_eq!(unsafe { dahlquist::__fmi2_exports::fmi2GetFMUstate(f.c, &mut again) }, FMI2_OK);
    assert_eq!(again, s);
    f.free_state(s);
}

#[test]
fn a_serialized_state_round_trips_into_another_instance() {
    let f = ready_at_half("a");
    let s = f.get_state();
    let bytes = f.serialize(s);
    let reference = run(&f, 0.5, 10);

    let g = Fmu::new("b"); // still Instantiated: the state brings its StepComplete with it
    let (st, restored) = g.deserialize(&bytes);
    assert_eq!(st, FMI2_OK, "{:?}", g.messages());
    assert_eq!(g.serialize(restored), bytes, "deserialize then serialize is the identity");
    assert_eq!(g.set_state(restored), FMI2_OK);
    assert_eq!(run(&g, 0.5, 10), reference);
    g.free_state(restored);
    f.free_state(s);
}

#[test]
fn corrupted_truncated_and_foreign_states_are_refused() {
    let f = ready_at_half("a");
    let s = f.get_state();
    let bytes = f.serialize(s);
    let before = f.outputs();

    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    assert_eq!(f.deserialize(&flipped).0, FMI2_ERROR);
    assert_eq!(f.last(), "fmi2DeSerializeFMUstate: refused: checksum mismatch: the state is corrupted");

    assert_eq!(f.deserialize(&bytes[..bytes.len() - 1]).0, FMI2_ERROR);
    assert!(f.last().contains("size mismatch"), "{}", f.last());
    assert_eq!(f.deserialize(&bytes[..5]).0, FMI2_ERROR);
    assert_eq!(f.deserialize(b"not a state at all").0, FMI2_ERROR);

    // A well-formed state of another build: right layout, other GUID.
    let other = fmustate::encode(
        "{11111111-2222-3333-4444-555555555555}",
        &LayerState { state: State::StepComplete, ..LayerState::instantiated() },
        &vec![Value::Real(0.0); 14],
        &[0; 16],
    );
    assert_eq!(f.deserialize(&other).0, FMI2_ERROR);
    assert!(
        f.last().contains("the state was saved by another build (GUID {11111111-2222-3333-4444-555555555555}"),
        "{}",
        f.last()
    );

    let mut size = 0usize;
    let c = f.c;
    assert_eq!(unsafe { dahlquist::__fmi2_exports::fmi2SerializedFMUstateSize(c, s, &mut size) }, FMI2_OK);
    let mut small = vec![0 as fmi2Byte; size - 1];
    let st = unsafe { dahlquist::__fmi2_exports::fmi2SerializeFMUstate(c, s, small.as_mut_ptr(), small.len()) };
    assert_eq!(st, FMI2_ERROR);
    assert_eq!(f.set_state(std::ptr::null_mut()), FMI2_ERROR);
    assert_eq!(f.last(), "fmi2SetFMUstate: FMUstate is NULL");
    assert_eq!(f.outputs(), before, "no refusal touched the instance");
    f.free_state(s);
}

#[test]
fn a_state_saved_before_a_failed_step_recovers_the_instance() {
    let f = ready_at_half("a");
    let s = f.get_state();
    assert_eq!(f.set_integer(&[vr("fault")], &[1]), FMI2_OK);
    assert_eq!(f.step(0.5, 0.05), FMI2_DISCARD);
    assert_eq!(f.set_state(s), FMI2_OK, "SetFMUstate is allowed in StepFailed");
    assert_eq!(f.get_integer(&[vr("fault")]).1, vec![0]);
    assert_eq!(f.step(0.5, 0.05), FMI2_OK);
    f.free_state(s);
}

/// `bytes` with its layer part and variables changed by `edit`, re-encoded with a correct
/// checksum: what a state edited by hand (or by a fuzzer) looks like.
fn edited(bytes: &[u8], edit: impl FnOnce(&mut LayerState, &mut Vec<Value>)) -> Vec<u8> {
    let desc = modeldescription::Description::<dahlquist::Dahlquist>::of_model().unwrap();
    let types: Vec<_> = desc.variables.iter().map(|v| v.var_type).collect();
    let d = fmustate::decode(desc.guid(), &types, bytes).unwrap();
    let (mut layer, mut values) = (d.layer, d.values);
    edit(&mut layer, &mut values);
    fmustate::encode(desc.guid(), &layer, &values, d.model)
}

#[test]
fn a_well_formed_state_with_values_set_would_refuse_is_refused_and_changes_nothing() {
    let f = ready_at_half("a");
    let bytes = f.serialize(f.get_state());
    let before = f.outputs();
    fn at(name: &str) -> usize {
        vr(name) as usize
    }
    type Edit = Box<dyn Fn(&mut LayerState, &mut Vec<Value>)>;
    let cases: Vec<(Edit, &str)> = vec![
        (Box::new(|_, v| v[at("k")] = Value::Real(-1.0)), "value Real(-1.0) of `k` (vr 1) is below min = 0"),
        (Box::new(|_, v| v[at("k")] = Value::Real(f64::NAN)), "of `k` (vr 1) is not finite"),
        (Box::new(|_, v| v[at("x0")] = Value::Real(f64::INFINITY)), "of `x0` (vr 2) is not finite"),
        (Box::new(|_, v| v[at("x")] = Value::Real(f64::NAN)), "of `x`"),
        (Box::new(|_, v| v[at("fault")] = Value::Integer(9)), "value Integer(9) of `fault`"),
        (Box::new(|l, _| l.time = f64::NAN), "time = NaN must be finite"),
        (Box::new(|l, _| l.last_successful_time = -1e300), "must be finite and >= startTime = 0"),
        (Box::new(|l, _| l.experiment.start_time = f64::NEG_INFINITY), "startTime = -inf is not finite"),
        (Box::new(|l, _| l.experiment.stop_time = Some(0.25)), "stopTime"),
        (Box::new(|l, _| l.experiment.tolerance = Some(-1.0)), "tolerance = -1 must be finite and > 0"),
        (Box::new(|l, _| l.state = State::StepInProgress), "state StepInProgress is never reached"),
        (Box::new(|_, v| v[at("time")] = Value::Real(7.0)), "the time variable is Real(7.0), the time 0.5"),
    ];
    for (edit, why) in cases {
        let bad = edited(&bytes, edit);
        assert_eq!(f.deserialize(&bad).0, FMI2_ERROR, "{why}");
        assert!(f.last().contains(why), "{why}: {}", f.last());
        assert_eq!(f.outputs(), before, "{why}: a refused state changed nothing");
    }
    // The untouched state still restores, and the instance goes on.
    let (st, s) = f.deserialize(&bytes);
    assert_eq!(st, FMI2_OK);
    assert_eq!(f.set_state(s), FMI2_OK);
    assert_eq!(f.step(0.5, 0.05), FMI2_OK);
    f.free_state(s);
}

#[test]
fn non_finite_outputs_from_finite_values_answer_error_never_ok() {
    // At initialization: x0 = 1e308 and u = -1e308 overflow x' = -k x + u to -inf.
    let f = Fmu::new("init");
    assert_eq!(f.set_real(&[vr("x0"), vr("u")], &[1e308, -1e308]), FMI2_OK);
    assert_eq!(f.setup(None, 0.0, None), FMI2_OK);
    assert_eq!(f.enter(), FMI2_OK);
    assert_eq!(f.exit(), FMI2_ERROR);
    assert!(f.last().contains("non-finite values computed from finite inputs: `der_x` = -inf"), "{}", f.last());
    assert_eq!(f.step(0.0, 0.1), FMI2_ERROR);
    assert!(f.last().contains("not allowed in state Error"), "{}", f.last());
    // In a step: the exact solution overflows.
    let g = Fmu::new("step");
    assert_eq!(g.set_real(&[vr("x0")], &[1e308]), FMI2_OK);
    assert_eq!(g.setup(None, 0.0, None), FMI2_OK);
    assert_eq!(g.enter(), FMI2_OK);
    assert_eq!(g.exit(), FMI2_OK);
    assert_eq!(g.set_real(&[vr("u")], &[-1e308]), FMI2_OK);
    assert_eq!(g.step(0.0, 0.1), FMI2_ERROR);
    assert!(g.last().starts_with("fmi2DoStep: step from 0 by 0.1 failed: non-finite values"), "{}", g.last());
    assert!(g.last().contains("`x` = "), "{}", g.last());
}
