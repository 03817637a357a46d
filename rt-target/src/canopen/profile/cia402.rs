//! The CiA 402 profile as the master drives it: cyclic synchronous torque (CST) or position
//! (CSP), the device-control state machine of [`crate::canopen::cia402`] stepped one command
//! per cycle, targets in the units of 0x6071 (per mille of rated torque) and 0x607A (encoder
//! increments).

use super::{BusContext, CommandCounters, DriveFeedback, DriveProfile, Intent, ObjectValues, ProfileSteps};
use crate::bus::description::{Limits, NodeConfig};
use crate::canopen::cia402::{self, Command, DriveState, OperationMode};
use crate::canopen::configure::Step;
use crate::canopen::master::AxisCommand;
use crate::canopen::od::{self, PdoObject};
use crate::canopen::pdo::PdoLayout;
use crate::canopen::units::Scaling;

/// The CiA 402 device profile number, the low 16 bits of the device type (0x1000).
const DEVICE_PROFILE: u32 = 402;

/// How far the drive's own rated torque (0x6076) may be from the description's: the value a
/// drive reports comes from its motor data and rounds differently from a datasheet. Within it,
/// the drive's value is the unit of its torque objects (per mille of it).
const RATED_TORQUE_TOLERANCE: f64 = 0.02;

/// How long a fault reset holds controlword bit 7 high (while the drive stays in Fault): drives
/// sample the controlword at their own rate, and some take the reset only after bit 7 has been
/// high for a few of their cycles (a one-cycle pulse can fall between two samples).
const FAULT_RESET_HOLD_S: f64 = 0.010;

/// How long a fault reset request waits for the drive to report Fault before it is dropped: a
/// request belongs to the fault present when it was made, never to one hours later.
const FAULT_RESET_WINDOW_S: f64 = 0.5;

/// Where a fault reset request stands; the counts are cycles left.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum ResetRequest {
    /// None asked, or the last one is spent.
    Idle,
    /// Asked; waits (at most its window) for a Fault state and a low bit 7 to make an edge.
    Armed(u32),
    /// Bit 7 is high; held until the drive leaves Fault or the hold ends.
    Holding(u32),
}

/// One CiA 402 drive: its description and what its TPDOs last said.
pub struct Cia402Drive {
    mode: OperationMode,
    /// The units of the objects: the description's, the torque's from the drive's 0x6076 once read.
    scaling: Scaling,
    described_torque_per_permille: f64,
    limits: Limits,
    has_velocity: bool,
    has_torque: bool,
    statusword: u16,
    state: Option<DriveState>,
    position: i32,
    velocity: i32,
    torque: i16,
    previous_position: Option<(i32, u64)>,
    /// Position change per cycle (joint units), from the last two positions.
    finite_difference_velocity: f64,
    reset: ResetRequest,
    /// The drive reached "operation enabled" under the intent to enable.
    was_enabled: bool,
    /// It then left it without being told (quick-stop input, STO, a fault): no step toward
    /// "operation enabled" until the master is told to enable again ([`DriveProfile::rearm`]).
    dropped_out: bool,
    last_cw: u16,
    rated_mnm: u32,
    quick_stop_option: i16,
    /// The last CSP target sent (counts), for the velocity feed-forward.
    last_target: Option<i32>,
    /// The bus's cycle, s (for the velocity feed-forward; set by the configuration).
    cycle_s: f64,
}

impl Cia402Drive {
    /// The drive of `node`.
    pub fn new(node: &NodeConfig) -> Cia402Drive {
        let mapped = |o: PdoObject| node.tpdo.iter().flatten().any(|&x| x == o);
        Cia402Drive {
            mode: node.mode,
            scaling: Scaling::of(node),
            described_torque_per_permille: Scaling::of(node).torque_per_permille,
            limits: node.limits,
            has_velocity: mapped(PdoObject::VelocityActual),
            has_torque: mapped(PdoObject::TorqueActual),
            statusword: 0,
            state: None,
            position: 0,
            velocity: 0,
            torque: 0,
            previous_position: None,
            finite_difference_velocity: 0.0,
            reset: ResetRequest::Idle,
            was_enabled: false,
            dropped_out: false,
            last_cw: 0,
            rated_mnm: (node.rated_torque * 1000.0).round() as u32,
            quick_stop_option: node.quick_stop_option,
            last_target: None,
            cycle_s: 1e-3,
        }
    }

