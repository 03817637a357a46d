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
