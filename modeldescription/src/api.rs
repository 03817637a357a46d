//! The generic bodies of the `fmi2*` C functions. [`crate::export_fmi2!`] generates one
//! `#[no_mangle] extern "C"` function per entry point that forwards here.
//!
//! Every function checks the component pointer, the state machine, NULL arrays and counts,
//! and runs inside `catch_unwind`: a panic becomes `fmi2Error` (state Error) and a log line,
//! and never crosses the C boundary.

#![allow(clippy::missing_safety_doc, clippy::too_many_arguments)]

use std::ffi::{c_char, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;

use crate::ffi::*;
use crate::instance::{Answer, Instance};
use crate::logging::Logger;
use crate::state::{Call, State};
use crate::{docs, uri, Description, Model};

fn panic_text(p: &(dyn std::any::Any + Send)) -> String {
    if let Some(s) = p.downcast_ref::<&str>() {
        (*s).to_owned()
    } else if let Some(s) = p.downcast_ref::<String>() {
        s.clone()
    } else {
        "a panic without message".to_owned()
    }
}

/// Runs `f` on the instance behind `c` if `call` is allowed in its state.
unsafe fn with<M: Model>(c: fmi2Component, call: Call, f: impl FnOnce(&mut Instance<M>) -> Answer) -> fmi2Status {
    if c.is_null() {
        return FMI2_ERROR;
    }
    // SAFETY: a non-NULL component comes from our fmi2Instantiate (the importer's contract).
    let inst = unsafe { &mut *(c as *mut Instance<M>) };
    let state = inst.state();
    if !call.allows(state) {
        inst.logger().error(&call.refusal(state));
        return FMI2_ERROR;
    }
    let result = catch_unwind(AssertUnwindSafe(|| f(&mut *inst)));
    match result {
        Ok(Ok(status)) => status,
        Ok(Err(msg)) => {
            inst.logger().error(&format!("{}: {msg}", call.name()));
            FMI2_ERROR
        }
        Err(p) => {
            inst.layer.state = State::Error;
            inst.logger().error(&format!(
                "{}: the model panicked: {}; the instance is now in state Error (call fmi2Reset or fmi2FreeInstance)",
                call.name(),
                panic_text(&*p)
            ));
            FMI2_ERROR
        }
    }
}

/// A C array as a slice, refusing NULL with a non-zero count and impossible counts.
unsafe fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL but its length is {n}"));
    }
    if n > isize::MAX as usize / std::mem::size_of::<T>().max(1) {
        return Err(format!("length {n} of {what} is impossible"));
    }
    // SAFETY: non-NULL, and the importer promises `n` elements.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

unsafe fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    unsafe { slice(p as *const T, n, what) }?;
    // SAFETY: checked just above; the importer promises `n` writable elements.
    Ok(if n == 0 { &mut [] } else { unsafe { std::slice::from_raw_parts_mut(p, n) } })
}

unsafe fn text<'a>(p: *const c_char, what: &str) -> Result<&'a str, String> {
    if p.is_null() {
        return Err(format!("{what} is NULL"));
    }
    // SAFETY: the importer passes NUL-terminated strings.
    unsafe { CStr::from_ptr(p) }.to_str().map_err(|_| format!("{what} is not UTF-8"))
}

/// `fmi2GetTypesPlatform`.
pub fn get_types_platform() -> *const c_char {
    c"default".as_ptr()
}

/// `fmi2GetVersion`.
pub fn get_version() -> *const c_char {
    c"2.0".as_ptr()
}

