//! The cyclic exchange: every received frame goes to the job it belongs to (TPDOs to the
//! node's profile, SDO responses to its boot, heartbeats and EMCYs to its monitor);
//! [`CanopenMaster::read`] turns what came into SI feedback, [`CanopenMaster::write`] sends
//! each drive its RPDOs (what the profile makes of the command and the intent), then the SYNC.
//! Allocation-free and non-blocking throughout.

use super::CanopenMaster;
use crate::bus::description::{Arm, MAX_AXES};
use crate::bus::frame::fd_padded_len;
use crate::bus::{BusError, CanBus, Frame};
use crate::canopen::cia402::DriveState;
use crate::canopen::cob::{self, Cob};
use crate::canopen::emcy::Emcy;
use crate::canopen::nmt::{self, NmtState};
use crate::canopen::profile::ft_sensor::WrenchReading;
use crate::canopen::profile::Intent;

/// One axis's command for a cycle, in joint SI units.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct AxisCommand {
    /// Torque (N·m) or force (N): the target in CST.
    pub torque: f64,
    /// Position (rad or m): the target in CSP.
    pub position: f64,
}

/// The commands of one bus for one cycle, indexed like the bus's nodes
/// (see [`CanopenMaster::axis_index`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Commands {
    /// Per axis.
    pub axes: [AxisCommand; MAX_AXES],
}

impl Default for Commands {
    fn default() -> Commands {
        Commands { axes: [AxisCommand::default(); MAX_AXES] }
    }
}

/// One axis's feedback, in joint SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AxisFeedback {
    /// Node id.
    pub node_id: u8,
    /// Arm.
    pub arm: Arm,
    /// Joint, 1..=6.
    pub joint: u8,
    /// Position (rad or m) from 0x6064.
    pub position: f64,
    /// Velocity from 0x606C when mapped, else the difference of the last two positions.
    pub velocity: f64,
    /// Torque (force) actual from 0x6077 when mapped, else 0.
    pub torque: f64,
    /// Last statusword.
    pub statusword: u16,
    /// CiA 402 state decoded from it.
    pub state: Option<DriveState>,
    /// A TPDO arrived since the previous `read`.
    pub fresh: bool,
    /// An EMCY arrived since the previous `read` (the last one if several).
    pub emcy: Option<Emcy>,
}

/// The wrist sensor's feedback, in SI.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct WrenchFeedback {
    /// Node id.
    pub node_id: u8,
    /// The reading as of its last TPDOs (`None` before its scale is known).
    pub reading: Option<WrenchReading>,
    /// A complete reading (both TPDOs of one SYNC) arrived since the previous `read`.
    pub fresh: bool,
}

/// Feedback of one bus for one cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feedback {
    axes: [AxisFeedback; MAX_AXES],
    len: usize,
    /// The wrist sensor, when it is on this bus.
    pub wrench: Option<WrenchFeedback>,
}

impl Default for Feedback {
    fn default() -> Feedback {
        let blank = AxisFeedback {
            node_id: 0,
            arm: Arm::Master,
            joint: 0,
            position: 0.0,
            velocity: 0.0,
            torque: 0.0,
            statusword: 0,
            state: None,
            fresh: false,
            emcy: None,
        };
        Feedback { axes: [blank; MAX_AXES], len: 0, wrench: None }
    }
}

impl Feedback {
    /// The axes, in the bus's node order.
    pub fn axes(&self) -> &[AxisFeedback] {
        &self.axes[..self.len]
    }
    /// The axis driving `joint` of `arm`, if on this bus.
    pub fn joint(&self, arm: Arm, joint: u8) -> Option<&AxisFeedback> {
        self.axes().iter().find(|a| a.arm == arm && a.joint == joint)
    }
}

/// One node's cyclic state: what is asked of it, when its PDOs came.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NodePdos {
    /// What the master asks of the drive.
    pub intent: Intent,
    /// The SYNC count when its last good TPDO came.
    pub last_tpdo_cycle: Option<u64>,
    /// A good TPDO came since the last `read`.
    fresh: bool,
}

impl Default for NodePdos {
    fn default() -> NodePdos {
        NodePdos { intent: Intent::Enabled, last_tpdo_cycle: None, fresh: false }
    }
}

impl NodePdos {
    /// A new boot: the drives are to be enabled, no TPDO of this boot yet.
    pub fn restart(&mut self) {
        self.last_tpdo_cycle = None;
        self.intent = Intent::Enabled;
    }
}

