//! The C types of the FMI 2.0 API (`fmi2TypesPlatform.h`, `fmi2FunctionTypes.h`), as the
//! generated entry points see them.

#![allow(non_camel_case_types)]

use std::os::raw::{c_char, c_int, c_uint, c_void};

/// `fmi2Component`: the instance pointer handed to the importer.
pub type fmi2Component = *mut c_void;
/// `fmi2ComponentEnvironment`: the importer's pointer, passed back to its logger.
pub type fmi2ComponentEnvironment = *mut c_void;
/// `fmi2FMUstate`: an opaque saved state.
pub type fmi2FMUstate = *mut c_void;
/// `fmi2ValueReference`.
pub type fmi2ValueReference = c_uint;
/// `fmi2Real`.
pub type fmi2Real = f64;
/// `fmi2Integer`.
pub type fmi2Integer = c_int;
/// `fmi2Boolean` (0 false, anything else true).
pub type fmi2Boolean = c_int;
/// `fmi2String`.
pub type fmi2String = *const c_char;
/// `fmi2Byte`.
pub type fmi2Byte = c_char;

/// `fmi2Status`.
pub type fmi2Status = c_int;
/// The call succeeded.
pub const FMI2_OK: fmi2Status = 0;
/// The call succeeded with a warning.
pub const FMI2_WARNING: fmi2Status = 1;
/// The step was not taken (co-simulation); the instance is in state StepFailed.
pub const FMI2_DISCARD: fmi2Status = 2;
/// The call failed.
pub const FMI2_ERROR: fmi2Status = 3;
/// The instance is unusable.
pub const FMI2_FATAL: fmi2Status = 4;

/// `fmi2Type`: the interface requested at instantiation.
pub type fmi2Type = c_int;
/// `fmi2ModelExchange`.
pub const FMI2_MODEL_EXCHANGE: fmi2Type = 0;
/// `fmi2CoSimulation`.
pub const FMI2_CO_SIMULATION: fmi2Type = 1;

/// `fmi2StatusKind`, the argument of the `fmi2Get*Status` functions.
pub type fmi2StatusKind = c_int;
/// `fmi2DoStepStatus`.
pub const FMI2_DO_STEP_STATUS: fmi2StatusKind = 0;
/// `fmi2PendingStatus`.
pub const FMI2_PENDING_STATUS: fmi2StatusKind = 1;
/// `fmi2LastSuccessfulTime`.
pub const FMI2_LAST_SUCCESSFUL_TIME: fmi2StatusKind = 2;
/// `fmi2Terminated`.
pub const FMI2_TERMINATED: fmi2StatusKind = 3;

/// `fmi2CallbackLogger`: variadic, `message` is a printf format.
pub type fmi2CallbackLogger =
    unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2String, fmi2Status, fmi2String, fmi2String, ...);
/// `fmi2CallbackAllocateMemory`.
pub type fmi2CallbackAllocateMemory = unsafe extern "C" fn(usize, usize) -> *mut c_void;
/// `fmi2CallbackFreeMemory`.
pub type fmi2CallbackFreeMemory = unsafe extern "C" fn(*mut c_void);
/// `fmi2StepFinished`.
pub type fmi2StepFinished = unsafe extern "C" fn(fmi2ComponentEnvironment, fmi2Status);

/// `fmi2CallbackFunctions`, passed by pointer to `fmi2Instantiate`.
#[repr(C)]
#[derive(Clone, Copy)]
pub struct fmi2CallbackFunctions {
    /// The importer's logger; may be NULL (then nothing is logged).
    pub logger: Option<fmi2CallbackLogger>,
    /// Unused: this layer allocates with Rust's allocator.
    pub allocate_memory: Option<fmi2CallbackAllocateMemory>,
    /// Unused.
    pub free_memory: Option<fmi2CallbackFreeMemory>,
    /// Unused: `fmi2DoStep` is synchronous.
    pub step_finished: Option<fmi2StepFinished>,
    /// Handed back to the logger.
    pub component_environment: fmi2ComponentEnvironment,
}
