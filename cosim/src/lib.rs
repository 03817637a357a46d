//! Closed-loop co-simulation of the teleoperation FMUs (`docs/interface.md`): a fixed-step Jacobi
//! master over FMI 2.0 co-simulation FMUs imported with the `fmi` crate, wired by
//! `cosim/data/system.json` or an SSP's `SystemStructure.ssd`; the paper's scenarios as data
//! files, their metrics, SVG plots, parameter sweeps and a benchmark; runs written as MCAP, and
//! a rig's recorded run replayed through the controller FMU.
#![deny(missing_docs)]

pub mod calibrate;
pub mod component;
pub mod contact;
pub mod error;
pub mod fmulog;
pub mod metrics;
pub mod paper;
pub mod plots;
pub mod progress;
pub mod recording;
pub mod replay;
pub mod results;
pub mod runner;
pub mod scenario;
pub mod svg;
pub mod sweep;
pub mod system;
pub mod table;
pub mod trace;
pub mod truth;

pub use component::{Component, Kind, Value, Variable};
pub use error::{Error, Result};
pub use metrics::Outcome;
pub use runner::{Grid, Init, Record, Setting, Simulation};
pub use scenario::Scenario;
pub use system::System;
pub use trace::Trace;
