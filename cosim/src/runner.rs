//! The co-simulation master: fixed communication step, Jacobi order.
//!
//! At each communication point `t_k = t0 + k h`:
//! 1. every component steps `fmi2DoStep(t_k, h)` on the inputs set at `t_k` — all on the
//!    outputs of the previous communication point, none sees another's new outputs;
//! 2. every component's outputs are read (`fmi2Get*`, batched per type);
//! 3. every connection is applied (`fmi2Set*` of the inputs, batched per type);
//! 4. the recorded signals are appended as the row of `t_{k+1}` (recorded inputs show the
//!    values just set, i.e. those the next step uses).
//!
//! This is what `fmpy.ssp.simulate_ssp` does (it labels the row with `t_k` instead).
//! Initialization: parameters are set after instantiation, then every component enters
//! Initialization Mode; with [`Init::Propagate`] the outputs are passed along the
//! connections (as many rounds as there are components, so chains settle) before
//! `fmi2ExitInitializationMode`, so the first step sees consistent inputs. [`Init::Zero`]
//! reproduces `simulate_ssp`, which sets every connected input to 0 (false) for the first step.
//!
//! The step loop allocates nothing: buffers and the trace are sized before it starts.

use crate::component::{Causality, Component, Kind, Value};
use crate::error::{Error, Result};
use crate::system::{End, System};
use crate::trace::Trace;

/// How connected inputs are set before the first step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Init {
    /// Outputs after initialization are passed along the connections (the default).
    #[default]
    Propagate,
    /// Every connected input is 0 / false in the first step (as `fmpy.ssp.simulate_ssp`).
    Zero,
}

/// What a run records.
#[derive(Clone, Debug, PartialEq)]
pub enum Record {
    /// Every output of every component.
    AllOutputs,
    /// These signals, `component.variable`; `component.name` stands for all of
    /// `name[1]`, `name[2]`, ... when the FMU has no scalar `name`.
    Signals(Vec<String>),
}

/// A parameter (or input start) to set before initialization.
#[derive(Clone, Debug, PartialEq)]
pub struct Setting {
    /// The component.
    pub component: String,
    /// The variable.
    pub variable: String,
    /// The value.
    pub value: Value,
}

/// The time grid of a run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Grid {
    /// Start time, s.
    pub start: f64,
    /// Stop time, s.
    pub stop: f64,
    /// Communication step, s.
    pub step: f64,
}

impl Grid {
    /// Number of steps: `(stop - start) / step`, rounded to the nearest integer.
    pub fn steps(&self) -> Result<usize> {
        let n = (self.stop - self.start) / self.step;
        if !(self.step > 0.0 && n.is_finite() && n >= 0.0) {
            return Err(Error::Spec(format!(
                "bad time grid: start {} s, stop {} s, step {} s",
                self.start, self.stop, self.step
            )));
        }
        let k = n.round();
        if (n - k).abs() > 1e-6 {
            return Err(Error::Spec(format!(
                "the stop time {} s is not a whole number of steps of {} s from {} s",
                self.stop, self.step, self.start
            )));
        }
        Ok(k as usize)
    }
}

/// Values read from or written to one component, per type: value references and values.
#[derive(Default)]
struct Bank<T> {
    vrs: Vec<u32>,
    values: Vec<T>,
}

impl<T: Copy + Default> Bank<T> {
    /// The slot of `vr`, added if new.
    fn slot(&mut self, vr: u32) -> usize {
        match self.vrs.iter().position(|&v| v == vr) {
            Some(i) => i,
            None => {
                self.vrs.push(vr);
                self.values.push(T::default());
                self.vrs.len() - 1
            }
        }
    }
}

/// One bank per type.
#[derive(Default)]
struct Banks {
    real: Bank<f64>,
    int: Bank<i32>,
    boolean: Bank<i32>,
}

