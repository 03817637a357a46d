//! The settings of a run (`data/teleop.json`): loop rate, real-time requests, state machine,
//! safety limits, telemetry, the scripted operator and the virtual rig.

use serde::Deserialize;

use crate::rt::sched::RtSettings;
use plant_fmus::models::OperatorData;

/// Everything a run is configured with.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeleopConfig {
    /// Free text.
    #[serde(default)]
    pub comment: String,
    /// Rig name: the `<rig>` of the telemetry keys `teleop/<rig>/...`.
    pub rig: String,
    /// The loop.
    #[serde(rename = "loop")]
    pub cycle: LoopSettings,
    /// Real-time requests (each refused one is a warning).
    pub rt: RtSettings,
    /// Cut-off of the first-order low-pass on measured velocities, Hz (0: none).
    pub velocity_filter_hz: f64,
    /// The teleoperation states.
    pub states: StateSettings,
    /// Safety limits and reactions.
    pub safety: SafetySettings,
    /// Telemetry.
    pub telemetry: TelemetrySettings,
    /// The scripted operator of a run without a real one.
    pub operator: OperatorSettings,
    /// The virtual rig.
    pub virtual_rig: VirtualRigSettings,
}

/// The loop's rate and measurement range.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopSettings {
    /// Cycle rate, Hz; `null` takes the bus description's `cycle_hz`.
    pub rate_hz: Option<f64>,
    /// Slow motion: the loop's wall-clock period is this many times the cycle period, while
    /// the controller, the drives' SYNC period and the virtual plants keep the cycle period
    /// (`null`: 1, real time). For emulated CPUs (the qemu VM test), whose plants cannot keep
    /// up with real time; a real rig runs at 1.
    pub time_scale: Option<f64>,
    /// Timing histograms cover 0..this many µs (1 µs buckets), the rest goes to overflow.
    pub histogram_max_us: usize,
}

/// State machine timing.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateSettings {
    /// Enabling (boot included) longer than this is a fault, ms.
    pub enable_timeout_ms: u64,
    /// Cycles of fresh, finite, in-limit feedback from enabled drives before "aligned".
    pub align_cycles: u32,
    /// Cycles a stop (Ctrl-C, `--duration`) keeps sending the disable before the loop ends.
    pub shutdown_cycles: u32,
}

/// What the slave does in a safe stop.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SlaveStop {
    /// CiA 402 quick stop of the slave's drives.
    QuickStop,
    /// The slave's PIDs hold the last target (only when its feedback is still trusted; a
    /// fault of feedback or timing quick-stops regardless).
    Hold,
}

/// Safety limits (joint limits come from the bus description).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SafetySettings {
    /// Cycles in a row without feedback from a drive before its silence is a fault.
    pub feedback_timeout_cycles: u32,
    /// Missed deadlines in a row that stop the rig.
    pub overrun_limit: u32,
    /// Cycles in a row a commanded torque may sit at the drive's limit.
    pub torque_saturation_cycles: u32,
    /// Master joint speed limits, rad/s (joint 3: m/s).
    pub master_velocity_max: [f64; 6],
    /// Slave actuator speed limits, rad/s.
    pub slave_velocity_max: [f64; 6],
    /// Largest `|theta_des - theta|` per slave actuator, rad.
    pub following_error_max: [f64; 6],
    /// The slave's reaction.
    pub slave_stop: SlaveStop,
}

/// Telemetry output.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TelemetrySettings {
    /// Publish at all (the rings are drained and events logged either way).
    pub enabled: bool,
    /// One sample every this many cycles.
    pub decimation: u32,
    /// Period of the `stats` key, s.
    pub stats_period_s: f64,
    /// Capacity of the sample ring (samples).
    pub ring_capacity: usize,
    /// Where the zenoh peer listens.
    pub listen: Vec<String>,
    /// Endpoints to connect to (a router at the site).
    pub connect: Vec<String>,
    /// Multicast scouting (off: no traffic leaves loopback).
    pub multicast_scouting: bool,
    /// A zenoh JSON5 configuration file; replaces the four settings above when given.
    pub zenoh_config: Option<String>,
}

