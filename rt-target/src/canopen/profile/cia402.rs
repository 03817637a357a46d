//! The CiA 402 profile as the master drives it: cyclic synchronous torque (CST) or position
//! (CSP), the device-control state machine of [`crate::canopen::cia402`] stepped one command
//! per cycle, targets in the units of 0x6071 (per mille of rated torque) and 0x607A (encoder
//! increments).

use super::{CommandCounters, DriveFeedback, DriveProfile, Intent, ObjectValues, ProfileSteps};
use crate::bus::description::{Limits, NodeConfig};
use crate::canopen::cia402::{self, Command, DriveState, OperationMode};
use crate::canopen::configure::Step;
use crate::canopen::master::AxisCommand;
use crate::canopen::od::{self, PdoObject};
use crate::canopen::pdo::PdoLayout;
use crate::canopen::units::Scaling;

/// The CiA 402 device profile number, the low 16 bits of the device type (0x1000).
const DEVICE_PROFILE: u32 = 402;

/// One CiA 402 drive: its description and what its TPDOs last said.
pub struct Cia402Drive {
    mode: OperationMode,
    scaling: Scaling,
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
    fault_reset: bool,
    last_cw: u16,
}

impl Cia402Drive {
    /// The drive of `node`.
    pub fn new(node: &NodeConfig) -> Cia402Drive {
        let mapped = |o: PdoObject| node.tpdo.iter().flatten().any(|&x| x == o);
        Cia402Drive {
            mode: node.mode,
            scaling: Scaling::of(node),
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
            fault_reset: false,
            last_cw: 0,
        }
    }

    /// The device-control command for this cycle.
    fn device_command(&mut self, intent: Intent) -> Command {
        match (intent, self.state) {
            (Intent::QuickStop, _) => Command::QuickStop,
            (Intent::Disabled, _) | (Intent::Enabled, None) => Command::DisableVoltage,
            (Intent::Enabled, Some(DriveState::Fault))
                if self.fault_reset && self.last_cw & cia402::cw::FAULT_RESET == 0 =>
            {
                self.fault_reset = false;
                Command::FaultReset
            }
            (Intent::Enabled, Some(s)) => cia402::step_toward_enabled(s),
        }
    }
}

impl DriveProfile for Cia402Drive {
    fn required_objects(&self) -> (&'static [PdoObject], &'static [PdoObject]) {
        let commands: &'static [PdoObject] = match self.mode {
            OperationMode::Cst => &[PdoObject::Controlword, PdoObject::TargetTorque],
            OperationMode::Csp => &[PdoObject::Controlword, PdoObject::TargetPosition],
        };
        (commands, &[PdoObject::Statusword, PdoObject::PositionActual])
    }

    fn configuration(&self, node: &NodeConfig) -> ProfileSteps {
        let scaling = self.scaling;
        let rated_mnm = (node.rated_torque * 1000.0).round() as u32;
        let max_pm =
            (self.limits.torque_max / scaling.torque_per_permille).round().clamp(1.0, f64::from(i16::MAX)) as u32;
        let mode = u32::from(self.mode.code() as u8);
        let w = |index, sub, value, len| Step::Write { index, sub, value, len };
        ProfileSteps {
            identity: vec![
                Step::Check {
                    index: od::DEVICE_TYPE,
                    sub: 0,
                    mask: 0xFFFF,
                    expect: DEVICE_PROFILE,
                    what: "device profile",
                },
                Step::Check {
                    index: od::MOTOR_RATED_TORQUE,
                    sub: 0,
                    mask: u32::MAX,
                    expect: rated_mnm,
                    what: "motor rated torque (mN·m)",
                },
            ],
            parameters: vec![
                w(od::MODES_OF_OPERATION, 0, mode, 1),
                w(od::MAX_TORQUE, 0, max_pm, 2),
                w(od::SOFTWARE_POSITION_LIMIT, 1, scaling.position_to_counts(self.limits.position_min) as u32, 4),
                w(od::SOFTWARE_POSITION_LIMIT, 2, scaling.position_to_counts(self.limits.position_max) as u32, 4),
                w(od::QUICK_STOP_OPTION, 0, u32::from(node.quick_stop_option as u16), 2),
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

    fn reset(&mut self) {
        self.state = None;
    }

    fn receive_tpdo(&mut self, layout: &PdoLayout, data: &[u8], cycle: u64) -> bool {
        // A statusword that codes no CiA 402 state is a damaged frame: drop the whole PDO
        // rather than act on it (an unknown state would make the master disable the drive).
        let mut statusword = None;
        layout.unpack(data, |o, v| {
            if o == PdoObject::Statusword {
                statusword = Some(v as u16);
            }
        });
        if statusword.is_some_and(|w| DriveState::from_statusword(w).is_none()) {
            return false;
        }
        let mut position = None;
        layout.unpack(data, |o, v| match o {
            PdoObject::Statusword => {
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
        true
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
        values.set(PdoObject::TargetTorque, i64::from(s.torque_to_permille(torque)));
        values.set(PdoObject::TargetPosition, i64::from(s.position_to_counts(position)));
        values
    }

    fn request_fault_reset(&mut self) {
        self.fault_reset = true;
    }
}
