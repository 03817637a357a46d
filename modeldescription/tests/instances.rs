//! Several instances per process, instances used from other threads, and panics that must
//! not cross the C boundary.

mod common;
#[path = "../examples/dahlquist.rs"]
#[allow(dead_code)]
mod dahlquist;

use std::ffi::CString;
use std::ptr;

use common::{callbacks, closed_form, vr, Fmu, Log};
use modeldescription::ffi::*;
use modeldescription::{api, Declarations, DefaultExperiment, Description, Experiment};
use modeldescription::{Model, ModelInfo, Setup, StepError};

fn run_to_one(f: &Fmu, k: f64) {
    assert_eq!(f.set_real(&[vr("k")], &[k]), FMI2_OK);
    for n in 0..20 {
        assert_eq!(f.step(n as f64 * 0.05, 0.05), FMI2_OK, "{}", f.last());
    }
}

#[test]
fn two_instances_with_different_parameters_do_not_interfere() {
    let a = Fmu::ready("a");
    let b = Fmu::ready("b");
    assert_eq!(a.set_real(&[vr("k")], &[0.5]), FMI2_OK);
    assert_eq!(b.set_real(&[vr("k")], &[4.0]), FMI2_OK);
    for n in 0..20 {
        let t = n as f64 * 0.05;
        assert_eq!(a.step(t, 0.05), FMI2_OK);
        assert_eq!(b.step(t, 0.05), FMI2_OK);
    }
    assert!((a.real("x") - closed_form(1.0, 0.5, 0.0, 1.0)).abs() < 1e-14);
    assert!((b.real("x") - closed_form(1.0, 4.0, 0.0, 1.0)).abs() < 1e-14);
    assert!(a.entries().iter().all(|e| e.instance == "a"));
}

#[test]
fn an_instance_works_from_another_thread_and_instances_run_in_parallel() {
    let created_here = Fmu::ready("moved");
    let moved = std::thread::spawn(move || {
        run_to_one(&created_here, 2.0);
        created_here.real("x")
    })
    .join()
    .unwrap();
    assert!((moved - closed_form(1.0, 2.0, 0.0, 1.0)).abs() < 1e-14);

    let handles: Vec<_> = (1..=4)
        .map(|i| {
            std::thread::spawn(move || {
                let f = Fmu::ready(&format!("t{i}"));
                for _ in 0..50 {
                    assert_eq!(f.reset(), FMI2_OK);
                    assert_eq!(f.setup(None, 0.0, None), FMI2_OK);
                    assert_eq!(f.enter(), FMI2_OK);
                    assert_eq!(f.exit(), FMI2_OK);
                    run_to_one(&f, i as f64);
                }
                (i, f.real("x"))
            })
        })
        .collect();
    for h in handles {
        let (i, x) = h.join().unwrap();
        assert!((x - closed_form(1.0, i as f64, 0.0, 1.0)).abs() < 1e-14, "thread {i}");
    }
}

/// A model that panics where asked, to check that no panic crosses the C boundary.
#[derive(Default)]
struct Panicky {
    when: i32,
    y: f64,
}

impl Model for Panicky {
    const INFO: ModelInfo = ModelInfo {
        model_name: "panicky",
        model_identifier: "panicky",
        description: "",
        author: "",
        version: "1",
        default_experiment: DefaultExperiment { start_time: 0.0, stop_time: None, step_size: None, tolerance: None },
        max_internal_steps: None,
    };
    fn declare(t: &mut Declarations<Self>) {
        t.integer("when", |m| &mut m.when).input().start(0);
        t.real("y", |m| &mut m.y).output().depends_on(&[]);
    }
    fn new(_: &Setup<'_>) -> Result<Self, String> {
        Ok(Panicky::default())
    }
    fn initialize(&mut self, _: &Experiment) -> Result<(), String> {
        if self.when == 1 {
            panic!("boom in initialize");
        }
        Ok(())
    }
    fn do_step(&mut self, _: f64, _: f64) -> Result<(), StepError> {
        if self.when == 2 {
            panic!("boom at step {}", self.y);
        }
        self.y += 1.0;
        Ok(())
    }
    fn save_state(&self, _: &mut Vec<u8>) {}
    fn load_state(&mut self, _: &[u8]) -> Result<(), String> {
        Ok(())
    }
}

#[test]
fn a_panic_becomes_fmi2error_with_a_log_line_and_reset_recovers() {
    let log = Log::default();
    let cb = callbacks(&log);
    let guid = CString::new(Description::<Panicky>::of_model().unwrap().guid()).unwrap();
    let name = CString::new("p").unwrap();
    unsafe {
        let c = api::instantiate::<Panicky>(name.as_ptr(), FMI2_CO_SIMULATION, guid.as_ptr(), ptr::null(), &cb, 0, 0);
        assert!(!c.is_null());
        let when = [0u32];
        assert_eq!(api::set_integer::<Panicky>(c, when.as_ptr(), 1, [2].as_ptr()), FMI2_OK);
        assert_eq!(api::setup_experiment::<Panicky>(c, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
        assert_eq!(api::enter_initialization_mode::<Panicky>(c), FMI2_OK);
        assert_eq!(api::exit_initialization_mode::<Panicky>(c), FMI2_OK);
        assert_eq!(api::do_step::<Panicky>(c, 0.0, 1.0, 0), FMI2_ERROR);
        let last = log.0.lock().unwrap().last().unwrap().message.clone();
        assert_eq!(last, "fmi2DoStep: the model panicked: boom at step 0; the instance is now in state Error (call fmi2Reset or fmi2FreeInstance)");
        assert_eq!(api::do_step::<Panicky>(c, 0.0, 1.0, 0), FMI2_ERROR, "state Error");
        assert_eq!(api::reset::<Panicky>(c), FMI2_OK);
        assert_eq!(api::set_integer::<Panicky>(c, when.as_ptr(), 1, [1].as_ptr()), FMI2_OK);
        assert_eq!(api::enter_initialization_mode::<Panicky>(c), FMI2_OK);
        assert_eq!(api::exit_initialization_mode::<Panicky>(c), FMI2_ERROR);
        assert!(log.0.lock().unwrap().last().unwrap().message.contains("boom in initialize"));
        api::free_instance::<Panicky>(c);
    }
}
