//! Executes a [`Case`] against an FMU's shared library through its C API, as an importer would,
//! and checks the contract every answer must keep:
//!
//! - the status is one of the five FMI statuses;
//! - a refusal (`fmi2Error`, `fmi2Fatal`, a NULL instance) comes with at least one log line;
//! - no Real read with `fmi2OK`/`fmi2Warning` is NaN or infinite, and after every accepted
//!   step all Reals read back finite;
//! - a refused `fmi2Set*` changes no value;
//! - a wrong GUID, an unsupported `fmuType` or an unusable resource location never gives an
//!   instance;
//! - no call takes longer than the call limit.
//!
//! It runs in a process of its own (`fmi-driver`), so a crash or a hang is seen by the parent
//! instead of taking the test harness down.

use std::ffi::{c_char, CString};
use std::ptr;
use std::time::{Duration, Instant};

use modeldescription::ffi::*;
use modeldescription::guid::fnv1a64;
use modeldescription::importer::{callbacks, Log};
use serde::{Deserialize, Serialize};

use crate::calls::{Call, Case, Edit, Guid, Resources, Time, Var, F};
use crate::fmu::{ModelInfo, Type};

/// What the driver reports.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Verdict {
    /// FMI calls made (a `Run` counts each step).
    pub calls: u64,
    /// How many calls answered each status (OK, Warning, Discard, Error, Fatal).
    pub statuses: [u64; 5],
    /// Broken promises, each naming the call.
    pub violations: Vec<String>,
}

type Instantiate = unsafe extern "C" fn(
    fmi2String,
    fmi2Type,
    fmi2String,
    fmi2String,
    *const fmi2CallbackFunctions,
    fmi2Boolean,
    fmi2Boolean,
) -> fmi2Component;
type Plain = unsafe extern "C" fn(fmi2Component) -> fmi2Status;
type Setup = unsafe extern "C" fn(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real) -> fmi2Status;
type Values<T> = unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, T) -> fmi2Status;
type DoStep = unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status;
type StateOut = unsafe extern "C" fn(fmi2Component, *mut fmi2FMUstate) -> fmi2Status;
type StateIn = unsafe extern "C" fn(fmi2Component, fmi2FMUstate) -> fmi2Status;
type StateSize = unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut usize) -> fmi2Status;
type Serialize_ = unsafe extern "C" fn(fmi2Component, fmi2FMUstate, *mut fmi2Byte, usize) -> fmi2Status;
type Deserialize_ = unsafe extern "C" fn(fmi2Component, *const fmi2Byte, usize, *mut fmi2FMUstate) -> fmi2Status;
type StatusOf<T> = unsafe extern "C" fn(fmi2Component, fmi2StatusKind, *mut T) -> fmi2Status;
type DebugLogging = unsafe extern "C" fn(fmi2Component, fmi2Boolean, usize, *const fmi2String) -> fmi2Status;

/// The entry points, looked up by name as an importer does.
struct Api {
    instantiate: Instantiate,
    free: unsafe extern "C" fn(fmi2Component),
    setup: Setup,
    enter: Plain,
    exit: Plain,
    terminate: Plain,
    reset: Plain,
    cancel: Plain,
    get_real: Values<*mut fmi2Real>,
    get_integer: Values<*mut fmi2Integer>,
    get_boolean: Values<*mut fmi2Boolean>,
    get_string: Values<*mut fmi2String>,
    set_real: Values<*const fmi2Real>,
    set_integer: Values<*const fmi2Integer>,
    set_boolean: Values<*const fmi2Boolean>,
    set_string: Values<*const fmi2String>,
    do_step: DoStep,
    get_state: StateOut,
    set_state: StateIn,
    free_state: StateOut,
    state_size: StateSize,
    serialize: Serialize_,
    deserialize: Deserialize_,
    status: StatusOf<fmi2Status>,
    real_status: StatusOf<fmi2Real>,
    integer_status: StatusOf<fmi2Integer>,
    boolean_status: StatusOf<fmi2Boolean>,
    string_status: StatusOf<fmi2String>,
    debug_logging: DebugLogging,
}

