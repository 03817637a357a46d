//! The importer's side of the logger: callbacks that record every line an FMU of this layer
//! logs, for Rust code that calls the generated `fmi2*` functions directly (the FMU crates'
//! tests and benches, an embedding application).

use crate::ffi::*;
use std::ffi::{c_char, c_void, CStr};
use std::sync::Mutex;

/// One call of the logger.
#[derive(Clone, Debug)]
pub struct Entry {
    /// The status the FMU logged with.
    pub status: fmi2Status,
    /// The instance name.
    pub instance: String,
    /// The log category.
    pub category: String,
    /// The format string (this layer always passes `"%s"`).
    pub format: String,
    /// The message.
    pub message: String,
}

/// What one instance logged; [`callbacks`] points the component environment at it, so it must
/// outlive the instance (box it beside the `fmi2Component`).
#[derive(Debug, Default)]
pub struct Log(pub Mutex<Vec<Entry>>);

impl Log {
    /// The messages so far.
    pub fn messages(&self) -> Vec<String> {
        self.0.lock().unwrap_or_else(|e| e.into_inner()).iter().map(|e| e.message.clone()).collect()
    }
}

fn owned(p: *const c_char) -> String {
    if p.is_null() {
        return "<NULL>".into();
    }
    // SAFETY: the layer passes NUL-terminated strings that live for the call.
    unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
}

/// Receives the layer's `logger(env, name, status, category, "%s", message)`. Rust cannot
/// define a C-variadic function; on x86-64 System V (the only platform the FMUs are built
/// for) a fixed-argument function receives the same registers, so this one reads the format
/// and its single argument as fixed arguments.
unsafe extern "C" fn record(
    env: *mut c_void,
    instance: *const c_char,
    status: fmi2Status,
    category: *const c_char,
    format: *const c_char,
    message: *const c_char,
) {
    // SAFETY: `env` is the `Log` that `callbacks` was given.
    let log = unsafe { &*(env as *const Log) };
    let entry = Entry {
        status,
        instance: owned(instance),
        category: owned(category),
        format: owned(format),
        message: owned(message),
    };
    log.0.lock().unwrap_or_else(|e| e.into_inner()).push(entry);
}

type Fixed = unsafe extern "C" fn(*mut c_void, *const c_char, fmi2Status, *const c_char, *const c_char, *const c_char);

/// Callbacks whose logger records into `log` (no memory callbacks: FMI 2.0 lets the FMU use
/// its own allocator).
pub fn callbacks(log: &Log) -> fmi2CallbackFunctions {
    // SAFETY: see `record`; same ABI for the fixed arguments on this platform.
    let logger = unsafe { std::mem::transmute::<Fixed, fmi2CallbackLogger>(record as Fixed) };
    fmi2CallbackFunctions {
        logger: Some(logger),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: log as *const Log as *mut c_void,
    }
}
