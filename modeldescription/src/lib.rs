//! The generic FMI 2.0 co-simulation export layer of this project.
//!
//! A model is a plain struct implementing [`Model`]; its [`Model::declare`] is the one
//! source of truth for its variables: from that table come the value references,
//! `modelDescription.xml` (our own emitter, [`Description::xml`]), the GUID (a hash of that
//! XML) and every check the `fmi2*` functions make. [`export_fmi2!`] generates the C entry
//! points, which forward to [`api`]. The crate's README follows: an example (a doctest), the
//! state machine, the FMU-state format and the communication-point tolerance.
//!
#![doc = include_str!("../README.md")]
#![deny(missing_docs)]
// Scalar functions from the pure-Rust libm only (clippy.toml says why).
#![cfg_attr(not(test), deny(clippy::disallowed_methods))]

mod access;
pub mod api;
pub mod codec;
mod description;
mod docs;
pub mod ffi;
pub mod fmustate;
pub mod guid;
pub mod importer;
mod instance;
mod logging;
mod macros;
mod markdown;
mod model;
mod rules;
mod state;
mod units;
mod uri;
mod variable;
mod xml;

pub use description::{Description, ScalarVariable, TableError};
pub use instance::{same_time, time_tolerance, Instance, TIME_ABS_TOL, TIME_REL_TOL};
pub use model::{DefaultExperiment, Experiment, Model, ModelInfo, Setup, StepError};
pub use state::{Call, State};
pub use variable::{
    Access, Accessor, Causality, CodedAccess, Declaration, Declarations, EnumItem, EnumType, Initial, Value, VarType,
    Variability,
};
pub use xml::Codes;
