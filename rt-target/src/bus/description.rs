//! The bus description: which CAN interfaces the rig has, which drive sits on which bus, how
//! its PDOs are mapped and how drive units relate to joint SI units; and, on one bus, the
//! slave's wrist force/torque sensor (`ft_sensor`). Read from JSON
//! (`rt-target/data/bus*.json`) and checked before anything touches a bus.

use serde::Deserialize;

use crate::canopen::cia402::OperationMode;
use crate::canopen::od::{Direction, PdoObject};
use crate::canopen::pdo::MAX_PDOS;
use crate::canopen::profile::{self, ProfileKind};

/// The most drives one bus (one [`crate::canopen::master::CanopenMaster`]) handles.
pub const MAX_AXES: usize = 16;

/// The whole rig: cycle rate, load limit, timeouts and the buses.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusDescription {
    /// Why the rig is laid out this way (free text).
    #[serde(default)]
    pub comment: String,
    /// SYNC / control rate, Hz.
    pub cycle_hz: f64,
    /// Highest accepted worst-case bus load, as a fraction (0.7 = 70 %).
    pub load_limit: f64,
    /// Timeouts of the boot sequence and the cyclic exchange.
    pub timeouts: Timeouts,
    /// The master as a node of every bus: its heartbeat, which every drive consumes, and what
    /// a drive does when it stops.
    pub master: MasterNode,
    /// The CAN buses.
    pub buses: Vec<BusConfig>,
}

/// Timeouts, in ms or cycles as named.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timeouts {
    /// One SDO request → response.
    pub sdo_ms: u32,
    /// NMT reset → every node's boot-up message.
    pub boot_ms: u32,
    /// NMT start → every drive in "operation enabled".
    pub enable_ms: u32,
    /// Cycles without a TPDO from a node before its feedback is reported stale.
    pub pdo_cycles: u32,
}

/// The master as the drives see it. It produces a heartbeat on every bus; each drive is
/// configured to consume it (0x1016) and, when it stops for `heartbeat_timeout_ms`, to leave
/// "operation enabled" as `on_loss` says (0x6007), so that a master that dies (a killed
/// process, a crashed host, a cut cable) does not leave the drives applying their last torque.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MasterNode {
    /// The master's node id, 1..=127, used by no device of any bus.
    pub node_id: u8,
    /// Its producer heartbeat period, ms.
    pub heartbeat_ms: u16,
    /// The drives' consumer heartbeat time, ms: above `heartbeat_ms` (CiA 301), at most
    /// twice it.
    pub heartbeat_timeout_ms: u16,
    /// What a drive does when the master's heartbeat stops.
    pub on_loss: AbortConnection,
}

teleop_core::coded! {
    /// A CiA 402 drive's reaction to a loss of its master (abort connection option code,
    /// 0x6007). "No action" (0) is not offered: it is the defect the heartbeat is there to fix.
    #[derive(Deserialize)]
    #[serde(rename_all = "snake_case")]
    pub enum AbortConnection {
        Fault = 1, "fault", "fault signal: the drive goes to fault and stays there until reset";
        DisableVoltage = 2, "disable_voltage", "disable voltage: the power stage off, the brake on";
        QuickStop = 3, "quick_stop", "quick stop: the drive brakes per its quick stop option code";
    }
}

/// One CAN bus and the drives on it.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusConfig {
    /// Name used in reports (e.g. `"master-a"`).
    pub name: String,
    /// `"vcan0"`, `"can0"`, ... (SocketCAN) or `"inproc"` (the in-process bus).
    pub interface: String,
    /// Nominal (arbitration) bit rate, bit/s.
    pub bitrate: u32,
    /// Present for a CAN FD bus.
    #[serde(default)]
    pub fd: Option<FdConfig>,
    /// The drives.
    #[serde(default)]
    pub nodes: Vec<NodeConfig>,
    /// The slave's wrist force/torque sensor, when it is on this bus.
    #[serde(default)]
    pub ft_sensor: Option<FtSensorConfig>,
}