unsafe fn sym<T: Copy>(lib: &libloading::Library, name: &str) -> Result<T, String> {
    // SAFETY: the caller names the FMI 2.0 signature of `name`.
    unsafe { lib.get::<T>(name.as_bytes()) }.map(|s| *s).map_err(|e| format!("{name}: {e}"))
}

impl Api {
    unsafe fn load(lib: &libloading::Library) -> Result<Api, String> {
        unsafe {
            Ok(Api {
                instantiate: sym(lib, "fmi2Instantiate")?,
                free: sym(lib, "fmi2FreeInstance")?,
                setup: sym(lib, "fmi2SetupExperiment")?,
                enter: sym(lib, "fmi2EnterInitializationMode")?,
                exit: sym(lib, "fmi2ExitInitializationMode")?,
                terminate: sym(lib, "fmi2Terminate")?,
                reset: sym(lib, "fmi2Reset")?,
                cancel: sym(lib, "fmi2CancelStep")?,
                get_real: sym(lib, "fmi2GetReal")?,
                get_integer: sym(lib, "fmi2GetInteger")?,
                get_boolean: sym(lib, "fmi2GetBoolean")?,
                get_string: sym(lib, "fmi2GetString")?,
                set_real: sym(lib, "fmi2SetReal")?,
                set_integer: sym(lib, "fmi2SetInteger")?,
                set_boolean: sym(lib, "fmi2SetBoolean")?,
                set_string: sym(lib, "fmi2SetString")?,
                do_step: sym(lib, "fmi2DoStep")?,
                get_state: sym(lib, "fmi2GetFMUstate")?,
                set_state: sym(lib, "fmi2SetFMUstate")?,
                free_state: sym(lib, "fmi2FreeFMUstate")?,
                state_size: sym(lib, "fmi2SerializedFMUstateSize")?,
                serialize: sym(lib, "fmi2SerializeFMUstate")?,
                deserialize: sym(lib, "fmi2DeSerializeFMUstate")?,
                status: sym(lib, "fmi2GetStatus")?,
                real_status: sym(lib, "fmi2GetRealStatus")?,
                integer_status: sym(lib, "fmi2GetIntegerStatus")?,
                boolean_status: sym(lib, "fmi2GetBooleanStatus")?,
                string_status: sym(lib, "fmi2GetStringStatus")?,
                debug_logging: sym(lib, "fmi2SetDebugLogging")?,
            })
        }
    }
}

/// The driver of one FMU for one case.
pub struct Driver<'a> {
    info: &'a ModelInfo,
    api: Api,
    _lib: libloading::Library,
    log: Box<Log>,
    c: fmi2Component,
    time: f64,
    slots: [fmi2FMUstate; 4],
    bytes: Vec<u8>,
    limit: Duration,
    verdict: Verdict,
    /// The call being made, for the violation messages.
    what: String,
}

const WRONG_GUID: &str = "{00000000-0000-0000-0000-000000000000}";
/// Length of the trailing checksum of a serialized state.
const SEAL: usize = 8;

fn cstring(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).expect("no NUL left")
}

