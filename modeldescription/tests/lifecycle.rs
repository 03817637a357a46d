//! The generated entry points of the dahlquist example, called as an importer would: life
//! cycle against the closed form, the state machine, argument checks, logging, instantiation.

mod common;
#[path = "../examples/dahlquist.rs"]
#[allow(dead_code)]
mod dahlquist;

use common::{closed_form, guid, instantiate, vr, Fmu};
use modeldescription::ffi::*;

#[test]
fn full_life_cycle_follows_the_closed_form() {
    let f = Fmu::new("a");
    assert_eq!(f.set_real(&[vr("k"), vr("x0")], &[2.0, 0.5]), FMI2_OK);
    assert_eq!(f.setup(None, 0.0, Some(1.0)), FMI2_OK);
    assert_eq!(f.enter(), FMI2_OK);
    assert_eq!(f.set_real(&[vr("u")], &[3.0]), FMI2_OK);
    assert_eq!(f.exit(), FMI2_OK);
    assert_eq!(f.real("x"), 0.5);
    // der_x = -k x + u at the start.
    assert_eq!(f.real("der_x"), -2.0 * 0.5 + 3.0);
    let h = 0.1;
    for n in 0..10 {
        assert_eq!(f.step(n as f64 * h, h), FMI2_OK, "{:?}", f.messages());
        let t = (n + 1) as f64 * h;
        let want = closed_form(0.5, 2.0, 3.0, t);
        assert!((f.real("x") - want).abs() < 1e-14, "t = {t}");
    }
    // Mean of x over [0, 1]: x_inf + (x0 - x_inf)(1 - e^{-kT}) / (kT).
    let (x_inf, k, t): (f64, f64, f64) = (1.5, 2.0, 1.0);
    let mean = x_inf + (0.5 - x_inf) * (1.0 - (-k * t).exp()) / (k * t);
    assert!((f.real("mean_x") - mean).abs() < 1e-14);
    assert_eq!(f.get_integer(&[vr("steps")]).1, vec![10]);
    assert_eq!(f.real("time"), 1.0);
    assert_eq!(f.last_successful_time(), (FMI2_OK, 1.0));
    assert_eq!(f.terminated(), (FMI2_OK, false));
    assert_eq!(f.terminate(), FMI2_OK);
    assert_eq!(f.get_real(&[vr("x")]).0, FMI2_OK, "outputs stay readable after fmi2Terminate");
    assert!(f.entries().iter().all(|e| e.status != FMI2_ERROR), "{:?}", f.messages());
}

#[test]
fn outputs_read_during_initialization_follow_what_was_set() {
    let f = Fmu::new("init");
    assert_eq!(f.setup(None, 0.0, None), FMI2_OK);
    assert_eq!(f.enter(), FMI2_OK);
    assert_eq!(f.real("x"), 1.0, "from the start value of x0");
    assert_eq!(f.set_real(&[vr("x0"), vr("u")], &[2.0, 0.5]), FMI2_OK);
    assert_eq!(f.get_real(&[vr("x"), vr("der_x")]).1, vec![2.0, -2.0 + 0.5]);
    assert_eq!(f.set_real(&[vr("k")], &[3.0]), FMI2_OK);
    assert_eq!(f.real("der_x"), -6.0 + 0.5);
    assert_eq!(f.exit(), FMI2_OK);
    assert_eq!(f.get_real(&[vr("x"), vr("der_x")]).1, vec![2.0, -6.0 + 0.5]);
}