/// The slave's wrist force/torque sensor: a CANopen node that streams its wrench as two TPDOs
/// on every SYNC (layout: [`crate::canopen::profile::ft_sensor`]).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FtSensorConfig {
    /// CANopen node id, 1..=127, unique on its bus.
    pub node_id: u8,
    /// Counts per N of the force readings; when absent the master reads the sensor's own
    /// (object 0x2100:1) at boot. When given, the sensor must agree.
    #[serde(default)]
    pub counts_per_newton: Option<u32>,
    /// Counts per N·m of the moment readings (0x2100:2), as `counts_per_newton`.
    #[serde(default)]
    pub counts_per_newton_metre: Option<u32>,
    /// Cycles without a complete reading (both TPDOs of one SYNC) after which the sensor is
    /// lost: with force feedback on, a fault.
    pub timeout_cycles: u32,
    /// Producer heartbeat period of the sensor, ms (object 0x1017).
    pub heartbeat_ms: u16,
    /// The master reports the sensor silent after this long without a heartbeat, ms.
    pub heartbeat_timeout_ms: u16,
    /// Present when the sensor is emulated: what the emulated one differs in from the plant
    /// model's sensor (`ft_sensor` of `plant-fmus/data/chula3_dynamics.json`).
    #[serde(default)]
    pub sim: Option<SimFtSensor>,
}

/// The emulated wrist sensor: the plant model's sensor (range, resolution, noise, low-pass,
/// bias) with these changes.
#[derive(Clone, Copy, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimFtSensor {
    /// Offsets of the unloaded sensor, `[Fx, Fy, Fz]` N then `[Mx, My, Mz]` N·m, instead of
    /// the model's.
    #[serde(default)]
    pub bias: Option<[f64; 6]>,
}

/// CAN FD settings of a bus.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FdConfig {
    /// Data-phase bit rate, bit/s (bit-rate switch on when above the nominal rate).
    pub data_bitrate: u32,
}

teleop_core::coded! {
    /// Which arm a drive belongs to (the bus description's `arm`, telemetry's `arm`).
    #[derive(Deserialize)]
    #[serde(rename_all = "snake_case")]
    pub enum Arm {
        Master = 0, "master", "the operator's master arm";
        Slave = 1, "slave", "the Chula III slave arm";
    }
}

impl Arm {
    /// Both arms, master first.
    pub const BOTH: [Arm; 2] = [Arm::Master, Arm::Slave];
}

/// One value per arm, indexed by [`Arm`] (never by a bare 0 or 1).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PerArm<T> {
    /// The master's.
    pub master: T,
    /// The slave's.
    pub slave: T,
}

impl<T> PerArm<T> {
    /// The value `f` gives for each arm.
    pub fn new(mut f: impl FnMut(Arm) -> T) -> PerArm<T> {
        PerArm { master: f(Arm::Master), slave: f(Arm::Slave) }
    }

    /// Both, with their arms, master first.
    pub fn iter(&self) -> impl Iterator<Item = (Arm, &T)> {
        [(Arm::Master, &self.master), (Arm::Slave, &self.slave)].into_iter()
    }
}

impl<T> core::ops::Index<Arm> for PerArm<T> {
    type Output = T;
    fn index(&self, arm: Arm) -> &T {
        match arm {
            Arm::Master => &self.master,
            Arm::Slave => &self.slave,
        }
    }
}

impl<T> core::ops::IndexMut<Arm> for PerArm<T> {
    fn index_mut(&mut self, arm: Arm) -> &mut T {
        match arm {
            Arm::Master => &mut self.master,
            Arm::Slave => &mut self.slave,
        }
    }
}

/// Revolute (rad, N·m) or prismatic (m, N) joint.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointKind {
    /// Rotation in rad, torque in N·m.
    #[default]
    Revolute,
    /// Translation in m, force in N.
    Prismatic,
}

/// One drive (CANopen node).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NodeConfig {
    /// CANopen node id, 1..=127.
    pub node_id: u8,
    /// The arm it drives.
    pub arm: Arm,
    /// The joint, 1..=6.
    pub joint: u8,
    /// Revolute by default.
    #[serde(default)]
    pub kind: JointKind,
    /// The drive profile (CiA 402 when absent).
    #[serde(default)]
    pub profile: ProfileKind,
    /// CST (torque) or CSP (position).
    pub mode: OperationMode,
    /// Objects of each RPDO (master → drive), in order; RPDO n is at 0x1400 + n - 1.
    pub rpdo: Vec<Vec<PdoObject>>,
    /// Objects of each TPDO (drive → master), in order; TPDO n is at 0x1800 + n - 1.
    pub tpdo: Vec<Vec<PdoObject>>,
    /// Encoder increments per motor revolution.
    pub counts_per_rev: u32,
    /// Motor revolutions per joint revolution (revolute) or per metre of travel (prismatic).
    pub gear_ratio: f64,
    /// Motor rated torque, N·m (object 0x6076 holds it in mN·m); the unit of torque per mille.
    pub rated_torque: f64,
    /// Joint limits in SI.
    pub limits: Limits,
    /// Producer heartbeat period of the drive, ms (object 0x1017).
    pub heartbeat_ms: u16,
    /// The master reports the drive silent after this long without a heartbeat, ms.
    pub heartbeat_timeout_ms: u16,
    /// Quick stop option code (0x605A): 1-4 end in "switch on disabled", 5-8 hold.
    pub quick_stop_option: i16,
    /// Parameters of the emulated axis, when this node is emulated.
    #[serde(default)]
    pub sim: Option<SimAxis>,
}

