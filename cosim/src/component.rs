//! One FMU instance of the system: the `fmi` crate's import and co-simulation instance, its
//! variables by name (from the model description), and FMI calls whose failures name the
//! component, the call and what the FMU logged.

use std::collections::HashMap;
use std::path::Path;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::schema::ScalarVariableElement;
use fmi::fmi2::{Fmi2Error, Fmi2Res};
use fmi::traits::FmiImport;

use crate::error::{Error, Result};
use crate::fmulog;

/// A variable's causality, as the `fmi` crate reads it from the model description: an enum, so
/// the runner's checks of it cannot be misspelled.
pub use fmi::fmi2::schema::Causality;

/// The FMI base types the runner moves between FMUs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Kind {
    /// `fmi2Real`.
    Real,
    /// `fmi2Integer` (and enumerations).
    Integer,
    /// `fmi2Boolean`.
    Boolean,
}

/// A scalar value of one of the [`Kind`]s.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// A Real.
    Real(f64),
    /// An Integer.
    Integer(i32),
    /// A Boolean.
    Boolean(bool),
}

/// A variable of a component, as its model description declares it.
#[derive(Clone, Debug, PartialEq)]
pub struct Variable {
    /// Its name, e.g. `x_sd[1]`.
    pub name: String,
    /// Its value reference.
    pub vr: u32,
    /// Its type.
    pub kind: Kind,
    /// Its causality: input, output, parameter, local, ...
    pub causality: Causality,
}

/// An instantiated FMU.
pub struct Component {
    name: String,
    // Declared before the import: dropped first, so the library is freed before its folder.
    instance: InstanceCS,
    _import: Fmi2Import,
    variables: Vec<Variable>,
    by_name: HashMap<String, usize>,
}

fn status(e: &Fmi2Error) -> String {
    match e {
        Fmi2Error::Discard => "fmi2Discard".into(),
        Fmi2Error::Error => "fmi2Error".into(),
        Fmi2Error::Fatal => "fmi2Fatal".into(),
        other => other.to_string(),
    }
}

impl Component {
    /// Extracts `fmu` and instantiates it for co-simulation as `name`.
    pub fn load(name: &str, fmu: &Path) -> Result<Component> {
        fmulog::install();
        let import: Fmi2Import = fmi::import::from_path(fmu).map_err(|e| Error::file(fmu, e))?;
        let md = import.model_description();
        if md.co_simulation.is_none() {
            return Err(Error::file(fmu, "the FMU does not support co-simulation"));
        }
        let mut variables = Vec::new();
        for v in md.get_model_variables() {
            let kind = match v.elem {
                ScalarVariableElement::Real(_) => Kind::Real,
                ScalarVariableElement::Integer(_) | ScalarVariableElement::Enumeration => Kind::Integer,
                ScalarVariableElement::Boolean(_) => Kind::Boolean,
                ScalarVariableElement::String => continue, // nothing of ours moves strings
            };
            variables.push(Variable {
                name: v.name.clone(),
                vr: v.value_reference,
                kind,
                causality: v.causality.clone(),
            });
        }
        let by_name = variables.iter().enumerate().map(|(i, v)| (v.name.clone(), i)).collect();
        fmulog::take(name);
        let instance = import.instantiate_cs(name, false, false).map_err(|e| Error::Fmi {
            component: name.to_owned(),
            call: "fmi2Instantiate",
            time: None,
            status: e.to_string(),
            log: fmulog::take(name),
        })?;
        Ok(Component { name: name.to_owned(), instance, _import: import, variables, by_name })
    }

    /// The instance name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Every variable that has a Real, Integer or Boolean type, in model-description order.
    pub fn variables(&self) -> &[Variable] {
        &self.variables
    }

    /// The variable called `name`, or an error naming the component and the variable.
    pub fn variable(&self, name: &str) -> Result<&Variable> {
        self.by_name
            .get(name)
            .map(|&i| &self.variables[i])
            .ok_or_else(|| Error::UnknownVariable { component: self.name.clone(), variable: name.to_owned() })
    }

    fn check(&self, call: &'static str, time: Option<f64>, r: std::result::Result<Fmi2Res, Fmi2Error>) -> Result<()> {
        match r {
            Ok(_) => Ok(()),
            Err(e) => Err(Error::Fmi {
                component: self.name.clone(),
                call,
                time,
                status: status(&e),
                log: fmulog::take(&self.name),
            }),
        }
    }