/// `fmi2Instantiate`: NULL (and a log line) on a wrong GUID, fmuType, name or table.
pub unsafe fn instantiate<M: Model>(
    instance_name: fmi2String,
    fmu_type: fmi2Type,
    guid: fmi2String,
    resource_location: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    logging_on: fmi2Boolean,
) -> fmi2Component {
    if functions.is_null() {
        return ptr::null_mut();
    }
    // SAFETY: non-NULL; copied so that the importer's struct may go away.
    let cb = unsafe { *functions };
    let result = catch_unwind(AssertUnwindSafe(|| {
        let name = unsafe { text(instance_name, "instanceName") }.unwrap_or("");
        let logger = Logger::new(cb.logger, cb.component_environment, name, logging_on != 0);
        let fail = |msg: String| {
            logger.error(&format!("fmi2Instantiate: {msg}"));
            ptr::null_mut()
        };
        if name.is_empty() {
            return fail("instanceName is NULL or empty".into());
        }
        let desc = match Description::<M>::of_model() {
            Ok(d) => d,
            Err(e) => return fail(e.to_string()),
        };
        match fmu_type {
            FMI2_CO_SIMULATION => {}
            FMI2_MODEL_EXCHANGE => {
                return fail(
                    "fmuType fmi2ModelExchange is not supported: this FMU implements co-simulation only".into(),
                )
            }
            t => return fail(format!("fmuType {t} is neither fmi2ModelExchange nor fmi2CoSimulation")),
        }
        let given = match unsafe { text(guid, "fmuGUID") } {
            Ok(g) => g,
            Err(e) => return fail(e),
        };
        if !desc.accepts_guid(given) {
            return fail(format!(
                "fmuGUID {given} does not match this binary's {}: modelDescription.xml and the binary come from different builds",
                desc.guid()
            ));
        }
        // A resource location that is given must be usable: a user who replaced a data file
        // gets it or an error, never the compiled-in copy in silence.
        let location = if resource_location.is_null() {
            Ok("")
        } else {
            unsafe { text(resource_location, "fmuResourceLocation") }
        };
        let resources = match location {
            Err(e) => return fail(format!("fmuResourceLocation unusable: {e}")),
            Ok(loc) if !loc.is_empty() => match uri::resource_folder(loc) {
                Ok(p) => Some(p),
                Err(e) => return fail(format!("fmuResourceLocation unusable: {e}")),
            },
            Ok(_) => {
                logger.log(
                    crate::logging::LOG_WARNING,
                    FMI2_WARNING,
                    "fmi2Instantiate: no fmuResourceLocation given (NULL or empty): the model uses its compiled-in data",
                );
                None
            }
        };
        logger.event(&format!("fmi2Instantiate: {} instantiated, resources {resources:?}", M::INFO.model_identifier));
        match Instance::<M>::new(desc, logger, name, resources) {
            Ok(inst) => Box::into_raw(Box::new(inst)) as fmi2Component,
            Err(e) => {
                let logger = Logger::new(cb.logger, cb.component_environment, name, false);
                logger.error(&format!("fmi2Instantiate: the model could not be created: {e}"));
                ptr::null_mut()
            }
        }
    }));
    result.unwrap_or(ptr::null_mut())
}

/// `fmi2FreeInstance`.
pub unsafe fn free_instance<M: Model>(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    // SAFETY: our own Box, freed once (the importer's contract).
    let inst = unsafe { Box::from_raw(c as *mut Instance<M>) };
    let _ = catch_unwind(AssertUnwindSafe(move || drop(inst)));
}

/// `fmi2SetDebugLogging`.
pub unsafe fn set_debug_logging<M: Model>(
    c: fmi2Component,
    on: fmi2Boolean,
    n: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    unsafe {
        with::<M>(c, Call::SetDebugLogging, |inst| {
            let ptrs = slice(categories, n, "categories")?;
            let names = ptrs.iter().map(|&p| text(p, "a category")).collect::<Result<Vec<_>, _>>()?;
            inst.set_debug_logging(on != 0, &names)
        })
    }
}

/// `fmi2SetupExperiment`.
pub unsafe fn setup_experiment<M: Model>(
    c: fmi2Component,
    tolerance_defined: fmi2Boolean,
    tolerance: fmi2Real,
    start_time: fmi2Real,
    stop_time_defined: fmi2Boolean,
    stop_time: fmi2Real,
) -> fmi2Status {
    let tol = (tolerance_defined != 0).then_some(tolerance);
    let stop = (stop_time_defined != 0).then_some(stop_time);
    unsafe { with::<M>(c, Call::SetupExperiment, |i| i.setup_experiment(tol, start_time, stop)) }
}

/// `fmi2EnterInitializationMode`.
pub unsafe fn enter_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with::<M>(c, Call::EnterInitializationMode, |i| i.enter_initialization()) }
}