#[test]
fn every_type_reads_and_writes() {
    let f = Fmu::new("types");
    assert_eq!(f.set_boolean(&[vr("frozen")], &[1]), FMI2_OK);
    assert_eq!(f.set_integer(&[vr("fault")], &[0]), FMI2_OK);
    assert_eq!(f.set_string(&[vr("label")], &[" näive 100%s "]), FMI2_OK);
    assert_eq!(f.setup(None, 0.0, None), FMI2_OK);
    assert_eq!(f.enter(), FMI2_OK);
    assert_eq!(f.exit(), FMI2_OK);
    assert_eq!(f.get_boolean(&[vr("frozen")]), (FMI2_OK, vec![1]));
    assert_eq!(f.get_string(&[vr("label"), vr("status")]).1, vec![" näive 100%s ", " näive 100%s  ok"]);
    // Frozen: x holds, steps count.
    assert_eq!(f.step(0.0, 0.5), FMI2_OK);
    assert_eq!(f.real("x"), 1.0);
    assert_eq!(f.set_boolean(&[vr("frozen")], &[0]), FMI2_OK);
    assert_eq!(f.step(0.5, 0.5), FMI2_OK);
    assert!((f.real("x") - (-0.5f64).exp()).abs() < 1e-15);
    assert_eq!(f.get_integer(&[vr("steps")]), (FMI2_OK, vec![2]));
    // A zero-length request is legal even with NULL arrays.
    unsafe {
        assert_eq!(dahlquist::__fmi2_exports::fmi2GetReal(f.c, std::ptr::null(), 0, std::ptr::null_mut()), FMI2_OK);
    }
}

#[test]
fn calls_out_of_order_are_refused_with_the_reason_and_change_nothing() {
    let f = Fmu::new("order");
    assert_eq!(f.step(0.0, 0.1), FMI2_ERROR);
    assert_eq!(
        f.last(),
        "fmi2DoStep: not allowed in state Instantiated (call fmi2EnterInitializationMode/fmi2ExitInitializationMode first)"
    );
    assert_eq!(f.exit(), FMI2_ERROR);
    assert_eq!(
        f.last(),
        "fmi2ExitInitializationMode: not allowed in state Instantiated (call fmi2EnterInitializationMode first)"
    );
    assert_eq!(f.get_real(&[vr("x")]).0, FMI2_ERROR);
    assert_eq!(f.terminate(), FMI2_ERROR);
    assert_eq!(f.enter(), FMI2_OK);
    assert_eq!(f.setup(None, 0.0, None), FMI2_ERROR);
    assert_eq!(
        f.last(),
        "fmi2SetupExperiment: not allowed in state InitializationMode (call fmi2ExitInitializationMode first)"
    );
    assert_eq!(f.step(0.0, 0.1), FMI2_ERROR);
    assert_eq!(f.exit(), FMI2_OK);
    assert_eq!(f.enter(), FMI2_ERROR);
    assert_eq!(f.last(), "fmi2EnterInitializationMode: not allowed in state StepComplete (the instance is initialized; call fmi2Reset to start over)");
    assert_eq!(unsafe { dahlquist::__fmi2_exports::fmi2CancelStep(f.c) }, FMI2_ERROR);
    assert_eq!(f.last(), "fmi2CancelStep: not allowed in state StepComplete (fmi2DoStep is synchronous in this FMU: no step is ever in progress)");
    // None of the refusals disturbed the instance.
    assert_eq!(f.step(0.0, 0.1), FMI2_OK);
    assert_eq!(f.terminate(), FMI2_OK);
    assert_eq!(f.step(0.1, 0.1), FMI2_ERROR);
    assert_eq!(
        f.last(),
        "fmi2DoStep: not allowed in state Terminated (the instance is terminated: call fmi2Reset or fmi2FreeInstance)"
    );
    assert_eq!(f.set_real(&[vr("u")], &[1.0]), FMI2_ERROR);
    assert_eq!(f.reset(), FMI2_OK);
    assert_eq!(f.enter(), FMI2_OK);
    assert!(f.entries().iter().all(|e| e.format == "%s"));
}