impl Banks {
    fn slot(&mut self, kind: Kind, vr: u32) -> usize {
        match kind {
            Kind::Real => self.real.slot(vr),
            Kind::Integer => self.int.slot(vr),
            Kind::Boolean => self.boolean.slot(vr),
        }
    }

    fn get(&mut self, c: &mut Component) -> Result<()> {
        c.get_reals(&self.real.vrs, &mut self.real.values)?;
        c.get_integers(&self.int.vrs, &mut self.int.values)?;
        c.get_booleans(&self.boolean.vrs, &mut self.boolean.values)
    }

    fn set(&self, c: &mut Component) -> Result<()> {
        c.set_reals(&self.real.vrs, &self.real.values)?;
        c.set_integers(&self.int.vrs, &self.int.values)?;
        c.set_booleans(&self.boolean.vrs, &self.boolean.values)
    }

    /// A slot's value as f64 (Booleans 0 / 1).
    fn value(&self, kind: Kind, slot: usize) -> f64 {
        match kind {
            Kind::Real => self.real.values[slot],
            Kind::Integer => f64::from(self.int.values[slot]),
            Kind::Boolean => f64::from(u8::from(self.boolean.values[slot] != 0)),
        }
    }
}

/// What is read from one component after a step and written to it before the next.
#[derive(Default)]
struct Io {
    out: Banks,
    inp: Banks,
    // Recorded variables that are not outputs (inputs, parameters, locals): read after the
    // inputs are set, so an input's row shows the value the next step uses.
    extra: Banks,
    // The links into this component: (input slot, source component, its output slot).
    real_src: Vec<Link>,
    int_src: Vec<Link>,
    bool_src: Vec<Link>,
}

/// A link into a component: its input slot, the source component and that one's output slot.
type Link = (usize, usize, usize);

/// Sets component `i`'s input values of one type from their sources (or to zero).
fn copy_links<T: Copy + Default>(
    io: &mut [Io],
    i: usize,
    zero: bool,
    links: fn(&Io) -> &Vec<Link>,
    outputs: fn(&Io) -> &Vec<T>,
    inputs: fn(&mut Io) -> &mut Vec<T>,
) {
    for k in 0..links(&io[i]).len() {
        let (slot, c, s) = links(&io[i])[k];
        let v = if zero { T::default() } else { outputs(&io[c])[s] };
        inputs(&mut io[i])[slot] = v;
    }
}

/// A recorded signal: component, type, slot in the output or the extra bank.
#[derive(Clone, Copy)]
struct Tap {
    component: usize,
    kind: Kind,
    output: bool,
    slot: usize,
}

/// The loaded and wired system, ready to run (several times: each run after the first
/// resets the instances with `fmi2Reset`).
pub struct Simulation {
    components: Vec<Component>,
    io: Vec<Io>,
    taps: Vec<Tap>,
    names: Vec<String>,
    used: bool,
    // Wall time inside each component's fmi2DoStep, when timing is on.
    timing: Option<Vec<std::time::Duration>>,
}

