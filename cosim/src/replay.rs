//! `teleop-cosim replay FILE.mcap`: a rig's recorded run through the controller FMU.
//!
//! The rig records every cycle's exact controller inputs (`controller_inputs`) and outputs
//! (`controller`), and its controller's parameters at the start (`parameters`). The replay sets
//! those parameters on `teleop_controller.fmu`, feeds it the inputs cycle by cycle (one
//! `fmi2DoStep` of `Ts` each) and compares every output of the contract with the recorded one,
//! bit for bit (`null`, a non-finite number, matches only a non-finite one). The same core with
//! the same inputs and parameters gives the same bits: any difference is a divergence between
//! the rig's controller and the FMU, reported by signal and cycle.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::Value;
use teleop_core::mapping::PositionGain;
use teleop_core::tick::{Field, Mode, OUTPUTS};
use teleop_core::Controller;
use teleop_telemetry::Key;

use crate::component::{Component, Kind};
use crate::error::{Error, Result};

/// Where the recorded and the replayed value of an output first differ.
#[derive(Clone, Debug, PartialEq)]
pub struct Divergence {
    /// The loop cycle.
    pub cycle: u64,
    /// The output, by its FMU name (`slave.tau[3]`).
    pub signal: String,
    /// The rig's value.
    pub recorded: String,
    /// The FMU's value.
    pub replayed: String,
}

/// What a replay found.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ReplayReport {
    /// The rig the recording is of.
    pub rig: String,
    /// Cycles replayed.
    pub cycles: u64,
    /// Output values compared (cycles × outputs).
    pub compared: u64,
    /// Output values that differ.
    pub differing: u64,
    /// Cycles with at least one difference.
    pub differing_cycles: u64,
    /// The first difference.
    pub first: Option<Divergence>,
    /// Differences per signal.
    pub by_signal: BTreeMap<String, u64>,
    /// Warnings on the parameters (the recorded controller's settings not the FMU's defaults).
    pub warnings: Vec<String>,
}

/// One scalar output of the FMU: its name, its type, its value reference.
struct Scalar {
    name: String,
    kind: Kind,
    vr: u32,
    /// The core's output row and the element in it.
    row: usize,
    element: Option<usize>,
}

fn spec(m: impl Into<String>) -> Error {
    Error::Spec(m.into())
}

/// The FMU's name of element `i` (0-based) of an output of `len` elements.
fn element_name(name: &str, len: usize, i: usize) -> String {
    if len == 1 {
        name.to_owned()
    } else {
        format!("{name}[{}]", i + 1)
    }
}

fn outputs(fmu: &Component) -> Result<Vec<Scalar>> {
    let mut v = Vec::new();
    for (row, o) in OUTPUTS.iter().enumerate() {
        let n = o.len();
        for i in 0..n {
            let name = element_name(o.name, n, i);
            let var = fmu.variable(&name)?;
            v.push(Scalar { name, kind: var.kind, vr: var.vr, row, element: (n > 1).then_some(i) });
        }
    }
    Ok(v)
}

/// The recorded value of `s` in the `controller` payload `rec`, as the FMU would give it:
/// a Real's bits (None: `null`, a non-finite number), an Integer or Boolean as an integer.
fn recorded(rec: &Value, s: &Scalar) -> std::result::Result<Option<i64>, String> {
    let o = &OUTPUTS[s.row];
    let v = &rec[o.name];
    let v = match s.element {
        Some(i) => &v[i],
        None => v,
    };
    let bad = || format!("`{}` is {v} in the recording", s.name);
    Ok(match o.field {
        Field::Reals(_) if v.is_null() => None,
        Field::Reals(_) => Some(v.as_f64().ok_or_else(bad)?.to_bits() as i64),
        Field::Boolean(_) => Some(i64::from(v.as_bool().ok_or_else(bad)?)),
        Field::Mode(_) => Some(i64::from(v.as_str().and_then(Mode::from_name).ok_or_else(bad)?.code())),
        Field::Status(_) => Some(v.as_i64().ok_or_else(bad)?),
    })
}

fn show(kind: Kind, bits: Option<i64>) -> String {
    match (kind, bits) {
        (Kind::Real, Some(b)) => format!("{:e}", f64::from_bits(b as u64)),
        (Kind::Real, None) => "non-finite".into(),
        (_, Some(i)) => i.to_string(),
        (_, None) => "null".into(),
    }
}

/// One cycle's inputs: the Reals by the FMU's names, then `enable` and `clutch`.
type CycleInputs = (Vec<(String, f64)>, [bool; 2]);