#[test]
fn unknown_or_mistyped_value_references_and_null_arrays_are_refused() {
    let f = Fmu::ready("vr");
    assert_eq!(f.get_real(&[vr("x"), 999]).0, FMI2_ERROR);
    assert_eq!(f.last(), "fmi2GetReal: unknown value reference 999 (this FMU has value references 0..14)");
    assert_eq!(f.get_integer(&[vr("x")]).0, FMI2_ERROR);
    assert_eq!(
        f.last(),
        format!("fmi2GetInteger: value reference {0} is `x` (vr {0}) of type Real, not Integer", vr("x"))
    );
    assert_eq!(f.set_real(&[1000], &[1.0]), FMI2_ERROR);
    assert!(f.last().contains("unknown value reference 1000"));
    let s = unsafe { dahlquist::__fmi2_exports::fmi2GetReal(f.c, std::ptr::null(), 2, [0.0; 2].as_mut_ptr()) };
    assert_eq!(s, FMI2_ERROR);
    assert_eq!(f.last(), "fmi2GetReal: vr[] is NULL but its length is 2");
    let vrs = [vr("u")];
    let s = unsafe { dahlquist::__fmi2_exports::fmi2SetReal(f.c, vrs.as_ptr(), 1, std::ptr::null()) };
    assert_eq!(s, FMI2_ERROR);
    assert_eq!(f.last(), "fmi2SetReal: value[] is NULL but its length is 1");
    let s = unsafe { dahlquist::__fmi2_exports::fmi2DoStep(std::ptr::null_mut(), 0.0, 0.1, 0) };
    assert_eq!(s, FMI2_ERROR, "a NULL component is refused (nothing to log to)");
}

#[test]
fn bad_values_are_refused_and_lose_nothing() {
    let f = Fmu::ready("values");
    let (u, w1) = (vr("u"), vr("w[1]"));
    assert_eq!(f.set_real(&[u, w1], &[0.3, 0.2]), FMI2_OK);
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        assert_eq!(f.set_real(&[u, w1], &[0.5, bad]), FMI2_ERROR);
        assert!(f.last().contains("is not finite; the value stays Real(0.2)"), "{}", f.last());
        assert_eq!(f.get_real(&[u, w1]).1, vec![0.3, 0.2], "the whole call had no effect");
    }
    assert_eq!(f.set_real(&[vr("k")], &[-1.0]), FMI2_ERROR);
    assert!(f.last().contains("is below min = 0"), "{}", f.last());
    assert_eq!(f.set_integer(&[vr("fault")], &[4]), FMI2_ERROR);
    assert!(f.last().contains("is above max = 3"), "{}", f.last());
    assert_eq!(f.get_integer(&[vr("fault")]).1, vec![0]);
    assert_eq!(f.step(0.0, 0.1), FMI2_OK, "the instance still steps");
}

#[test]
fn causality_and_variability_decide_what_may_be_set_when() {
    let f = Fmu::new("rules");
    // Before initialization: parameters, inputs; never an output or the time.
    assert_eq!(f.set_real(&[vr("x0")], &[2.0]), FMI2_OK);
    assert_eq!(f.set_real(&[vr("x")], &[2.0]), FMI2_ERROR);
    assert_eq!(
        f.last(),
        "fmi2SetReal: cannot set `x` (vr 9) (causality=output, variability=continuous) in state Instantiated: only variables with a start value (initial exact/approx) or inputs can be set before initialization"
    );
    assert_eq!(f.set_real(&[vr("time")], &[2.0]), FMI2_ERROR);
    assert!(f.last().contains("the time is set by fmi2SetupExperiment and fmi2DoStep only"));
    assert_eq!(f.setup(None, 0.0, None), FMI2_OK);
    assert_eq!(f.enter(), FMI2_OK);
    assert_eq!(f.exit(), FMI2_OK);
    // After initialization: a fixed parameter is refused, a tunable one is taken.
    assert_eq!(f.set_real(&[vr("x0")], &[3.0]), FMI2_ERROR);
    assert!(f.last().contains("cannot set `x0` (vr 2) (causality=parameter, variability=fixed) in state StepComplete: only inputs and tunable parameters can be set after initialization"));
    assert_eq!(f.set_string(&[vr("label")], &["late"]), FMI2_ERROR);
    assert_eq!(f.step(0.0, 0.5), FMI2_OK);
    assert_eq!(f.set_real(&[vr("k")], &[3.0]), FMI2_OK);
    assert_eq!(f.step(0.5, 0.5), FMI2_OK);
    // x(1) = 2 e^{-0.5} e^{-1.5}: the tuned k applies from the next step on.
    assert!((f.real("x") - 2.0 * (-0.5f64).exp() * (-1.5f64).exp()).abs() < 1e-15);
}