    /// Sets a parameter or input by name, converting JSON-ish values to the variable's type.
    pub fn set(&mut self, name: &str, value: Value) -> Result<()> {
        let v = self.variable(name)?.clone();
        let bad =
            |message: String| Error::Variable { component: self.name.clone(), variable: name.to_owned(), message };
        let vr = [v.vr];
        let r = match (v.kind, value) {
            (Kind::Real, Value::Real(x)) => self.instance.set_real(&vr, &[x]),
            (Kind::Real, Value::Integer(i)) => self.instance.set_real(&vr, &[f64::from(i)]),
            (Kind::Integer, Value::Integer(i)) => self.instance.set_integer(&vr, &[i]),
            (Kind::Integer, Value::Real(x)) if x.fract() == 0.0 && x.abs() <= f64::from(i32::MAX) => {
                self.instance.set_integer(&vr, &[x as i32])
            }
            (Kind::Boolean, Value::Boolean(b)) => self.instance.set_boolean(&vr, &[i32::from(b)]),
            (kind, value) => return Err(bad(format!("cannot set a {kind:?} variable to {value:?}"))),
        };
        self.check("fmi2Set*", None, r).map_err(|e| match e {
            Error::Fmi { log, status, .. } => {
                bad(format!("the FMU refused the value {value:?} ({status}) {}", log.join("; ")))
            }
            other => other,
        })
    }

    /// `fmi2SetupExperiment` (no tolerance) and `fmi2EnterInitializationMode`.
    pub fn enter_initialization(&mut self, start: f64, stop: Option<f64>) -> Result<()> {
        let r = self.instance.setup_experiment(None, start, stop);
        self.check("fmi2SetupExperiment", None, r)?;
        let r = self.instance.enter_initialization_mode();
        self.check("fmi2EnterInitializationMode", None, r)
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization(&mut self) -> Result<()> {
        let r = self.instance.exit_initialization_mode();
        self.check("fmi2ExitInitializationMode", None, r)
    }

    /// `fmi2DoStep(t, h, noSetFMUStatePriorToCurrentPoint = true)`.
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<()> {
        let r = self.instance.do_step(t, h, true);
        self.check("fmi2DoStep", Some(t), r)
    }

    /// `fmi2Reset`: back to the state after instantiation, every variable at its start.
    pub fn reset(&mut self) -> Result<()> {
        let r = self.instance.reset();
        self.check("fmi2Reset", None, r)
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Result<()> {
        let r = self.instance.terminate();
        self.check("fmi2Terminate", None, r)
    }

    /// One batched get/set call: nothing for no variables, else `f` and its status checked.
    fn batch(
        &mut self,
        call: &'static str,
        n: usize,
        f: impl FnOnce(&mut InstanceCS) -> std::result::Result<Fmi2Res, Fmi2Error>,
    ) -> Result<()> {
        if n == 0 {
            return Ok(());
        }
        let r = f(&mut self.instance);
        self.check(call, None, r)
    }

    /// `fmi2GetReal` of `vrs` into `out`.
    pub fn get_reals(&mut self, vrs: &[u32], out: &mut [f64]) -> Result<()> {
        self.batch("fmi2GetReal", vrs.len(), |i| i.get_real(vrs, out))
    }

    /// `fmi2GetInteger` of `vrs` into `out`.
    pub fn get_integers(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<()> {
        self.batch("fmi2GetInteger", vrs.len(), |i| i.get_integer(vrs, out))
    }

    /// `fmi2GetBoolean` of `vrs` into `out` (0 false, else true).
    pub fn get_booleans(&mut self, vrs: &[u32], out: &mut [i32]) -> Result<()> {
        self.batch("fmi2GetBoolean", vrs.len(), |i| i.get_boolean(vrs, out))
    }

    /// `fmi2SetReal`.
    pub fn set_reals(&mut self, vrs: &[u32], values: &[f64]) -> Result<()> {
        self.batch("fmi2SetReal", vrs.len(), |i| i.set_real(vrs, values))
    }

    /// `fmi2SetInteger`.
    pub fn set_integers(&mut self, vrs: &[u32], values: &[i32]) -> Result<()> {
        self.batch("fmi2SetInteger", vrs.len(), |i| i.set_integer(vrs, values))
    }

    /// `fmi2SetBoolean`.
    pub fn set_booleans(&mut self, vrs: &[u32], values: &[i32]) -> Result<()> {
        self.batch("fmi2SetBoolean", vrs.len(), |i| i.set_boolean(vrs, values))
    }
}