/// Joint limits in SI (rad or m; N·m or N at the joint).
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Lowest position.
    pub position_min: f64,
    /// Highest position.
    pub position_max: f64,
    /// Largest torque (force) magnitude, at the joint.
    pub torque_max: f64,
}

/// The built-in emulated axis: an inertia with viscous friction, seen at the joint.
#[derive(Clone, Copy, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimAxis {
    /// Inertia (kg·m²) or mass (kg) at the joint.
    pub inertia: f64,
    /// Viscous friction, N·m·s/rad or N·s/m.
    pub damping: f64,
    /// CSP position loop stiffness, N·m/rad.
    pub position_gain: f64,
    /// CSP and quick-stop velocity loop gain, N·m·s/rad.
    pub velocity_gain: f64,
    /// Start position.
    pub initial_position: f64,
    /// The motor has a holding brake: engaged whenever the power stage is off (every drive
    /// state but "operation enabled") and at a quick stop, so an axis under gravity does not
    /// fall while the drive is not servoing it.
    #[serde(default)]
    pub holding_brake: bool,
}

/// A description that cannot be used, with the reason.
#[derive(Clone, Debug, PartialEq)]
pub struct DescriptionError(pub String);

impl core::fmt::Display for DescriptionError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "bus description: {}", self.0)
    }
}

impl std::error::Error for DescriptionError {}

impl BusDescription {
    /// Parses and validates a description.
    pub fn from_json(text: &str) -> Result<BusDescription, DescriptionError> {
        let d: BusDescription = serde_json::from_str(text).map_err(|e| DescriptionError(e.to_string()))?;
        d.validate()?;
        Ok(d)
    }

    /// Reads, parses and validates a description file.
    pub fn load(path: &std::path::Path) -> Result<BusDescription, DescriptionError> {
        let text = std::fs::read_to_string(path).map_err(|e| DescriptionError(format!("{}: {e}", path.display())))?;
        BusDescription::from_json(&text).map_err(|e| DescriptionError(format!("{}: {}", path.display(), e.0)))
    }

    /// The drives' torque limits of `arm`'s joints, N·m (the master's joint 3: N); NaN for a
    /// joint without a drive.
    pub fn torque_limits(&self, arm: Arm) -> [f64; 6] {
        let mut l = [f64::NAN; 6];
        for n in self.buses.iter().flat_map(|b| &b.nodes).filter(|n| n.arm == arm) {
            l[usize::from(n.joint - 1)] = n.limits.torque_max;
        }
        l
    }

    /// The wrist sensor and the index of its bus, if the rig has one.
    pub fn ft_sensor(&self) -> Option<(usize, &FtSensorConfig)> {
        self.buses.iter().enumerate().find_map(|(i, b)| b.ft_sensor.as_ref().map(|s| (i, s)))
    }

    /// Every node id of every bus, drives and sensor.
    pub fn node_ids(&self) -> Vec<u8> {
        self.buses.iter().flat_map(BusConfig::node_ids).collect()
    }

    /// True when every bus is `inproc`: the virtual rig in this process.
    pub fn all_in_process(&self) -> bool {
        self.buses.iter().all(|b| b.interface == "inproc")
    }

    /// The cycle period in µs.
    pub fn cycle_us(&self) -> u64 {
        (1e6 / self.cycle_hz).round() as u64
    }

