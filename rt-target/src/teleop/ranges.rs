//! The allowed range of every numeric setting, declared once in [`SETTINGS`] and checked before
//! anything starts ([`check`]), plus the checks that need the loop's rate ([`check_timing`]).
//!
//! The ranges also keep the loop's arithmetic in bounds: the longest wall-clock period is
//! [`MAX_WALL_PERIOD_S`], so deadlines in u64 ns cannot wrap for ~580 years of running, and
//! cycle counts derived from durations stay far below `u64::MAX`.

use super::config::TeleopConfig;

/// A closed range `[min, max]` of a setting, with its unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    /// Smallest value allowed.
    pub min: f64,
    /// Largest value allowed.
    pub max: f64,
    /// Unit, for messages.
    pub unit: &'static str,
}

impl Range {
    const fn new(min: f64, max: f64, unit: &'static str) -> Range {
        Range { min, max, unit }
    }

    /// True when `v` is inside (a NaN never is).
    pub fn contains(&self, v: f64) -> bool {
        v >= self.min && v <= self.max
    }

    /// `Ok` inside; else the message naming `name`, its value and the range.
    pub fn check(&self, name: &str, v: impl Into<Value>) -> Result<(), String> {
        let v = v.into();
        if self.contains(v.as_f64()) {
            Ok(())
        } else {
            Err(format!("{name} = {v} is outside the allowed range [{}, {}] {}", self.min, self.max, self.unit))
        }
    }
}

/// A setting's value: an integer kept exact for messages, or a float.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// A count, an id, a capacity.
    Int(u64),
    /// A real number.
    Real(f64),
}

impl Value {
    fn as_f64(self) -> f64 {
        match self {
            Value::Int(i) => i as f64,
            Value::Real(r) => r,
        }
    }
}

impl core::fmt::Display for Value {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Value::Int(i) => write!(f, "{i}"),
            // Debug: 1e300 as `1e300`, not 300 digits.
            Value::Real(r) => write!(f, "{r:?}"),
        }
    }
}

impl From<f64> for Value {
    fn from(v: f64) -> Value {
        Value::Real(v)
    }
}
impl From<u64> for Value {
    fn from(v: u64) -> Value {
        Value::Int(v)
    }
}
impl From<u32> for Value {
    fn from(v: u32) -> Value {
        Value::Int(u64::from(v))
    }
}
impl From<usize> for Value {
    fn from(v: usize) -> Value {
        Value::Int(v as u64)
    }
}

/// Loop (and SYNC) rate: below 10 Hz nothing is controlled; above 10 kHz the CAN buses cannot
/// carry a cycle.
pub const RATE_HZ: Range = Range::new(10.0, 10_000.0, "Hz");
/// Slow motion factor (the qemu VM runs 10).
pub const TIME_SCALE: Range = Range::new(1.0, 100.0, "");
/// Run lengths and times after the start (`--duration`, `--inject ...@T`, the script's times):
/// up to 10^7 s (115 days); a run without `--duration` has no end.
pub const RUN_TIME_S: Range = Range::new(0.0, 1e7, "s");
/// Missed deadlines in a row that stop the rig (`--overrun-limit`, `safety.overrun_limit`,
/// `virtual_rig.overrun_limit`; the qemu VM runs 10^6).
pub const OVERRUN_LIMIT: Range = Range::new(1.0, 1e7, "cycles");
/// The longest wall-clock period (`time_scale / rate`): a stop, a SYNC and a safety check at
/// least this often.
pub const MAX_WALL_PERIOD_S: f64 = 0.1;
/// The longest wall time of the shutdown sequence (`shutdown_cycles` periods).
pub const MAX_SHUTDOWN_S: f64 = 1.0;

type Get = fn(&TeleopConfig) -> Vec<Value>;

/// One numeric setting: its name in `data/teleop.json`, its range, its value(s).
pub struct Setting {
    /// Dotted name as in the settings file.
    pub name: &'static str,
    /// Allowed range.
    pub range: Range,
    get: Get,
}

