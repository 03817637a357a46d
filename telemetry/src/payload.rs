//! The payloads that come from the controller core alone: its inputs, its outputs and the
//! torques sent to the drives, as the rig publishes them and the co-simulation records them.
//!
//! Numbers are written by serde_json's shortest round-trip formatting, so a reader that parses
//! correctly rounded (Python's `json`, serde_json with `float_roundtrip`) gets the very binary64
//! the core saw; a non-finite number is `null` (JSON has none).
//!
//! ```
//! use teleop_telemetry::payload::{core_payload, CoreSample, Head};
//! use teleop_telemetry::Key;
//! use teleop_core::{TickInputs, TickOutputs};
//! let inputs = TickInputs { master_q: [0.1, 1.5, 0.425, 0.0, 0.0, 0.0], ..TickInputs::default() };
//! let s = CoreSample { inputs: &inputs, out: &TickOutputs::default(), master_tau: &[0.0; 6], slave_tau: &[0.0; 6] };
//! let head = Head { seq: 7, cycle: 70, t_s: 0.07, t_wall_ns: 1_700_000_000_000_000_000 };
//! let v = core_payload(Key::MasterJointState, &head, &s).unwrap();
//! assert_eq!(v["q"][2], 0.425);
//! assert_eq!(v["seq"], 7);
//! ```

use serde_json::{json, Map, Value};
use teleop_core::tick::{Field, OUTPUTS};
use teleop_core::{Controller, TickInputs, TickOutputs};

use crate::Key;

/// The fields every payload starts with.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Head {
    /// Consecutive per key and stream.
    pub seq: u64,
    /// The loop cycle (controller step).
    pub cycle: u64,
    /// Time since the start, s.
    pub t_s: f64,
    /// Wall clock, ns since the Unix epoch.
    pub t_wall_ns: u64,
}

/// One cycle of the core: what it was given, what it gave, what the drives were sent.
#[derive(Clone, Copy, Debug)]
pub struct CoreSample<'a> {
    /// The tick's inputs.
    pub inputs: &'a TickInputs,
    /// The tick's outputs.
    pub out: &'a TickOutputs,
    /// Master torques sent (after the safety layer), N·m (joint 3: N).
    pub master_tau: &'a [f64; 6],
    /// Slave torques sent (likewise), N·m.
    pub slave_tau: &'a [f64; 6],
}

/// The keys [`core_payload`] builds, in the order publishers send them.
pub const CORE_KEYS: [Key; 9] = [
    Key::MasterJointState,
    Key::MasterPose,
    Key::MasterTorque,
    Key::SlaveJointState,
    Key::SlavePose,
    Key::SlaveTorque,
    Key::Wall,
    Key::Controller,
    Key::ControllerInputs,
];