    /// Checks everything the master relies on (ids, joints, PDO contents and sizes, units).
    pub fn validate(&self) -> Result<(), DescriptionError> {
        let err = |m: String| Err(DescriptionError(m));
        // The loop's own range: a rate near 0 would make one cycle (and the virtual rig's
        // plant step in it) last for ever.
        if let Err(e) = crate::teleop::ranges::RATE_HZ.check("cycle_hz", self.cycle_hz) {
            return err(e);
        }
        if !(self.load_limit > 0.0 && self.load_limit <= 1.0) {
            return err(format!("load_limit {} outside (0, 1]", self.load_limit));
        }
        let t = &self.timeouts;
        if t.sdo_ms == 0 || t.boot_ms == 0 || t.enable_ms == 0 || t.pdo_cycles == 0 {
            return err("timeouts must be positive".into());
        }
        self.master.validate(self)?;
        let mut joints = Vec::new();
        for bus in &self.buses {
            bus.validate()?;
            for n in &bus.nodes {
                if joints.contains(&(n.arm, n.joint)) {
                    return err(format!("{:?} joint {} is driven by two nodes", n.arm, n.joint));
                }
                joints.push((n.arm, n.joint));
            }
        }
        if self.buses.iter().filter(|b| b.ft_sensor.is_some()).count() > 1 {
            return err("more than one ft_sensor: the slave has one wrist".into());
        }
        Ok(())
    }
}

impl BusConfig {
    /// True for a CAN FD bus.
    pub fn is_fd(&self) -> bool {
        self.fd.is_some()
    }

    /// True when FD frames switch to the data bit rate.
    pub fn brs(&self) -> bool {
        self.fd.is_some_and(|fd| fd.data_bitrate > self.bitrate)
    }

    /// The node ids on this bus: the drives, then the sensor.
    pub fn node_ids(&self) -> impl Iterator<Item = u8> + '_ {
        self.nodes.iter().map(|n| n.node_id).chain(self.ft_sensor.map(|s| s.node_id))
    }

    fn validate(&self) -> Result<(), DescriptionError> {
        let e = |m: String| Err(DescriptionError(format!("bus `{}`: {m}", self.name)));
        if self.bitrate == 0 || self.bitrate > 1_000_000 {
            return e(format!("nominal bitrate {} outside (0, 1 Mbit/s]", self.bitrate));
        }
        if self.fd.is_some() {
            // The frame layer speaks FD (SocketCAN FD frames); CANopen over it is CiA 1301,
            // whose devices are configured by USDO: a classic CANopen device refuses a PDO
            // longer than 8 bytes, an FD device has no SDO server. No standard device follows a
            // CiA 301 configuration over FD.
            return e("CAN FD is not offered: CANopen FD (CiA 1301) configures its devices by USDO, which this \
                      master does not speak, and a classic CANopen device refuses PDOs longer than 8 bytes; \
                      remove `fd` and map at most 8 bytes per PDO (data/bus-csp.json shows a CSP rig so)"
                .into());
        }
        let devices = self.nodes.len() + usize::from(self.ft_sensor.is_some());
        if devices == 0 || devices > MAX_AXES {
            return e(format!("{devices} nodes (1..={MAX_AXES} per bus, the sensor counted)"));
        }
        if let Some(s) = &self.ft_sensor {
            if self.nodes.iter().any(|n| n.node_id == s.node_id) {
                return e(format!("node id {} used twice (a drive and the ft_sensor)", s.node_id));
            }
            s.validate().map_err(|m| DescriptionError(format!("bus `{}`, ft_sensor {}: {m}", self.name, s.node_id)))?;
        }
        for (i, n) in self.nodes.iter().enumerate() {
            if self.nodes[..i].iter().any(|m| m.node_id == n.node_id) {
                return e(format!("node id {} used twice", n.node_id));
            }
            n.validate(self.is_fd())
                .map_err(|m| DescriptionError(format!("bus `{}`, node {}: {m}", self.name, n.node_id)))?;
        }
        Ok(())
    }
}

impl MasterNode {
    /// The master heartbeat's period, µs.
    pub fn heartbeat_us(&self) -> u64 {
        u64::from(self.heartbeat_ms) * 1000
    }

    fn validate(&self, desc: &BusDescription) -> Result<(), DescriptionError> {
        let err = |m: String| Err(DescriptionError(format!("master: {m}")));
        if !(1..=127).contains(&self.node_id) {
            return err(format!("node id {} outside 1..=127", self.node_id));
        }
        if desc.node_ids().contains(&self.node_id) {
            return err(format!(
                "node id {} is also a device's: the master's heartbeat would be taken for it",
                self.node_id
            ));
        }
        if self.heartbeat_ms == 0
            || self.heartbeat_timeout_ms <= self.heartbeat_ms
            || self.heartbeat_timeout_ms > 2 * self.heartbeat_ms
        {
            return err(format!(
                "heartbeat_timeout_ms {} must exceed a non-zero heartbeat_ms {} (CiA 301) and be at most twice it \
                 (the drives must notice a dead master within two periods)",
                self.heartbeat_timeout_ms, self.heartbeat_ms
            ));
        }
        if u64::from(self.heartbeat_ms) * 1000 < desc.cycle_us() {
            return err(format!("heartbeat_ms {} shorter than a cycle", self.heartbeat_ms));
        }
        Ok(())
    }
}