impl<'a> Driver<'a> {
    /// Opens the FMU's library; `limit` is the longest any one call may take.
    pub fn new(info: &'a ModelInfo, limit: Duration) -> Result<Driver<'a>, String> {
        let path = info.library();
        // SAFETY: loading runs the library's initialisers; ours has none of consequence.
        let lib = unsafe { libloading::Library::new(&path) }.map_err(|e| format!("{}: {e}", path.display()))?;
        let api = unsafe { Api::load(&lib) }?;
        Ok(Driver {
            info,
            api,
            _lib: lib,
            log: Box::new(Log::default()),
            c: ptr::null_mut(),
            time: 0.0,
            slots: [ptr::null_mut(); 4],
            bytes: Vec::new(),
            limit,
            verdict: Verdict::default(),
            what: String::new(),
        })
    }

    /// Runs every call of `case` and frees what is left.
    pub fn run(mut self, case: &Case) -> Verdict {
        for (k, call) in case.calls.iter().enumerate() {
            self.call(k, call);
        }
        self.free_instance();
        std::mem::take(&mut self.verdict)
    }

    fn log_len(&self) -> usize {
        self.log.0.lock().unwrap_or_else(|e| e.into_inner()).len()
    }

    fn violation(&mut self, text: String) {
        self.verdict.violations.push(format!("{}: {text}", self.what));
    }

    /// Makes one FFI call: times it, counts its status, checks the status is valid and that a
    /// refusal was logged.
    fn checked(&mut self, name: &str, f: impl FnOnce(&Api) -> fmi2Status) -> fmi2Status {
        let before = self.log_len();
        let had_instance = !self.c.is_null();
        let start = Instant::now();
        let status = f(&self.api);
        let took = start.elapsed();
        self.verdict.calls += 1;
        if took > self.limit {
            self.violation(format!(
                "{name} took {:.1} s (limit {:.1} s)",
                took.as_secs_f64(),
                self.limit.as_secs_f64()
            ));
        }
        match usize::try_from(status).ok().filter(|&s| s < 5) {
            Some(s) => self.verdict.statuses[s] += 1,
            None => self.violation(format!("{name} answered status {status}, which FMI 2.0 does not define")),
        }
        if (status == FMI2_ERROR || status == FMI2_FATAL) && had_instance && self.log_len() == before {
            self.violation(format!("{name} refused (status {status}) without a log line"));
        }
        status
    }

    fn vrs(&self, ty: Type, vars: &[Var]) -> Vec<u32> {
        let of: Vec<u32> = self.info.of_type(ty).map(|v| v.vr).collect();
        vars.iter()
            .map(|v| match v {
                Var::Index(k) if !of.is_empty() => of[*k as usize % of.len()],
                Var::Index(k) => u32::from(*k) + 1_000_000,
                Var::Name(n) => self.info.variables.iter().find(|v| &v.name == n).map_or(u32::MAX - 1, |v| v.vr),
                Var::Raw(r) => *r,
            })
            .collect()
    }

    fn all_reals(&mut self) -> Option<Vec<f64>> {
        let vrs: Vec<u32> = self.info.of_type(Type::Real).map(|v| v.vr).collect();
        let mut out = vec![f64::NAN; vrs.len()];
        let c = self.c;
        // SAFETY: arrays of the length passed.
        let s = unsafe { (self.api.get_real)(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s == FMI2_OK || s == FMI2_WARNING).then_some(out)
    }

    fn all_bits<T: Copy + Default + PartialEq>(&mut self, ty: Type, get: Values<*mut T>) -> Option<Vec<T>> {
        let vrs: Vec<u32> = self.info.of_type(ty).map(|v| v.vr).collect();
        let mut out = vec![T::default(); vrs.len()];
        let c = self.c;
        // SAFETY: arrays of the length passed.
        let s = unsafe { get(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) };
        (s == FMI2_OK || s == FMI2_WARNING).then_some(out)
    }

    /// Reads every Real and flags the non-finite ones; `must_read`: the state allows
    /// `fmi2GetReal` for certain (after a step), so a refusal is a finding too.
    fn check_finite(&mut self, after: &str, must_read: bool) {
        if self.c.is_null() {
            return;
        }
        let names: Vec<(u32, String)> = self.info.of_type(Type::Real).map(|v| (v.vr, v.name.clone())).collect();
        match self.all_reals() {
            None if must_read => self.violation(format!("fmi2GetReal of every Real refused after an accepted {after}")),
            None => {}
            Some(values) => {
                let bad: Vec<String> = values
                    .iter()
                    .zip(&names)
                    .filter(|(v, _)| !v.is_finite())
                    .map(|(v, (_, n))| format!("{n} = {v}"))
                    .take(6)
                    .collect();
                if !bad.is_empty() {
                    self.violation(format!("non-finite values with fmi2OK after {after}: {}", bad.join(", ")));
                }
            }
        }
    }

    fn free_slots(&mut self) {
        for k in 0..self.slots.len() {
            if !self.slots[k].is_null() && !self.c.is_null() {
                let c = self.c;
                let slot = &mut self.slots[k] as *mut fmi2FMUstate;
                // SAFETY: a state this instance's library made.
                unsafe { (self.api.free_state)(c, slot) };
            }
            // A state the FMU would not free (refused) is left to the process's end.
            self.slots[k] = ptr::null_mut();
        }
    }

    fn free_instance(&mut self) {
        self.free_slots();
        if !self.c.is_null() {
            let c = self.c;
            // SAFETY: our instance, freed once.
            unsafe { (self.api.free)(c) };
            self.c = ptr::null_mut();
        }
    }

    fn step(&mut self, t: f64, h: f64) -> fmi2Status {
        let c = self.c;
        let s = self.checked("fmi2DoStep", |a| unsafe { (a.do_step)(c, t, h, 1) });
        if s == FMI2_OK || s == FMI2_WARNING {
            self.time = t + h;
            self.check_finite(&format!("fmi2DoStep(t = {t:e}, h = {h:e})"), true);
        }
        s
    }

    fn call(&mut self, k: usize, call: &Call) {
        self.what = format!("call {k} {}", short(call));
        let c = self.c;
        match call {
            Call::Instantiate { guid, resources, fmu_type, logging, empty_name } => {
                self.free_instance();
                let name = cstring(if *empty_name { "" } else { "fuzz" });
                let guid_c = cstring(match guid {
                    Guid::Right => &self.info.guid,
                    Guid::Wrong | Guid::Null => WRONG_GUID,
                });
                let res_c = match resources {
                    Resources::Packaged => Some(cstring(&self.info.resource_uri())),
                    Resources::Null => None,
                    Resources::Text(t) => Some(cstring(t)),
                };
                let cb = callbacks(&self.log);
                let before = self.log_len();
                let start = Instant::now();
                // SAFETY: valid strings (or NULL) and callbacks that outlive the instance.
                let inst = unsafe {
                    (self.api.instantiate)(
                        name.as_ptr(),
                        *fmu_type,
                        if *guid == Guid::Null { ptr::null() } else { guid_c.as_ptr() },
                        res_c.as_ref().map_or(ptr::null(), |r| r.as_ptr()),
                        &cb,
                        0,
                        *logging as fmi2Boolean,
                    )
                };
                self.verdict.calls += 1;
                if start.elapsed() > self.limit {
                    self.violation(format!("fmi2Instantiate took {:.1} s", start.elapsed().as_secs_f64()));
                }
                if inst.is_null() {
                    self.verdict.statuses[FMI2_ERROR as usize] += 1;
                    if self.log_len() == before {
                        self.violation("fmi2Instantiate returned NULL without a log line".into());
                    }
                } else {
                    self.verdict.statuses[FMI2_OK as usize] += 1;
                    if *guid != Guid::Right || *fmu_type != FMI2_CO_SIMULATION {
                        self.violation(format!("an instance for guid {guid:?}, fmuType {fmu_type}"));
                    }
                    // Resources that were given must be used or refused, never replaced by the
                    // compiled-in data in silence (only NULL or "" means "no resources").
                    if let Resources::Text(t) = resources {
                        if !t.is_empty() && !std::path::Path::new(t.trim_start_matches("file://")).is_dir() {
                            self.violation(format!("an instance for the unusable resource location `{t}`"));
                        }
                    }
                }
                self.c = inst;
                self.time = 0.0;
            }
            Call::Free => self.free_instance(),
            Call::Setup { tolerance, start, stop } => {
                let (td, tv) = (tolerance.is_some() as i32, tolerance.map_or(0.0, |F(x)| x));
                let (sd, sv) = (stop.is_some() as i32, stop.map_or(0.0, |F(x)| x));
                let s = self.checked("fmi2SetupExperiment", |a| unsafe { (a.setup)(c, td, tv, start.0, sd, sv) });
                if s == FMI2_OK {
                    self.time = start.0;
                }
            }
            Call::EnterInit => {
                self.checked("fmi2EnterInitializationMode", |a| unsafe { (a.enter)(c) });
            }
            Call::ExitInit => {
                if self.checked("fmi2ExitInitializationMode", |a| unsafe { (a.exit)(c) }) == FMI2_OK {
                    self.check_finite("fmi2ExitInitializationMode", true);
                }
            }
            Call::Terminate => {
                self.checked("fmi2Terminate", |a| unsafe { (a.terminate)(c) });
            }
            Call::Reset => {
                if self.checked("fmi2Reset", |a| unsafe { (a.reset)(c) }) == FMI2_OK {
                    self.time = 0.0;
                }
            }
            Call::Cancel => {
                self.checked("fmi2CancelStep", |a| unsafe { (a.cancel)(c) });
            }
            Call::SetReal(vars, values) => {
                let vrs = self.vrs(Type::Real, vars);
                let vals: Vec<f64> =
                    (0..vrs.len()).map(|i| values.get(i % values.len().max(1)).map_or(0.0, |F(x)| *x)).collect();
                let before = self.all_reals();
                let s =
                    self.checked("fmi2SetReal", |a| unsafe { (a.set_real)(c, vrs.as_ptr(), vrs.len(), vals.as_ptr()) });
                if s == FMI2_ERROR {
                    self.unchanged_reals(before);
                }
            }
            Call::SetInteger(vars, values) => {
                let (get, set) = (self.api.get_integer, self.api.set_integer);
                self.set_int_like("fmi2SetInteger", Type::Integer, vars, values, get, set);
            }
            Call::SetBoolean(vars, values) => {
                let (get, set) = (self.api.get_boolean, self.api.set_boolean);
                self.set_int_like("fmi2SetBoolean", Type::Boolean, vars, values, get, set);
            }
            Call::SetString(vars, values) => {
                let vrs = self.vrs(Type::String, vars);
                let owned: Vec<CString> =
                    (0..vrs.len()).map(|i| cstring(values.get(i % values.len().max(1)).map_or("", |s| s))).collect();
                let ptrs: Vec<*const c_char> = owned.iter().map(|s| s.as_ptr()).collect();
                self.checked("fmi2SetString", |a| unsafe { (a.set_string)(c, vrs.as_ptr(), vrs.len(), ptrs.as_ptr()) });
            }
            Call::GetReal(vars) => {
                let vrs = self.vrs(Type::Real, vars);
                let mut out = vec![0.0; vrs.len()];
                let s = self
                    .checked("fmi2GetReal", |a| unsafe { (a.get_real)(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr()) });
                if (s == FMI2_OK || s == FMI2_WARNING) && out.iter().any(|v| !v.is_finite()) {
                    self.violation(format!("fmi2GetReal answered {s} with non-finite values {out:?}"));
                }
            }
            Call::GetInteger(vars) => {
                let vrs = self.vrs(Type::Integer, vars);
                let mut out = vec![0; vrs.len()];
                self.checked("fmi2GetInteger", |a| unsafe {
                    (a.get_integer)(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr())
                });
            }
            Call::GetBoolean(vars) => {
                let vrs = self.vrs(Type::Boolean, vars);
                let mut out = vec![0; vrs.len()];
                self.checked("fmi2GetBoolean", |a| unsafe {
                    (a.get_boolean)(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr())
                });
            }
            Call::GetString(vars) => {
                let vrs = self.vrs(Type::String, vars);
                let mut out = vec![ptr::null(); vrs.len()];
                self.checked("fmi2GetString", |a| unsafe {
                    (a.get_string)(c, vrs.as_ptr(), vrs.len(), out.as_mut_ptr())
                });
            }
            Call::NullArrays { which, n } => {
                let n = *n as usize;
                let vr = [0u32; 1];
                let s = self.checked("a get/set with NULL arrays", |a| unsafe {
                    match which % 8 {
                        0 => (a.get_real)(c, ptr::null(), n, ptr::null_mut()),
                        1 => (a.get_integer)(c, vr.as_ptr(), n.min(1), ptr::null_mut()),
                        2 => (a.get_boolean)(c, ptr::null(), n, ptr::null_mut()),
                        3 => (a.get_string)(c, vr.as_ptr(), n.min(1), ptr::null_mut()),
                        4 => (a.set_real)(c, ptr::null(), n, ptr::null()),
                        5 => (a.set_integer)(c, vr.as_ptr(), n.min(1), ptr::null()),
                        6 => (a.set_boolean)(c, ptr::null(), n, ptr::null()),
                        _ => (a.set_string)(c, vr.as_ptr(), n.min(1), ptr::null()),
                    }
                });
                if n > 0 && s == FMI2_OK {
                    self.violation("NULL arrays with a non-zero count accepted".into());
                }
            }
            Call::DoStep { t, h } => {
                let t = match t {
                    Time::Current => self.time,
                    Time::Offset(F(d)) => self.time + d,
                    Time::At(F(x)) => *x,
                };
                self.step(t, h.0);
            }
            Call::Run { n } => {
                let h = self.info.step.unwrap_or(1e-3);
                let found = self.verdict.violations.len();
                for _ in 0..*n {
                    // One finding per run is enough; the steps after it would repeat it.
                    if self.step(self.time, h) != FMI2_OK || self.verdict.violations.len() > found {
                        break;
                    }
                }
            }
            Call::GetState { slot } => {
                let p = &mut self.slots[*slot as usize % 4] as *mut fmi2FMUstate;
                self.checked("fmi2GetFMUstate", |a| unsafe { (a.get_state)(c, p) });
            }
            Call::SetState { slot } => {
                let st = self.slots[*slot as usize % 4];
                if self.checked("fmi2SetFMUstate", |a| unsafe { (a.set_state)(c, st) }) == FMI2_OK {
                    // The restored state decides the communication point: where its last step ended.
                    let mut t = f64::NAN;
                    // SAFETY: one Real out.
                    if unsafe { (self.api.real_status)(c, FMI2_LAST_SUCCESSFUL_TIME, &mut t) } == FMI2_OK {
                        if t.is_finite() {
                            self.time = t;
                        } else {
                            self.violation(format!("a restored state's last successful time is {t}"));
                        }
                    }
                    self.check_finite("fmi2SetFMUstate", false);
                }
            }
            Call::FreeState { slot } => {
                let p = &mut self.slots[*slot as usize % 4] as *mut fmi2FMUstate;
                self.checked("fmi2FreeFMUstate", |a| unsafe { (a.free_state)(c, p) });
            }
            Call::Serialize { slot } => {
                let st = self.slots[*slot as usize % 4];
                let mut size = 0usize;
                if self.checked("fmi2SerializedFMUstateSize", |a| unsafe { (a.state_size)(c, st, &mut size) })
                    == FMI2_OK
                {
                    if size > 1 << 26 {
                        self.violation(format!("a serialized state of {size} bytes"));
                        return;
                    }
                    let mut buf = vec![0u8; size];
                    if self.checked("fmi2SerializeFMUstate", |a| unsafe {
                        (a.serialize)(c, st, buf.as_mut_ptr() as *mut fmi2Byte, size)
                    }) == FMI2_OK
                    {
                        self.bytes = buf;
                    }
                }
            }
            Call::Deserialize { slot, edits, reseal } => {
                let mut buf = self.bytes.clone();
                for e in edits {
                    edit(&mut buf, e);
                }
                if *reseal && buf.len() >= SEAL {
                    let n = buf.len() - SEAL;
                    let sum = fnv1a64(&buf[..n]);
                    buf[n..].copy_from_slice(&sum.to_le_bytes());
                }
                let p = &mut self.slots[*slot as usize % 4] as *mut fmi2FMUstate;
                self.checked("fmi2DeSerializeFMUstate", |a| unsafe {
                    (a.deserialize)(c, buf.as_ptr() as *const fmi2Byte, buf.len(), p)
                });
            }
            Call::Status { which, kind } => {
                let kind = *kind;
                let (mut s, mut r, mut i, mut b, mut t) = (0, 0.0, 0, 0, ptr::null());
                let st = self.checked("fmi2Get*Status", |a| unsafe {
                    match which % 5 {
                        0 => (a.status)(c, kind, &mut s),
                        1 => (a.real_status)(c, kind, &mut r),
                        2 => (a.integer_status)(c, kind, &mut i),
                        3 => (a.boolean_status)(c, kind, &mut b),
                        _ => (a.string_status)(c, kind, &mut t),
                    }
                });
                if st == FMI2_OK && which % 5 == 1 && !r.is_finite() {
                    self.violation(format!("fmi2GetRealStatus gave {r}"));
                }
            }
            Call::DebugLogging { on, categories } => {
                let owned: Vec<CString> = categories.iter().map(|s| cstring(s)).collect();
                let ptrs: Vec<*const c_char> = owned.iter().map(|s| s.as_ptr()).collect();
                let on = *on as i32;
                self.checked("fmi2SetDebugLogging", |a| unsafe { (a.debug_logging)(c, on, ptrs.len(), ptrs.as_ptr()) });
            }
        }
    }

    /// `fmi2SetInteger` or `fmi2SetBoolean` (both pass `int`s): a refusal must change nothing.
    fn set_int_like(
        &mut self,
        name: &str,
        ty: Type,
        vars: &[Var],
        values: &[i32],
        get: Values<*mut i32>,
        set: Values<*const i32>,
    ) {
        let c = self.c;
        let vrs = self.vrs(ty, vars);
        let vals: Vec<i32> =
            (0..vrs.len()).map(|i| values.get(i % values.len().max(1)).copied().unwrap_or(0)).collect();
        let before = self.all_bits(ty, get);
        // SAFETY: arrays of the length passed.
        let s = self.checked(name, |_| unsafe { set(c, vrs.as_ptr(), vrs.len(), vals.as_ptr()) });
        if s == FMI2_ERROR && before.is_some() && self.all_bits(ty, get) != before {
            self.violation(format!("a refused {name} changed values"));
        }
    }

    fn unchanged_reals(&mut self, before: Option<Vec<f64>>) {
        let Some(before) = before else { return };
        let Some(after) = self.all_reals() else { return };
        let names: Vec<&str> = self.info.of_type(Type::Real).map(|v| v.name.as_str()).collect();
        let changed: Vec<String> = before
            .iter()
            .zip(&after)
            .zip(&names)
            .filter(|((a, b), _)| a.to_bits() != b.to_bits())
            .map(|((a, b), n)| format!("{n}: {a} -> {b}"))
            .take(4)
            .collect();
        if !changed.is_empty() {
            self.violation(format!("a refused fmi2SetReal changed {}", changed.join(", ")));
        }
    }
}

impl Drop for Driver<'_> {
    fn drop(&mut self) {
        self.free_instance();
    }
}

fn edit(buf: &mut Vec<u8>, e: &Edit) {
    let len = buf.len();
    if len == 0 {
        return;
    }
    match *e {
        Edit::Flip { at, bit } => buf[at as usize % len] ^= 1 << (bit % 8),
        Edit::Real { at, value } => write(buf, at as usize % len, &value.0.to_le_bytes()),
        Edit::Integer { at, value } => write(buf, at as usize % len, &value.to_le_bytes()),
        Edit::Truncate { len: keep } => buf.truncate(keep as usize % (len + 1)),
    }
}

fn write(buf: &mut [u8], at: usize, bytes: &[u8]) {
    let n = bytes.len().min(buf.len() - at);
    buf[at..at + n].copy_from_slice(&bytes[..n]);
}

/// A call's name and its short arguments, for messages.
pub fn short(call: &Call) -> String {
    let text = serde_json::to_string(call).unwrap_or_default();
    if text.len() > 160 {
        format!("{}...", &text[..text.char_indices().take_while(|(i, _)| *i < 160).last().map_or(0, |(i, _)| i)])
    } else {
        text
    }
}