impl CanopenMaster {
    /// Takes every received frame to the job it belongs to, then the bus's status.
    pub(super) fn drain<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) {
        loop {
            match bus.recv() {
                Ok(Some(f)) => self.dispatch(&f, now_us),
                Ok(None) => break,
                // A receive error (e.g. the controller went bus-off) is reported by status().
                Err(_) => break,
            }
        }
        self.counters.bus_status = bus.status();
    }

    fn dispatch(&mut self, f: &Frame, now_us: u64) {
        let (fd, running, cycle) = (self.fd, self.sequencer.is_running(), self.cycle);
        let known = match Cob::classify(f.id()) {
            Cob::Heartbeat(id) => self.node_of(id).map(|n| {
                let state = nmt::decode_heartbeat(f);
                if state == Some(NmtState::BootUp) {
                    n.boot.on_boot_up();
                }
                n.monitor.on_heartbeat(state, now_us, running);
            }),
            Cob::Emcy(id) => self.node_of(id).map(|n| {
                if let Some(e) = Emcy::decode(f) {
                    n.monitor.on_emcy(e);
                }
            }),
            Cob::SdoTx(id) => self.node_of(id).map(|n| n.boot.on_sdo(f)),
            Cob::Tpdo(k, id) => self.node_of(id).and_then(|n| {
                let layout = *n.setup.tpdo(k)?;
                let expected = if fd { fd_padded_len(layout.len()).unwrap_or(usize::MAX) } else { layout.len() };
                if f.len() == expected && n.profile.receive_tpdo(&layout, f.data(), cycle) {
                    n.pdos.last_tpdo_cycle = Some(cycle);
                    n.pdos.fresh = true;
                } else {
                    n.monitor.on_malformed();
                }
                Some(())
            }),
            _ => None,
        };
        if known.is_none() {
            self.counters.unknown_frames += 1;
        }
    }

    /// Drains the received frames and fills `feedback` (TPDO values in SI, states, EMCYs).
    /// Call once per cycle before [`CanopenMaster::write`]. Non-blocking, allocation-free.
    pub fn read<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64, feedback: &mut Feedback) {
        self.drain(bus, now_us);
        self.produce_heartbeat(bus, now_us);
        feedback.len = self.axes;
        let cycle_s = self.cycle_us as f64 * 1e-6;
        let (drives, sensor) = self.nodes.split_at_mut(self.axes);
        feedback.wrench = sensor.first_mut().map(|n| {
            let reading = n.profile.wrench();
            let fresh = core::mem::take(&mut n.pdos.fresh) && reading.is_some_and(|r| r.complete);
            WrenchFeedback { node_id: n.setup.id, reading, fresh }
        });
        for (n, out) in drives.iter_mut().zip(feedback.axes.iter_mut()) {
            let d = n.profile.feedback(cycle_s);
            *out = AxisFeedback {
                node_id: n.setup.id,
                arm: n.setup.arm,
                joint: n.setup.joint,
                position: d.position,
                velocity: d.velocity,
                torque: d.torque,
                statusword: d.statusword,
                state: d.state,
                fresh: core::mem::take(&mut n.pdos.fresh),
                emcy: n.monitor.take_new_emcy(),
            };
        }
    }

    /// Sends every drive its RPDOs (controlword from the intent and the drive's state, targets
    /// clipped to the description's limits), then the SYNC. Non-blocking, allocation-free; a
    /// refused frame is counted and the rest still go out; the first error is returned.
    pub fn write<B: CanBus + ?Sized>(&mut self, bus: &mut B, commands: &Commands) -> Result<(), BusError> {
        let mut first_error = None;
        let (fd, brs) = (self.fd, self.brs);
        for (n, command) in self.nodes.iter_mut().zip(&commands.axes) {
            let values = n.profile.command(n.pdos.intent, command, &mut self.counters.commands);
            for (k, layout) in n.setup.rpdos().iter().enumerate() {
                let mut buf = [0u8; 64];
                let payload = &mut buf[..layout.len()];
                layout.pack(payload, |o| values.get(o));
                let id = cob::rpdo(k, n.setup.id);
                let f = if fd { Frame::fd(id, payload, brs) } else { Frame::classic(id, payload) };
                if let Err(e) = self.counters.send(bus, &f) {
                    first_error.get_or_insert(e);
                }
            }
        }
        if let Err(e) = self.counters.send(bus, &nmt::sync_frame(cob::SYNC)) {
            first_error.get_or_insert(e);
        }
        self.cycle += 1;
        first_error.map_or(Ok(()), Err)
    }

    /// Sets the intent of every drive: quick stop.
    pub fn quick_stop(&mut self) {
        self.set_intent(Intent::QuickStop);
    }

    /// Sets the intent of every drive: disable voltage (power stage off).
    pub fn disable(&mut self) {
        self.set_intent(Intent::Disabled);
    }

    /// Sets the intent of every drive: (re-)enable operation, stepping through the CiA 402
    /// sequence over the next cycles. A faulted drive stays faulted until [`Self::fault_reset`];
    /// a drive that left "operation enabled" on its own since the last call is brought back
    /// only by this call, never by the master alone.
    pub fn enable(&mut self) {
        self.set_intent(Intent::Enabled);
        for n in &mut self.nodes {
            n.profile.rearm();
        }
    }

    fn set_intent(&mut self, intent: Intent) {
        for n in &mut self.nodes {
            n.pdos.intent = intent;
        }
    }

    /// Requests a fault reset of `node`: bit 7 of its controlword rises on the next cycle it
    /// reports Fault and stays high for a few milliseconds or until the drive leaves Fault; a
    /// request the drive does not take within half a second is dropped. `false` when the node
    /// is not on this bus.
    pub fn fault_reset(&mut self, node: u8) -> bool {
        match self.node_of(node) {
            Some(n) => {
                n.profile.request_fault_reset();
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{desc, Rig, Wire};
    use super::*;
    use crate::bus::description::NodeConfig;
    use crate::canopen::od::PdoObject;
    use crate::canopen::pdo::PdoLayout;

    /// Encoder counts per joint unit of a revolute node, from the description's numbers.
    fn counts_per_rad(n: &NodeConfig) -> f64 {
        n.gear_ratio * f64::from(n.counts_per_rev) / std::f64::consts::TAU
    }

    /// TPDO1 of `n` with statusword `sw` and position `counts` (other objects 0).
    fn tpdo1(n: &NodeConfig, sw: u16, counts: i32) -> Frame {
        let layout = PdoLayout::from_objects(&n.tpdo[0], 8).unwrap();
        let mut buf = [0u8; 8];
        layout.pack(&mut buf[..layout.len()], |o| match o {
            PdoObject::Statusword => i64::from(sw),
            PdoObject::PositionActual => i64::from(counts),
            _ => 0,
        });
        Frame::classic(cob::tpdo(0, n.node_id), &buf[..layout.len()])
    }

    /// The rig booted, then left without its drives (the test sends their frames).
    fn quiet_rig() -> (Rig, NodeConfig) {
        let mut r = Rig::booted();
        let mut fb = Feedback::default();
        r.cycle(&mut fb);
        r.master.read(&mut r.ep, r.now_us, &mut fb);
        let n = desc().buses[0].nodes[0].clone();
        assert!(n.tpdo[0].contains(&PdoObject::PositionActual) && n.tpdo[0].contains(&PdoObject::Statusword));
        (r, n)
    }

    #[test]
    fn a_tpdo_of_the_wrong_length_is_counted_and_ignored() {
        let (mut r, n) = quiet_rig();
        let mut fb = Feedback::default();
        let good = tpdo1(&n, 0x0237, 5000);
        r.test_ep.send(&good).unwrap();
        r.master.read(&mut r.ep, r.now_us, &mut fb);
        let a = fb.axes()[0];
        assert!(a.fresh);
        assert!((a.position - 5000.0 / counts_per_rad(&n)).abs() < 1e-12, "{}", a.position);
        assert_eq!(a.state, Some(DriveState::OperationEnabled));
        // One byte short, then one byte long: neither is taken.
        let short = Frame::classic(good.id() as u16, &good.data()[..good.len() - 1]);
        let mut long_data = tpdo1(&n, 0x0237, 9000).data().to_vec();
        long_data.push(0);
        for f in [short, Frame::classic(good.id() as u16, &long_data)] {
            r.test_ep.send(&f).unwrap();
            r.master.read(&mut r.ep, r.now_us, &mut fb);
            assert!(!fb.axes()[0].fresh);
            assert_eq!(fb.axes()[0].position, a.position);
        }
        assert_eq!(r.master.health(r.now_us).nodes[0].unwrap().malformed_pdos, 2);
    }

    #[test]
    fn a_statusword_that_codes_no_state_is_not_acted_on_but_the_position_beside_it_is_kept() {
        let (mut r, n) = quiet_rig();
        let mut fb = Feedback::default();
        let before = r.master.health(r.now_us).nodes[0].unwrap();
        // 0x0009: fault bit with "ready to switch on": no state of CiA 402.
        r.test_ep.send(&tpdo1(&n, 0x0009, 777_777)).unwrap();
        r.master.read(&mut r.ep, r.now_us, &mut fb);
        assert!(!fb.axes()[0].fresh, "a damaged frame is no fresh feedback");
        assert!((fb.axes()[0].position * counts_per_rad(&n) - 777_777.0).abs() < 1e-6, "the position is the drive's");
        assert_eq!(fb.axes()[0].state, Some(DriveState::OperationEnabled), "the last state stands");
        assert_eq!(r.master.health(r.now_us).nodes[0].unwrap().malformed_pdos, before.malformed_pdos + 1);
    }

    #[test]
    fn frames_no_node_or_pdo_of_the_bus_accounts_for_are_unknown() {
        let (mut r, n) = quiet_rig();
        let mut fb = Feedback::default();
        let before = r.master.health(r.now_us).unknown_frames;
        r.test_ep.send(&Frame::classic(cob::tpdo(3, n.node_id), &[0; 2])).unwrap(); // no TPDO4
        r.test_ep.send(&Frame::classic(cob::tpdo(0, 99), &[0; 6])).unwrap(); // no node 99
        r.test_ep.send(&Frame::classic(0x7FF, &[])).unwrap();
        r.master.read(&mut r.ep, r.now_us, &mut fb);
        assert_eq!(r.master.health(r.now_us).unknown_frames, before + 3);
        assert_eq!(r.master.health(r.now_us).nodes[0].unwrap().malformed_pdos, 0);
    }

    #[test]
    fn write_sends_every_rpdo_then_the_sync_and_a_refused_frame_does_not_stop_the_rest() {
        let d = desc();
        let mut m = CanopenMaster::new(&d, 0).unwrap();
        let mut wire = Wire::default();
        m.write(&mut wire, &Commands::default()).unwrap();
        let mut ids: Vec<u32> = Vec::new();
        for n in &d.buses[0].nodes {
            ids.extend((0..n.rpdo.len()).map(|k| 0x200 + 0x100 * k as u32 + u32::from(n.node_id)));
        }
        ids.push(0x080);
        assert_eq!(wire.sent.iter().map(Frame::id).collect::<Vec<_>>(), ids);
        assert!(wire.sent.last().unwrap().is_empty(), "SYNC without counter");
        // The drives' state is unknown: every controlword is "disable voltage".
        assert!(wire.sent[..ids.len() - 1].iter().all(|f| f.data()[0..2] == [0, 0]));
        assert_eq!(m.cycles(), 1);
        wire.sent.clear();
        wire.refuse = 1;
        assert_eq!(m.write(&mut wire, &Commands::default()), Err(BusError::TxFull));
        assert_eq!(wire.sent.len(), ids.len() - 1, "all but the refused one");
        assert_eq!(wire.sent.last().unwrap().id(), 0x080);
        assert_eq!(m.health(0).send_failures, 1);
    }

    #[test]
    fn the_intents_reach_the_drives() {
        let mut r = Rig::booted();
        let mut fb = Feedback::default();
        let states = |r: &mut Rig, fb: &mut Feedback| {
            for _ in 0..20 {
                r.cycle(fb);
            }
            r.master.read(&mut r.ep, r.now_us, fb);
            fb.axes().iter().map(|a| a.state).collect::<Vec<_>>()
        };
        assert_eq!(states(&mut r, &mut fb), [Some(DriveState::OperationEnabled); 3]);
        r.master.quick_stop();
        // The shipped option code holds in "quick stop active" (5-8).
        assert_eq!(states(&mut r, &mut fb), [Some(DriveState::QuickStopActive); 3]);
        r.master.disable();
        assert_eq!(states(&mut r, &mut fb), [Some(DriveState::SwitchOnDisabled); 3]);
        r.master.enable();
        assert_eq!(states(&mut r, &mut fb), [Some(DriveState::OperationEnabled); 3]);
        assert!(!r.master.fault_reset(99), "no node 99 on this bus");
    }
}