impl FtSensorConfig {
    fn validate(&self) -> Result<(), String> {
        if !(1..=127).contains(&self.node_id) {
            return Err("node id outside 1..=127".into());
        }
        if self.counts_per_newton == Some(0) || self.counts_per_newton_metre == Some(0) {
            return Err("counts_per_newton and counts_per_newton_metre must be positive".into());
        }
        if self.timeout_cycles == 0 {
            return Err("timeout_cycles must be positive".into());
        }
        if self.heartbeat_ms == 0 || self.heartbeat_timeout_ms <= self.heartbeat_ms {
            return Err("heartbeat_timeout_ms must exceed a non-zero heartbeat_ms".into());
        }
        if let Some(b) = self.sim.and_then(|s| s.bias) {
            if !b.iter().all(|x| x.is_finite()) {
                return Err("sim.bias must be finite".into());
            }
        }
        Ok(())
    }
}

impl NodeConfig {
    fn validate(&self, fd: bool) -> Result<(), String> {
        if !(1..=127).contains(&self.node_id) {
            return Err("node id outside 1..=127".into());
        }
        if !(1..=6).contains(&self.joint) {
            return Err(format!("joint {} outside 1..=6", self.joint));
        }
        if self.counts_per_rev == 0 || !positive(self.gear_ratio) || !positive(self.rated_torque) {
            return Err("counts_per_rev, gear_ratio and rated_torque must be positive".into());
        }
        let l = &self.limits;
        if !positive(l.position_max - l.position_min) || !positive(l.torque_max) || !l.position_min.is_finite() {
            return Err("limits need position_min < position_max and torque_max > 0".into());
        }
        if self.heartbeat_ms == 0 || self.heartbeat_timeout_ms <= self.heartbeat_ms {
            return Err("heartbeat_timeout_ms must exceed a non-zero heartbeat_ms".into());
        }
        if !(1..=8).contains(&self.quick_stop_option) {
            return Err(format!("quick_stop_option {} outside 1..=8", self.quick_stop_option));
        }
        let max_bytes = if fd { 64 } else { 8 };
        for (kind, pdos, dir) in [("rpdo", &self.rpdo, Direction::Command), ("tpdo", &self.tpdo, Direction::Feedback)] {
            if pdos.is_empty() || pdos.len() > MAX_PDOS {
                return Err(format!("{} {kind}s (1..={MAX_PDOS})", pdos.len()));
            }
            for (i, objs) in pdos.iter().enumerate() {
                let bytes: usize = objs.iter().map(|o| usize::from(o.bits()) / 8).sum();
                if objs.is_empty() || bytes > max_bytes || objs.len() > 8 {
                    return Err(format!(
                        "{kind} {}: {} objects, {bytes} bytes (max 8 objects, {max_bytes} bytes)",
                        i + 1,
                        objs.len()
                    ));
                }
                if let Some(o) = objs.iter().find(|o| o.direction() != dir) {
                    return Err(format!("{kind} {} cannot carry {o:?}", i + 1));
                }
            }
        }
        let has = |pdos: &Vec<Vec<PdoObject>>, o: PdoObject| pdos.iter().flatten().filter(|&&x| x == o).count();
        let profile = profile::build(self);
        let (commands, feedback) = profile.required_objects();
        for (pdos, objects) in [(&self.rpdo, commands), (&self.tpdo, feedback)] {
            if let Some(o) = objects.iter().find(|&&o| has(pdos, o) != 1) {
                return Err(format!("{o:?} must be mapped exactly once for {:?}", self.mode));
            }
        }
        for (o, why) in profile.ignored_objects() {
            if has(&self.rpdo, *o) > 0 {
                return Err(format!("{o:?} is mapped, but {why}"));
            }
        }
        for o in PdoObject::ALL {
            if has(&self.rpdo, o) + has(&self.tpdo, o) > 1 {
                return Err(format!("{o:?} mapped twice"));
            }
        }
        Ok(())
    }
}

/// True for a finite number above zero (false for NaN).
fn positive(x: f64) -> bool {
    x.is_finite() && x > 0.0
}