impl Simulation {
    /// Instantiates every component of `system` and resolves its connections and the
    /// signals to record against the FMUs' model descriptions.
    pub fn new(system: &System, record: &Record) -> Result<Simulation> {
        let mut components = Vec::with_capacity(system.components.len());
        for c in &system.components {
            components.push(Component::load(&c.name, &c.fmu)?);
        }
        let mut io: Vec<Io> = components.iter().map(|_| Io::default()).collect();
        let find = |name: &str| {
            system
                .components
                .iter()
                .position(|c| c.name == name)
                .ok_or_else(|| Error::UnknownComponent(name.to_owned()))
        };
        for c in &system.connections {
            let (fi, ti) = (find(&c.from.component)?, find(&c.to.component)?);
            let from = components[fi].variable(&c.from.variable)?.clone();
            let to = components[ti].variable(&c.to.variable)?.clone();
            let wrong = |e: &End, message: String| Error::Variable {
                component: e.component.clone(),
                variable: e.variable.clone(),
                message,
            };
            if from.causality != Causality::Output {
                return Err(wrong(
                    &c.from,
                    format!("is {}, not an output: it cannot drive a connection", from.causality),
                ));
            }
            if to.causality != Causality::Input {
                return Err(wrong(&c.to, format!("is {}, not an input: no connection can drive it", to.causality)));
            }
            if from.kind != to.kind {
                return Err(wrong(
                    &c.to,
                    format!("is {:?} but {}.{} is {:?}", to.kind, c.from.component, c.from.variable, from.kind),
                ));
            }
            let s = io[fi].out.slot(from.kind, from.vr);
            let d = io[ti].inp.slot(to.kind, to.vr);
            let links = match from.kind {
                Kind::Real => &mut io[ti].real_src,
                Kind::Integer => &mut io[ti].int_src,
                Kind::Boolean => &mut io[ti].bool_src,
            };
            links.push((d, fi, s));
        }
        let mut taps = Vec::new();
        let mut names = vec!["time".to_owned()];
        let wanted: Vec<(usize, String)> = match record {
            Record::AllOutputs => components
                .iter()
                .enumerate()
                .flat_map(|(i, c)| {
                    c.variables().iter().filter(|v| v.causality == Causality::Output).map(move |v| (i, v.name.clone()))
                })
                .collect(),
            Record::Signals(list) => {
                let mut out = Vec::new();
                for s in list {
                    let (ci, var) = split_signal(system, s)?;
                    let c = &components[ci];
                    if c.variable(var).is_ok() {
                        out.push((ci, var.to_owned()));
                    } else {
                        let elems: Vec<_> =
                            (1..).map(|i| format!("{var}[{i}]")).take_while(|n| c.variable(n).is_ok()).collect();
                        if elems.is_empty() {
                            c.variable(var)?;
                        }
                        out.extend(elems.into_iter().map(|n| (ci, n)));
                    }
                }
                out
            }
        };
        for (ci, var) in wanted {
            let v = components[ci].variable(&var)?;
            let output = v.causality == Causality::Output;
            let bank = if output { &mut io[ci].out } else { &mut io[ci].extra };
            let slot = bank.slot(v.kind, v.vr);
            taps.push(Tap { component: ci, kind: v.kind, output, slot });
            names.push(format!("{}.{}", system.components[ci].name, var));
        }
        Ok(Simulation { components, io, taps, names, used: false, timing: None })
    }

    /// The recorded column names (`time` first).
    pub fn signal_names(&self) -> &[String] {
        &self.names
    }

    /// Measures the wall time each component spends in `fmi2DoStep` from now on (two clock
    /// reads per step and component; for benchmarks).
    pub fn measure_steps(&mut self) {
        self.timing = Some(vec![std::time::Duration::ZERO; self.components.len()]);
    }

    /// The measured time in `fmi2DoStep` per component (instance name, seconds) since
    /// [`Simulation::measure_steps`].
    pub fn step_times(&self) -> Vec<(String, f64)> {
        let t = self.timing.as_deref().unwrap_or(&[]);
        self.components.iter().zip(t).map(|(c, d)| (c.name().to_owned(), d.as_secs_f64())).collect()
    }

    /// A component by instance name.
    pub fn component(&self, name: &str) -> Result<&Component> {
        self.components.iter().find(|c| c.name() == name).ok_or_else(|| Error::UnknownComponent(name.to_owned()))
    }

