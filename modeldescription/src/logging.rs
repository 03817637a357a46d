//! The instance's logger: the importer's variadic callback, always called with format `"%s"`,
//! filtered by the categories `fmi2SetDebugLogging` enabled.

use std::ffi::CString;

use crate::ffi::{self, fmi2CallbackLogger, fmi2ComponentEnvironment, fmi2Status};

/// A log category of the `LogCategories` element.
#[derive(Clone, Copy, Debug)]
pub struct Category {
    /// Its name, as given to `fmi2SetDebugLogging`.
    pub name: &'static str,
    /// What it reports.
    pub description: &'static str,
}

/// Index of `logEvents` in [`CATEGORIES`].
pub const LOG_EVENTS: usize = 0;
/// Index of `logStatusWarning`.
pub const LOG_WARNING: usize = 1;
/// Index of `logStatusDiscard`.
pub const LOG_DISCARD: usize = 2;
/// Index of `logStatusError`.
pub const LOG_ERROR: usize = 3;
/// Index of `logStatusFatal`.
pub const LOG_FATAL: usize = 4;

/// The categories every FMU of this layer declares. Discards, errors and fatal errors are
/// always reported, even with logging off: they are the only explanation of a failed call.
pub const CATEGORIES: &[Category] = &[
    Category {
        name: "logEvents",
        description: "life-cycle events: instantiation, initialization, termination, reset, FMU state restore",
    },
    Category { name: "logStatusWarning", description: "calls that returned fmi2Warning" },
    Category { name: "logStatusDiscard", description: "steps the model discarded (fmi2Discard), and why" },
    Category {
        name: "logStatusError",
        description: "refused calls and failures (fmi2Error), and why; always reported",
    },
    Category { name: "logStatusFatal", description: "fatal errors; always reported" },
    Category { name: "logAll", description: "all of the above" },
];

const ALWAYS: u32 = (1 << LOG_DISCARD) | (1 << LOG_ERROR) | (1 << LOG_FATAL);
const ALL: u32 = (1 << (CATEGORIES.len() - 1)) - 1;

/// The importer's logger and the enabled categories.
pub struct Logger {
    callback: Option<fmi2CallbackLogger>,
    env: fmi2ComponentEnvironment,
    instance_name: CString,
    enabled: u32,
}

fn c_string(s: &str) -> CString {
    CString::new(s.replace('\0', "\\0")).expect("NULs were replaced")
}

impl Logger {
    /// A logger for `instance_name`; `logging_on` enables every category.
    pub fn new(
        callback: Option<fmi2CallbackLogger>,
        env: fmi2ComponentEnvironment,
        instance_name: &str,
        logging_on: bool,
    ) -> Self {
        let enabled = if logging_on { ALL } else { 0 };
        Logger { callback, env, instance_name: c_string(instance_name), enabled }
    }

    /// Applies `fmi2SetDebugLogging`: with no categories, all follow `on`; otherwise each
    /// named one does (`logAll` names them all). An unknown name is refused, changing nothing.
    pub fn set_categories(&mut self, on: bool, names: &[&str]) -> Result<(), String> {
        let mut mask = 0;
        for n in names {
            match CATEGORIES.iter().position(|c| c.name == *n) {
                Some(i) if i == CATEGORIES.len() - 1 => mask |= ALL,
                Some(i) => mask |= 1 << i,
                None => {
                    let known: Vec<_> = CATEGORIES.iter().map(|c| c.name).collect();
                    return Err(format!("unknown log category `{n}` (known: {})", known.join(", ")));
                }
            }
        }
        if names.is_empty() {
            mask = ALL;
        }
        if on {
            self.enabled |= mask;
        } else {
            self.enabled &= !mask;
        }
        Ok(())
    }

    /// Whether a message of `category` would reach the importer.
    pub fn is_enabled(&self, category: usize) -> bool {
        self.callback.is_some() && ((self.enabled | ALWAYS) & (1 << category)) != 0
    }

    /// Sends `message` (never interpreted as a format) if its category is enabled.
    pub fn log(&self, category: usize, status: fmi2Status, message: &str) {
        let Some(cb) = self.callback else { return };
        if !self.is_enabled(category) {
            return;
        }
        let cat = c_string(CATEGORIES[category].name);
        let msg = c_string(message);
        // SAFETY: the importer gave this callback for exactly this use; every pointer is a
        // NUL-terminated string that outlives the call, and "%s" consumes one `char*`.
        unsafe {
            cb(self.env, self.instance_name.as_ptr(), status, cat.as_ptr(), c"%s".as_ptr(), msg.as_ptr());
        }
    }

    /// Logs an error (always shown).
    pub fn error(&self, message: &str) {
        self.log(LOG_ERROR, ffi::FMI2_ERROR, message);
    }

    /// Logs a life-cycle event.
    pub fn event(&self, message: &str) {
        self.log(LOG_EVENTS, ffi::FMI2_OK, message);
    }
}
