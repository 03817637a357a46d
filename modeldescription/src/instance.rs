//! One FMU instance: the model, its checked table, the state machine, time and logger.
//! Everything lives here, behind the `fmi2Component` pointer: no global or thread-local state.

use std::ffi::CString;
use std::path::PathBuf;

use crate::access::{self, Slot};
use crate::description::{Description, ScalarVariable};
use crate::ffi::{fmi2Status, FMI2_DISCARD, FMI2_ERROR, FMI2_OK};
use crate::fmustate::{self, LayerState};
use crate::logging::{Logger, LOG_DISCARD};
use crate::model::{Experiment, Model, Setup, StepError};
use crate::rules::{causality_name, type_name, variability_name};
use crate::state::{Call, State};
use crate::variable::{Causality, Initial, Value, VarType, Variability};

/// Relative part of the communication-point tolerance.
pub const TIME_REL_TOL: f64 = 1e-9;
/// Absolute part of the communication-point tolerance.
pub const TIME_ABS_TOL: f64 = 1e-12;

/// How far an importer's time may drift from the instance's: `1e-9 * max(1, |t|) + 1e-12`,
/// i.e. relative for large times and about a nanosecond near zero.
pub fn time_tolerance(t: f64) -> f64 {
    TIME_REL_TOL * t.abs().max(1.0) + TIME_ABS_TOL
}

/// Whether `a` and `b` are the same instant within [`time_tolerance`] of `b`.
pub fn same_time(a: f64, b: f64) -> bool {
    (a - b).abs() <= time_tolerance(b)
}

/// What the layer answers: an FMI status, or a refusal to log (the call changed nothing and
/// returns `fmi2Error`).
pub type Answer = Result<fmi2Status, String>;

/// An FMU instance of model `M`.
pub struct Instance<M: Model> {
    pub(crate) desc: Description<M>,
    pub(crate) model: M,
    pub(crate) layer: LayerState,
    pub(crate) logger: Logger,
    instance_name: String,
    resource_dir: Option<PathBuf>,
    /// Keeps the strings `fmi2GetString` returned alive until its next call.
    strings_out: Vec<CString>,
    /// Values were set in Initialization Mode since `Model::initialize` last ran.
    dirty: bool,
    /// The value reference of the variable the layer keeps at `time` (independent or clock).
    time_vr: Option<u32>,
}

fn describe(v: &ScalarVariable) -> String {
    format!("`{}` (vr {})", v.name, v.value_reference)
}

/// Why `fmi2SetupExperiment` (or a restored FMU state) may not record `e`.
fn check_experiment(e: &Experiment) -> Result<(), String> {
    let start = e.start_time;
    if !start.is_finite() {
        return Err(format!("startTime = {start} is not finite"));
    }
    if let Some(s) = e.stop_time.filter(|s| !s.is_finite() || *s < start) {
        return Err(format!("stopTime = {s} must be finite and >= startTime = {start}"));
    }
    if let Some(t) = e.tolerance.filter(|t| !t.is_finite() || *t <= 0.0) {
        return Err(format!("tolerance = {t} must be finite and > 0"));
    }
    Ok(())
}

/// Why a restored layer state cannot be one this layer reached: the experiment as
/// `fmi2SetupExperiment` checks it, and the times as `fmi2DoStep` keeps them (finite, from
/// startTime on, not past stopTime), in a state the layer can be in.
fn check_layer(l: &LayerState) -> Result<(), String> {
    check_experiment(&l.experiment)?;
    if matches!(l.state, State::StepInProgress | State::StepCanceled | State::Fatal) {
        return Err(format!("state {:?} is never reached by this FMU", l.state));
    }
    let start = l.experiment.start_time;
    for (what, t) in [("time", l.time), ("lastSuccessfulTime", l.last_successful_time)] {
        if !t.is_finite() || t < start - time_tolerance(start) {
            return Err(format!("{what} = {t} must be finite and >= startTime = {start}"));
        }
        if let Some(stop) = l.experiment.stop_time.filter(|&stop| t > stop + time_tolerance(stop)) {
            return Err(format!("{what} = {t} is after stopTime = {stop}"));
        }
    }
    if l.last_successful_time > l.time + time_tolerance(l.time) {
        return Err(format!("lastSuccessfulTime = {} is after time = {}", l.last_successful_time, l.time));
    }
    Ok(())
}