fn one(v: impl Into<Value>) -> Vec<Value> {
    vec![v.into()]
}
fn opt(v: Option<impl Into<Value>>) -> Vec<Value> {
    v.into_iter().map(Into::into).collect()
}
fn six(v: &[f64; 6]) -> Vec<Value> {
    v.iter().map(|&x| Value::Real(x)).collect()
}

/// Every numeric setting and its range: the one place they are declared.
pub const SETTINGS: &[Setting] = &[
    Setting { name: "loop.rate_hz", range: RATE_HZ, get: |c| opt(c.cycle.rate_hz) },
    Setting { name: "loop.time_scale", range: TIME_SCALE, get: |c| opt(c.cycle.time_scale) },
    Setting {
        name: "loop.histogram_max_us",
        range: Range::new(100.0, crate::rt::timing::MAX_BUCKETS as f64, "µs"),
        get: |c| one(c.cycle.histogram_max_us),
    },
    Setting {
        name: "rt.fifo_priority",
        range: Range::new(0.0, 99.0, ""),
        get: |c| vec![Value::Real(f64::from(c.rt.fifo_priority))],
    },
    Setting { name: "rt.cpu", range: Range::new(0.0, 1023.0, ""), get: |c| opt(c.rt.cpu) },
    Setting { name: "velocity_filter_hz", range: Range::new(0.0, 5_000.0, "Hz"), get: |c| one(c.velocity_filter_hz) },
    Setting {
        name: "states.enable_timeout_ms",
        range: Range::new(100.0, 600_000.0, "ms"),
        get: |c| one(c.states.enable_timeout_ms),
    },
    // At least one cycle of fresh feedback: "aligned" anchors the mapping at the measured pose.
    Setting {
        name: "states.align_cycles",
        range: Range::new(1.0, 10_000.0, "cycles"),
        get: |c| one(c.states.align_cycles),
    },
    // At least one cycle sends the disable; the wall-time bound is in `check_timing`.
    Setting {
        name: "states.shutdown_cycles",
        range: Range::new(1.0, 10_000.0, "cycles"),
        get: |c| one(c.states.shutdown_cycles),
    },
    Setting {
        name: "safety.feedback_timeout_cycles",
        range: Range::new(1.0, 1_000.0, "cycles"),
        get: |c| one(c.safety.feedback_timeout_cycles),
    },
    Setting { name: "safety.overrun_limit", range: OVERRUN_LIMIT, get: |c| one(c.safety.overrun_limit) },
    Setting {
        name: "safety.torque_saturation_cycles",
        range: Range::new(1.0, 1e6, "cycles"),
        get: |c| one(c.safety.torque_saturation_cycles),
    },
    Setting {
        name: "safety.master_velocity_max",
        range: Range::new(1e-3, 100.0, "rad/s (joint 3 m/s)"),
        get: |c| six(&c.safety.master_velocity_max),
    },
    Setting {
        name: "safety.slave_velocity_max",
        range: Range::new(1e-3, 100.0, "rad/s"),
        get: |c| six(&c.safety.slave_velocity_max),
    },
    Setting {
        name: "safety.following_error_max",
        range: Range::new(1e-6, std::f64::consts::PI, "rad"),
        get: |c| six(&c.safety.following_error_max),
    },
    Setting {
        name: "telemetry.decimation",
        range: Range::new(1.0, 10_000.0, "cycles"),
        get: |c| one(c.telemetry.decimation),
    },
    Setting {
        name: "telemetry.stats_period_s",
        range: Range::new(0.01, 3_600.0, "s"),
        get: |c| one(c.telemetry.stats_period_s),
    },
    Setting {
        name: "telemetry.ring_capacity",
        range: Range::new(2.0, crate::rt::ring::MAX_CAPACITY as f64, "samples"),
        get: |c| one(c.telemetry.ring_capacity),
    },
    Setting { name: "operator.enable_at_s", range: RUN_TIME_S, get: |c| one(c.operator.enable_at_s) },
    Setting {
        name: "operator.deadman_after_aligned_s",
        range: RUN_TIME_S,
        get: |c| one(c.operator.deadman_after_aligned_s),
    },
    Setting {
        name: "operator.clutch_after_enabled_s",
        range: RUN_TIME_S,
        get: |c| one(c.operator.clutch_after_enabled_s),
    },
    Setting { name: "operator.clutch_hold_s", range: RUN_TIME_S, get: |c| one(c.operator.clutch_hold_s) },
    Setting { name: "operator.clutch_period_s", range: RUN_TIME_S, get: |c| one(c.operator.clutch_period_s) },
    Setting {
        name: "virtual_rig.master_start",
        range: Range::new(-std::f64::consts::TAU, std::f64::consts::TAU, "rad (joint 3 m)"),
        get: |c| c.virtual_rig.master_start.as_ref().map_or_else(Vec::new, six),
    },
    Setting {
        name: "virtual_rig.payload_kg",
        range: Range::new(0.0, 100.0, "kg"),
        get: |c| opt(c.virtual_rig.payload_kg),
    },
    Setting { name: "virtual_rig.overrun_limit", range: OVERRUN_LIMIT, get: |c| opt(c.virtual_rig.overrun_limit) },
    Setting {
        name: "virtual_rig.emulate_poll_us",
        range: Range::new(10.0, 100_000.0, "µs"),
        get: |c| one(c.virtual_rig.emulate_poll_us),
    },
];

