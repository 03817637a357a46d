//! The controller's own FMU-state bytes: the records `controller state`, `parameters in
//! force` and `controller snapshot`, each refused with a message naming it when it is not one
//! this build wrote, and the parameters in force saved apart from the parameter variables.

#[path = "../../plant-fmus/tests/fmi_harness/mod.rs"]
mod harness;

use harness::Fmu;
use modeldescription::ffi::FMI2_OK;
use modeldescription::{fmustate, Description};
use teleop_controller::TeleopController;

fn api() -> harness::Api {
    fmi_api!(teleop_controller::__fmi2_exports)
}

const TS: f64 = 0.001;

/// An instance after a few ticks with the master moving, and its serialized state.
fn running() -> (Fmu<TeleopController>, Vec<u8>) {
    let fmu = Fmu::<TeleopController>::ready(api(), &[]);
    let home = fmu.get("master.q[1]");
    for k in 0..10 {
        fmu.set("master.q[1]", home + 1e-3 * k as f64);
        fmu.run(k as f64 * TS, TS, 1);
    }
    let good = fmu.state_bytes();
    (fmu, good)
}

/// Where the values of the record `tag` start in `model` (after its header).
fn values_of(model: &[u8], tag: &str) -> usize {
    let at = model.windows(tag.len()).position(|w| w == tag.as_bytes()).expect("the record is there");
    assert_eq!(model[at - 1] as usize, tag.len(), "{tag}: its header's length byte");
    at + tag.len() + 2
}

#[test]
fn a_record_that_is_not_one_of_this_build_is_refused_naming_it() {
    let (fmu, good) = running();
    let desc = Description::<TeleopController>::of_model().unwrap();
    let types: Vec<_> = desc.variables.iter().map(|v| v.var_type).collect();
    let d = fmustate::decode(desc.guid(), &types, &good).unwrap();
    let snap = values_of(d.model, "controller snapshot");
    let params = values_of(d.model, "parameters in force");
    type EditFn = Box<dyn Fn(&mut Vec<u8>)>;
    let cases: Vec<(EditFn, &str)> = vec![
        (
            // The next layout's number (the version is a u16, little-endian).
            Box::new(move |m| m[snap - 2] = 7),
            "controller snapshot: the state holds record `controller snapshot` version 7, this build reads version 6",
        ),
        (
            Box::new(move |m| m[snap..snap + 4].copy_from_slice(&7i32.to_le_bytes())),
            "mode code 7 is not one of [0, 1, 2]",
        ),
        (Box::new(move |m| m[snap + 4] = 2), "controller snapshot: reanchor byte 2 is not a flag (0 or 1)"),
        (
            // q_des[1]: after the mode (i32) and the reanchor flag.
            Box::new(move |m| m[snap + 5..snap + 13].copy_from_slice(&f64::NAN.to_le_bytes())),
            "controller snapshot: q_des value 1 = NaN is not finite",
        ),
        (
            // Gp, the first parameter: after the count (u32) and its type tag.
            Box::new(move |m| m[params + 5..params + 13].copy_from_slice(&1e6f64.to_le_bytes())),
            "parameters in force: value Real(1000000.0) for `Gp` is above max",
        ),
        (Box::new(|m| m.push(0)), "controller snapshot: 1 bytes left over after the last value"),
        (Box::new(|m| m.truncate(m.len() - 1)), "controller snapshot: passivity.energy is truncated"),
        (Box::new(|m| m[0] = 3), "controller state: the state holds record `con` version"),
    ];
    for (edit, why) in cases {
        let mut model = d.model.to_vec();
        edit(&mut model);
        let bad = fmustate::encode(desc.guid(), &d.layer, &d.values, &model);
        assert_eq!(fmu.restore_bytes(&good), FMI2_OK);
        let before = fmu.all_reals();
        assert_ne!(fmu.restore_bytes(&bad), FMI2_OK, "{why}: accepted");
        let last = fmu.messages().last().cloned().unwrap_or_default();
        assert!(last.contains(why), "{why}: {last}");
        assert_eq!(fmu.all_reals(), before, "{why}: a refused state changed nothing");
    }
}

/// A tunable parameter set after the last step is not in force yet: the state keeps both, so
/// a restored instance applies it at its next step (re-anchoring) exactly as the saver does.
#[test]
fn a_parameter_set_but_not_yet_in_force_restores_as_such() {
    let (a, _) = running();
    a.set("Gp", 2.0);
    let state = a.state_bytes();
    let drive = |fmu: &Fmu<TeleopController>| {
        let home = fmu.get("master.q[1]");
        (10..30)
            .map(|k| {
                fmu.set("master.q[1]", home + 1e-3);
                fmu.run(k as f64 * TS, TS, 1);
                fmu.get_array::<3>("x_sd").map(f64::to_bits)
            })
            .collect::<Vec<_>>()
    };
    let expected = drive(&a);
    let b = Fmu::<TeleopController>::ready(api(), &[]);
    assert_eq!(b.restore_bytes(&state), FMI2_OK, "{:?}", b.messages());
    assert_eq!(b.get("Gp"), 2.0);
    assert_eq!(drive(&b), expected);
}
