//! Drives a plant FMU crate's generated `fmi2*` functions as an importer would. Shared by the
//! FMU crates' tests (each includes this file with `#[path]`); [`fmi_api!`] collects one
//! crate's entry points.
#![allow(dead_code)] // each FMU's tests use a different subset

use std::ffi::CString;
use std::ptr;

use modeldescription::ffi::*;
use modeldescription::fmustate::{self, LayerState};
use modeldescription::importer::{callbacks, Log};
use modeldescription::{Description, Model, Value, VarType};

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
    pub set_boolean:
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Boolean) -> fmi2Status,
    pub get_state: unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status,
    pub set_state: unsafe extern "C" fn(fmi2Component, fmi2FMUstate) -> fmi2Status,
    pub free_state: unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status,
    pub get_integer:
        unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Integer) -> fmi2Status,
    pub state_size: unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut usize) -> fmi2Status,
    pub serialize: unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut fmi2Byte, usize) -> fmi2Status,
    pub deserialize: unsafe extern "C" fn(fmi2Component, *const fmi2Byte, usize, *mut fmi2FMUstate) -> fmi2Status,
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
            set_boolean: e::fmi2SetBoolean,
            get_state: e::fmi2GetFMUstate,
            set_state: e::fmi2SetFMUstate,
            free_state: e::fmi2FreeFMUstate,
            get_integer: e::fmi2GetInteger,
            state_size: e::fmi2SerializedFMUstateSize,
            serialize: e::fmi2SerializeFMUstate,
            deserialize: e::fmi2DeSerializeFMUstate,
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
        Self::with_resources(api, None).unwrap_or_else(|log| panic!("{log:?}"))
    }

    /// Instantiated with `resource_location` (`None`: NULL), logging on; `Err` with the log
    /// lines if `fmi2Instantiate` returned NULL.
    pub fn with_resources(api: Api, resource_location: Option<&str>) -> Result<Self, Vec<String>> {
        let desc = Description::<M>::of_model().expect("the table is valid");
        let log = Box::new(Log::default());
        let cb = callbacks(&log);
        let name = CString::new("test").unwrap();
        let guid = CString::new(desc.guid()).unwrap();
        let res = resource_location.map(|r| CString::new(r).unwrap());
        let res_ptr = res.as_ref().map_or(ptr::null(), |r| r.as_ptr());
        let c = unsafe { (api.instantiate)(name.as_ptr(), FMI2_CO_SIMULATION, guid.as_ptr(), res_ptr, &cb, 0, 1) };
        let fmu = Fmu { api, c, desc, log };
        if fmu.c.is_null() {
            let lines = fmu.messages();
            std::mem::forget(fmu); // nothing to free
            return Err(lines);
        }
        Ok(fmu)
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

    /// Sets up at 0, enters and exits initialization: the first status that is not OK.
    pub fn try_initialize(&self) -> fmi2Status {
        let st = unsafe { (self.api.setup)(self.c, 0, 0.0, 0.0, 0, 0.0) };
        if st != FMI2_OK {
            return st;
        }
        let st = unsafe { (self.api.enter)(self.c) };
        if st != FMI2_OK {
            return st;
        }
        unsafe { (self.api.exit)(self.c) }
    }

    /// The instance, for calls the helpers do not wrap.
    pub fn component(&self) -> fmi2Component {
        self.c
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

    pub fn set_bool(&self, name: &str, value: bool) {
        let vr = self.vr(name);
        self.ok(unsafe { (self.api.set_boolean)(self.c, &vr, 1, &fmi2Boolean::from(value)) });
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

/// Values a fuzzer writes into a restored state: NaN, infinities, huge, tiny, negative.
pub const BAD_REALS: [f64; 8] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300, 1e-300, -1.0, 1e6];
/// Integers a fuzzer writes.
pub const BAD_INTEGERS: [i32; 4] = [i32::MIN, -1, 7, i32::MAX];

impl<M: Model> Fmu<M> {
    pub fn get_integer(&self, name: &str) -> i32 {
        let vr = self.vr(name);
        let mut v = 0;
        self.ok(unsafe { (self.api.get_integer)(self.c, &vr, 1, &mut v) });
        v
    }

    /// The current FMU state, serialized.
    pub fn state_bytes(&self) -> Vec<u8> {
        let s = self.save();
        let mut size = 0usize;
        self.ok(unsafe { (self.api.state_size)(self.c, s, &mut size) });
        let mut buf = vec![0u8; size];
        self.ok(unsafe { (self.api.serialize)(self.c, s, buf.as_mut_ptr() as *mut fmi2Byte, size) });
        self.free_state(s);
        buf
    }

    /// Deserializes `bytes` and sets the state: the first status that is not OK, or OK.
    pub fn restore_bytes(&self, bytes: &[u8]) -> fmi2Status {
        let mut s: fmi2FMUstate = ptr::null_mut();
        let st = unsafe { (self.api.deserialize)(self.c, bytes.as_ptr() as *const fmi2Byte, bytes.len(), &mut s) };
        if st != FMI2_OK {
            return st;
        }
        let st = unsafe { (self.api.set_state)(self.c, s) };
        self.free_state(s);
        st
    }

    /// Every Real variable's value (bits), read without asserting the status.
    pub fn all_reals(&self) -> Vec<u64> {
        let vrs: Vec<u32> =
            self.desc.variables.iter().filter(|v| v.var_type == VarType::Real).map(|v| v.value_reference).collect();
        let mut out = vec![0.0; vrs.len()];
        unsafe { (self.api.get_real)(self.c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        out.iter().map(|x| x.to_bits()).collect()
    }

    /// Names of the Real variables that are not finite now.
    pub fn non_finite(&self) -> Vec<String> {
        let reals = self.desc.variables.iter().filter(|v| v.var_type == VarType::Real);
        reals
            .zip(self.all_reals())
            .filter(|(_, b)| !f64::from_bits(*b).is_finite())
            .map(|(v, _)| v.name.clone())
            .collect()
    }

    /// Every way a fuzzer edits the serialized state `good` (the checksum recomputed): each
    /// Real variable and each 8-byte window of the model's own bytes set to each of
    /// [`BAD_REALS`], each Integer variable to each of [`BAD_INTEGERS`], each time of the
    /// layer to each of [`BAD_REALS`]. Each case must be refused with a log line and change
    /// nothing, or be accepted and then take `steps` steps of `h` in bounded time, each OK
    /// (or a logged discard) with every Real finite. Returns (refused, accepted).
    pub fn abuse_state(&self, good: &[u8], h: f64, steps: usize) -> (usize, usize) {
        let types: Vec<_> = self.desc.variables.iter().map(|v| v.var_type).collect();
        let d = fmustate::decode(self.desc.guid(), &types, good).expect("a good state");
        let mut cases: Vec<(String, Vec<u8>)> = Vec::new();
        let encode = |layer: &LayerState, values: &[Value], model: &[u8]| {
            fmustate::encode(self.desc.guid(), layer, values, model)
        };
        for (vr, v) in d.values.iter().enumerate() {
            let name = &self.desc.variables[vr].name;
            let bad: Vec<Value> = match v {
                Value::Real(_) => BAD_REALS.iter().map(|&x| Value::Real(x)).collect(),
                Value::Integer(_) => BAD_INTEGERS.iter().map(|&i| Value::Integer(i)).collect(),
                _ => continue,
            };
            for b in bad {
                let mut values = d.values.clone();
                values[vr] = b.clone();
                cases.push((format!("{name} = {b:?}"), encode(&d.layer, &values, d.model)));
            }
        }
        for at in 0..d.model.len().saturating_sub(7) {
            for x in BAD_REALS {
                let mut model = d.model.to_vec();
                model[at..at + 8].copy_from_slice(&x.to_le_bytes());
                cases.push((format!("model bytes {at}.. = {x}"), encode(&d.layer, &d.values, &model)));
            }
        }
        for x in BAD_REALS {
            let mut layers = vec![d.layer; 5];
            layers[0].time = x;
            layers[1].experiment.start_time = x;
            layers[2].experiment.stop_time = Some(x);
            layers[3].experiment.tolerance = Some(x);
            layers[4].last_successful_time = x;
            for (i, l) in layers.iter().enumerate() {
                cases.push((format!("layer field {i} = {x}"), encode(l, &d.values, d.model)));
            }
        }
        let (mut refused, mut accepted) = (0, 0);
        for (what, bytes) in &cases {
            assert_eq!(self.restore_bytes(good), FMI2_OK, "the good state restores: {:?}", self.messages());
            let before = self.all_reals();
            let lines = self.messages().len();
            if self.restore_bytes(bytes) != FMI2_OK {
                refused += 1;
                assert!(self.messages().len() > lines, "{what}: refused without a log line");
                assert_eq!(self.all_reals(), before, "{what}: a refused state changed a value");
                continue;
            }
            accepted += 1;
            let mut t = f64::from_bits(self.all_reals()[self.time_index()]);
            for k in 0..steps {
                let started = std::time::Instant::now();
                let st = self.step(t, h);
                assert!(started.elapsed().as_secs_f64() < 1.0, "{what}: step {k} took {:?}", started.elapsed());
                assert!(
                    st == FMI2_OK || st == FMI2_DISCARD,
                    "{what}: step {k} gave {st}: {:?}",
                    self.messages().last()
                );
                assert!(self.non_finite().is_empty(), "{what}: step {k}: non-finite {:?}", self.non_finite());
                if st != FMI2_OK {
                    break;
                }
                t += h;
            }
        }
        (refused, accepted)
    }

    fn time_index(&self) -> usize {
        let mut reals = self.desc.variables.iter().filter(|v| v.var_type == VarType::Real);
        reals.position(|v| v.name == "time").expect("a time variable")
    }
}

/// A fresh folder holding `files` (name, text), and its file URI: an FMU's `resources/`
/// as a user who edited a data file leaves it.
pub fn resource_folder(tag: &str, files: &[(&str, String)]) -> (std::path::PathBuf, String) {
    let dir = std::env::temp_dir().join(format!("fmu-res-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    for (name, text) in files {
        std::fs::write(dir.join(name), text).unwrap();
    }
    let uri = format!("file://{}", dir.display());
    (dir, uri)
}

/// `json` with the value at `pointer` (a JSON pointer) replaced.
pub fn edit_json(json: &str, pointer: &str, value: serde_json::Value) -> String {
    let mut v: serde_json::Value = serde_json::from_str(json).unwrap();
    *v.pointer_mut(pointer).unwrap_or_else(|| panic!("no {pointer}")) = value;
    v.to_string()
}

/// The resource checks every FMU makes at `fmi2Instantiate`, for the data files `files`
/// (name, shipped text) of model `M`: no resources at all gives the compiled-in data with a
/// warning; a folder given but missing, a file missing from it, a file with a number out of
/// range (`bad`: the file, a JSON pointer, the value and the field path the error names)
/// each make it fail with a log line naming the path and the reason.
pub fn check_resources<M: Model>(api: impl Fn() -> Api, files: &[(&str, &str)], bad: (&str, &str, f64, &str)) {
    let tag = M::INFO.model_identifier;
    for none in [None, Some("")] {
        let fmu = Fmu::<M>::with_resources(api(), none).unwrap_or_else(|l| panic!("{none:?}: {l:?}"));
        assert!(
            fmu.messages().iter().any(|m| m.contains("no fmuResourceLocation given") && m.contains("compiled-in")),
            "{none:?}: {:?}",
            fmu.messages()
        );
    }
    let all: Vec<(&str, String)> = files.iter().map(|(n, t)| (*n, t.to_string())).collect();
    let (dir, uri) = resource_folder(tag, &all);
    Fmu::<M>::with_resources(api(), Some(&uri)).unwrap_or_else(|l| panic!("the shipped files: {l:?}"));
    let refused = |uri: &str, why: &str| {
        let log = Fmu::<M>::with_resources(api(), Some(uri)).err().unwrap_or_else(|| panic!("{uri} accepted ({why})"));
        assert!(log.iter().any(|m| m.starts_with("fmi2Instantiate: ") && m.contains(why)), "{why}: {log:?}");
    };
    refused(&format!("{uri}-missing"), &format!("{}-missing", dir.display()));
    refused("http://example.invalid/resources", "is not a file: URI");
    for (name, _) in files {
        let (sub, sub_uri) = resource_folder(
            &format!("{tag}-no-{name}"),
            &all.iter().filter(|(n, _)| n != name).cloned().collect::<Vec<_>>(),
        );
        refused(&sub_uri, &format!("cannot read {}", sub.join(name).display()));
        std::fs::remove_dir_all(&sub).unwrap();
    }
    let (file, pointer, value, field) = bad;
    let text = files.iter().find(|(n, _)| *n == file).expect("the bad file is one of them").1;
    std::fs::write(dir.join(file), edit_json(text, pointer, serde_json::json!(value))).unwrap();
    refused(&uri, &format!("{}: field `{field}` = {value} is outside its range", dir.join(file).display()));
    std::fs::remove_dir_all(&dir).unwrap();
}
