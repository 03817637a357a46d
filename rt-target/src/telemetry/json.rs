//! The JSON payloads of the telemetry keys. Every payload carries `seq` (consecutive per key:
//! a gap is a publication the subscriber lost), `cycle` (the loop cycle: a step larger than the
//! decimation is a sample the ring dropped) and `t` (s since the start).

use serde_json::{json, Map, Value};

use super::sample::{Event, EventKind, Sample};
use super::SAMPLE_KEYS;
use crate::bus::description::Arm;
use crate::teleop::Fault;
use teleop_core::controller::Status;
use teleop_core::tick::{Field, OUTPUTS};
use teleop_core::TickOutputs;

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
        "value": finite_or_null(f.value),
        "limit": finite_or_null(f.limit),
        "code": f.code,
        "cycle": f.cycle,
    })
}

fn finite_or_null(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// `[f64]` as JSON numbers, NaN and infinities as `null` (JSON has no NaN).
fn nums(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| finite_or_null(x)).collect())
}

/// The payloads of one sample, in the order of [`super::SAMPLE_KEYS`]; `seq[k]` is the
/// sequence number of key `k`.
pub fn sample_payloads(s: &Sample, seq: &[u64; SAMPLE_KEYS.len()]) -> [Value; SAMPLE_KEYS.len()] {
    let o = &s.out;
    let t = s.t_ns as f64 * 1e-9;
    let head = |k: usize| json!({ "seq": seq[k], "cycle": s.cycle, "t": t });
    let with = |k: usize, body: Value| {
        let mut v = head(k);
        if let (Value::Object(m), Value::Object(b)) = (&mut v, body) {
            m.extend(b);
        }
        v
    };
    [
        with(0, json!({ "q": nums(&s.master_q), "qd": nums(&s.master_qd) })),
        with(1, json!({ "x": nums(&o.x_m), "R": nums(&o.r_m) })),
        with(2, json!({ "tau": nums(&s.master_tau) })),
        with(
            3,
            json!({ "theta": nums(&s.slave_theta), "thetad": nums(&s.slave_thetad), "theta_des": nums(&o.slave_theta_des) }),
        ),
        with(
            4,
            json!({ "x": nums(&o.x_s), "R": nums(&o.r_s), "x_des": nums(&o.x_sd),
                    "err_pos": finite_or_null(o.err_pos), "err_rot": finite_or_null(o.err_rot) }),
        ),
        with(5, json!({ "tau": nums(&s.slave_tau) })),
        with(
            6,
            json!({ "F": nums(&o.wall_f), "contact": o.wall_contact, "penetration": finite_or_null(o.wall_penetration), "energy": finite_or_null(o.wall_energy), "proxy": nums(&o.wall_proxy) }),
        ),
        with(
            7,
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
        ),
        with(8, controller_outputs(&s.out)),
    ]
}

/// Every output of the controller core's table ([`OUTPUTS`]) under its contract name (the
/// FMU's): arrays as arrays, a scalar as a number, the mode by name, the status as its bits.
pub fn controller_outputs(out: &TickOutputs) -> Value {
    let mut o = out.with_euler();
    let mut m = Map::new();
    for row in OUTPUTS {
        let v = match row.field {
            Field::Reals(get) => match get(&mut o) {
                [x] => finite_or_null(*x),
                xs => nums(xs),
            },
            Field::Boolean(get) => json!(*get(&mut o)),
            Field::Mode(get) => json!(get(&mut o).name()),
            Field::Status(get) => json!(get(&mut o).bits()),
        };
        m.insert(row.name.to_owned(), v);
    }
    Value::Object(m)
}

/// An event as JSON (published on `fault` for faults, logged for all).
pub fn event(e: &Event, seq: u64) -> Value {
    let mut v = json!({ "seq": seq, "cycle": e.cycle, "t": e.t_ns as f64 * 1e-9 });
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