/// The scripted operator: when the enable switch, the deadman and the clutch are pressed.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatorSettings {
    /// Enable switch on at this time after the start, s.
    pub enable_at_s: f64,
    /// Deadman pressed this long after the rig reported "aligned", s.
    pub deadman_after_aligned_s: f64,
    /// First clutch press this long after "enabled", s.
    pub clutch_after_enabled_s: f64,
    /// Clutch held for, s.
    pub clutch_hold_s: f64,
    /// Clutch pressed again every, s.
    pub clutch_period_s: f64,
}

/// The virtual rig: the plant models of `plant-fmus` behind the emulated drives.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VirtualRigSettings {
    /// Free text.
    #[serde(default)]
    pub comment: serde::de::IgnoredAny,
    /// The operator's hand on the master's stick: its script and grip
    /// (`plant-fmus/data/operator.json` format); `null` takes that file's.
    pub hand: Option<OperatorData>,
    /// Where the master arm starts, at rest (its joints: rad, joint 3 m); `null` for the arm's
    /// home (`teleop-core/data/master_arm.json`).
    pub master_start: Option<[f64; 6]>,
    /// Payload of the Chula III, kg; `null` takes `plant-fmus/data/chula3_dynamics.json`'s.
    pub payload_kg: Option<f64>,
    /// Missed deadlines in a row that stop the virtual rig, replacing `safety.overrun_limit`
    /// on in-process buses (the plants run on the loop's own clock, so a stall of the host
    /// pauses them with the loop instead of leaving an arm unattended); `null` keeps the
    /// safety setting. Misses are counted and reported either way.
    pub overrun_limit: Option<u32>,
    /// Poll period of the drive emulators in `emulate` mode, µs.
    pub emulate_poll_us: u64,
}

impl VirtualRigSettings {
    /// The hand's script and grip in force.
    pub fn hand_script(&self) -> OperatorData {
        self.hand.unwrap_or_else(plant_fmus::models::defaults::operator)
    }
}

impl TeleopConfig {
    /// Parses settings.
    pub fn from_json(text: &str) -> Result<TeleopConfig, String> {
        let c: TeleopConfig = serde_json::from_str(text).map_err(|e| format!("teleop settings: {e}"))?;
        c.validate()?;
        Ok(c)
    }

    /// Reads settings from a file.
    pub fn load(path: &std::path::Path) -> Result<TeleopConfig, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        TeleopConfig::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))
    }

    /// The shipped settings.
    pub fn defaults() -> TeleopConfig {
        TeleopConfig::from_json(crate::DEFAULT_TELEOP_JSON).expect("shipped teleop.json is valid")
    }

    /// On a virtual rig (every bus of `desc` in-process) with `virtual_rig.overrun_limit` set,
    /// makes that the overrun limit and returns the warning to print; real drives keep
    /// `safety.overrun_limit`.
    pub fn use_virtual_rig_overrun_limit(&mut self, desc: &crate::bus::description::BusDescription) -> Option<String> {
        let n = self.virtual_rig.overrun_limit.filter(|_| desc.all_in_process())?;
        let warning = format!(
            "virtual rig: a safe stop after {n} missed deadlines in a row (virtual_rig.overrun_limit), \
             not {} (safety.overrun_limit, which real drives get): host stalls pause the plants \
             with the loop; misses are still counted and reported",
            self.safety.overrun_limit
        );
        self.safety.overrun_limit = n;
        Some(warning)
    }

    /// Checks every numeric setting against its range (`ranges::SETTINGS`) and the rules
    /// that tie settings together.
    pub fn validate(&self) -> Result<(), String> {
        super::ranges::check(self)?;
        if self.rig.is_empty() || self.rig.contains(['/', '*', '$', '?', '#']) {
            return Err(format!("rig `{}` must be a plain key chunk (no / * $ ? #)", self.rig));
        }
        let (hold, period) = (self.operator.clutch_hold_s, self.virtual_rig.hand_script().period);
        let turns = hold / period;
        if self.operator.clutch_period_s > 0.0 && hold > 0.0 && (turns < 0.5 || (turns - turns.round()).abs() > 1e-6) {
            // Each hold indexes the slave by the stick's travel during it: only whole periods of
            // the hand's script bring the stick back, otherwise the slave walks press by press
            // to the edge of its workspace.
            return Err(format!(
                "operator.clutch_hold_s {hold} s must be a whole number of the hand's script periods ({period} s)"
            ));
        }
        Ok(())
    }
}