/// `fmi2ExitInitializationMode`.
pub unsafe fn exit_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with::<M>(c, Call::ExitInitializationMode, |i| i.exit_initialization()) }
}

/// `fmi2Terminate`.
pub unsafe fn terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with::<M>(c, Call::Terminate, |i| i.terminate()) }
}

/// `fmi2Reset`.
pub unsafe fn reset<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with::<M>(c, Call::Reset, |i| i.reset()) }
}

/// Generates the `fmi2Get*`/`fmi2Set*` bodies of the types passed by value.
macro_rules! value_fns {
    (@fn $doc:literal, $name:ident, $call:ident, $arg:ty, |$i:ident, $vrs:ident, $value:ident| $body:expr) => {
        #[doc = $doc]
        pub unsafe fn $name<M: Model>(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            nvr: usize,
            $value: $arg,
        ) -> fmi2Status {
            unsafe {
                with::<M>(c, Call::$call, |$i| {
                    let $vrs = slice(vr, nvr, "vr[]")?;
                    $body
                })
            }
        }
    };
    (get $doc:literal, $name:ident, $call:ident, $c:ty, $rust:ty, |$v:ident| $conv:expr) => {
        value_fns!(@fn $doc, $name, $call, *mut $c, |i, vrs, value| {
            let out = slice_mut(value, vrs.len(), "value[]")?;
            i.get::<$rust>(Call::$call, vrs, |k, $v| out[k] = $conv)
        });
    };
    (set $doc:literal, $name:ident, $call:ident, $c:ty, $rust:ty, |$v:ident| $conv:expr) => {
        value_fns!(@fn $doc, $name, $call, *const $c, |i, vrs, value| {
            let vals = slice(value, vrs.len(), "value[]")?;
            i.set::<$rust>(vrs, |k| {
                let $v = vals[k];
                $conv
            })
        });
    };
}

value_fns!(get "`fmi2GetReal`.", get_real, GetReal, fmi2Real, f64, |v| v);
value_fns!(get "`fmi2GetInteger`.", get_integer, GetInteger, fmi2Integer, i32, |v| v);
value_fns!(get "`fmi2GetBoolean`.", get_boolean, GetBoolean, fmi2Boolean, bool, |v| v as fmi2Boolean);
value_fns!(set "`fmi2SetReal`.", set_real, SetReal, fmi2Real, f64, |v| v);
value_fns!(set "`fmi2SetInteger`.", set_integer, SetInteger, fmi2Integer, i32, |v| v);
value_fns!(set "`fmi2SetBoolean`.", set_boolean, SetBoolean, fmi2Boolean, bool, |v| v != 0);

/// `fmi2GetString`.
pub unsafe fn get_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        with::<M>(c, Call::GetString, |i| {
            let (vrs, out) = (slice(vr, nvr, "vr[]")?, slice_mut(value, nvr, "value[]")?);
            i.get_strings(vrs, |k, p| out[k] = p)
        })
    }
}

/// `fmi2SetString`.
pub unsafe fn set_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    unsafe {
        with::<M>(c, Call::SetString, |i| {
            let (vrs, ptrs) = (slice(vr, nvr, "vr[]")?, slice(value, nvr, "value[]")?);
            let strings =
                ptrs.iter().map(|&p| text(p, "a string value").map(str::to_owned)).collect::<Result<Vec<_>, _>>()?;
            i.set::<String>(vrs, |k| strings[k].clone())
        })
    }
}

const SNAPSHOT_MAGIC: u64 = 0x5253_464d_4932_5354;

/// What an `fmi2FMUstate` points at: the serialized state, so that saving, restoring and
/// (de)serializing share one checked format.
struct Snapshot {
    magic: u64,
    bytes: Vec<u8>,
}

unsafe fn snapshot<'a>(s: fmi2FMUstate) -> Result<&'a mut Snapshot, String> {
    if s.is_null() {
        return Err("FMUstate is NULL".into());
    }
    // SAFETY: non-NULL FMU states come from our fmi2GetFMUstate/fmi2DeSerializeFMUstate.
    let snap = unsafe { &mut *(s as *mut Snapshot) };
    if snap.magic != SNAPSHOT_MAGIC {
        return Err("FMUstate was not created by this FMU".into());
    }
    Ok(snap)
}

