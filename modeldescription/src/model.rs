//! The trait a model implements to become an FMU.

use std::path::Path;

use crate::variable::Declarations;

/// `DefaultExperiment` of the model description.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DefaultExperiment {
    /// `startTime`.
    pub start_time: f64,
    /// `stopTime`, if the model suggests one.
    pub stop_time: Option<f64>,
    /// `stepSize`: the communication step the model is meant for.
    pub step_size: Option<f64>,
    /// `tolerance`, if relevant.
    pub tolerance: Option<f64>,
}

impl DefaultExperiment {
    /// From time 0 to `stop_time` at communication step `step_size`, no tolerance: what a
    /// fixed-step co-simulation model suggests.
    pub const fn fixed_step(stop_time: f64, step_size: f64) -> DefaultExperiment {
        DefaultExperiment { start_time: 0.0, stop_time: Some(stop_time), step_size: Some(step_size), tolerance: None }
    }
}

/// The fixed facts about a model that go into `fmiModelDescription` and `CoSimulation`.
#[derive(Clone, Copy, Debug)]
pub struct ModelInfo {
    /// `modelName`.
    pub model_name: &'static str,
    /// `modelIdentifier`: the shared library's file name without extension, and the
    /// `model-identifier` in the crate's `[package.metadata.fmu]`.
    pub model_identifier: &'static str,
    /// `description`.
    pub description: &'static str,
    /// `author`.
    pub author: &'static str,
    /// `version`.
    pub version: &'static str,
    /// `DefaultExperiment`.
    pub default_experiment: DefaultExperiment,
    /// The most internal steps (controller ticks, integrator steps: see
    /// [`Model::internal_steps`]) one `fmi2DoStep` may take, so that no call costs more than a
    /// bounded time: a longer step is refused with `fmi2Error` and changes nothing. `None`:
    /// the model's cost does not grow with the step size.
    pub max_internal_steps: Option<u64>,
}

/// What `fmi2Instantiate` tells the model.
#[derive(Clone, Copy, Debug)]
pub struct Setup<'a> {
    /// The importer's `instanceName`.
    pub instance_name: &'a str,
    /// The unpacked FMU's `resources/` folder; `None` when the importer gave no resource
    /// location (NULL or empty: the model may fall back to compiled-in data, the layer has
    /// logged a warning). A location that is given but is not an existing folder never gets
    /// here: `fmi2Instantiate` refuses it.
    pub resource_dir: Option<&'a Path>,
}

/// What `fmi2SetupExperiment` recorded (start time, optional stop time and tolerance).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Experiment {
    /// `startTime`.
    pub start_time: f64,
    /// `stopTime` when `stopTimeDefined`.
    pub stop_time: Option<f64>,
    /// `tolerance` when `toleranceDefined`.
    pub tolerance: Option<f64>,
}

impl Default for Experiment {
    fn default() -> Self {
        Experiment { start_time: 0.0, stop_time: None, tolerance: None }
    }
}

/// Why a model could not take a step.
#[derive(Clone, Debug, PartialEq)]
pub enum StepError {
    /// The step was not taken but the instance is sound (`fmi2Discard`, state StepFailed):
    /// the importer may restore an FMU state and retry, e.g. with a smaller step.
    Discard(String),
    /// The simulation has ended for this model (`fmi2Discard` and
    /// `fmi2GetBooleanStatus(fmi2Terminated)` = true).
    Terminate(String),
    /// The model is broken (`fmi2Error`, state Error): only reset, a saved FMU state or
    /// freeing the instance help.
    Error(String),
}

/// A co-simulation model. The model owns a plain struct of values; [`Model::declare`] maps
/// each FMU variable to one of its fields. The export layer ([`crate::export_fmi2!`]) does
/// all the FMI bookkeeping around these few methods.
pub trait Model: Sized + Send + 'static {
    /// Names, identifier and default experiment.
    const INFO: ModelInfo;

    /// Declares every variable, in value-reference order (see [`Declarations`]).
    fn declare(table: &mut Declarations<Self>);

    /// Creates the model; start values from the table are applied afterwards, so fields
    /// that are variables may start with any value.
    fn new(setup: &Setup<'_>) -> Result<Self, String>;

    /// Called by `fmi2EnterInitializationMode`.
    fn enter_initialization(&mut self, _experiment: &Experiment) -> Result<(), String> {
        Ok(())
    }

    /// Computes calculated parameters and outputs from the parameters and inputs set so far.
    /// Called by `fmi2ExitInitializationMode`, and by `fmi2Get*` in Initialization Mode when
    /// values were set since the last call (so an importer can read consistent outputs while
    /// it initializes a loop of FMUs): it must give the same result however often it is called.
    fn initialize(&mut self, experiment: &Experiment) -> Result<(), String>;

    /// Checks the parameters as a whole after the importer changed a tunable one between
    /// steps; an `Err` makes the layer put the old values back and answer `fmi2Error` with the
    /// message, so a bad value costs nothing (the instance stays in StepComplete). Default:
    /// everything the table's min/max allow is fine.
    fn check_parameters(&self) -> Result<(), String> {
        Ok(())
    }

    /// Between steps, after the importer set inputs and before it reads outputs: recompute the
    /// outputs that depend directly on inputs (those declared with a non-empty
    /// `depends_on`), at time `t`, without advancing. Default: nothing (no feedthrough).
    /// Called at most once per set/get sequence; must not allocate.
    fn refresh_outputs(&mut self, _t: f64) -> Result<(), String> {
        Ok(())
    }

    /// How many internal steps a communication step of `h` takes with the current
    /// parameters (checked against [`ModelInfo::max_internal_steps`] before the step).
    /// Default: one.
    fn internal_steps(&self, _h: f64) -> f64 {
        1.0
    }

    /// Advances from `t` to `t + h`, reading inputs and writing outputs in the fields (the
    /// layer itself sets the independent variable, if declared, to `t + h` afterwards).
    /// Called once per communication step: must not allocate, lock or log.
    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError>;

    /// Appends the model's state that is not a table variable (integrator states, filter
    /// memories, ...) to `out`, for `fmi2GetFMUstate`. Table variables are saved by the layer.
    fn save_state(&self, out: &mut Vec<u8>);

    /// Restores what [`Model::save_state`] wrote, for `fmi2SetFMUstate`: called after the
    /// layer wrote the state's variables (each checked as `fmi2Set*` checks it), so it can
    /// check its own values against them; then [`Model::check_parameters`] runs. Any `Err`
    /// makes the layer put the previous state back, so a refused state changes nothing.
    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String>;
}
