//! One emulated CiA 402 drive: NMT slave, SDO server over its [`Dictionary`], synchronous
//! RPDOs/TPDOs, heartbeat producer and consumer, EMCY producer, and the drive state machine
//! with quick stop, fault and fault reset. Nothing here allocates.
//!
//! It watches its communication as a conforming drive does, so that a master that forgets to
//! configure it is caught here and not on the rig: the consumer heartbeat (0x1016), whose loss
//! is a heartbeat event — EMCY 0x8130, pre-operational (CiA 301's default error behaviour) and
//! the abort connection option 0x6007 (fault, disable voltage or quick stop); and the SYNC,
//! when the master gives the communication cycle period 0x1006, whose loss for 1.5 periods is
//! a SYNC timeout (as CANopenNode does) with the same consequences. Its mechanics advance one
//! interpolation period (0x60C2; 2 ms when the master sets none) per SYNC, and, for an axis of
//! its own, go on with the last command when the SYNCs stop, as a real drive does: a CST drive
//! keeps its last torque. A drive of the virtual rig, whose plant steps in lockstep with the
//! loop in the loop's thread, watches neither (a host stall would look like a lost master).

use super::axis::{Axis, Setpoint};
use super::dictionary::Dictionary;
use super::heartbeat::Heartbeat;
use crate::bus::description::{BusConfig, NodeConfig, SimAxis};
use crate::bus::{CanBus, Frame};
use crate::canopen::cia402::{self, Command, DriveState, OperationMode};
use crate::canopen::cob::Cob;
use crate::canopen::emcy::{code, register, Emcy};
use crate::canopen::nmt::{self, NmtCommand, NmtState};
use crate::canopen::od::PdoObject;
use crate::canopen::pdo::MAX_PDOS;
use crate::canopen::sdo::{SdoRequest, SdoResponse};
use crate::canopen::units::Scaling;

/// An emulated drive around an [`Axis`].
pub struct DriveEmulator<A: Axis> {
    node: u8,
    fd: bool,
    brs: bool,
    od: Dictionary,
    defaults: Dictionary,
    nmt: NmtState,
    state: DriveState,
    axis: A,
    scaling: Scaling,
    brake_gain: f64,
    holding_brake: bool,
    heartbeat: Heartbeat,
    previous_cw: u16,
    rpdo_pending: [Option<Frame>; MAX_PDOS],
    pending_fault: Option<(u16, [u8; 5])>,
    pending_emcy_reset: bool,
    sync_count: u32,
    sent_failed: u64,
    /// When the consumed heartbeat last came (`None`: not yet, or its loss was handled).
    master_seen_us: Option<u64>,
    /// When the last SYNC came (`None`: not yet, or its loss was handled).
    last_sync_us: Option<u64>,
    /// Until when the axis has been advanced.
    motion_us: Option<u64>,
}

impl<A: Axis> DriveEmulator<A> {
    /// A drive at `node` with `axis`, scaled as `node` describes, on `bus` (FD or classic).
    /// From `sim`: an axis with a holding brake is braked whenever the drive is not in
    /// "operation enabled" (a quick stop included); one without decelerates at a quick stop
    /// with `τ = −velocity_gain · q̇` and is left free otherwise.
    pub fn new(node: &NodeConfig, bus: &BusConfig, axis: A, sim: &SimAxis) -> DriveEmulator<A> {
        let rated_mnm = (node.rated_torque * 1000.0).round() as u32;
        let max_bytes = if bus.is_fd() { 64 } else { 8 };
        let od = Dictionary::new(node.node_id, rated_mnm, node.quick_stop_option, max_bytes);
        DriveEmulator {
            node: node.node_id,
            fd: bus.is_fd(),
            brs: bus.brs(),
            defaults: od.clone(),
            od,
            nmt: NmtState::BootUp,
            state: DriveState::NotReadyToSwitchOn,
            axis,
            scaling: Scaling::of(node),
            brake_gain: sim.velocity_gain,
            holding_brake: sim.holding_brake,
            heartbeat: Heartbeat::new(),
            previous_cw: 0,
            rpdo_pending: [None; MAX_PDOS],
            pending_fault: None,
            pending_emcy_reset: false,
            sync_count: 0,
            sent_failed: 0,
            master_seen_us: None,
            last_sync_us: None,
            motion_us: None,
        }
    }