#[test]
fn communication_point_tolerates_drift_but_not_a_different_time() {
    let f = Fmu::ready("drift");
    let h = 0.1;
    let mut t_sum = 0.0; // an importer that accumulates t += h
    for n in 0..1000 {
        let t_mul = n as f64 * h; // ... and one that multiplies: both must be accepted
        let t = if n % 2 == 0 { t_sum } else { t_mul };
        assert_eq!(f.step(t, h), FMI2_OK, "n = {n}: {}", f.last());
        t_sum += h;
    }
    assert!((t_sum - 100.0).abs() > 1e-13, "the two clocks really drifted apart");
    let now = f.real("time");
    let tol = modeldescription::time_tolerance(now);
    assert_eq!(tol, 1e-9 * now + 1e-12);
    assert_eq!(f.step(now + 0.9 * tol, h), FMI2_OK);
    let now = f.real("time");
    assert_eq!(f.step(now + 2.0 * modeldescription::time_tolerance(now), h), FMI2_ERROR);
    assert!(f.last().starts_with("fmi2DoStep: currentCommunicationPoint = "), "{}", f.last());
    assert!(f.last().ends_with("a step must start where the last one ended"));
    assert_eq!(f.step(now - 0.05, h), FMI2_ERROR);
    for bad in [0.0, -0.1, f64::NAN, f64::INFINITY] {
        assert_eq!(f.step(now, bad), FMI2_ERROR);
        assert_eq!(f.last(), format!("fmi2DoStep: communicationStepSize = {bad} must be finite and > 0"));
    }
    assert_eq!(f.step(now, h), FMI2_OK, "refusals did not move the clock");
}

#[test]
fn steps_past_stop_time_are_refused() {
    let f = Fmu::new("stop");
    assert_eq!(f.setup(Some(1e-6), 0.0, Some(1.0)), FMI2_OK);
    assert_eq!(f.enter(), FMI2_OK);
    assert_eq!(f.exit(), FMI2_OK);
    let mut t = 0.0;
    for _ in 0..10 {
        assert_eq!(f.step(t, 0.1), FMI2_OK, "{}", f.last());
        t += 0.1; // ends at 0.9999999999999999: within tolerance of stopTime
    }
    assert_eq!(f.step(t, 0.1), FMI2_ERROR);
    assert!(f.last().contains("would pass stopTime = 1"), "{}", f.last());
    assert_eq!(f.setup(None, 0.0, None), FMI2_ERROR, "only in Instantiated");
    let g = Fmu::new("stop-bad");
    assert_eq!(g.setup(None, 1.0, Some(0.5)), FMI2_ERROR);
    assert_eq!(g.last(), "fmi2SetupExperiment: stopTime = 0.5 must be finite and >= startTime = 1");
    assert_eq!(g.setup(Some(-1.0), 0.0, None), FMI2_ERROR);
    assert_eq!(g.setup(None, 2.0, Some(3.0)), FMI2_OK);
    assert_eq!(g.enter(), FMI2_OK);
    assert_eq!(g.exit(), FMI2_OK);
    assert_eq!(g.real("time"), 2.0);
    assert_eq!(g.step(0.0, 0.1), FMI2_ERROR, "time starts at startTime");
    assert_eq!(g.step(2.0, 0.5), FMI2_OK);
}

