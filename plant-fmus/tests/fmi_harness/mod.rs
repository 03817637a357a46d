//! Drives a plant FMU crate's generated `fmi2*` functions as an importer would. Shared by the
//! FMU crates' tests (each includes this file with `#[path]`); [`fmi_api!`] collects one
//! crate's entry points.
#![allow(dead_code)] // each FMU's tests use a different subset

use std::ffi::CString;
use std::ptr;

use modeldescription::ffi::*;
use modeldescription::importer::{callbacks, Log};
use modeldescription::{Description, Model};

/// The entry points of one FMU crate.
pub struct Api {
    pub instantiate: unsafe extern "C" fn(
        fmi2String,
        fmi2Type,
        fmi2String,
        fmi2String,
        *const fmi2CallbackFunctions,
        fmi2Boolean,
        fmi2Boolean,
    ) -> fmi2Component,
    pub free: unsafe extern "C" fn(fmi2Component),
    pub setup:
        unsafe extern "C" fn(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real) -> fmi2Status,
    pub enter: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub exit: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub reset: unsafe extern "C" fn(fmi2Component) -> fmi2Status,
    pub do_step: unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status,
    pub get_real: unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Real) -> fmi2Status,
    pub get_boolean:
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Boolean) -> fmi2Status,
    pub set_real: unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Real) -> fmi2Status,
    pub set_integer:
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Integer) -> fmi2Status,
    pub get_state: unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status,
    pub set_state: unsafe extern "C" fn(fmi2Component, fmi2FMUstate) -> fmi2Status,
    pub free_state: unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status,
}

/// The [`Api`] of the crate whose generated module is `$exports` (`crate::__fmi2_exports`).
#[macro_export]
macro_rules! fmi_api {
    ($exports:path) => {{
        use $exports as e;
        $crate::harness::Api {
            instantiate: e::fmi2Instantiate,
            free: e::fmi2FreeInstance,
            setup: e::fmi2SetupExperiment,
            enter: e::fmi2EnterInitializationMode,
            exit: e::fmi2ExitInitializationMode,
            reset: e::fmi2Reset,
            do_step: e::fmi2DoStep,
            get_real: e::fmi2GetReal,
            get_boolean: e::fmi2GetBoolean,
            set_real: e::fmi2SetReal,
            set_integer: e::fmi2SetInteger,
            get_state: e::fmi2GetFMUstate,
            set_state: e::fmi2SetFMUstate,
            free_state: e::fmi2FreeFMUstate,
        }
    }};
}

/// One instance of model `M` through `api`; freed on drop.
pub struct Fmu<M: Model> {
    api: Api,
    c: fmi2Component,
    desc: Description<M>,
    log: Box<Log>,
}

impl<M: Model> Fmu<M> {
    /// Instantiated (no resource location: the compiled-in data).
    pub fn new(api: Api) -> Self {
        let desc = Description::<M>::of_model().expect("the table is valid");
        let log = Box::new(Log::default());
        let cb = callbacks(&log);
        let name = CString::new("test").unwrap();
        let guid = CString::new(desc.guid()).unwrap();
        let c = unsafe { (api.instantiate)(name.as_ptr(), FMI2_CO_SIMULATION, guid.as_ptr(), ptr::null(), &cb, 0, 0) };
        let fmu = Fmu { api, c, desc, log };
        assert!(!fmu.c.is_null(), "{:?}", fmu.messages());
        fmu
    }

    /// Instantiated, `params` set, set up at start time 0 and initialized.
    pub fn ready(api: Api, params: &[(&str, f64)]) -> Self {
        let fmu = Fmu::new(api);
        fmu.initialize(params);
        fmu
    }

    /// Sets `params`, sets up at 0 and initializes.
    pub fn initialize(&self, params: &[(&str, f64)]) {
        for (name, value) in params {
            self.set(name, *value);
        }
        self.ok(unsafe { (self.api.setup)(self.c, 0, 0.0, 0.0, 0, 0.0) });
        self.ok(unsafe { (self.api.enter)(self.c) });
        self.ok(unsafe { (self.api.exit)(self.c) });
    }

    pub fn messages(&self) -> Vec<String> {
        self.log.messages()
    }

    fn ok(&self, status: fmi2Status) {
        assert_eq!(status, FMI2_OK, "{:?}", self.messages());
    }

