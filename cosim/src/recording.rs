//! A run's MCAP beside its CSV (`teleop-cosim run --mcap`): the controller's keys as the rig
//! records them (same channels, schemas and Foxglove frames, `teleop/cosim/...`), one message
//! per communication point, from the trace of every output.
//!
//! The joint states are the plants' (`master_arm.q`, `chula3.theta`...), the torques the
//! controller's (no safety layer here). There is no `controller_inputs` channel: in a Jacobi
//! master the controller's inputs are the plants' outputs of the point before, which a trace
//! row does not pair with this row's outputs, so a co-simulation's MCAP is for viewing, not for
//! `replay`.

use std::path::Path;

use teleop_core::tick::{Field, Mode, Status, OUTPUTS};
use teleop_core::{TickInputs, TickOutputs};
use teleop_telemetry::payload::{core_payload, CoreSample, Head, CORE_KEYS};
use teleop_telemetry::record::{RecordSummary, Recorder};
use teleop_telemetry::Key;

use crate::error::{Error, Result};
use crate::trace::Trace;

/// The `<rig>` of a co-simulation's keys.
pub const RIG: &str = "cosim";

fn column(trace: &Trace, name: &str) -> Result<usize> {
    trace.index(name).ok_or_else(|| Error::Spec(format!("--mcap: the trace has no `{name}` (record every output)")))
}

/// The columns `component.name[1..=n]`.
fn columns(trace: &Trace, component: &str, name: &str, n: usize) -> Result<Vec<usize>> {
    if n == 1 {
        return Ok(vec![column(trace, &format!("{component}.{name}"))?]);
    }
    (1..=n).map(|i| column(trace, &format!("{component}.{name}[{i}]"))).collect()
}

/// Writes `trace` (every output of the system's components) to the MCAP file `path`.
pub fn write_mcap(trace: &Trace, path: &Path, scenario: &str) -> Result<RecordSummary> {
    let time = column(trace, "time")?;
    let outs = OUTPUTS.iter().map(|o| columns(trace, "controller", o.name, o.len())).collect::<Result<Vec<_>>>()?;
    let arm = |c: &str, n: &str| columns(trace, c, n, 6);
    let (mq, mqd, st, std_) =
        (arm("master_arm", "q")?, arm("master_arm", "qd")?, arm("chula3", "theta")?, arm("chula3", "thetad")?);
    let meta = [("rig", RIG.to_owned()), ("source", "teleop-cosim".to_owned()), ("scenario", scenario.to_owned())];
    let fail = |e: String| Error::file(path, e);
    let mut rec = Recorder::create(path, concat!("teleop-cosim ", env!("CARGO_PKG_VERSION")), &meta).map_err(fail)?;
    // Simulated time on the wall clock of the run's end, so viewers show a plain timeline.
    let epoch = teleop_telemetry::wall_clock_ns();
    for k in 0..trace.len() {
        let row = trace.row(k);
        let six = |cols: &[usize]| -> [f64; 6] { core::array::from_fn(|i| row[cols[i]]) };
        let mut out = TickOutputs::default();
        for (o, cols) in OUTPUTS.iter().zip(&outs) {
            match o.field {
                Field::Reals(get) => get(&mut out).iter_mut().zip(cols).for_each(|(x, &c)| *x = row[c]),
                Field::Boolean(get) => *get(&mut out) = row[cols[0]] != 0.0,
                Field::Mode(get) => *get(&mut out) = Mode::from_code(row[cols[0]] as i32).unwrap_or_default(),
                Field::Status(get) => *get(&mut out) = Status::from_bits_truncate(row[cols[0]] as u32),
            }
        }
        let inputs = TickInputs {
            master_q: six(&mq),
            master_qd: six(&mqd),
            slave_theta: six(&st),
            slave_thetad: six(&std_),
            ..Default::default()
        };
        let s = CoreSample { inputs: &inputs, out: &out, master_tau: &out.master_tau, slave_tau: &out.slave_tau };
        let t = row[time];
        let head = Head { seq: k as u64, cycle: k as u64, t_s: t, t_wall_ns: epoch + (t * 1e9).round() as u64 };
        for key in CORE_KEYS.into_iter().filter(|&k| k != Key::ControllerInputs) {
            let v = core_payload(key, &head, &s).expect("a core key");
            rec.write_payload(RIG, key, &v, head.t_wall_ns).map_err(fail)?;
        }
    }
    rec.finish().map_err(fail)
}