    /// Runs the system on `grid` with `settings` applied before initialization.
    /// `progress` is called with the fraction done, about a hundred times per run.
    pub fn run(
        &mut self,
        grid: Grid,
        settings: &[Setting],
        init: Init,
        progress: &mut dyn FnMut(f64),
    ) -> Result<Trace> {
        let n = grid.steps()?;
        if self.used {
            for c in &mut self.components {
                c.reset()?;
            }
        }
        self.used = true;
        for s in settings {
            let c = self
                .components
                .iter_mut()
                .find(|c| c.name() == s.component)
                .ok_or_else(|| Error::UnknownComponent(s.component.clone()))?;
            c.set(&s.variable, s.value)?;
        }
        for c in &mut self.components {
            c.enter_initialization(grid.start, Some(grid.stop))?;
        }
        if init == Init::Propagate {
            for _ in 0..self.components.len() {
                self.read_outputs()?;
                self.write_inputs(false)?;
            }
        }
        for c in &mut self.components {
            c.exit_initialization()?;
        }
        self.read_outputs()?;
        self.write_inputs(init == Init::Zero)?;
        self.read_extras()?;
        let mut trace = Trace::with_capacity(self.names.clone(), n + 1);
        self.record(&mut trace, grid.start);
        let every = (n / 100).max(1);
        for k in 0..n {
            let t = grid.start + k as f64 * grid.step;
            match self.timing.as_mut() {
                None => {
                    for c in &mut self.components {
                        c.do_step(t, grid.step)?;
                    }
                }
                Some(spent) => {
                    for (c, d) in self.components.iter_mut().zip(spent.iter_mut()) {
                        let t0 = std::time::Instant::now();
                        c.do_step(t, grid.step)?;
                        *d += t0.elapsed();
                    }
                }
            }
            self.read_outputs()?;
            self.write_inputs(false)?;
            self.read_extras()?;
            self.record(&mut trace, grid.start + (k + 1) as f64 * grid.step);
            if (k + 1) % every == 0 {
                progress((k + 1) as f64 / n as f64);
            }
        }
        for c in &mut self.components {
            c.terminate()?;
        }
        Ok(trace)
    }

    /// Reads one bank of every component (the outputs, or the recorded non-outputs).
    fn read(&mut self, bank: fn(&mut Io) -> &mut Banks) -> Result<()> {
        for (c, io) in self.components.iter_mut().zip(&mut self.io) {
            bank(io).get(c)?;
        }
        Ok(())
    }

    fn read_outputs(&mut self) -> Result<()> {
        self.read(|io| &mut io.out)
    }

    fn read_extras(&mut self) -> Result<()> {
        self.read(|io| &mut io.extra)
    }

    /// Copies every connection's output value to its input, then sets the inputs; with
    /// `zero`, sets every connected input to 0 / false instead.
    fn write_inputs(&mut self, zero: bool) -> Result<()> {
        for i in 0..self.io.len() {
            copy_links(
                &mut self.io,
                i,
                zero,
                |io| &io.real_src,
                |io| &io.out.real.values,
                |io| &mut io.inp.real.values,
            );
            copy_links(&mut self.io, i, zero, |io| &io.int_src, |io| &io.out.int.values, |io| &mut io.inp.int.values);
            copy_links(
                &mut self.io,
                i,
                zero,
                |io| &io.bool_src,
                |io| &io.out.boolean.values,
                |io| &mut io.inp.boolean.values,
            );
            self.io[i].inp.set(&mut self.components[i])?;
        }
        Ok(())
    }

    fn record(&self, trace: &mut Trace, t: f64) {
        let io = &self.io;
        trace.push(std::iter::once(t).chain(self.taps.iter().map(|tap| {
            let b = &io[tap.component];
            if tap.output { &b.out } else { &b.extra }.value(tap.kind, tap.slot)
        })));
    }
}

/// `component.variable` split at the component's name (variable names contain dots too).
fn split_signal<'a>(system: &System, signal: &'a str) -> Result<(usize, &'a str)> {
    system
        .components
        .iter()
        .enumerate()
        .find_map(|(i, c)| signal.strip_prefix(c.name.as_str()).and_then(|r| r.strip_prefix('.')).map(|v| (i, v)))
        .ok_or_else(|| {
            Error::Spec(format!("signal `{signal}`: expected `component.variable` with a component of the system"))
        })
}