/// The controller's inputs of one cycle, by the FMU's input names.
fn inputs(v: &Value) -> std::result::Result<CycleInputs, String> {
    let mut reals = Vec::with_capacity(30);
    let arr = |k: &str| -> std::result::Result<Vec<f64>, String> {
        let a = v[k].as_array().filter(|a| a.len() == 6).ok_or(format!("`{k}` is not 6 numbers"))?;
        // null: a non-finite input, which the core answers by zero torques and a status bit.
        Ok(a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
    };
    for (k, fmu) in [
        ("master_q", "master.q"),
        ("master_qd", "master.qd"),
        ("slave_theta", "slave.theta"),
        ("slave_thetad", "slave.thetad"),
    ] {
        for (i, x) in arr(k)?.into_iter().enumerate() {
            reals.push((format!("{fmu}[{}]", i + 1), x));
        }
    }
    for (i, x) in arr("slave_ft")?.into_iter().enumerate() {
        let name = if i < 3 { format!("slave.ft.F[{}]", i + 1) } else { format!("slave.ft.M[{}]", i - 2) };
        reals.push((name, x));
    }
    let flag = |k: &str| v[k].as_bool().ok_or(format!("`{k}` is not a Boolean"));
    Ok((reals, [flag("enable")?, flag("clutch")?]))
}

/// The recorded run's parameters set on the FMU; a warning when the recorded controller is not
/// the one the FMU's defaults and these parameters make.
fn set_parameters(fmu: &mut Component, p: &Value, report: &mut ReplayReport) -> Result<f64> {
    let f = &p["fmu"];
    let num = |k: &str| f[k].as_f64().ok_or_else(|| spec(format!("the recording's parameters have no number `{k}`")));
    let (ts, gp, gr) = (num("Ts")?, num("Gp")?, num("Gr")?);
    let walls = f["wall.count"].as_u64().unwrap_or(0);
    if walls > 0 {
        return Err(spec(format!(
            "the recorded rig had {walls} virtual fixtures in force: the replay sets none on the FMU yet"
        )));
    }
    let mode =
        f["orientation_mode"].as_i64().ok_or_else(|| spec("the recording's parameters have no orientation_mode"))?;
    fmu.set("Ts", crate::Value::Real(ts))?;
    fmu.set("Gp", crate::Value::Real(gp))?;
    if gr.to_bits() != gp.to_bits() {
        fmu.set("Gr_follows_Gp", crate::Value::Boolean(false))?;
        fmu.set("Gr", crate::Value::Real(gr))?;
    }
    fmu.set("orientation_mode", crate::Value::Integer(mode as i32))?;
    // The controller these parameters make from the compiled-in data, as the rig makes its
    // own (its period, then its gains): the FMU starts from the same data files.
    let mut ctl = Controller::from_defaults();
    let mut params = *ctl.params();
    params.ts = ts;
    if ctl.set_params(params).is_ok() && ctl.set_gains(PositionGain::scalar(gp), gr).is_ok() {
        let ours = teleop_telemetry::payload::fingerprint(&ctl);
        let theirs = p["fingerprint"].as_str().unwrap_or("");
        if ours != theirs {
            report.warnings.push(format!(
                "the recorded controller's settings (fingerprint {theirs}) are not the compiled-in data's with these \
                 parameters ({ours}): the FMU may differ where its data files do"
            ));
        }
    }
    Ok(ts)
}

/// The rig of the recording's `parameters` channel (`teleop/<rig>/parameters`), its payload.
fn find_parameters(path: &Path) -> Result<(String, Value)> {
    let mut found = None;
    teleop_telemetry::record::read_messages(path, |topic, _, data| {
        if found.is_none() {
            if let Some((rig, Key::Parameters)) = Key::parse(topic) {
                found = Some((rig.to_owned(), serde_json::from_slice(data).map_err(|e| e.to_string())?));
            }
        }
        Ok(())
    })
    .map_err(|e| Error::file(path, e))?;
    found.ok_or_else(|| {
        spec(format!(
            "{}: no `parameters` channel: record with `teleop-rt --record` (a network recording has no \
             every-cycle inputs)",
            path.display()
        ))
    })
}

/// Replays the recording at `path` through the controller FMU `fmu`.
pub fn replay(path: &Path, fmu: &Path) -> Result<ReplayReport> {
    let (rig, params) = find_parameters(path)?;
    let mut report = ReplayReport { rig: rig.clone(), ..ReplayReport::default() };
    let mut c = Component::load("controller", fmu)?;
    let ts = set_parameters(&mut c, &params, &mut report)?;
    c.enter_initialization(0.0, None)?;
    c.exit_initialization()?;
    let outs = outputs(&c)?;
    let real_vrs: Vec<u32> = outs.iter().filter(|s| s.kind == Kind::Real).map(|s| s.vr).collect();
    let int_vrs: Vec<u32> = outs.iter().filter(|s| s.kind == Kind::Integer).map(|s| s.vr).collect();
    let bool_vrs: Vec<u32> = outs.iter().filter(|s| s.kind == Kind::Boolean).map(|s| s.vr).collect();
    let (mut reals, mut ints, mut bools) = (vec![0.0; real_vrs.len()], vec![0; int_vrs.len()], vec![0; bool_vrs.len()]);
    let mut input_vrs: Option<(Vec<u32>, [u32; 2])> = None;
    let (outputs_topic, inputs_topic) =
        (teleop_telemetry::key(&rig, Key::Controller), teleop_telemetry::key(&rig, Key::ControllerInputs));
    // The outputs of the cycle whose inputs come next (the rig writes them first).
    let mut pending: Option<(u64, Value)> = None;
    let mut first_cycle = None;
    let mut next_cycle = 0;
    let mut failure: Option<Error> = None;
    let read = teleop_telemetry::record::read_messages(path, |topic, _, data| {
        if topic != outputs_topic && topic != inputs_topic {
            return Ok(());
        }
        let v: Value = serde_json::from_slice(data).map_err(|e| format!("{topic}: {e}"))?;
        let cycle = v["cycle"].as_u64().ok_or(format!("{topic}: no cycle"))?;
        if topic == outputs_topic {
            pending = Some((cycle, v));
            return Ok(());
        }
        let start = *first_cycle.get_or_insert(cycle);
        if cycle != next_cycle.max(start) {
            return Err(format!("cycle {} is missing from the recording: replay stops there", next_cycle.max(start)));
        }
        next_cycle = cycle + 1;
        let rec = match pending.take() {
            Some((c, out)) if c == cycle => out,
            _ => return Err(format!("cycle {cycle}: the recording has no controller outputs")),
        };
        let (values, switches) = inputs(&v).map_err(|e| format!("cycle {cycle}: {e}"))?;
        let mut step = || -> Result<()> {
            let (vrs, flags) = match &input_vrs {
                Some(x) => x.clone(),
                None => {
                    let vrs = values.iter().map(|(n, _)| c.variable(n).map(|v| v.vr)).collect::<Result<Vec<_>>>()?;
                    let flags = [c.variable("enable")?.vr, c.variable("clutch")?.vr];
                    input_vrs = Some((vrs.clone(), flags));
                    (vrs, flags)
                }
            };
            let xs: Vec<f64> = values.iter().map(|(_, x)| *x).collect();
            c.set_reals(&vrs, &xs)?;
            c.set_booleans(&flags, &switches.map(i32::from))?;
            c.do_step((cycle - start) as f64 * ts, ts)?;
            c.get_reals(&real_vrs, &mut reals)?;
            c.get_integers(&int_vrs, &mut ints)?;
            c.get_booleans(&bool_vrs, &mut bools)
        };
        if let Err(e) = step() {
            failure = Some(e);
            return Err(String::new());
        }
        let (mut r, mut i, mut b) = (0, 0, 0);
        let mut differs = false;
        for s in &outs {
            let got = match s.kind {
                Kind::Real => {
                    r += 1;
                    let x = reals[r - 1];
                    x.is_finite().then_some(x.to_bits() as i64)
                }
                Kind::Integer => {
                    i += 1;
                    Some(i64::from(ints[i - 1]))
                }
                Kind::Boolean => {
                    b += 1;
                    Some(i64::from(bools[b - 1] != 0))
                }
            };
            let want = recorded(&rec, s).map_err(|e| format!("cycle {cycle}: {e}"))?;
            report.compared += 1;
            if got != want {
                differs = true;
                report.differing += 1;
                *report.by_signal.entry(s.name.clone()).or_default() += 1;
                if report.first.is_none() {
                    report.first = Some(Divergence {
                        cycle,
                        signal: s.name.clone(),
                        recorded: show(s.kind, want),
                        replayed: show(s.kind, got),
                    });
                }
            }
        }
        report.differing_cycles += u64::from(differs);
        report.cycles += 1;
        Ok(())
    });
    if let Some(e) = failure {
        return Err(e);
    }
    read.map_err(|e| Error::file(path, e))?;
    c.terminate()?;
    Ok(report)
}
