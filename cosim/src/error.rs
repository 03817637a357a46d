//! Errors of the runner, each naming the component and variable it is about.

use std::fmt;

/// Everything that can go wrong loading, wiring or stepping a system.
#[derive(Debug, Clone, PartialEq)]
pub enum Error {
    /// A file could not be read, parsed or written.
    File {
        /// The file.
        path: String,
        /// What went wrong.
        message: String,
    },
    /// A system, scenario or sweep description is inconsistent.
    Spec(String),
    /// A component name that the system does not have.
    UnknownComponent(String),
    /// A variable name that the component's model description does not have.
    UnknownVariable {
        /// The component.
        component: String,
        /// The variable asked for.
        variable: String,
    },
    /// A variable used against its causality or type (e.g. an output wired as an input).
    Variable {
        /// The component.
        component: String,
        /// The variable.
        variable: String,
        /// What is wrong.
        message: String,
    },
    /// An FMI call that did not return OK/Warning.
    Fmi {
        /// The component (instance name).
        component: String,
        /// The FMI function, e.g. `fmi2DoStep`.
        call: &'static str,
        /// The communication point, for steps.
        time: Option<f64>,
        /// The status returned (Discard, Error, Fatal).
        status: String,
        /// What the FMU logged while the call ran.
        log: Vec<String>,
    },
}

impl Error {
    /// A file error from anything displayable.
    pub fn file(path: impl AsRef<std::path::Path>, message: impl fmt::Display) -> Error {
        Error::File { path: path.as_ref().display().to_string(), message: message.to_string() }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::File { path, message } => write!(f, "{path}: {message}"),
            Error::Spec(m) => write!(f, "{m}"),
            Error::UnknownComponent(c) => write!(f, "the system has no component `{c}`"),
            Error::UnknownVariable { component, variable } => {
                write!(f, "component `{component}` has no variable `{variable}`")
            }
            Error::Variable { component, variable, message } => write!(f, "{component}.{variable}: {message}"),
            Error::Fmi { component, call, time, status, log } => {
                write!(f, "component `{component}`: {call}")?;
                if let Some(t) = time {
                    write!(f, " at t = {t} s")?;
                }
                write!(f, " returned {status}")?;
                for line in log {
                    write!(f, "\n  {component}: {line}")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for Error {}

/// Shorthand for results of this crate.
pub type Result<T> = std::result::Result<T, Error>;