#[test]
fn a_discarded_step_leads_to_step_failed() {
    let f = Fmu::ready("discard");
    assert_eq!(f.step(0.0, 0.1), FMI2_OK);
    let x = f.real("x");
    assert_eq!(f.set_integer(&[vr("fault")], &[1]), FMI2_OK);
    assert_eq!(f.step(0.1, 0.1), FMI2_DISCARD);
    assert_eq!(
        f.last(),
        "fmi2DoStep: step from 0.1 by 0.1 discarded: fault = 1 asks to discard this step; state StepFailed"
    );
    assert_eq!(f.entries().last().unwrap().category, "logStatusDiscard");
    assert_eq!(f.last_successful_time(), (FMI2_OK, 0.1));
    assert_eq!(f.terminated(), (FMI2_OK, false));
    assert_eq!(f.real("x"), x, "outputs stay readable");
    assert_eq!(f.step(0.1, 0.1), FMI2_ERROR);
    assert_eq!(f.last(), "fmi2DoStep: not allowed in state StepFailed (the last step failed: call fmi2SetFMUstate, fmi2Terminate or fmi2Reset)");
    assert_eq!(f.set_integer(&[vr("fault")], &[0]), FMI2_ERROR, "no set in StepFailed");
    assert_eq!(f.terminate(), FMI2_OK);
}

#[test]
fn a_model_error_leads_to_state_error_and_reset_recovers() {
    let f = Fmu::ready("error");
    assert_eq!(f.set_integer(&[vr("fault")], &[2]), FMI2_OK);
    assert_eq!(f.step(0.0, 0.1), FMI2_ERROR);
    assert!(f.last().starts_with(
        "fmi2DoStep: step from 0 by 0.1 failed: fault = 2 asks for an error; the instance is now in state Error"
    ));
    assert_eq!(f.terminate(), FMI2_ERROR);
    assert_eq!(f.get_real(&[vr("x")]).0, FMI2_OK, "values stay readable for debugging");
    assert_eq!(f.reset(), FMI2_OK);
    assert_eq!(f.get_integer(&[vr("fault")]).0, FMI2_ERROR, "Instantiated again: no get");
    assert_eq!(f.setup(None, 0.0, None), FMI2_OK);
    assert_eq!(f.enter(), FMI2_OK);
    assert_eq!(f.get_integer(&[vr("fault")]), (FMI2_OK, vec![0]), "start value restored");
}

#[test]
fn the_model_may_end_the_simulation() {
    let f = Fmu::ready("end");
    assert_eq!(f.set_integer(&[vr("fault")], &[3]), FMI2_OK);
    assert_eq!(f.step(0.0, 0.1), FMI2_DISCARD);
    assert_eq!(f.terminated(), (FMI2_OK, true));
    assert_eq!(f.last_successful_time(), (FMI2_OK, 0.0));
    assert_eq!(f.terminate(), FMI2_OK);
}

#[test]
fn reset_restores_start_values_and_time_so_a_rerun_is_identical() {
    let f = Fmu::new("reset");
    let run = |k: f64| {
        assert_eq!(f.set_real(&[vr("k")], &[k]), FMI2_OK);
        assert_eq!(f.setup(None, 0.0, None), FMI2_OK);
        assert_eq!(f.enter(), FMI2_OK);
        assert_eq!(f.exit(), FMI2_OK);
        let mut out = Vec::new();
        for n in 0..20 {
            assert_eq!(f.set_real(&[vr("u")], &[(n as f64).sin()]), FMI2_OK);
            assert_eq!(f.step(n as f64 * 0.05, 0.05), FMI2_OK);
            out.push(f.outputs());
        }
        out
    };
    let first = run(1.5);
    assert_eq!(f.reset(), FMI2_OK);
    assert_eq!(f.setup(None, 0.0, None), FMI2_OK);
    assert_eq!(f.enter(), FMI2_OK);
    assert_eq!(f.get_real(&[vr("k"), vr("u")]).1, vec![1.0, 0.0], "start values are back");
    assert_eq!(f.reset(), FMI2_OK);
    assert_eq!(run(1.5), first);
}