    /// Cycles in `seconds`, at least one.
    fn cycles(&self, seconds: f64) -> u32 {
        (seconds / self.cycle_s).ceil().max(1.0) as u32
    }

    /// The fault reset's command this cycle, if a reset is under way: the rising edge of bit 7
    /// and its hold, whatever the intent (resetting a fault powers nothing: the drive goes to
    /// "switch on disabled", and the intent's sequence goes on from there).
    fn reset_command(&mut self) -> Option<Command> {
        let in_fault = self.state == Some(DriveState::Fault);
        let out_of_fault =
            self.state.is_some_and(|s| !matches!(s, DriveState::Fault | DriveState::FaultReactionActive));
        let (next, command) = match self.reset {
            ResetRequest::Idle => (ResetRequest::Idle, None),
            // Out of fault (or never in one): nothing to reset, the request is spent.
            _ if out_of_fault => (ResetRequest::Idle, None),
            ResetRequest::Holding(1) => (ResetRequest::Idle, None),
            ResetRequest::Holding(n) => (ResetRequest::Holding(n - 1), Some(Command::FaultReset)),
            // An edge needs bit 7 low first.
            ResetRequest::Armed(_) if in_fault && self.last_cw & cia402::cw::FAULT_RESET == 0 => {
                (ResetRequest::Holding(self.cycles(FAULT_RESET_HOLD_S)), Some(Command::FaultReset))
            }
            ResetRequest::Armed(1) => (ResetRequest::Idle, None),
            ResetRequest::Armed(n) => (ResetRequest::Armed(n - 1), None),
        };
        self.reset = next;
        command
    }

    /// The device-control command for this cycle.
    fn device_command(&mut self, intent: Intent) -> Command {
        if let Some(c) = self.reset_command() {
            return c;
        }
        match (intent, self.state) {
            (Intent::Enabled, Some(DriveState::OperationEnabled)) => self.was_enabled = true,
            (Intent::Enabled, Some(_)) if self.was_enabled => self.dropped_out = true,
            (Intent::Enabled, _) => {}
            _ => self.was_enabled = false,
        }
        match (intent, self.state) {
            (Intent::QuickStop, _) => Command::QuickStop,
            (Intent::Disabled, _) | (Intent::Enabled, None) => Command::DisableVoltage,
            // Left "operation enabled" on its own: a drive holding in quick stop keeps holding,
            // any other stays without power, until told to enable again.
            (Intent::Enabled, Some(DriveState::QuickStopActive)) if self.dropped_out => Command::QuickStop,
            (Intent::Enabled, Some(_)) if self.dropped_out => Command::DisableVoltage,
            (Intent::Enabled, Some(s)) => cia402::step_toward_enabled(s),
        }
    }
}

/// The interpolation time period 0x60C2 of a cycle of `cycle_us`: `(value, exponent)`, the
/// period being `value · 10^exponent` s (sub 1 UNSIGNED8, sub 2 INTEGER8, -128..=63).
pub fn interpolation_period(cycle_us: u32) -> (u8, i8) {
    let (mut value, mut exponent) = (cycle_us, -6i8);
    while value > u32::from(u8::MAX) || (value % 10 == 0 && value > 0) {
        // Rounds only a period no u8 holds exactly (none of the rates a rig runs).
        value = (value + 5) / 10;
        exponent += 1;
    }
    (value as u8, exponent)
}

