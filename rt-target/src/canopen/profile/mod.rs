//! Device profiles: the application layer of one kind of drive (or sensor), above the CiA 301
//! services.
//!
//! The master ([`super::master`]) does everything CiA 301 asks of any device: NMT, SYNC,
//! heartbeat, EMCY, SDO transfers, the PDO mapping procedure, frame lengths, timeouts. What the
//! objects in the PDOs mean (which ones a drive needs, what a command becomes, what a statusword
//! says, how a drive is enabled) is its [`DriveProfile`]. CiA 402 ([`cia402`]) is the one
//! profile of the drives; [`ft_sensor`] is that of the slave's wrist force/torque sensor, a
//! node with TPDOs only, which reports "operation enabled" while it streams and its reading
//! through [`DriveProfile::wrench`].
//!
//! A second profile (say a vendor's velocity-mode drive) is one new file here with a type
//! implementing [`DriveProfile`], plus its variant in [`ProfileKind`] (the name a node's
//! `"profile"` takes in the bus description) and its arm in [`build`]. It must provide:
//!
//! - **the objects it maps** ([`DriveProfile::required_objects`]): each must be mapped exactly
//!   once, or the bus description is refused; an object the rig does not know yet is added to
//!   [`super::od::PdoObject`], which the description, the master and the emulator share;
//! - **its configuration** ([`DriveProfile::configuration`]): the SDO steps that check the
//!   drive's identity (before the master sets up SYNC and the PDOs), set its parameters (mode,
//!   limits, stop behaviour; after the PDOs) and read back what must hold (at the end);
//! - **TPDO → feedback and state** ([`DriveProfile::receive_tpdo`], [`DriveProfile::feedback`]):
//!   positions, velocities and torques in SI, and the drive's state mapped onto the CiA 402
//!   states ([`DriveState`]), which the master's boot and health and the safety monitor speak
//!   ("operation enabled": follows its commands; "fault"; "quick stop active");
//! - **command → RPDO** ([`DriveProfile::command`]): the value of every object it maps, once per
//!   cycle, for the master's [`Intent`] and the axis's command, with the command clipped to the
//!   description's limits and a NaN replaced (both counted);
//! - **its enable, quick-stop, disable and fault-reset sequence**: inside `command`, one step per
//!   cycle toward what the intent asks, a fault reset only when [`DriveProfile::request_fault_reset`]
//!   asked for one while the drive is faulted.
//!
//! [`build`] and `configuration` run when the master is made and may allocate; every other
//! method runs in the cyclic path and must not allocate, lock or log.

pub mod cia402;
pub mod ft_sensor;

use serde::Deserialize;

use super::cia402::DriveState;
use super::configure::Step;
use super::master::AxisCommand;
use super::od::PdoObject;
use super::pdo::PdoLayout;
use crate::bus::description::{MasterNode, NodeConfig};

/// The profiles a node of the bus description may name (`"profile"`, CiA 402 when absent).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ProfileKind {
    /// CiA 402 drives in cyclic synchronous torque or position mode.
    #[default]
    Cia402,
}

/// The profile of `node`, as its description names it: the one place profiles are chosen.
pub fn build(node: &NodeConfig) -> Box<dyn DriveProfile> {
    match node.profile {
        ProfileKind::Cia402 => Box::new(cia402::Cia402Drive::new(node)),
    }
}

/// What the master asks of its drives.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Intent {
    /// Bring to and keep in "operation enabled", follow the commands.
    Enabled,
    /// Quick stop (the drive brakes per its quick stop option code).
    QuickStop,
    /// Disable voltage: power stage off, the axis coasts.
    Disabled,
}

/// What a profile's configuration needs of its bus: the cycle a drive interpolates over, and
/// the master whose loss it must react to.
#[derive(Clone, Copy, Debug)]
pub struct BusContext {
    /// SYNC period, µs.
    pub cycle_us: u32,
    /// The master, as the drives see it.
    pub master: MasterNode,
}

/// The profile's part of a drive's SDO configuration, in the order the master sends it around
/// its own (CiA 301) steps: `identity`, then SYNC, cycle period and the PDOs, then
/// `parameters`, then the heartbeat, then `verification`.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct ProfileSteps {
    /// Checks that the drive is what the description says, before anything is written.
    pub identity: Vec<Step>,
    /// The profile's parameters (mode, limits, stop behaviour).
    pub parameters: Vec<Step>,
    /// Read-backs of what the parameters must have achieved.
    pub verification: Vec<Step>,
}

/// One axis's feedback as the profile decodes it, in joint SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DriveFeedback {
    /// Position (rad or m).
    pub position: f64,
    /// Velocity (rad/s or m/s).
    pub velocity: f64,
    /// Torque (N·m) or force (N).
    pub torque: f64,
    /// The drive's raw status word, for reports.
    pub statusword: u16,
    /// Its state; `None` until a TPDO told it.
    pub state: Option<DriveState>,
}