    /// Node id.
    pub fn node(&self) -> u8 {
        self.node
    }
    /// CiA 402 state.
    pub fn state(&self) -> DriveState {
        self.state
    }
    /// NMT state.
    pub fn nmt_state(&self) -> NmtState {
        self.nmt
    }
    /// The object dictionary (for tests and diagnostics).
    pub fn dictionary(&self) -> &Dictionary {
        &self.od
    }
    /// The axis.
    pub fn axis(&self) -> &A {
        &self.axis
    }
    /// The axis, mutably (to disturb it or to exchange values with a plant).
    pub fn axis_mut(&mut self) -> &mut A {
        &mut self.axis
    }
    /// Frames the bus refused to send.
    pub fn send_failures(&self) -> u64 {
        self.sent_failed
    }

    /// Makes the drive fault with emergency error code `code` at its next poll: fault reaction,
    /// EMCY, then Fault until a fault reset.
    pub fn inject_fault(&mut self, code: u16, manufacturer: [u8; 5]) {
        self.pending_fault = Some((code, manufacturer));
    }

    /// Clears the drive's consumer heartbeat entry, as a master that never configured it
    /// leaves it: the drive then does not notice that master's loss.
    pub fn forget_master(&mut self) {
        self.od.consumer_heartbeat = 0;
    }

    fn send<B: CanBus + ?Sized>(&mut self, bus: &mut B, f: &Frame) {
        if bus.send(f).is_err() {
            self.sent_failed += 1;
        }
    }

    fn emcy<B: CanBus + ?Sized>(&mut self, bus: &mut B, code: u16, manufacturer: [u8; 5]) {
        let e = Emcy { code, register: self.od.error_register, manufacturer };
        self.send(bus, &e.frame(self.node));
    }