impl<M: Model> Instance<M> {
    /// Creates the model and applies the table's start values.
    pub fn new(
        desc: Description<M>,
        logger: Logger,
        instance_name: &str,
        resource_dir: Option<PathBuf>,
    ) -> Result<Self, String> {
        let model = Self::fresh_model(&desc, instance_name, resource_dir.as_deref())?;
        let time_vr = desc.variables.iter().find(|v| v.keeps_time).map(|v| v.value_reference);
        Ok(Instance {
            desc,
            model,
            layer: LayerState::instantiated(),
            logger,
            instance_name: instance_name.to_owned(),
            resource_dir,
            strings_out: Vec::new(),
            dirty: true,
            time_vr,
        })
    }

    fn fresh_model(
        desc: &Description<M>,
        instance_name: &str,
        resource_dir: Option<&std::path::Path>,
    ) -> Result<M, String> {
        let mut model = M::new(&Setup { instance_name, resource_dir })?;
        for v in &desc.variables {
            if let Some(start) = &v.start {
                access::write_value(desc.access(v.value_reference), &mut model, start);
            }
        }
        Ok(model)
    }

    /// The state machine's state.
    pub fn state(&self) -> State {
        self.layer.state
    }

    /// The current communication point.
    pub fn time(&self) -> f64 {
        self.layer.time
    }

    /// The checked table.
    pub fn description(&self) -> &Description<M> {
        &self.desc
    }

    /// The logger (for the entry points' refusals).
    pub fn logger(&self) -> &Logger {
        &self.logger
    }

    /// Changes the enabled log categories.
    pub fn set_debug_logging(&mut self, on: bool, categories: &[&str]) -> Answer {
        self.logger.set_categories(on, categories).map(|()| FMI2_OK)
    }

    /// Sets the time and the variable that keeps it (if the table has one) together.
    fn set_time(&mut self, t: f64) {
        self.layer.time = t;
        if let Some(vr) = self.time_vr {
            access::write(self.desc.access(vr), &mut self.model, t);
        }
    }

