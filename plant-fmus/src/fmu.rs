//! What the plant FMU crates share on top of the FMI export layer (feature `fmu`).

use crate::models::{Integration, Integrator};
use modeldescription::{Declarations, EnumType};
use teleop_core::codes::{CodeList, Coded};

/// The most internal steps one `fmi2DoStep` of a plant FMU takes: 10 s at the default 1 ms
/// (about 0.6 s of computing for the Chula III, more while ROS2 splits steps in an end stop).
/// A longer step is refused (fmi2Error, nothing changes).
pub const MAX_INTERNAL_STEPS: u64 = 10_000;

/// How many internal steps a communication step of `h` takes at `h_internal`.
pub fn internal_steps(h: f64, h_internal: f64) -> f64 {
    (h / h_internal).ceil()
}

/// `Err` naming the first joint of `state` (what: its name) outside the arm's plausible
/// envelope (joint range plus margin, largest rate): for restored FMU states and start
/// values, so a plant never starts from a state no arm can be in.
pub fn check_plausible(what: &str, ok: bool, q: &[f64; 6], qd: &[f64; 6]) -> Result<(), String> {
    if ok {
        Ok(())
    } else {
        Err(format!(
            "{what}: q = {q:?}, rates {qd:?} are outside the arm's plausible envelope (the joint range widened by \
             plausible.position_margin, rates up to plausible.max_rate of its data file)"
        ))
    }
}

/// Declares the parameters `h_internal` and `integrator` of a plant FMU, their start values
/// from the data file's `integration`.
pub fn declare_integration<M: 'static>(
    t: &mut Declarations<M>,
    defaults: &Integration,
    h_internal: fn(&mut M) -> &mut f64,
    integrator: fn(&mut M) -> &mut i32,
) {
    let h_range = teleop_core::params::range_of::<crate::models::Chula3Data>("h_internal");
    t.real("h_internal", h_internal)
        .parameter()
        .start(defaults.h_internal)
        .min(h_range.min)
        .max(h_range.max)
        .unit("s")
        .describe(
            "internal step; a communication step h takes ceil(h / h_internal) equal steps (a step needing more than the FMU's bound is refused)",
        );
    t.integer("integrator", integrator)
        .parameter()
        .start(defaults.integrator.code())
        .min(f64::from(Integrator::min_code()))
        .max(f64::from(Integrator::max_code()))
        .enumeration(EnumType::new(Integrator::TYPE_NAME, teleop_core::codes::items::<Integrator>()))
        .describe(&format!("how the internal steps integrate: {}", CodeList::<Integrator>::meanings()));
}
