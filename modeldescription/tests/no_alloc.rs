//! The per-step path (set inputs, step, get outputs) must not allocate: counted with a
//! counting global allocator in this test binary (which has this one test only).

mod common;
#[path = "../examples/dahlquist.rs"]
#[allow(dead_code)]
mod dahlquist;

use common::{vr, Fmu};
use modeldescription::ffi::FMI2_OK;

#[global_allocator]
static GLOBAL: test_support::CountingAllocator = test_support::CountingAllocator;

#[test]
fn a_communication_step_does_not_allocate() {
    let f = Fmu::ready("no-alloc");
    let inputs = [vr("u"), vr("w[1]"), vr("w[2]")];
    let outputs = [vr("x"), vr("der_x"), vr("mean_x")];
    let (flags, fault) = ([vr("frozen")], [vr("fault")]);
    let mut out = [0.0; 3];
    let mut ints = [0];
    const VR_STEPS: u32 = 12;
    assert_eq!(vr("steps"), VR_STEPS);
    let c = f.c;
    let before = test_support::allocations();
    for n in 0..1000 {
        let t = n as f64 * 1e-3;
        unsafe {
            use dahlquist::__fmi2_exports as fmi;
            assert_eq!(fmi::fmi2SetReal(c, inputs.as_ptr(), 3, [t, 0.5, -0.5].as_ptr()), FMI2_OK);
            assert_eq!(fmi::fmi2SetBoolean(c, flags.as_ptr(), 1, [0].as_ptr()), FMI2_OK);
            assert_eq!(fmi::fmi2SetInteger(c, fault.as_ptr(), 1, [0].as_ptr()), FMI2_OK);
            assert_eq!(fmi::fmi2DoStep(c, t, 1e-3, 1), FMI2_OK);
            assert_eq!(fmi::fmi2GetReal(c, outputs.as_ptr(), 3, out.as_mut_ptr()), FMI2_OK);
            assert_eq!(fmi::fmi2GetInteger(c, [VR_STEPS].as_ptr(), 1, ints.as_mut_ptr()), FMI2_OK);
        }
    }
    let after = test_support::allocations();
    assert_eq!(ints[0], 1000);
    assert_eq!(after - before, 0, "allocations on the per-step path");
    // The counter itself works: a refused step allocates its log line.
    assert_eq!(f.step(5.0, 1e-3), modeldescription::ffi::FMI2_ERROR);
    assert!(test_support::allocations() > after);
}
