//! What the plant FMU crates share on top of the FMI export layer (feature `fmu`).

use crate::models::{Integration, Integrator};
use modeldescription::Declarations;

/// Declares the parameters `h_internal` and `integrator` of a plant FMU, their start values
/// from the data file's `integration`.
pub fn declare_integration<M: 'static>(
    t: &mut Declarations<M>,
    defaults: &Integration,
    h_internal: fn(&mut M) -> &mut f64,
    integrator: fn(&mut M) -> &mut i32,
) {
    t.real("h_internal", h_internal)
        .parameter()
        .start(defaults.h_internal)
        .min(1e-6)
        .max(0.01)
        .unit("s")
        .describe("internal step; a communication step h takes ceil(h / h_internal) equal steps");
    t.integer("integrator", integrator)
        .parameter()
        .start(defaults.integrator.code())
        .min(1.0)
        .max(2.0)
        .describe(Integrator::DESCRIPTION);
}