    /// Puts the instance into Error after a failure of the model itself.
    fn model_failed(&mut self, call: Call, msg: &str) -> fmi2Status {
        self.layer.state = State::Error;
        self.logger.error(&format!(
            "{}: {msg}; the instance is now in state Error (call fmi2Reset, fmi2SetFMUstate or fmi2FreeInstance)",
            call.name()
        ));
        FMI2_ERROR
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start: f64, stop: Option<f64>) -> Answer {
        let experiment = Experiment { start_time: start, stop_time: stop, tolerance };
        check_experiment(&experiment)?;
        self.layer.experiment = experiment;
        self.set_time(start);
        self.layer.last_successful_time = start;
        Ok(FMI2_OK)
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self) -> Answer {
        let exp = self.layer.experiment;
        if let Err(e) = self.model.enter_initialization(&exp) {
            return Ok(self.model_failed(Call::EnterInitializationMode, &e));
        }
        self.layer.state = State::InitializationMode;
        self.logger.event("fmi2EnterInitializationMode: state InitializationMode");
        Ok(FMI2_OK)
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization(&mut self) -> Answer {
        let exp = self.layer.experiment;
        if let Err(e) = self.model.initialize(&exp).and_then(|()| self.outputs_finite()) {
            return Ok(self.model_failed(Call::ExitInitializationMode, &e));
        }
        self.dirty = false;
        self.layer.state = State::StepComplete;
        self.logger.event(&format!("fmi2ExitInitializationMode: state StepComplete at t = {}", exp.start_time));
        Ok(FMI2_OK)
    }

    /// Recomputes what depends on values set since the last time, before a `fmi2Get*`: in
    /// Initialization Mode through [`Model::initialize`], between steps through
    /// [`Model::refresh_outputs`] (outputs with direct feedthrough). `Some(status)` if the
    /// model failed.
    fn refresh(&mut self, call: Call) -> Option<fmi2Status> {
        if !self.dirty {
            return None;
        }
        let result = match self.layer.state {
            State::InitializationMode => {
                let exp = self.layer.experiment;
                self.model.initialize(&exp)
            }
            State::StepComplete => self.model.refresh_outputs(self.layer.time),
            _ => return None,
        }
        .and_then(|()| self.outputs_finite());
        match result {
            Ok(()) => {
                self.dirty = false;
                None
            }
            Err(e) => Some(self.model_failed(call, &e)),
        }
    }

    /// `Err` naming every Real output, local or calculated parameter that is not finite: the
    /// last guard that no call answers fmi2OK with a NaN or an infinity, whatever the model
    /// did. Allocates only to say what failed.
    fn outputs_finite(&mut self) -> Result<(), String> {
        let mut bad = String::new();
        for v in &self.desc.variables {
            let computed = matches!(v.causality, Causality::Output | Causality::Local | Causality::CalculatedParameter);
            if v.var_type == VarType::Real && computed {
                let x: f64 = access::read(self.desc.access(v.value_reference), &mut self.model);
                if !x.is_finite() {
                    let sep = if bad.is_empty() { "" } else { ", " };
                    bad.push_str(&format!("{sep}`{}` = {x}", v.name));
                }
            }
        }
        if bad.is_empty() {
            Ok(())
        } else {
            Err(format!("non-finite values computed from finite inputs: {bad}"))
        }
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Answer {
        self.layer.state = State::Terminated;
        self.logger.event(&format!("fmi2Terminate: terminated at t = {}", self.layer.time));
        Ok(FMI2_OK)
    }

    /// `fmi2Reset`: a new model with the start values, time and experiment as after
    /// `fmi2Instantiate`.
    pub fn reset(&mut self) -> Answer {
        match Self::fresh_model(&self.desc, &self.instance_name, self.resource_dir.as_deref()) {
            Ok(m) => self.model = m,
            Err(e) => return Ok(self.model_failed(Call::Reset, &format!("the model could not be recreated: {e}"))),
        }
        self.layer = LayerState::instantiated();
        self.dirty = true;
        self.logger.event("fmi2Reset: state Instantiated, start values restored");
        Ok(FMI2_OK)
    }

    fn lookup<T: Slot<M>>(&self, vr: u32) -> Result<&ScalarVariable, String> {
        let Some(var) = self.desc.variable(vr) else {
            return Err(format!(
                "unknown value reference {vr} (this FMU has value references 0..{})",
                self.desc.variables.len()
            ));
        };
        if var.var_type != T::TYPE {
            return Err(format!(
                "value reference {vr} is {} of type {}, not {}",
                describe(var),
                type_name(var.var_type),
                type_name(T::TYPE)
            ));
        }
        Ok(var)
    }

    /// `fmi2Get*`: all value references are checked before anything is written to `put`.
    pub fn get<T: Slot<M>>(&mut self, call: Call, vrs: &[u32], mut put: impl FnMut(usize, T)) -> Answer {
        for &vr in vrs {
            self.lookup::<T>(vr)?;
        }
        if let Some(status) = self.refresh(call) {
            return Ok(status);
        }
        // After a failed step a model may hold values that are not numbers; they are never
        // handed out with fmi2OK.
        let mut not_finite = Vec::new();
        for (i, &vr) in vrs.iter().enumerate() {
            let v: T = access::read(self.desc.access(vr), &mut self.model);
            if T::TYPE == crate::variable::VarType::Real {
                if let crate::variable::Value::Real(x) = v.to_value() {
                    if !x.is_finite() {
                        not_finite.push(format!("{} = {x}", self.desc.variable(vr).map_or("?", |d| d.name.as_str())));
                    }
                }
            }
            put(i, v);
        }
        if !not_finite.is_empty() {
            return Err(format!(
                "{} not finite (left by a failed step): call fmi2Reset or restore a saved state",
                not_finite.join(", ")
            ));
        }
        Ok(FMI2_OK)
    }

    /// `fmi2GetString`: the returned pointers stay valid until the next `fmi2GetString`.
    pub fn get_strings(&mut self, vrs: &[u32], mut put: impl FnMut(usize, *const std::ffi::c_char)) -> Answer {
        let mut out = Vec::with_capacity(vrs.len());
        self.get::<String>(Call::GetString, vrs, |_, s| {
            out.push(CString::new(s.replace('\0', "")).expect("NULs removed"))
        })?;
        self.strings_out = out;
        for (i, s) in self.strings_out.iter().enumerate() {
            put(i, s.as_ptr());
        }
        Ok(FMI2_OK)
    }

    /// Why `var` may not be set in the current state (FMI 2.0, 4.2.4, notes 1, 3 and 6).
    fn settable(&self, var: &ScalarVariable) -> Result<(), String> {
        let why = if var.variability == Variability::Constant {
            Some("a constant can never be set")
        } else if var.keeps_time {
            Some("the time is set by fmi2SetupExperiment and fmi2DoStep only")
        } else {
            let input = var.causality == Causality::Input;
            match self.layer.state {
                State::Instantiated if input || matches!(var.initial, Some(Initial::Exact | Initial::Approx)) => None,
                State::Instantiated => Some("only variables with a start value (initial exact/approx) or inputs can be set before initialization"),
                State::InitializationMode if input || var.initial == Some(Initial::Exact) => None,
                State::InitializationMode => Some("only inputs and variables with initial=exact can be set during initialization"),
                _ if input || (var.causality == Causality::Parameter && var.variability == Variability::Tunable) => None,
                _ => Some("only inputs and tunable parameters can be set after initialization"),
            }
        };
        match why {
            None => Ok(()),
            Some(why) => Err(format!(
                "cannot set {} (causality={}, variability={}) in state {:?}: {why}",
                describe(var),
                causality_name(var.causality),
                variability_name(var.variability),
                self.layer.state
            )),
        }
    }

    /// `fmi2Set*`: every value is checked before any is written, so a refused call changes
    /// nothing.
    pub fn set<T: Slot<M>>(&mut self, vrs: &[u32], value: impl Fn(usize) -> T) -> Answer {
        for (i, &vr) in vrs.iter().enumerate() {
            let var = self.lookup::<T>(vr)?;
            self.settable(var)?;
            let v = value(i);
            if let Err(why) = v.check(var) {
                let old: T = access::read(self.desc.access(vr), &mut self.model);
                return Err(format!(
                    "value {:?} for {} {why}; the value stays {:?}",
                    v.to_value(),
                    describe(&self.desc.variables[vr as usize]),
                    old.to_value()
                ));
            }
        }
        // A tunable parameter changed between steps may be refused by the model as a whole
        // (e.g. a wall axis of zero length): keep the old values to put back. Inputs never
        // take this path, so setting inputs stays allocation-free.
        let tunable_change = self.layer.state == State::StepComplete
            && vrs.iter().any(|&vr| self.desc.variables[vr as usize].causality == Causality::Parameter);
        let old: Vec<T> = if tunable_change {
            vrs.iter().map(|&vr| access::read(self.desc.access(vr), &mut self.model)).collect()
        } else {
            Vec::new()
        };
        for (i, &vr) in vrs.iter().enumerate() {
            // Coded storage takes only its type's codes; its min/max (checked above) are the
            // codes' range, so this refuses only a code missing inside that range.
            if !access::write(self.desc.access(vr), &mut self.model, value(i)) {
                return Err(format!(
                    "value {:?} for {} is not a code of its type",
                    value(i).to_value(),
                    describe(&self.desc.variables[vr as usize])
                ));
            }
        }
        if tunable_change {
            if let Err(why) = self.model.check_parameters() {
                for (&vr, v) in vrs.iter().zip(old) {
                    access::write(self.desc.access(vr), &mut self.model, v);
                }
                return Err(format!("parameter change refused: {why}; the previous values stay"));
            }
        }
        self.dirty |= !vrs.is_empty();
        Ok(FMI2_OK)
    }

    /// `fmi2DoStep`: checks the communication point, step size and stop time, then steps.
    pub fn do_step(&mut self, t: f64, h: f64) -> Answer {
        let now = self.layer.time;
        if !(h.is_finite() && h > 0.0) {
            return Err(format!("communicationStepSize = {h} must be finite and > 0"));
        }
        if !t.is_finite() || !same_time(t, now) {
            return Err(format!(
                "currentCommunicationPoint = {t} is not the instance's time {now} (difference {:e}, \
                 tolerance {:e}): a step must start where the last one ended",
                t - now,
                time_tolerance(now)
            ));
        }
        let end = t + h;
        if let Some(stop) = self.layer.experiment.stop_time {
            if end > stop + time_tolerance(stop) {
                return Err(format!("a step from {t} by {h} to {end} would pass stopTime = {stop}"));
            }
        }
        if let Some(max) = M::INFO.max_internal_steps {
            let n = self.model.internal_steps(h);
            if n.is_nan() || n > max as f64 {
                return Err(format!(
                    "communicationStepSize = {h} s would take {n:e} internal steps of {:e} s, more than the {max} \
                     one fmi2DoStep of this model may take (the bound keeps the cost of one call bounded): \
                     take steps of at most {:e} s",
                    h / n,
                    h / n * max as f64
                ));
            }
        }
        // A step the model took but whose outputs are not finite is an error, never fmi2OK.
        let result = self.model.do_step(t, h).and_then(|()| self.outputs_finite().map_err(StepError::Error));
        match result {
            Ok(()) => {
                self.dirty = false;
                self.set_time(end);
                self.layer.last_successful_time = end;
                Ok(FMI2_OK)
            }
            Err(StepError::Discard(msg)) => {
                self.layer.state = State::StepFailed;
                let text = format!("fmi2DoStep: step from {t} by {h} discarded: {msg}; state StepFailed");
                self.logger.log(LOG_DISCARD, FMI2_DISCARD, &text);
                Ok(FMI2_DISCARD)
            }
            Err(StepError::Terminate(msg)) => {
                self.layer.state = State::StepFailed;
                self.layer.terminated = true;
                let text = format!("fmi2DoStep: the model ends the simulation at {t}: {msg}");
                self.logger.log(LOG_DISCARD, FMI2_DISCARD, &text);
                Ok(FMI2_DISCARD)
            }
            Err(StepError::Error(msg)) => {
                Ok(self.model_failed(Call::DoStep, &format!("step from {t} by {h} failed: {msg}")))
            }
        }
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&self) -> f64 {
        self.layer.last_successful_time
    }

    /// `fmi2GetBooleanStatus(fmi2Terminated)`.
    pub fn terminated(&self) -> bool {
        self.layer.terminated
    }

    /// The instance's state serialized ([`crate::fmustate`]).
    pub fn save_state(&mut self) -> Vec<u8> {
        let mut values = Vec::with_capacity(self.desc.variables.len());
        for vr in 0..self.desc.variables.len() as u32 {
            values.push(access::read_value(self.desc.access(vr), &mut self.model));
        }
        let mut own = Vec::new();
        self.model.save_state(&mut own);
        fmustate::encode(self.desc.guid(), &self.layer, &values, &own)
    }

    /// Checks a serialized state against this build and the checks of `fmi2Set*` and
    /// `fmi2SetupExperiment`, without applying it (the model's own checks run when it is).
    pub fn check_state(&self, bytes: &[u8]) -> Result<(), String> {
        self.checked_decode(bytes).map(|_| ())
    }

    /// A decoded state whose layer part and every variable pass the checks of
    /// `fmi2SetupExperiment`, `fmi2DoStep` and `fmi2Set*` (finite, min/max).
    fn checked_decode<'a>(&self, bytes: &'a [u8]) -> Result<fmustate::Decoded<'a>, String> {
        let d = self.decode(bytes)?;
        check_layer(&d.layer)?;
        for (vr, value) in d.values.iter().enumerate() {
            let var = &self.desc.variables[vr];
            let checked = match value {
                Value::Real(x) => <f64 as Slot<M>>::check(x, var),
                Value::Integer(i) => <i32 as Slot<M>>::check(i, var),
                Value::Boolean(_) | Value::String(_) => Ok(()),
            };
            checked.map_err(|why| format!("value {value:?} of {} {why}", describe(var)))?;
        }
        if let Some(vr) = self.time_vr {
            if d.values[vr as usize] != Value::Real(d.layer.time) {
                return Err(format!("the time variable is {:?}, the time {}", d.values[vr as usize], d.layer.time));
            }
        }
        Ok(d)
    }