/// The first setting outside its range, as a message naming it, its value and the range.
pub fn check(cfg: &TeleopConfig) -> Result<(), String> {
    for s in SETTINGS {
        let values = (s.get)(cfg);
        let many = values.len() > 1;
        for (i, v) in values.into_iter().enumerate() {
            let name = if many { format!("{}[{i}]", s.name) } else { s.name.to_string() };
            s.range.check(&name, v)?;
        }
    }
    Ok(())
}

/// The checks that need the loop's rate `rate_hz` (the settings', the command line's or the bus
/// description's): the rate itself, the wall-clock period and the shutdown's wall time.
pub fn check_timing(cfg: &TeleopConfig, rate_hz: f64) -> Result<(), String> {
    RATE_HZ.check("the loop rate", rate_hz)?;
    let scale = cfg.cycle.time_scale.unwrap_or(1.0);
    TIME_SCALE.check("loop.time_scale", scale)?;
    let wall = scale / rate_hz;
    if wall > MAX_WALL_PERIOD_S {
        return Err(format!(
            "loop.time_scale {scale} at {rate_hz} Hz makes a {wall} s wall-clock period, above the {MAX_WALL_PERIOD_S} s allowed"
        ));
    }
    let shutdown = f64::from(cfg.states.shutdown_cycles) * wall;
    if shutdown > MAX_SHUTDOWN_S {
        return Err(format!(
            "states.shutdown_cycles {} at a {wall} s wall-clock period takes {shutdown} s, above the {MAX_SHUTDOWN_S} s allowed",
            cfg.states.shutdown_cycles
        ));
    }
    Ok(())
}

/// The master's heartbeat goes out from the loop, at most once per wall-clock period: a period
/// of the loop later than due in the worst case. The drives must not take that for a dead
/// master: `heartbeat_ms` plus the wall-clock period must stay below their
/// `heartbeat_timeout_ms` (a slow-motion run needs a longer heartbeat).
pub fn check_master_heartbeat(
    cfg: &TeleopConfig,
    rate_hz: f64,
    master: &crate::bus::description::MasterNode,
) -> Result<(), String> {
    let wall_ms = cfg.cycle.time_scale.unwrap_or(1.0) / rate_hz * 1e3;
    if f64::from(master.heartbeat_ms) + wall_ms >= f64::from(master.heartbeat_timeout_ms) {
        return Err(format!(
            "bus description master.heartbeat_ms {} + the loop's {wall_ms} ms wall-clock period reaches the drives' \
             master.heartbeat_timeout_ms {}: they would stop the rig between two heartbeats",
            master.heartbeat_ms, master.heartbeat_timeout_ms
        ));
    }
    Ok(())
}
