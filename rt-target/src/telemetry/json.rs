//! The JSON payloads of the telemetry keys (their schema: `teleop_telemetry::schema`). Every
//! payload carries `seq` (consecutive per key: a gap is a publication the subscriber lost),
//! `cycle` (the loop cycle: a step larger than the decimation is a sample the ring dropped),
//! `t` (s since the start) and `t_wall_ns` (the wall clock, ns since the Unix epoch).

use serde_json::{json, Value};
use teleop_telemetry::payload::{self, core_payload, num, with_head, CoreSample, Head};
use teleop_telemetry::Key;

pub use teleop_telemetry::payload::controller_outputs;

use super::sample::{Event, EventKind, Sample};
use super::{SAMPLE, SAMPLE_KEYS};
use crate::bus::description::{Arm, BusDescription};
use crate::teleop::Fault;
use teleop_core::controller::Status;

/// Names of the core's status bits that are set.
pub fn status_names(status: Status) -> Vec<&'static str> {
    status.names().collect()
}

/// A fault as JSON.
pub fn fault(f: &Fault) -> Value {
    json!({
        "kind": f.kind.name(),
        "detail": f.to_string(),
        "arm": f.arm.map(Arm::name),
        "joint": f.joint,
        "node": f.node,
        "value": num(f.value),
        "limit": num(f.limit),
        "code": f.code,
        "cycle": f.cycle,
    })
}

/// The head of sample `s` with sequence number `seq`.
pub fn head(s: &Sample, seq: u64) -> Head {
    Head { seq, cycle: s.cycle, t_s: s.t_ns as f64 * 1e-9, t_wall_ns: s.wall_ns }
}

/// The `state` payload of `s`.
fn state(s: &Sample, h: &Head) -> Value {
    let o = &s.out;
    with_head(
        h,
        json!({
            "state": s.state.name(),
            "mode": o.mode.name(),
            "enable": s.enable,
            "deadman": s.deadman,
            "clutch": s.clutch,
            "status": o.status.bits(),
            "status_names": status_names(o.status),
            "fault": s.fault.as_ref().map(fault),
            "latency_us": s.latency_ns as f64 * 1e-3,
            "misses": s.misses,
            "consecutive_misses": s.consecutive_misses,
            "malformed_pdos": s.malformed_pdos,
            "send_failures": s.send_failures,
        }),
    )
}

/// The payload of sample key `k` (one of [`SAMPLE`]) of `s`.
pub fn sample_payload(k: Key, s: &Sample, seq: u64) -> Value {
    let h = head(s, seq);
    if k == Key::State {
        return state(s, &h);
    }
    let core = CoreSample { inputs: &s.inputs, out: &s.out, master_tau: &s.master_tau, slave_tau: &s.slave_tau };
    core_payload(k, &h, &core).unwrap_or(Value::Null)
}

/// The payloads of one sample, in the order of [`SAMPLE_KEYS`]; `seq[k]` is the sequence
/// number of key `k`.
pub fn sample_payloads(s: &Sample, seq: &[u64; SAMPLE_KEYS.len()]) -> [Value; SAMPLE_KEYS.len()] {
    core::array::from_fn(|k| sample_payload(SAMPLE[k], s, seq[k]))
}

/// The `parameters` payload of a run of `ctl` at `rate_hz` on the rig `desc` describes,
/// stamped now.
pub fn parameters(ctl: &teleop_core::Controller, rate_hz: f64, desc: &BusDescription) -> Value {
    let h = Head { seq: 0, cycle: 0, t_s: 0.0, t_wall_ns: teleop_telemetry::wall_clock_ns() };
    let mut p = payload::parameters(&h, rate_hz, ctl);
    p["slave_tau_limit"] = payload::nums(&desc.torque_limits(Arm::Slave));
    p
}

/// An event as JSON (published on `fault` for faults, logged for all).
pub fn event(e: &Event, seq: u64) -> Value {
    let h = Head { seq, cycle: e.cycle, t_s: e.t_ns as f64 * 1e-9, t_wall_ns: e.wall_ns };
    let mut v = with_head(&h, Value::Null);
    let body = match e.kind {
        EventKind::State { from, to } => json!({ "event": "state", "from": from.name(), "to": to.name() }),
        EventKind::Fault(f) => {
            let mut b = fault(&f);
            b["event"] = json!("fault");
            b
        }
        EventKind::Injected(i) => json!({ "event": "injected", "fault": i.to_string() }),
        EventKind::Reset => json!({ "event": "reset" }),
        EventKind::Gain(g) => json!({ "event": "gain", "gp": g }),
        EventKind::Walls(n) => json!({ "event": "walls", "count": n }),
        EventKind::Refused(why) => json!({ "event": "refused", "why": why }),
        EventKind::Stopping => json!({ "event": "stopping" }),
        EventKind::Reaction { injection, cycles, bound } => {
            json!({ "event": "reaction", "fault": injection.to_string(), "cycles": cycles, "bound": bound })
        }
        EventKind::HoldLost { joint } => json!({ "event": "hold_lost", "joint": joint }),
    };
    if let (Value::Object(m), Value::Object(b)) = (&mut v, body) {
        m.extend(b);
    }
    v
}

/// A log line for an event.
pub fn event_line(e: &Event) -> String {
    let when = format!("[t={:.3} s cycle {}]", e.t_ns as f64 * 1e-9, e.cycle);
    match e.kind {
        EventKind::State { from, to } => format!("{when} state {} -> {}", from.name(), to.name()),
        EventKind::Fault(f) => format!("{when} FAULT {f}: safe stop"),
        EventKind::Injected(i) => format!("{when} injected {i}"),
        EventKind::Reset => format!("{when} fault reset requested"),
        EventKind::Gain(g) => format!("{when} G_p = {g}"),
        EventKind::Walls(n) => format!("{when} fixtures replaced: {n} in force"),
        EventKind::Refused(why) => format!("{when} refused: {why}"),
        EventKind::Stopping => format!("{when} stopping: drives disabled"),
        EventKind::Reaction { injection, cycles, bound } => {
            format!("{when} safe stop {cycles} cycles after `{injection}` (bound {bound})")
        }
        EventKind::HoldLost { joint } => {
            format!("{when} slave hold lost: no trusted feedback of joint {joint}; quick stop")
        }
    }
}