    fn decode<'a>(&self, bytes: &'a [u8]) -> Result<fmustate::Decoded<'a>, String> {
        let types: Vec<_> = self.desc.variables.iter().map(|v| v.var_type).collect();
        fmustate::decode(self.desc.guid(), &types, bytes)
    }

    /// Restores a serialized state. Every value passes the checks `fmi2Set*`,
    /// `fmi2SetupExperiment` and initialization make (finite, min/max, the model's
    /// [`Model::check_parameters`] and its own [`Model::load_state`] checks, finite outputs);
    /// a refused state changes nothing.
    pub fn restore_state(&mut self, bytes: &[u8]) -> Answer {
        let d = self.checked_decode(bytes).map_err(|e| format!("{e}; the instance keeps its state"))?;
        let backup = self.save_state();
        let applied =
            self.apply_state(&d).and_then(|()| self.model.check_parameters()).and_then(|()| self.outputs_finite());
        if let Err(e) = applied {
            let old = self.decode(&backup).expect("a state this instance just saved decodes");
            if let Err(again) = self.apply_state(&old) {
                return Ok(
                    self.model_failed(Call::SetFMUstate, &format!("{e}; restoring the previous state failed: {again}"))
                );
            }
            return Err(format!("{e}; the instance keeps its state"));
        }
        self.layer = d.layer;
        self.dirty = true;
        self.logger.event(&format!("fmi2SetFMUstate: state {:?} at t = {}", self.layer.state, self.layer.time));
        Ok(FMI2_OK)
    }

    /// Writes the variables of a decoded state, then lets the model load its own bytes (which
    /// it may check against the restored variables).
    fn apply_state(&mut self, d: &fmustate::Decoded<'_>) -> Result<(), String> {
        for (vr, v) in d.values.iter().enumerate() {
            let ok = access::write_value(self.desc.access(vr as u32), &mut self.model, v);
            debug_assert!(ok, "decode checked every type");
        }
        self.model.load_state(d.model).map_err(|e| format!("the model refused its saved bytes: {e}"))
    }

    /// Every variable's current value, in value-reference order (for tests and tools).
    pub fn values(&mut self) -> Vec<Value> {
        (0..self.desc.variables.len() as u32)
            .map(|vr| access::read_value(self.desc.access(vr), &mut self.model))
            .collect()
    }
}