/// Commands the profile had to correct, counted for the health report.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CommandCounters {
    /// Values replaced because they were NaN or infinite.
    pub invalid: u64,
    /// Values clipped to the description's limits.
    pub clipped: u64,
}

/// The value of each mappable object in this cycle's RPDOs (0 for what the profile leaves
/// unset). Fixed size, `Copy`: built in the cyclic path.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct ObjectValues([i64; PdoObject::ALL.len()]);

impl ObjectValues {
    /// Sets `object` to `value`.
    pub fn set(&mut self, object: PdoObject, value: i64) {
        self.0[object as usize] = value;
    }
    /// The value of `object`.
    pub fn get(&self, object: PdoObject) -> i64 {
        self.0[object as usize]
    }
}

/// The application layer of one drive (one instance per node, holding that drive's state).
/// See the module documentation for what a profile must provide.
pub trait DriveProfile: Send {
    /// The objects that must be mapped exactly once: (in the RPDOs, in the TPDOs).
    fn required_objects(&self) -> (&'static [PdoObject], &'static [PdoObject]);

    /// Objects the drive ignores in its present mode, with why: a description that maps one
    /// of them in an RPDO is refused (the value would be lost without a word).
    fn ignored_objects(&self) -> &'static [(PdoObject, &'static str)] {
        &[]
    }

    /// The profile's SDO configuration of its node on a bus of `bus`, which the profile also
    /// takes for its own use (allocates: called once, when the master is made).
    fn configuration(&mut self, bus: &BusContext) -> ProfileSteps;

    /// The value of a [`Step::Read`] of the configuration; `false` when the profile cannot
    /// use it (the boot then fails naming the object).
    fn on_upload(&mut self, _index: u16, _sub: u8, _value: u32) -> bool {
        false
    }

    /// A new boot: the drive's state is unknown until its next TPDO.
    fn reset(&mut self);

    /// The master is told to enable: a drive that left its operating state on its own may be
    /// brought back (until then the profile keeps it stopped). Nothing for a profile without one.
    fn rearm(&mut self) {}

    /// Takes one received TPDO laid out as `layout`; the master has checked its length.
    /// `cycle` is the master's SYNC count. `false` when the frame is damaged (what of it is
    /// sound may be taken: a CiA 402 drive's position beside a statusword that is no state).
    fn receive_tpdo(&mut self, layout: &PdoLayout, data: &[u8], cycle: u64) -> bool;

    /// The feedback as of the last TPDO taken; `cycle_s` is the SYNC period (s).
    fn feedback(&self, cycle_s: f64) -> DriveFeedback;

    /// The drive's state as of the last TPDO taken.
    fn state(&self) -> Option<DriveState>;

    /// This cycle's RPDO values for `intent` and `command`: one step of the enable, quick-stop
    /// or disable sequence, and the targets (clipped, NaN replaced, counted in `counters`).
    fn command(&mut self, intent: Intent, command: &AxisCommand, counters: &mut CommandCounters) -> ObjectValues;

    /// Asks for a fault reset of the drive's present fault on the next cycles (the request
    /// expires when the drive reports no fault within a short window).
    fn request_fault_reset(&mut self);

    /// The wrench as of the last TPDOs taken, for a profile that measures one (the wrist
    /// sensor); `None` for a drive, or before the sensor's scale is known.
    fn wrench(&self) -> Option<ft_sensor::WrenchReading> {
        None
    }
}

/// The context of bus 0 of the shipped description, for the profiles' unit tests.
#[cfg(test)]
pub(crate) fn testing_context() -> BusContext {
    let d = crate::bus::description::BusDescription::from_json(crate::DEFAULT_BUS_JSON).unwrap();
    BusContext { cycle_us: d.cycle_us() as u32, master: d.master }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_object_has_its_own_value() {
        let mut v = ObjectValues::default();
        for (i, &o) in PdoObject::ALL.iter().enumerate() {
            v.set(o, 100 + i as i64);
        }
        for (i, &o) in PdoObject::ALL.iter().enumerate() {
            assert_eq!(v.get(o), 100 + i as i64, "{o:?}");
        }
        assert_eq!(ObjectValues::default().get(PdoObject::TargetTorque), 0);
    }

    #[test]
    fn a_node_without_a_profile_is_cia402_and_unknown_profiles_are_refused() {
        let json = crate::DEFAULT_BUS_JSON;
        let desc = crate::bus::description::BusDescription::from_json(json).unwrap();
        assert!(desc.buses.iter().flat_map(|b| &b.nodes).all(|n| n.profile == ProfileKind::Cia402));
        let named = json.replacen("\"node_id\": 1,", "\"node_id\": 1, \"profile\": \"cia402\",", 1);
        assert_ne!(named, json, "the edit applies");
        assert!(crate::bus::description::BusDescription::from_json(&named).is_ok());
        let unknown = json.replacen("\"node_id\": 1,", "\"node_id\": 1, \"profile\": \"cia999\",", 1);
        let e = crate::bus::description::BusDescription::from_json(&unknown).unwrap_err();
        assert!(e.0.contains("cia999"), "{e}");
    }
}