#[test]
fn instantiate_checks_guid_type_name_and_parses_the_resource_uri() {
    let bad = instantiate("g", FMI2_CO_SIMULATION, "{00000000-0000-0000-0000-000000000000}", None, false);
    assert!(bad.c.is_null());
    assert!(bad
        .last()
        .starts_with("fmi2Instantiate: fmuGUID {00000000-0000-0000-0000-000000000000} does not match this binary's {"));
    assert_eq!(bad.entries()[0].instance, "g");
    let me = instantiate("m", FMI2_MODEL_EXCHANGE, &guid(), None, false);
    assert!(me.c.is_null());
    assert_eq!(
        me.last(),
        "fmi2Instantiate: fmuType fmi2ModelExchange is not supported: this FMU implements co-simulation only"
    );
    let unnamed = instantiate("", FMI2_CO_SIMULATION, &guid(), None, false);
    assert!(unnamed.c.is_null());
    assert_eq!(unnamed.last(), "fmi2Instantiate: instanceName is NULL or empty");

    let dir = std::env::temp_dir().join(format!("md res {}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("label.txt"), "from a file\n").unwrap();
    let uri = format!("file://{}", dir.display()).replace(' ', "%20");
    let f = instantiate("r", FMI2_CO_SIMULATION, &guid(), Some(&uri), false);
    assert!(!f.c.is_null(), "{:?}", f.messages());
    assert_eq!(f.setup(None, 0.0, None), FMI2_OK);
    assert_eq!(f.enter(), FMI2_OK);
    assert_eq!(f.exit(), FMI2_OK);
    assert_eq!(f.get_string(&[vr("status")]).1, vec!["dahlquist ok (from a file)"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_resource_location_given_but_unusable_fails_instantiate_and_none_warns() {
    let refused = |uri: &str, why: &str| {
        let f = instantiate("r", FMI2_CO_SIMULATION, &guid(), Some(uri), false);
        assert!(f.c.is_null(), "{uri} accepted");
        assert!(f.last().starts_with("fmi2Instantiate: fmuResourceLocation unusable: "), "{:?}", f.messages());
        assert!(f.last().contains(why), "{uri}: {:?}", f.messages());
    };
    refused("http://example.invalid/r", "`http://example.invalid/r` is not a file: URI");
    let missing = std::env::temp_dir().join(format!("md no such folder {}", std::process::id()));
    let missing_uri = format!("file://{}", missing.display()).replace(' ', "%20");
    refused(&missing_uri, &format!("{} (from `{missing_uri}`): No such file", missing.display()));
    let file = std::env::temp_dir().join(format!("md-res-file-{}", std::process::id()));
    std::fs::write(&file, "not a folder").unwrap();
    refused(&format!("file://{}", file.display()), "is not a folder");
    std::fs::remove_file(&file).unwrap();

    for none in [None, Some("")] {
        let f = instantiate("n", FMI2_CO_SIMULATION, &guid(), none, true);
        assert!(!f.c.is_null(), "{none:?}: {:?}", f.messages());
        let warning = f.entries().into_iter().find(|e| e.status == FMI2_WARNING).expect("a warning");
        assert!(warning.message.contains("no fmuResourceLocation given"), "{}", warning.message);
    }
}

#[test]
fn logging_honours_categories_and_always_reports_errors() {
    let quiet = Fmu::ready("quiet");
    assert!(quiet.messages().is_empty(), "loggingOn=false: no events {:?}", quiet.messages());
    assert_eq!(quiet.step(1.0, 0.1), FMI2_ERROR);
    assert_eq!(quiet.entries().len(), 1, "errors are always reported");
    assert_eq!(quiet.entries()[0].category, "logStatusError");
    assert_eq!(quiet.entries()[0].status, FMI2_ERROR);

    let f = Fmu::new("loud");
    assert_eq!(f.debug_logging(true, &["logEvents"]), FMI2_OK);
    assert_eq!(f.setup(None, 0.0, None), FMI2_OK);
    assert_eq!(f.enter(), FMI2_OK);
    assert_eq!(f.last(), "fmi2EnterInitializationMode: state InitializationMode");
    assert_eq!(f.entries().last().unwrap().category, "logEvents");
    assert_eq!(f.debug_logging(false, &[]), FMI2_OK);
    f.clear();
    assert_eq!(f.exit(), FMI2_OK);
    assert!(f.messages().is_empty());
    // A message is never used as the format: '%' arrives literally.
    assert_eq!(f.debug_logging(true, &["%s%n%d"]), FMI2_ERROR);
    let e = f.entries().pop().unwrap();
    assert_eq!(e.format, "%s");
    assert!(
        e.message.starts_with("fmi2SetDebugLogging: unknown log category `%s%n%d` (known: logEvents,"),
        "{}",
        e.message
    );
    assert_eq!(e.instance, "loud");
    assert_eq!(f.debug_logging(true, &["logAll"]), FMI2_OK);
    assert_eq!(f.terminate(), FMI2_OK);
    assert!(f.last().starts_with("fmi2Terminate: terminated at t = 0"));
}

#[test]
fn unsupported_functions_say_so() {
    let f = Fmu::ready("unsupported");
    let vrs = [vr("x")];
    let mut out = [0.0];
    let s = unsafe {
        dahlquist::__fmi2_exports::fmi2GetDirectionalDerivative(
            f.c,
            vrs.as_ptr(),
            1,
            vrs.as_ptr(),
            1,
            [1.0].as_ptr(),
            out.as_mut_ptr(),
        )
    };
    assert_eq!(s, FMI2_ERROR);
    assert_eq!(f.last(), "fmi2GetDirectionalDerivative: not supported: providesDirectionalDerivative=\"false\"");
    let s = unsafe {
        dahlquist::__fmi2_exports::fmi2SetRealInputDerivatives(f.c, vrs.as_ptr(), 1, [1].as_ptr(), [0.0].as_ptr())
    };
    assert_eq!(s, FMI2_ERROR);
    let mut status = 0;
    let s = unsafe { dahlquist::__fmi2_exports::fmi2GetStatus(f.c, FMI2_DO_STEP_STATUS, &mut status) };
    assert_eq!(s, FMI2_ERROR);
    assert!(f.last().contains("fmi2DoStep is synchronous here"));
    let version = unsafe { std::ffi::CStr::from_ptr(dahlquist::__fmi2_exports::fmi2GetVersion()) };
    assert_eq!(version.to_str().unwrap(), "2.0");
    let platform = unsafe { std::ffi::CStr::from_ptr(dahlquist::__fmi2_exports::fmi2GetTypesPlatform()) };
    assert_eq!(platform.to_str().unwrap(), "default");
}

#[test]
fn the_exported_document_is_the_tables_xml() {
    let mut len = 0usize;
    let f = dahlquist::__fmi2_exports::modeldescription_export_document;
    assert_eq!(unsafe { f(0, std::ptr::null_mut(), 0, &mut len) }, 0);
    let mut buf = vec![0u8; len];
    assert_eq!(unsafe { f(0, buf.as_mut_ptr(), len, &mut len) }, 0);
    let xml = String::from_utf8(buf).unwrap();
    assert!(xml.contains(&format!("guid=\"{}\"", guid())));
    assert!(xml.contains(&format!("modelIdentifier=\"{}\"", common::model_identifier())));
    assert_eq!(unsafe { f(7, std::ptr::null_mut(), 0, &mut len) }, 2, "unknown document");
}
