//! The controller FMU's own FMU-state bytes (the layer saves the variables): three codec
//! records.
//!
//! - `controller state`: whether the controller is built (not before initialization), the
//!   tick grid (next tick, start time);
//! - `parameters in force`: every parameter the controller runs with, through the parameter
//!   declarations ([`params::table`]), so each is checked as `fmi2Set*` checks it and a new
//!   parameter is saved without code here;
//! - `controller snapshot` (when built): teleop-core's [`Snapshot`], value by value.

use crate::params::{self, Parameters};
use crate::TeleopController;
use modeldescription::codec::{Reader, Record, Writer};
use teleop_core::codes::Coded;
use teleop_core::controller::{Snapshot, StateVisitor};

const STATE: Record = Record { tag: "controller state", version: 1 };
const PARAMETERS: Record = Record { tag: "parameters in force", version: 1 };
const SNAPSHOT: Record = Record { tag: "controller snapshot", version: Snapshot::LAYOUT };

/// Writes each visited value.
struct Save<'w, 'a>(&'w mut Writer<'a>);

impl StateVisitor for Save<'_, '_> {
    fn reals(&mut self, _: &'static str, values: &mut [f64]) {
        self.0.f64s(values);
    }
    fn flag(&mut self, _: &'static str, value: &mut bool) {
        self.0.bool(*value);
    }
    fn choice<T: Coded>(&mut self, _: &'static str, value: &mut T) {
        self.0.i32(value.code());
    }
}

/// Reads each visited value, checked (finite Reals, exact flags, known codes); after the first
/// refusal it reads nothing more and keeps that error.
struct Load<'r, 'a> {
    r: &'r mut Reader<'a>,
    error: Option<String>,
}

impl<'a> Load<'_, 'a> {
    fn read<T>(&mut self, f: impl FnOnce(&mut Reader<'a>) -> Result<T, String>) -> Option<T> {
        if self.error.is_some() {
            return None;
        }
        f(self.r).map_err(|e| self.error = Some(e)).ok()
    }
}

impl StateVisitor for Load<'_, '_> {
    fn reals(&mut self, name: &'static str, values: &mut [f64]) {
        self.read(|r| r.f64s_into(name, values));
    }
    fn flag(&mut self, name: &'static str, value: &mut bool) {
        if let Some(b) = self.read(|r| r.bool(name)) {
            *value = b;
        }
    }
    fn choice<T: Coded>(&mut self, name: &'static str, value: &mut T) {
        let Some(c) = self.read(|r| r.i32(name)) else { return };
        match T::from_code(c) {
            Some(t) => *value = t,
            None => {
                let codes: Vec<i32> = T::TABLE.iter().map(|t| t.code).collect();
                self.error = Some(format!("{}: {name} code {c} is not one of {codes:?}", SNAPSHOT.tag));
            }
        }
    }
}

/// [`modeldescription::Model::save_state`] of the controller FMU.
pub fn save(m: &TeleopController, out: &mut Vec<u8>) {
    let w = &mut Writer::new(out, STATE);
    w.bool(m.ctl.is_some()).u64(m.next_tick).f64(m.start_time);
    w.record(PARAMETERS).variables(params::table(), &mut m.applied.clone());
    if let Some(ctl) = &m.ctl {
        w.record(SNAPSHOT);
        ctl.snapshot().visit(&mut Save(w));
    }
}

/// [`modeldescription::Model::load_state`] of the controller FMU: every value checked, against
/// the restored variables too; an error changes nothing.
pub fn load(m: &mut TeleopController, bytes: &[u8]) -> Result<(), String> {
    let mut r = Reader::new(bytes, STATE)?;
    let has_controller = r.bool("controller built")?;
    let next_tick = r.u64("next tick")?;
    let start_time = r.f64("start time")?;
    r.record(PARAMETERS)?;
    let mut applied = Parameters::default();
    r.variables(params::table(), &mut applied)?;
    if has_controller && applied.ts != m.p.ts {
        return Err(format!("controller state: Ts in force {} is not the parameter Ts = {}", applied.ts, m.p.ts));
    }
    // The next tick falls within one period after the restored time (the layer wrote
    // `time` already): else a step would run ticks from a far time, or none for ages.
    let t_next = start_time + next_tick as f64 * applied.ts;
    let tol = modeldescription::time_tolerance(m.time);
    if has_controller && !(t_next >= m.time - tol && t_next <= m.time + applied.ts + tol) {
        return Err(format!(
            "controller state: the next tick at {t_next} s (start {start_time} s, tick {next_tick}) is not within \
             one period Ts = {} s of the time {} s",
            applied.ts, m.time
        ));
    }
    let ctl = if has_controller {
        r.record(SNAPSHOT)?;
        // Rebuild from the parameters in force when the state was taken, then its memory.
        let mut ctl = params::rebuild(&m.data, &applied)?;
        let mut snap = ctl.snapshot();
        let mut load = Load { r: &mut r, error: None };
        snap.visit(&mut load);
        load.error.map_or(Ok(()), Err)?;
        r.finish()?;
        ctl.restore(&snap).map_err(|e| format!("controller state: {e}"))?;
        Some(ctl)
    } else {
        r.finish()?;
        None
    };
    m.next_tick = next_tick;
    m.start_time = start_time;
    m.applied = applied;
    m.ctl = ctl;
    Ok(())
}