unsafe fn store(slot: *mut fmi2FMUstate, bytes: Vec<u8>) -> Result<(), String> {
    if slot.is_null() {
        return Err("FMUstate* is NULL".into());
    }
    // SAFETY: `slot` is a valid pointer to an FMUstate variable (checked non-NULL).
    unsafe {
        if (*slot).is_null() {
            *slot = Box::into_raw(Box::new(Snapshot { magic: SNAPSHOT_MAGIC, bytes })) as fmi2FMUstate;
        } else {
            snapshot(*slot)?.bytes = bytes;
        }
    }
    Ok(())
}

/// `fmi2GetFMUstate`: reuses `*state` when it is not NULL.
pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe { with::<M>(c, Call::GetFMUstate, |i| store(state, i.save_state()).map(|()| FMI2_OK)) }
}

/// `fmi2SetFMUstate`.
pub unsafe fn set_fmu_state<M: Model>(c: fmi2Component, state: fmi2FMUstate) -> fmi2Status {
    unsafe {
        with::<M>(c, Call::SetFMUstate, |i| {
            let snap = snapshot(state)?;
            i.restore_state(&snap.bytes)
        })
    }
}

/// `fmi2FreeFMUstate`: frees `*state` and sets it to NULL.
pub unsafe fn free_fmu_state<M: Model>(c: fmi2Component, state: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        with::<M>(c, Call::FreeFMUstate, |_| {
            if state.is_null() {
                return Err("FMUstate* is NULL".into());
            }
            if !(*state).is_null() {
                snapshot(*state)?;
                drop(Box::from_raw(*state as *mut Snapshot));
                *state = ptr::null_mut();
            }
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2SerializedFMUstateSize`.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    unsafe {
        with::<M>(c, Call::SerializedFMUstateSize, |_| {
            let snap = snapshot(state)?;
            let out = slice_mut(size, 1, "size")?;
            out[0] = snap.bytes.len();
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2SerializeFMUstate`: `size` must be what `fmi2SerializedFMUstateSize` said.
pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi2Component,
    state: fmi2FMUstate,
    buf: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    unsafe {
        with::<M>(c, Call::SerializeFMUstate, |_| {
            let snap = snapshot(state)?;
            if size != snap.bytes.len() {
                return Err(format!(
                    "size = {size}, but the state has {} bytes (ask fmi2SerializedFMUstateSize)",
                    snap.bytes.len()
                ));
            }
            let out = slice_mut(buf as *mut u8, size, "serializedState")?;
            out.copy_from_slice(&snap.bytes);
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2DeSerializeFMUstate`: refuses a buffer of another build, truncated or corrupted.
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi2Component,
    buf: *const fmi2Byte,
    size: usize,
    state: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        with::<M>(c, Call::DeSerializeFMUstate, |i| {
            let bytes = slice(buf as *const u8, size, "serializedState")?;
            i.check_state(bytes).map_err(|e| format!("refused: {e}"))?;
            store(state, bytes.to_vec()).map(|()| FMI2_OK)
        })
    }
}

/// An entry point this layer does not support: checks the state, then refuses with `why`.
pub unsafe fn unsupported<M: Model>(c: fmi2Component, call: Call, why: &'static str) -> fmi2Status {
    unsafe { with::<M>(c, call, |_| Err(format!("not supported: {why}"))) }
}

/// `fmi2DoStep` (`noSetFMUStatePriorToCurrentPoint` is accepted and needs nothing).
pub unsafe fn do_step<M: Model>(c: fmi2Component, t: fmi2Real, h: fmi2Real, _no_set_prior: fmi2Boolean) -> fmi2Status {
    unsafe { with::<M>(c, Call::DoStep, |i| i.do_step(t, h)) }
}

/// `fmi2CancelStep`: allowed only while a step is in progress, which never happens here.
pub unsafe fn cancel_step<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { unsupported::<M>(c, Call::CancelStep, "fmi2DoStep is synchronous") }
}

fn pending_only(kind: fmi2StatusKind) -> Answer {
    Err(format!(
        "status kind {kind} is only defined while an asynchronous step is pending; fmi2DoStep is synchronous here"
    ))
}

/// `fmi2GetStatus`.
pub unsafe fn get_status<M: Model>(c: fmi2Component, kind: fmi2StatusKind, _value: *mut fmi2Status) -> fmi2Status {
    unsafe { with::<M>(c, Call::GetStatus, |_| pending_only(kind)) }
}

/// `fmi2GetRealStatus`: `fmi2LastSuccessfulTime`.
pub unsafe fn get_real_status<M: Model>(c: fmi2Component, kind: fmi2StatusKind, value: *mut fmi2Real) -> fmi2Status {
    unsafe {
        with::<M>(c, Call::GetRealStatus, |i| {
            if kind != FMI2_LAST_SUCCESSFUL_TIME {
                return Err(format!("status kind {kind} has no Real value (only fmi2LastSuccessfulTime = 2)"));
            }
            slice_mut(value, 1, "value")?[0] = i.last_successful_time();
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2GetIntegerStatus`: no Integer status is defined by FMI 2.0.
pub unsafe fn get_integer_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    _value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe { with::<M>(c, Call::GetIntegerStatus, |_| Err(format!("status kind {kind} has no Integer value"))) }
}

/// `fmi2GetBooleanStatus`: `fmi2Terminated`.
pub unsafe fn get_boolean_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with::<M>(c, Call::GetBooleanStatus, |i| {
            if kind != FMI2_TERMINATED {
                return Err(format!("status kind {kind} has no Boolean value (only fmi2Terminated = 3)"));
            }
            slice_mut(value, 1, "value")?[0] = i.terminated() as fmi2Boolean;
            Ok(FMI2_OK)
        })
    }
}

/// `fmi2GetStringStatus`: only `fmi2PendingStatus`, which needs a pending step.
pub unsafe fn get_string_status<M: Model>(
    c: fmi2Component,
    kind: fmi2StatusKind,
    _value: *mut fmi2String,
) -> fmi2Status {
    unsafe { with::<M>(c, Call::GetStringStatus, |_| pending_only(kind)) }
}

/// Which document [`export_document`] renders.
pub const DOC_MODEL_DESCRIPTION: u32 = 0;
/// `documentation/index.html`.
pub const DOC_HTML: u32 = 1;
/// The model's section of the interface contract, Markdown (`cargo xtask docs` assembles
/// `docs/interface.md` from these).
pub const DOC_INTERFACE: u32 = 2;
/// `modelDescription.xml` with coded variables as plain Integers (see [`crate::Codes`]).
pub const DOC_MODEL_DESCRIPTION_INTEGER_CODES: u32 = 3;

/// Renders a document of the model (for the packager): writes it to `buf` if `cap` is large
/// enough and always stores its length in `*len`. Returns 0 on success, 1 if the table is
/// invalid (then the document is the error message), 2 on bad arguments.
pub unsafe fn export_document<M: Model>(what: u32, buf: *mut u8, cap: usize, len: *mut usize) -> i32 {
    let r = catch_unwind(|| match Description::<M>::of_model() {
        Ok(d) if what == DOC_MODEL_DESCRIPTION => Some((0, d.xml().to_owned())),
        Ok(d) if what == DOC_MODEL_DESCRIPTION_INTEGER_CODES => {
            Some((0, d.rendered(crate::Codes::Integers).1.to_owned()))
        }
        Ok(d) if what == DOC_HTML => Some((0, docs::html(&d))),
        Ok(d) if what == DOC_INTERFACE => Some((0, crate::markdown::interface_section(&d))),
        Ok(_) => None,
        Err(e) => Some((1, e.to_string())),
    });
    let Ok(Some((code, doc))) = r else { return 2 };
    if len.is_null() {
        return 2;
    }
    // SAFETY: the caller passes a valid `len` and a buffer of `cap` bytes (or NULL).
    unsafe {
        *len = doc.len();
        if !buf.is_null() && cap >= doc.len() {
            ptr::copy_nonoverlapping(doc.as_ptr(), buf, doc.len());
        }
    }
    code
}