    pub fn vr(&self, name: &str) -> u32 {
        self.desc.value_reference(name).unwrap_or_else(|| panic!("no variable {name}"))
    }

    pub fn get(&self, name: &str) -> f64 {
        let vr = self.vr(name);
        let mut v = f64::NAN;
        self.ok(unsafe { (self.api.get_real)(self.c, &vr, 1, &mut v) });
        v
    }

    /// `name[1..=N]`.
    pub fn get_bool(&self, name: &str) -> bool {
        let vr = self.vr(name);
        let mut v: fmi2Boolean = 0;
        self.ok(unsafe { (self.api.get_boolean)(self.c, &vr, 1, &mut v) });
        v != 0
    }

    pub fn get_array<const N: usize>(&self, name: &str) -> [f64; N] {
        core::array::from_fn(|i| self.get(&format!("{name}[{}]", i + 1)))
    }

    pub fn set(&self, name: &str, value: f64) {
        let vr = self.vr(name);
        self.ok(unsafe { (self.api.set_real)(self.c, &vr, 1, &value) });
    }

    pub fn set_integer(&self, name: &str, value: i32) {
        self.ok(self.try_set_integer(name, value));
    }

    /// The status of `fmi2SetInteger` for one variable.
    pub fn try_set_integer(&self, name: &str, value: i32) -> fmi2Status {
        let vr = self.vr(name);
        unsafe { (self.api.set_integer)(self.c, &vr, 1, &value) }
    }

    pub fn set_array(&self, name: &str, values: &[f64]) {
        for (i, v) in values.iter().enumerate() {
            self.set(&format!("{name}[{}]", i + 1), *v);
        }
    }

    /// `fmi2DoStep(t, h)`'s status.
    pub fn step(&self, t: f64, h: f64) -> fmi2Status {
        unsafe { (self.api.do_step)(self.c, t, h, 1) }
    }

    /// `n` steps of `h` from `t0`, each of which must succeed; returns the end time.
    pub fn run(&self, t0: f64, h: f64, n: usize) -> f64 {
        for k in 0..n {
            self.ok(self.step(t0 + k as f64 * h, h));
        }
        t0 + n as f64 * h
    }

    pub fn reset(&self) {
        self.ok(unsafe { (self.api.reset)(self.c) });
    }

    pub fn save(&self) -> fmi2FMUstate {
        let mut s: fmi2FMUstate = ptr::null_mut();
        self.ok(unsafe { (self.api.get_state)(self.c, &mut s) });
        s
    }

    pub fn restore(&self, s: fmi2FMUstate) {
        self.ok(unsafe { (self.api.set_state)(self.c, s) });
    }

    pub fn free_state(&self, mut s: fmi2FMUstate) {
        self.ok(unsafe { (self.api.free_state)(self.c, &mut s) });
    }

    /// Every output as bits, for identity checks.
    pub fn outputs(&self, names: &[&str]) -> Vec<u64> {
        names.iter().map(|n| self.get(n).to_bits()).collect()
    }

    /// On an instance just initialized with `params` (and its inputs set): runs `warmup`
    /// steps of `h`, saves the FMU state, runs `n` more, restores and runs them again: both
    /// runs must give bit-identical `outputs`. Then `fmi2Reset` and the same initialization
    /// must give the outputs the instance started with.
    pub fn check_state_and_reset(&self, params: &[(&str, f64)], outputs: &[&str], h: f64, warmup: usize, n: usize) {
        let initial = self.outputs(outputs);
        let t = self.run(0.0, h, warmup);
        let saved = self.outputs(outputs);
        let s = self.save();
        self.run(t, h, n);
        let first = self.outputs(outputs);
        assert_ne!(first, saved, "the outputs should change over the run");
        self.restore(s);
        assert_eq!(self.outputs(outputs), saved, "restoring gives the saved outputs");
        self.run(t, h, n);
        assert_eq!(self.outputs(outputs), first, "the restored run repeats the first bit for bit");
        self.free_state(s);
        self.reset();
        self.initialize(params);
        assert_eq!(self.outputs(outputs), initial, "after reset and initialization: the start outputs");
    }
}

impl<M: Model> Drop for Fmu<M> {
    fn drop(&mut self) {
        unsafe { (self.api.free)(self.c) };
    }
}
