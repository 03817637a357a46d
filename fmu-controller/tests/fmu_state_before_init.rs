//! FMI 2.0 allows `fmi2GetFMUstate` and `fmi2SetFMUstate` in Instantiated and Initialization
//! Mode (the standard's table of allowed calls). A state taken there must restore, and the
//! instance must then run as a fresh one does — here checked through the FMU's own entry
//! points, in process (`tests/python/test_controller_fmu.py` checks the same through fmpy
//! with the log lines).

use std::ffi::CString;
use std::ptr;

use modeldescription::ffi::*;
use modeldescription::Description;
use teleop_controller::{__fmi2_exports as fmi, TeleopController};
use teleop_core::{Controller, TickInputs};

const TS: f64 = 0.001;

struct Instance(fmi2Component);

impl Drop for Instance {
    fn drop(&mut self) {
        // SAFETY: a live instance, freed once.
        unsafe { fmi::fmi2FreeInstance(self.0) }
    }
}

fn instantiate() -> Instance {
    let d = Description::<TeleopController>::of_model().expect("the table");
    let guid = CString::new(d.guid()).expect("GUID");
    let name = CString::new("early").expect("name");
    // No logger: the statuses say enough here (fmpy's test shows the messages).
    let cb = fmi2CallbackFunctions {
        logger: None,
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: ptr::null_mut(),
    };
    // SAFETY: valid strings and callbacks; a NULL resource location selects the compiled-in data.
    let c = unsafe { fmi::fmi2Instantiate(name.as_ptr(), FMI2_CO_SIMULATION, guid.as_ptr(), ptr::null(), &cb, 0, 0) };
    assert!(!c.is_null(), "fmi2Instantiate");
    Instance(c)
}

fn x_sd_after_steps(f: &Instance, n: usize) -> Vec<[f64; 3]> {
    let d = Description::<TeleopController>::of_model().expect("the table");
    let x: Vec<u32> = (1..=3).map(|i| d.value_reference(&format!("x_sd[{i}]")).expect("x_sd")).collect();
    let q1 = d.value_reference("master.q[1]").expect("master.q[1]");
    let home = Controller::from_defaults().master().params.home;
    (0..n)
        .map(|k| {
            let q = home[0] + 1e-4 * k as f64;
            let mut out = [0.0; 3];
            // SAFETY: a live instance; counts match the slices.
            unsafe {
                assert_eq!(fmi::fmi2SetReal(f.0, &q1, 1, &q), FMI2_OK);
                assert_eq!(fmi::fmi2DoStep(f.0, k as f64 * TS, TS, 1), FMI2_OK, "step {k}");
                assert_eq!(fmi::fmi2GetReal(f.0, x.as_ptr(), 3, out.as_mut_ptr()), FMI2_OK);
            }
            out
        })
        .collect()
}

/// teleop-core's targets for the same inputs (slave at its home, master joint 1 turning).
fn core_x_sd(n: usize) -> Vec<[f64; 3]> {
    let mut ctl = Controller::from_defaults();
    let home = ctl.master().params.home;
    let qs = ctl.slave().home_joints().expect("home").q;
    let theta = ctl.slave().five_bar().actuators_from_joints(&qs);
    (0..n)
        .map(|k| {
            let mut master_q = home;
            master_q[0] += 1e-4 * k as f64;
            let inp = TickInputs { master_q, slave_theta: theta, enable: true, ..Default::default() };
            ctl.step(&inp).x_sd
        })
        .collect()
}

#[test]
fn a_state_taken_before_initialization_restores_and_runs_as_a_fresh_instance() {
    let f = instantiate();
    let mut instantiated: fmi2FMUstate = ptr::null_mut();
    let mut initializing: fmi2FMUstate = ptr::null_mut();
    // SAFETY: a live instance and out-pointers to locals.
    unsafe {
        assert_eq!(fmi::fmi2GetFMUstate(f.0, &mut instantiated), FMI2_OK);
        assert_eq!(fmi::fmi2SetupExperiment(f.0, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
        assert_eq!(fmi::fmi2EnterInitializationMode(f.0), FMI2_OK);
        assert_eq!(fmi::fmi2GetFMUstate(f.0, &mut initializing), FMI2_OK);
        assert_eq!(fmi::fmi2ExitInitializationMode(f.0), FMI2_OK);
    }
    let want = core_x_sd(20);
    assert_eq!(x_sd_after_steps(&f, 20), want);
    // SAFETY: as above; the states belong to this instance.
    unsafe {
        assert_eq!(fmi::fmi2SetFMUstate(f.0, initializing), FMI2_OK, "state of Initialization Mode");
        assert_eq!(fmi::fmi2ExitInitializationMode(f.0), FMI2_OK);
    }
    assert_eq!(x_sd_after_steps(&f, 20), want);
    // SAFETY: as above.
    unsafe {
        assert_eq!(fmi::fmi2SetFMUstate(f.0, instantiated), FMI2_OK, "state of Instantiated");
        assert_eq!(fmi::fmi2SetupExperiment(f.0, 0, 0.0, 0.0, 0, 0.0), FMI2_OK);
        assert_eq!(fmi::fmi2EnterInitializationMode(f.0), FMI2_OK);
        assert_eq!(fmi::fmi2ExitInitializationMode(f.0), FMI2_OK);
    }
    assert_eq!(x_sd_after_steps(&f, 20), want);
    // SAFETY: as above; each state freed once.
    unsafe {
        assert_eq!(fmi::fmi2FreeFMUstate(f.0, &mut instantiated), FMI2_OK);
        assert_eq!(fmi::fmi2FreeFMUstate(f.0, &mut initializing), FMI2_OK);
    }
}