    /// Time-driven duties: boot-up message, heartbeat, pending faults, the watch of the
    /// master's heartbeat and of the SYNC, the axis between SYNCs that do not come.
    pub fn poll<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) {
        self.watch_communication(bus, now_us);
        self.move_on(now_us);
        let booting = self.heartbeat.booting();
        if let Some(f) = self.heartbeat.poll(self.node, &mut self.nmt, self.od.heartbeat_ms, now_us) {
            if booting {
                self.state = DriveState::SwitchOnDisabled;
            }
            self.send(bus, &f);
        }
        if let Some((c, m)) = self.pending_fault.take() {
            if !matches!(self.state, DriveState::Fault | DriveState::FaultReactionActive) {
                self.state = DriveState::FaultReactionActive;
                self.od.error_code = c;
                self.od.error_register |= register::GENERIC | error_class_bit(c);
                self.emcy(bus, c, m);
            }
        }
        self.od.statusword = self.statusword();
    }

    /// Handles one received frame.
    pub fn handle<B: CanBus + ?Sized>(&mut self, frame: &Frame, bus: &mut B, now_us: u64) {
        if frame.id() == self.od.sync_cob_id & 0x7FF && frame.id() != 0 {
            if self.nmt == NmtState::Operational {
                self.last_sync_us = Some(now_us);
                self.motion_us = Some(now_us);
                self.on_sync(bus);
            }
            return;
        }
        match Cob::classify(frame.id()) {
            Cob::Heartbeat(n) if self.od.consumed_heartbeat().is_some_and(|(m, _)| m == n) => {
                self.master_seen_us = Some(now_us);
            }
            Cob::Nmt => {
                if let Some(c) = nmt::decode_nmt(frame, self.node) {
                    self.on_nmt(c, now_us);
                }
            }
            Cob::SdoRx(n) if n == self.node && self.nmt != NmtState::Stopped && !self.heartbeat.booting() => {
                let response = match SdoRequest::decode(frame) {
                    Ok(SdoRequest::Upload { index, sub }) => match self.od.read(index, sub) {
                        Ok((value, len)) => SdoResponse::Uploaded { index, sub, value, len },
                        Err(code) => SdoResponse::Abort { index, sub, code },
                    },
                    Ok(SdoRequest::Download { index, sub, value, len }) => {
                        match self.od.write(index, sub, value, len) {
                            Ok(()) => SdoResponse::Downloaded { index, sub },
                            Err(code) => SdoResponse::Abort { index, sub, code },
                        }
                    }
                    Err((index, sub, code)) => SdoResponse::Abort { index, sub, code },
                };
                self.send(bus, &response.frame(self.node));
            }
            _ if self.nmt == NmtState::Operational => {
                let id = frame.id();
                if let Some(i) = self.od.rpdo.iter().position(|p| p.active() && p.cob_id & 0x7FF == id) {
                    self.on_rpdo(i, frame, bus);
                }
            }
            _ => {}
        }
    }

    fn on_nmt(&mut self, c: NmtCommand, now_us: u64) {
        match c {
            NmtCommand::Start if self.nmt != NmtState::BootUp => self.nmt = NmtState::Operational,
            NmtCommand::Stop => self.nmt = NmtState::Stopped,
            NmtCommand::PreOperational => self.nmt = NmtState::PreOperational,
            NmtCommand::ResetNode => {
                // The application restarts too: targets and drive state from scratch; the
                // mechanics keep their position.
                self.od = self.defaults.clone();
                self.restart(now_us);
            }
            NmtCommand::ResetCommunication => {
                let defaults = self.defaults.clone();
                self.od.reset_communication(&defaults);
                self.restart(now_us);
            }
            NmtCommand::Start => {}
        }
    }

    fn restart(&mut self, now_us: u64) {
        self.heartbeat.restart(now_us);
        (self.master_seen_us, self.last_sync_us) = (None, None);
        self.nmt = NmtState::BootUp;
        self.state = DriveState::NotReadyToSwitchOn;
        self.rpdo_pending = [None; MAX_PDOS];
        self.previous_cw = 0;
        if self.holding_brake {
            self.axis.apply_brake();
        } else {
            self.axis.apply_torque(0.0);
        }
    }

    fn on_rpdo<B: CanBus + ?Sized>(&mut self, i: usize, frame: &Frame, bus: &mut B) {
        let need = self.od.rpdo[i].layout.len();
        let expected = if frame.is_fd() { crate::bus::frame::fd_padded_len(need).unwrap_or(need) } else { need };
        if frame.len() < need {
            // CiA 301: a PDO shorter than its mapping is not processed; EMCY 0x8210.
            self.emcy(bus, code::PDO_LENGTH, [0; 5]);
            return;
        }
        if frame.len() > expected {
            self.emcy(bus, code::PDO_LENGTH_EXCEEDED, [0; 5]);
        }
        // Synchronous RPDO: its data takes effect at the next SYNC.
        self.rpdo_pending[i] = Some(*frame);
    }

    fn on_sync<B: CanBus + ?Sized>(&mut self, bus: &mut B) {
        self.sync_count = self.sync_count.wrapping_add(1);
        for i in 0..MAX_PDOS {
            if let Some(f) = self.rpdo_pending[i].take() {
                let layout = self.od.rpdo[i].layout;
                let od = &mut self.od;
                layout.unpack(f.data(), |o, v| match o {
                    PdoObject::Controlword => od.controlword = v as u16,
                    PdoObject::TargetTorque => od.target_torque = v as i16,
                    PdoObject::TargetPosition => od.target_position = v as i32,
                    PdoObject::TorqueOffset => od.torque_offset = v as i16,
                    PdoObject::VelocityOffset => od.velocity_offset = v as i32,
                    _ => {}
                });
            }
        }
        self.run_state_machine();
        if core::mem::take(&mut self.pending_emcy_reset) {
            // CiA 301: an EMCY with code 0000 tells the consumers that the error is gone.
            self.emcy(bus, code::NO_ERROR, [0; 5]);
        }
        self.sample_inputs();
        for i in 0..MAX_PDOS {
            let p = self.od.tpdo[i];
            if p.active() && self.sync_count.is_multiple_of(u32::from(p.transmission)) {
                let mut buf = [0u8; 64];
                let n = p.layout.len();
                let od = &self.od;
                p.layout.pack(&mut buf[..n], |o| match o {
                    PdoObject::Statusword => i64::from(od.statusword),
                    PdoObject::PositionActual => i64::from(od.position_actual),
                    PdoObject::VelocityActual => i64::from(od.velocity_actual),
                    PdoObject::TorqueActual => i64::from(od.torque_actual),
                    PdoObject::ModesDisplay => i64::from(od.mode_display),
                    _ => 0,
                });
                let id = (p.cob_id & 0x7FF) as u16;
                let f = if self.fd { Frame::fd(id, &buf[..n], self.brs) } else { Frame::classic(id, &buf[..n]) };
                self.send(bus, &f);
            }
        }
        self.actuate();
    }

    fn run_state_machine(&mut self) {
        let cw = self.od.controlword;
        let command = Command::from_controlword(cw, self.previous_cw);
        self.previous_cw = cw;
        if self.state == DriveState::FaultReactionActive {
            // The fault reaction (power stage off) completes within one cycle.
            self.state = DriveState::Fault;
        } else if let Some(c) = command {
            let next = cia402::transition(self.state, c, self.od.quick_stop_option);
            if self.state == DriveState::Fault && next != DriveState::Fault {
                self.od.error_code = 0;
                self.od.error_register = 0;
                self.pending_emcy_reset = true;
            }
            self.state = next;
        }
        if self.state == DriveState::QuickStopActive && !cia402::quick_stop_holds(self.od.quick_stop_option) {
            // Option codes 1-4: once stopped, continue to "switch on disabled" (transition 12).
            let dt = self.dt();
            if (self.axis.velocity() * dt * self.scaling.counts_per_unit).abs() < 1.0 {
                self.state = DriveState::SwitchOnDisabled;
            }
        }
        self.od.mode_display = if self.state == DriveState::NotReadyToSwitchOn { 0 } else { self.od.mode };
        self.od.statusword = self.statusword();
    }

    fn statusword(&self) -> u16 {
        use crate::canopen::cia402::sw;
        let mut word = self.state.statusword_bits() | sw::REMOTE;
        if self.state.power_on() || matches!(self.state, DriveState::ReadyToSwitchOn | DriveState::SwitchedOn) {
            word |= sw::VOLTAGE_ENABLED;
        }
        if self.od.error_register != 0 && !matches!(self.state, DriveState::Fault | DriveState::FaultReactionActive) {
            word |= sw::WARNING;
        }
        word
    }

    fn sample_inputs(&mut self) {
        let s = self.scaling;
        self.od.position_actual = s.position_to_counts(self.axis.position());
        self.od.velocity_actual = s.velocity_to_counts(self.axis.velocity());
        self.od.torque_actual = s.torque_to_permille(self.axis.torque_actual());
    }

    fn dt(&self) -> f64 {
        self.od.interpolation_period_us() * 1e-6
    }

    /// The heartbeat consumer and the SYNC monitor: each loss is handled once, until the
    /// heartbeat or the SYNC comes again.
    fn watch_communication<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) {
        if !self.axis.moves_without_sync() {
            // A drive of a plant in lockstep with the loop runs in the loop's thread: it
            // cannot see the master stop, only the host stall the loop with it.
            return;
        }
        if let (Some((_, timeout_us)), Some(seen)) = (self.od.consumed_heartbeat(), self.master_seen_us) {
            if now_us.saturating_sub(seen) > timeout_us {
                self.master_seen_us = None;
                self.communication_lost(bus, code::HEARTBEAT);
            }
        }
        let period_us = u64::from(self.od.cycle_period_us);
        if let (true, Some(last)) = (period_us > 0 && self.nmt == NmtState::Operational, self.last_sync_us) {
            if 2 * now_us.saturating_sub(last) > 3 * period_us {
                self.last_sync_us = None;
                self.communication_lost(bus, code::SYNC_TIMEOUT);
            }
        }
    }

    /// A heartbeat event or a SYNC timeout: EMCY, pre-operational, and the drive's reaction
    /// per its abort connection option code.
    fn communication_lost<B: CanBus + ?Sized>(&mut self, bus: &mut B, emcy: u16) {
        self.od.error_register |= register::COMMUNICATION;
        self.emcy(bus, emcy, [0; 5]);
        if self.nmt == NmtState::Operational {
            self.nmt = NmtState::PreOperational;
        }
        let powered =
            matches!(self.state, DriveState::OperationEnabled | DriveState::SwitchedOn | DriveState::ReadyToSwitchOn);
        self.state = match self.od.abort_connection {
            1 if self.state != DriveState::Fault => {
                self.od.error_code = emcy;
                DriveState::FaultReactionActive
            }
            2 if powered => DriveState::SwitchOnDisabled,
            3 if self.state == DriveState::OperationEnabled => DriveState::QuickStopActive,
            3 if powered => DriveState::SwitchOnDisabled,
            _ => self.state,
        };
        self.od.statusword = self.statusword();
        self.apply_command();
    }

    /// The axis of a drive whose SYNCs stopped goes on with its last command, in steps of the
    /// interpolation period (the quick stop's braking re-evaluated at each).
    fn move_on(&mut self, now_us: u64) {
        if !self.axis.moves_without_sync() {
            return;
        }
        let step_us = self.od.interpolation_period_us().max(1.0) as u64;
        let Some(mut t) = self.motion_us else {
            self.motion_us = Some(now_us);
            return;
        };
        // Within a SYNC period and a half of the last, the next SYNC moves it.
        if 2 * now_us.saturating_sub(t) <= 3 * step_us {
            return;
        }
        while t + step_us <= now_us {
            self.apply_command();
            self.axis.advance(step_us as f64 * 1e-6);
            t += step_us;
        }
        self.motion_us = Some(t);
    }

    fn actuate(&mut self) {
        self.apply_command();
        let dt = self.dt();
        self.axis.advance(dt);
    }

    /// The command the drive's state gives the axis until the next one.
    fn apply_command(&mut self) {
        let s = self.scaling;
        let limit = s.permille_to_torque(self.od.max_torque.min(i16::MAX as u16) as i16);
        match self.state {
            DriveState::OperationEnabled => match OperationMode::from_code(self.od.mode) {
                Some(OperationMode::Cst) => {
                    self.axis.apply_torque(s.permille_to_torque(self.od.target_torque).clamp(-limit, limit));
                }
                Some(OperationMode::Csp) => {
                    let [lo, hi] = self.od.position_limit;
                    let target = self.od.target_position.clamp(lo, hi);
                    let setpoint = Setpoint {
                        position: s.counts_to_position(target),
                        velocity: s.counts_to_velocity(self.od.velocity_offset),
                        torque: s.permille_to_torque(self.od.torque_offset),
                    };
                    self.axis.apply_position_target(setpoint, limit);
                }
                None => self.axis.apply_torque(0.0),
            },
            _ if self.holding_brake => self.axis.apply_brake(),
            DriveState::QuickStopActive => {
                let brake = (-self.brake_gain * self.axis.velocity()).clamp(-limit, limit);
                self.axis.apply_torque(brake);
            }
            _ => self.axis.apply_torque(0.0),
        }
    }
}

/// The error register bit for an emergency error code's class.
fn error_class_bit(code: u16) -> u8 {
    match code >> 12 {
        0x2 => register::CURRENT,
        0x3 => register::VOLTAGE,
        0x4 => register::TEMPERATURE,
        0x8 => register::COMMUNICATION,
        _ => register::MANUFACTURER,
    }
}