impl DriveProfile for Cia402Drive {
    fn required_objects(&self) -> (&'static [PdoObject], &'static [PdoObject]) {
        let commands: &'static [PdoObject] = match self.mode {
            OperationMode::Cst => &[PdoObject::Controlword, PdoObject::TargetTorque],
            OperationMode::Csp => &[PdoObject::Controlword, PdoObject::TargetPosition],
        };
        (commands, &[PdoObject::Statusword, PdoObject::PositionActual])
    }

    fn ignored_objects(&self) -> &'static [(PdoObject, &'static str)] {
        match self.mode {
            OperationMode::Cst => &[],
            OperationMode::Csp => &[(
                PdoObject::TargetTorque,
                "CSP ignores the target torque (0x6071): the torque feed-forward is torque_offset (0x60B2)",
            )],
        }
    }

    fn configuration(&mut self, bus: &BusContext) -> ProfileSteps {
        self.cycle_s = f64::from(bus.cycle_us) * 1e-6;
        let scaling = self.scaling;
        let max_pm =
            (self.limits.torque_max / scaling.torque_per_permille).round().clamp(1.0, f64::from(i16::MAX)) as u32;
        let mode = u32::from(self.mode.code() as u8);
        let w = |index, sub, value, len| Step::Write { index, sub, value, len };
        let optional = |index, sub, value, len| Step::Try { index, sub, value, len };
        let (period, exponent) = interpolation_period(bus.cycle_us);
        ProfileSteps {
            identity: vec![
                Step::Check {
                    index: od::DEVICE_TYPE,
                    sub: 0,
                    mask: 0xFFFF,
                    expect: DEVICE_PROFILE,
                    what: "device profile",
                },
                Step::Read {
                    index: od::MOTOR_RATED_TORQUE,
                    sub: 0,
                    what: "motor rated torque (mN·m; more than 2 % from the description's)",
                },
            ],
            parameters: vec![
                w(od::MODES_OF_OPERATION, 0, mode, 1),
                w(od::MAX_TORQUE, 0, max_pm, 2),
                w(od::SOFTWARE_POSITION_LIMIT, 1, scaling.position_to_counts(self.limits.position_min) as u32, 4),
                w(od::SOFTWARE_POSITION_LIMIT, 2, scaling.position_to_counts(self.limits.position_max) as u32, 4),
                w(od::QUICK_STOP_OPTION, 0, u32::from(self.quick_stop_option as u16), 2),
                // What the drive does when the master's heartbeat stops: mandatory, a drive
                // that cannot be told is refused.
                w(od::ABORT_CONNECTION, 0, bus.master.on_loss.code() as u32, 2),
                // The period the drive interpolates its targets over (CiA 402 leaves it to the
                // drive to default: AKD's is 2 ms), where it has one.
                optional(od::INTERPOLATION_PERIOD, 1, u32::from(period), 1),
                optional(od::INTERPOLATION_PERIOD, 2, u32::from(exponent as u8), 1),
            ],
            verification: vec![Step::Check {
                index: od::MODES_DISPLAY,
                sub: 0,
                mask: 0xFF,
                expect: mode,
                what: "modes of operation display",
            }],
        }
    }

    fn on_upload(&mut self, index: u16, sub: u8, value: u32) -> bool {
        if (index, sub) != (od::MOTOR_RATED_TORQUE, 0) || value == 0 {
            return false;
        }
        let described = f64::from(self.rated_mnm);
        if (f64::from(value) - described).abs() > RATED_TORQUE_TOLERANCE * described {
            return false;
        }
        self.scaling = Scaling {
            torque_per_permille: self.described_torque_per_permille * f64::from(value) / described,
            ..self.scaling
        };
        true
    }

    fn reset(&mut self) {
        self.state = None;
        // A new boot enables the drives deliberately.
        self.was_enabled = false;
        self.dropped_out = false;
    }

    fn rearm(&mut self) {
        self.was_enabled = false;
        self.dropped_out = false;
    }

    fn receive_tpdo(&mut self, layout: &PdoLayout, data: &[u8], cycle: u64) -> bool {
        // A statusword that codes no CiA 402 state is not acted on (an unknown state would make
        // the master disable the drive): the last state stands. The measurements beside it are
        // the drive's all the same, and taken.
        let mut statusword = None;
        layout.unpack(data, |o, v| {
            if o == PdoObject::Statusword {
                statusword = Some(v as u16);
            }
        });
        let decodable = statusword.is_none_or(|w| DriveState::from_statusword(w).is_some());
        let mut position = None;
        layout.unpack(data, |o, v| match o {
            PdoObject::Statusword if decodable => {
                self.statusword = v as u16;
                self.state = DriveState::from_statusword(v as u16);
            }
            PdoObject::PositionActual => position = Some(v as i32),
            PdoObject::VelocityActual => self.velocity = v as i32,
            PdoObject::TorqueActual => self.torque = v as i16,
            _ => {}
        });
        if let Some(p) = position {
            if let Some((prev, at)) = self.previous_position {
                let cycles = cycle.saturating_sub(at).max(1) as f64;
                // On the counts, so that an encoder that wraps past i32 gives the small step.
                self.finite_difference_velocity = self.scaling.counts_to_position(p.wrapping_sub(prev)) / cycles;
            }
            self.previous_position = Some((p, cycle));
            self.position = p;
        }
        decodable
    }

    fn feedback(&self, cycle_s: f64) -> DriveFeedback {
        let s = self.scaling;
        DriveFeedback {
            position: s.counts_to_position(self.position),
            velocity: if self.has_velocity {
                s.counts_to_velocity(self.velocity)
            } else {
                self.finite_difference_velocity / cycle_s
            },
            torque: if self.has_torque { s.permille_to_torque(self.torque) } else { 0.0 },
            statusword: self.statusword,
            state: self.state,
        }
    }

    fn state(&self) -> Option<DriveState> {
        self.state
    }

    fn command(&mut self, intent: Intent, c: &AxisCommand, counters: &mut CommandCounters) -> ObjectValues {
        let cw = self.device_command(intent).controlword();
        self.last_cw = cw;
        let mut values = ObjectValues::default();
        values.set(PdoObject::Controlword, i64::from(cw));
        let live = intent == Intent::Enabled && self.state == Some(DriveState::OperationEnabled);
        let hold = self.position;
        if !live {
            // Outside operation: no torque, and a CSP target equal to where the axis is, so that
            // enabling never jumps.
            values.set(PdoObject::TargetPosition, i64::from(hold));
            self.last_target = None;
            return values;
        }
        let s = self.scaling;
        let mut finite = |x: f64, fallback: f64| {
            if x.is_finite() {
                x
            } else {
                counters.invalid += 1;
                fallback
            }
        };
        let mut clip = |x: f64, lo: f64, hi: f64| {
            if x < lo || x > hi {
                counters.clipped += 1;
            }
            x.clamp(lo, hi)
        };
        let l = self.limits;
        let (torque, position) = match self.mode {
            OperationMode::Cst => {
                let t = finite(c.torque, 0.0);
                (clip(t, -l.torque_max, l.torque_max), s.counts_to_position(hold))
            }
            OperationMode::Csp => {
                let p = finite(c.position, s.counts_to_position(hold));
                let t = finite(c.torque, 0.0);
                (t.clamp(-l.torque_max, l.torque_max), clip(p, l.position_min, l.position_max))
            }
        };
        let target = s.position_to_counts(position);
        values.set(PdoObject::TargetTorque, i64::from(s.torque_to_permille(torque)));
        values.set(PdoObject::TargetPosition, i64::from(target));
        if self.mode == OperationMode::Csp {
            values.set(PdoObject::TorqueOffset, i64::from(s.torque_to_permille(torque)));
            // The velocity feed-forward: the targets' own rate, per cycle of the bus.
            let step = self.last_target.map_or(0, |t| target.wrapping_sub(t));
            values.set(PdoObject::VelocityOffset, (f64::from(step) / self.cycle_s).round() as i64);
        }
        self.last_target = Some(target);
        values
    }

    fn request_fault_reset(&mut self) {
        if self.reset == ResetRequest::Idle {
            self.reset = ResetRequest::Armed(self.cycles(FAULT_RESET_WINDOW_S));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bus::description::BusDescription;
    use core::f64::consts::TAU;

    /// Node 1 of the shipped rig: CST, revolute, TPDO statusword + position.
    fn cst_node() -> NodeConfig {
        BusDescription::from_json(crate::DEFAULT_BUS_JSON).unwrap().buses[0].nodes[0].clone()
    }

    /// Node 11 of the CSP rig, with velocity and torque in its TPDO (12 bytes: a layout the
    /// profile reads whatever the bus carries).
    fn csp_node() -> NodeConfig {
        let d = BusDescription::from_json(include_str!("../../../data/bus-csp.json")).unwrap();
        let mut n = d.buses.iter().flat_map(|b| &b.nodes).find(|n| n.node_id == 11).unwrap().clone();
        assert_eq!(n.mode, OperationMode::Csp);
        n.tpdo = vec![vec![
            PdoObject::Statusword,
            PdoObject::PositionActual,
            PdoObject::VelocityActual,
            PdoObject::TorqueActual,
        ]];
        n
    }

    /// The drive's TPDO1 with statusword `sw`, position `counts`, velocity `v`, torque `t` (those
    /// of them mapped).
    fn tpdo(d: &mut Cia402Drive, n: &NodeConfig, sw: u16, counts: i32, v: i32, t: i16, cycle: u64) -> bool {
        let layout = PdoLayout::from_objects(&n.tpdo[0], 64).unwrap();
        let mut buf = [0u8; 64];
        layout.pack(&mut buf[..layout.len()], |o| match o {
            PdoObject::Statusword => i64::from(sw),
            PdoObject::PositionActual => i64::from(counts),
            PdoObject::VelocityActual => i64::from(v),
            PdoObject::TorqueActual => i64::from(t),
            _ => 0,
        });
        d.receive_tpdo(&layout, &buf[..layout.len()], cycle)
    }

    /// The drive of `n` told it is in `state` at position `counts`.
    fn in_state(n: &NodeConfig, state: DriveState, counts: i32) -> Cia402Drive {
        let mut d = Cia402Drive::new(n);
        assert!(tpdo(&mut d, n, state.statusword_bits(), counts, 0, 0, 1));
        d
    }

    fn cw(d: &mut Cia402Drive, intent: Intent) -> u16 {
        d.command(intent, &AxisCommand::default(), &mut CommandCounters::default()).get(PdoObject::Controlword) as u16
    }

    #[test]
    fn the_intents_become_the_controlwords_of_the_device_control_table() {
        let n = cst_node();
        use DriveState::*;
        // Enabled: shutdown, switch on, enable operation (0x06, 0x07, 0x0F); out of a quick stop
        // or a fault first "disable voltage" (0x00).
        for (state, word) in [
            (SwitchOnDisabled, 0x06),
            (ReadyToSwitchOn, 0x07),
            (SwitchedOn, 0x0F),
            (OperationEnabled, 0x0F),
            (QuickStopActive, 0x00),
            (Fault, 0x00),
        ] {
            assert_eq!(cw(&mut in_state(&n, state, 0), Intent::Enabled), word, "{state:?}");
        }
        assert_eq!(cw(&mut Cia402Drive::new(&n), Intent::Enabled), 0x00, "state unknown: disable voltage");
        assert_eq!(cw(&mut in_state(&n, OperationEnabled, 0), Intent::QuickStop), 0x02);
        assert_eq!(cw(&mut in_state(&n, OperationEnabled, 0), Intent::Disabled), 0x00);
    }

    /// Cycles of `seconds` on the 1 ms bus of the tests.
    fn ms(seconds: f64) -> usize {
        (seconds * 1e3).round() as usize
    }

    #[test]
    fn a_fault_reset_is_a_rising_edge_of_bit_7_held_until_the_drive_leaves_fault() {
        let n = cst_node();
        let mut d = in_state(&n, DriveState::Fault, 0);
        assert_eq!(cw(&mut d, Intent::Enabled), 0x00, "no reset unasked");
        d.request_fault_reset();
        // High for the whole hold while the drive stays in Fault, then low: the request is
        // spent, and no second edge comes unasked.
        let hold = ms(FAULT_RESET_HOLD_S);
        assert!(hold >= 5);
        for k in 0..hold {
            assert_eq!(cw(&mut d, Intent::Enabled), 0x80, "cycle {k} of the hold");
        }
        for _ in 0..100 {
            assert_eq!(cw(&mut d, Intent::Enabled), 0x00);
        }
        // Asked again: the drive leaves Fault in the second cycle, bit 7 drops at once and the
        // enable sequence goes on from "switch on disabled".
        d.request_fault_reset();
        assert_eq!(cw(&mut d, Intent::Enabled), 0x80);
        assert!(tpdo(&mut d, &n, DriveState::SwitchOnDisabled.statusword_bits(), 0, 0, 0, 2));
        assert_eq!(cw(&mut d, Intent::Enabled), 0x06);
        // Asked while disabled or quick-stopping, it goes out at once, not at the next enable.
        for intent in [Intent::Disabled, Intent::QuickStop] {
            let mut d = in_state(&n, DriveState::Fault, 0);
            d.request_fault_reset();
            assert_eq!(cw(&mut d, intent), 0x80, "{intent:?}");
            assert!(tpdo(&mut d, &n, DriveState::SwitchOnDisabled.statusword_bits(), 0, 0, 0, 2));
            assert_eq!(cw(&mut d, intent), Command::QuickStop.controlword() * u16::from(intent == Intent::QuickStop));
        }
    }

    #[test]
    fn a_fault_reset_request_belongs_to_the_fault_of_its_time_and_expires() {
        let n = cst_node();
        // Asked while the drive was fine: spent at once, a later fault stays.
        let mut d = in_state(&n, DriveState::OperationEnabled, 0);
        d.request_fault_reset();
        assert_eq!(cw(&mut d, Intent::Enabled), 0x0F);
        assert!(tpdo(&mut d, &n, DriveState::Fault.statusword_bits(), 0, 0, 0, 2));
        for _ in 0..3 {
            assert_eq!(cw(&mut d, Intent::Enabled), 0x00);
        }
        // Asked while the drive says nothing (rebooting, silent): it waits half a second for a
        // Fault, then is dropped; a fault reported later stays.
        let mut d = Cia402Drive::new(&n);
        d.request_fault_reset();
        for _ in 0..ms(FAULT_RESET_WINDOW_S) {
            assert_eq!(cw(&mut d, Intent::Disabled), 0x00);
        }
        assert!(tpdo(&mut d, &n, DriveState::Fault.statusword_bits(), 0, 0, 0, 600));
        for _ in 0..3 {
            assert_eq!(cw(&mut d, Intent::Enabled), 0x00, "an expired request fires nothing");
        }
        // Within the window, the fault the drive boots into is reset.
        let mut d = Cia402Drive::new(&n);
        d.request_fault_reset();
        for _ in 0..ms(FAULT_RESET_WINDOW_S) - 1 {
            cw(&mut d, Intent::Disabled);
        }
        assert!(tpdo(&mut d, &n, DriveState::Fault.statusword_bits(), 0, 0, 0, 499));
        assert_eq!(cw(&mut d, Intent::Disabled), 0x80);
    }

    #[test]
    fn a_drive_that_leaves_operation_enabled_on_its_own_is_not_re_enabled_until_told() {
        let n = cst_node();
        use DriveState::*;
        // Safe torque off: the drive falls to "switch on disabled"; the master keeps it there.
        let mut d = in_state(&n, OperationEnabled, 0);
        assert_eq!(cw(&mut d, Intent::Enabled), 0x0F);
        assert!(tpdo(&mut d, &n, SwitchOnDisabled.statusword_bits(), 0, 0, 0, 2));
        for _ in 0..100 {
            assert_eq!(cw(&mut d, Intent::Enabled), 0x00, "no shutdown / switch on / enable on its own");
        }
        d.rearm();
        assert_eq!(cw(&mut d, Intent::Enabled), 0x06, "told to enable: the sequence runs");
        // Its quick-stop input: a drive holding in "quick stop active" keeps holding.
        let mut d = in_state(&n, OperationEnabled, 0);
        assert_eq!(cw(&mut d, Intent::Enabled), 0x0F);
        assert!(tpdo(&mut d, &n, QuickStopActive.statusword_bits(), 0, 0, 0, 2));
        for _ in 0..100 {
            assert_eq!(cw(&mut d, Intent::Enabled), 0x02);
        }
        // A fault, then its reset: out of Fault the drive stays disabled until told to enable.
        let mut d = in_state(&n, OperationEnabled, 0);
        assert_eq!(cw(&mut d, Intent::Enabled), 0x0F);
        assert!(tpdo(&mut d, &n, Fault.statusword_bits(), 0, 0, 0, 2));
        assert_eq!(cw(&mut d, Intent::Enabled), 0x00);
        d.request_fault_reset();
        assert_eq!(cw(&mut d, Intent::Enabled), 0x80);
        assert!(tpdo(&mut d, &n, SwitchOnDisabled.statusword_bits(), 0, 0, 0, 3));
        assert_eq!(cw(&mut d, Intent::Enabled), 0x00);
        d.rearm();
        assert_eq!(cw(&mut d, Intent::Enabled), 0x06);
        // Disabled by the master itself, then enabled: no drop-out to answer.
        let mut d = in_state(&n, OperationEnabled, 0);
        assert_eq!(cw(&mut d, Intent::Enabled), 0x0F);
        assert_eq!(cw(&mut d, Intent::Disabled), 0x00);
        assert!(tpdo(&mut d, &n, SwitchOnDisabled.statusword_bits(), 0, 0, 0, 2));
        assert_eq!(cw(&mut d, Intent::Enabled), 0x06);
        // A new boot enables deliberately.
        let mut d = in_state(&n, OperationEnabled, 0);
        assert_eq!(cw(&mut d, Intent::Enabled), 0x0F);
        assert!(tpdo(&mut d, &n, SwitchOnDisabled.statusword_bits(), 0, 0, 0, 2));
        assert_eq!(cw(&mut d, Intent::Enabled), 0x00);
        d.reset();
        assert!(tpdo(&mut d, &n, SwitchOnDisabled.statusword_bits(), 0, 0, 0, 3));
        assert_eq!(cw(&mut d, Intent::Enabled), 0x06);
    }

    #[test]
    fn cst_torques_are_clipped_to_the_limit_and_a_nan_is_zero() {
        let n = cst_node();
        let counts_per_rad = n.gear_ratio * f64::from(n.counts_per_rev) / TAU;
        let newton_metre_per_permille = n.gear_ratio * n.rated_torque / 1000.0;
        let mut d = in_state(&n, DriveState::OperationEnabled, 1234);
        let mut c = CommandCounters::default();
        let torque = |d: &mut Cia402Drive, tau: f64, c: &mut CommandCounters| {
            let v = d.command(Intent::Enabled, &AxisCommand { torque: tau, position: 99.0 }, c);
            (v.get(PdoObject::TargetTorque), v.get(PdoObject::TargetPosition))
        };
        let inside = 0.5 * n.limits.torque_max;
        assert_eq!(torque(&mut d, inside, &mut c), ((inside / newton_metre_per_permille).round() as i64, 1234));
        assert_eq!(c, CommandCounters::default());
        let max = (n.limits.torque_max / newton_metre_per_permille).round() as i64;
        assert_eq!(torque(&mut d, -10.0 * n.limits.torque_max, &mut c).0, -max);
        assert_eq!(c, CommandCounters { invalid: 0, clipped: 1 });
        assert_eq!(torque(&mut d, f64::NAN, &mut c).0, 0);
        assert_eq!(c, CommandCounters { invalid: 1, clipped: 1 });
        // Out of operation: no torque, the position where the axis is.
        let v = d.command(Intent::QuickStop, &AxisCommand { torque: inside, position: 0.0 }, &mut c);
        assert_eq!((v.get(PdoObject::TargetTorque), v.get(PdoObject::TargetPosition)), (0, 1234));
        assert!((d.feedback(1e-3).position - 1234.0 / counts_per_rad).abs() < 1e-12);
    }

    #[test]
    fn csp_positions_are_clipped_and_a_nan_holds_the_axis_where_it_is() {
        let n = csp_node();
        let counts_per_rad = n.gear_ratio * f64::from(n.counts_per_rev) / TAU;
        let mut d = in_state(&n, DriveState::OperationEnabled, -5000);
        let mut c = CommandCounters::default();
        let mut position = |x: f64| {
            d.command(Intent::Enabled, &AxisCommand { torque: 0.0, position: x }, &mut c).get(PdoObject::TargetPosition)
        };
        assert_eq!(position(0.5), (0.5 * counts_per_rad).round() as i64);
        assert_eq!(position(100.0), (n.limits.position_max * counts_per_rad).round() as i64);
        assert_eq!(position(f64::NAN), -5000);
        assert_eq!(c, CommandCounters { invalid: 1, clipped: 1 });
    }

    #[test]
    fn feedback_in_si_with_a_finite_difference_when_no_velocity_is_mapped() {
        let n = cst_node();
        let counts_per_rad = n.gear_ratio * f64::from(n.counts_per_rev) / TAU;
        let mut d = Cia402Drive::new(&n);
        let sw = DriveState::OperationEnabled.statusword_bits();
        assert!(tpdo(&mut d, &n, sw, 1000, 0, 0, 10));
        assert!(tpdo(&mut d, &n, sw, 3000, 0, 0, 12));
        let f = d.feedback(1e-3);
        // 2000 counts in two cycles of 1 ms.
        assert!((f.velocity - 2000.0 / counts_per_rad / 2e-3).abs() < 1e-9, "{}", f.velocity);
        assert_eq!((f.torque, f.state, f.statusword), (0.0, Some(DriveState::OperationEnabled), sw));
        // Mapped velocity (counts/s) and torque (per mille) are taken as such.
        let m = csp_node();
        let mut d = Cia402Drive::new(&m);
        assert!(tpdo(&mut d, &m, sw, 0, 8192, -100, 1));
        let f = d.feedback(1e-3);
        let counts_per_rad = m.gear_ratio * f64::from(m.counts_per_rev) / TAU;
        assert!((f.velocity - 8192.0 / counts_per_rad).abs() < 1e-12);
        assert!((f.torque + 100.0 * m.gear_ratio * m.rated_torque / 1000.0).abs() < 1e-12);
        // A statusword that is no state: the state and statusword stand, the measurements are
        // taken (the frame counts as damaged).
        assert!(!tpdo(&mut d, &m, 0x0009, 5, 7, 3, 2));
        let g = d.feedback(1e-3);
        assert_eq!((g.state, g.statusword), (f.state, f.statusword));
        assert!((g.position - 5.0 / counts_per_rad).abs() < 1e-15 && (g.velocity - 7.0 / counts_per_rad).abs() < 1e-15);
        assert!((g.torque - 3.0 * m.gear_ratio * m.rated_torque / 1000.0).abs() < 1e-12);
    }

    #[test]
    fn the_drives_rated_torque_within_2_percent_is_the_unit_of_its_torques() {
        let n = cst_node();
        let described = (n.rated_torque * 1000.0).round();
        let newton_metre_per_permille = n.gear_ratio * n.rated_torque / 1000.0;
        let target = |d: &mut Cia402Drive| {
            d.command(Intent::Enabled, &AxisCommand { torque: 1.0, position: 0.0 }, &mut CommandCounters::default())
                .get(PdoObject::TargetTorque)
        };
        let mut d = in_state(&n, DriveState::OperationEnabled, 0);
        assert_eq!(target(&mut d), (1.0 / newton_metre_per_permille).round() as i64);
        // The drive says 1.5 % more: accepted, and a per mille is now 1.5 % more torque.
        let reported = (described * 1.015).round();
        assert!(d.on_upload(0x6076, 0, reported as u32));
        let per_permille = newton_metre_per_permille * reported / described;
        assert_eq!(target(&mut d), (1.0 / per_permille).round() as i64);
        assert!(tpdo(&mut d, &n, DriveState::OperationEnabled.statusword_bits(), 0, 0, 0, 2));
        // 3 % off, zero, or another object: refused (the boot fails naming 0x6076).
        for (index, value) in [
            (0x6076, (described * 1.03) as u32),
            (0x6076, (described * 0.97) as u32),
            (0x6076, 0),
            (0x6075, described as u32),
        ] {
            assert!(!Cia402Drive::new(&n).on_upload(index, 0, value), "{index:04X} {value}");
        }
    }

    #[test]
    fn the_interpolation_period_is_the_cycle_in_the_units_of_0x60c2() {
        assert_eq!(interpolation_period(1000), (1, -3));
        assert_eq!(interpolation_period(500), (5, -4));
        assert_eq!(interpolation_period(2000), (2, -3));
        assert_eq!(interpolation_period(1250), (125, -5));
        assert_eq!(interpolation_period(250), (25, -5));
        assert_eq!(interpolation_period(10_000), (1, -2));
        for us in [100u32, 250, 400, 500, 1000, 1250, 2000, 4000, 5000] {
            let (v, e) = interpolation_period(us);
            assert!((f64::from(v) * 10f64.powi(i32::from(e)) - f64::from(us) * 1e-6).abs() < 1e-15, "{us}");
        }
    }

    #[test]
    fn the_objects_it_needs_follow_the_mode_and_the_identity_comes_first() {
        let (cst, mut csp) = (Cia402Drive::new(&cst_node()), Cia402Drive::new(&csp_node()));
        assert_eq!(cst.required_objects().0, [PdoObject::Controlword, PdoObject::TargetTorque]);
        assert_eq!(csp.required_objects().0, [PdoObject::Controlword, PdoObject::TargetPosition]);
        assert_eq!(cst.required_objects().1, [PdoObject::Statusword, PdoObject::PositionActual]);
        let steps = csp.configuration(&super::super::testing_context());
        assert!(matches!(steps.identity[0], Step::Check { index: 0x1000, mask: 0xFFFF, expect: 402, .. }));
        // CSP is mode 8 (0x6060), read back from 0x6061.
        assert!(steps.parameters.contains(&Step::Write { index: 0x6060, sub: 0, value: 8, len: 1 }));
        assert!(matches!(steps.verification[..], [Step::Check { index: 0x6061, expect: 8, .. }]));
    }
}