/// `x` as JSON, `null` when not finite.
pub fn num(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

/// `[f64]` as JSON numbers ([`num`]).
pub fn nums(xs: &[f64]) -> Value {
    Value::Array(xs.iter().map(|&x| num(x)).collect())
}

/// `body`'s fields after the head's.
pub fn with_head(h: &Head, body: Value) -> Value {
    let mut m = Map::new();
    m.insert("seq".into(), json!(h.seq));
    m.insert("cycle".into(), json!(h.cycle));
    m.insert("t".into(), json!(h.t_s));
    m.insert("t_wall_ns".into(), json!(h.t_wall_ns));
    if let Value::Object(b) = body {
        m.extend(b);
    }
    Value::Object(m)
}

/// The payload of core key `k` (None for a key that is not one of [`CORE_KEYS`]).
pub fn core_payload(k: Key, h: &Head, s: &CoreSample) -> Option<Value> {
    let (i, o) = (s.inputs, s.out);
    let body = match k {
        Key::MasterJointState => json!({ "q": nums(&i.master_q), "qd": nums(&i.master_qd) }),
        Key::MasterPose => json!({ "x": nums(&o.x_m), "R": nums(&o.r_m) }),
        Key::MasterTorque => json!({ "tau": nums(s.master_tau) }),
        Key::SlaveJointState => json!({ "theta": nums(&i.slave_theta), "thetad": nums(&i.slave_thetad),
                                         "theta_des": nums(&o.slave_theta_des) }),
        Key::SlavePose => json!({ "x": nums(&o.x_s), "R": nums(&o.r_s), "x_des": nums(&o.x_sd),
                                   "err_pos": num(o.err_pos), "err_rot": num(o.err_rot) }),
        Key::SlaveTorque => json!({ "tau": nums(s.slave_tau) }),
        Key::Wall => json!({ "F": nums(&o.wall_f), "contact": o.wall_contact, "penetration": num(o.wall_penetration),
                              "energy": num(o.wall_energy), "proxy": nums(&o.wall_proxy) }),
        Key::Controller => controller_outputs(o),
        Key::ControllerInputs => json!({
            "master_q": nums(&i.master_q), "master_qd": nums(&i.master_qd),
            "slave_theta": nums(&i.slave_theta), "slave_thetad": nums(&i.slave_thetad),
            "enable": i.enable, "clutch": i.clutch, "slave_ft": nums(&i.slave_ft),
        }),
        _ => return None,
    };
    Some(with_head(h, body))
}

/// Every output of the controller core's table ([`OUTPUTS`]) under its contract name (the
/// FMU's): arrays as arrays, a scalar as a number, the mode by name, the status as its bits.
pub fn controller_outputs(out: &TickOutputs) -> Value {
    let mut o = out.with_euler();
    let mut m = Map::new();
    for row in OUTPUTS {
        let v = match row.field {
            Field::Reals(get) => match get(&mut o) {
                [x] => num(*x),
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

/// FNV-1a, 64 bits: a short, stable hash of a text.
fn fnv1a(text: &str) -> u64 {
    text.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3))
}

/// A hash of every setting of `ctl`: its parameters, both arms' data and its fixtures (their
/// `Debug` text, which writes every number so it reads back exactly).
pub fn fingerprint(ctl: &Controller) -> String {
    let text = format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{}",
        ctl.params(),
        ctl.master().params,
        ctl.slave().params,
        ctl.walls(),
        ctl.mapping().gp(),
        ctl.mapping().gr()
    );
    format!("{:016x}", fnv1a(&text))
}

/// The `parameters` payload of `ctl` running at `rate_hz`: the parameters a replay sets on the
/// controller FMU, by the FMU's names, and the [`fingerprint`].
pub fn parameters(h: &Head, rate_hz: f64, ctl: &Controller) -> Value {
    let gp = ctl.mapping().gp().0;
    // A matrix G_p has no FMU parameter: NaN (null) says so.
    let scalar = gp == nalgebra::Matrix3::identity() * gp[(0, 0)];
    with_head(
        h,
        json!({
            "rate_hz": rate_hz,
            "fmu": {
                "Ts": ctl.params().ts,
                "Gp": if scalar { gp[(0, 0)] } else { f64::NAN },
                "Gr": ctl.mapping().gr(),
                "orientation_mode": ctl.mapping().mode().code(),
                "wall.count": ctl.walls().len(),
            },
            "fingerprint": fingerprint(ctl),
        }),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// serde_json writes the shortest text that reads back as the same binary64; read with
    /// `float_roundtrip` (as the replay does) it is the same bits, signs of zero included.
    #[test]
    fn numbers_round_trip_bit_for_bit() {
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        let mut values = vec![0.0, -0.0, f64::MIN_POSITIVE, 5e-324, f64::MAX, 0.1 + 0.2, 1.0 / 3.0];
        for _ in 0..100_000 {
            // xorshift: bit patterns over every exponent.
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let f = f64::from_bits(x);
            if f.is_finite() {
                values.push(f);
            }
        }
        let text = nums(&values).to_string();
        let back: Vec<f64> = serde_json::from_str(&text).unwrap();
        for (a, b) in values.iter().zip(&back) {
            assert_eq!(a.to_bits(), b.to_bits(), "{a:e} read back as {b:e}");
        }
    }

    #[test]
    fn non_finite_numbers_are_null() {
        assert_eq!(nums(&[f64::NAN, f64::INFINITY, 1.0]).to_string(), "[null,null,1.0]");
    }

    #[test]
    fn parameters_name_the_fmus_parameters() {
        let ctl = Controller::from_defaults();
        let p = parameters(&Head::default(), 1000.0, &ctl);
        assert_eq!(p["fmu"]["Ts"], ctl.params().ts);
        assert_eq!(p["fmu"]["wall.count"], 0);
        assert_eq!(p["fingerprint"], fingerprint(&Controller::from_defaults()));
        let mut other = Controller::from_defaults();
        other.set_gains(teleop_core::mapping::PositionGain::scalar(2.0), 2.0).unwrap();
        assert_ne!(fingerprint(&other), fingerprint(&ctl));
    }
}
