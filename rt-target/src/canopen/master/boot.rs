//! The boot sequencer: NMT reset → every node's boot-up → the SDO configuration of every node
//! (their scripts run side by side, one transfer per node at a time) → NMT start → the drives
//! stepped to "operation enabled" by the cyclic write. One step per call of
//! [`CanopenMaster::poll_boot`], so the boot runs inside the loop without blocking it; each
//! phase is bounded by its timeout of the description.

use super::{CanopenMaster, Commands};
use crate::bus::CanBus;
use crate::canopen::cia402::DriveState;
use crate::canopen::configure::Step;
use crate::canopen::health::{BootError, NodeSet};
use crate::canopen::nmt::{self, NmtCommand};
use crate::canopen::sdo::{SdoClient, SdoError, SdoRequest, SdoResponse};

/// Where the boot sequence is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum BootProgress {
    /// NMT reset sent, waiting for boot-up messages.
    Resetting,
    /// SDO configuration: steps done of total.
    Configuring {
        /// Steps completed, all nodes.
        done: usize,
        /// Steps in all.
        total: usize,
    },
    /// NMT started, stepping the drives to "operation enabled".
    Enabling,
    /// Every drive is in "operation enabled": run the cyclic exchange.
    Ready,
}

#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
enum Phase {
    #[default]
    Idle,
    WaitBootUp,
    Configure,
    Enable,
    Running,
}

/// The bus's boot phase and since when.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Sequencer {
    phase: Phase,
    phase_since_us: u64,
    running_since_us: u64,
}

impl Sequencer {
    /// True once every drive reached "operation enabled".
    pub fn is_running(&self) -> bool {
        self.phase == Phase::Running
    }

    /// When the boot last ended (µs).
    pub fn running_since_us(&self) -> u64 {
        self.running_since_us
    }

    fn enter(&mut self, phase: Phase, now_us: u64) {
        self.phase = phase;
        self.phase_since_us = now_us;
    }
}

/// One node's boot progress.
pub(crate) struct NodeBoot {
    /// Steps of the script done.
    step: usize,
    sdo: SdoClient,
    /// The outcome of the transfer of `step`, once its response came.
    outcome: Option<Result<SdoResponse, SdoError>>,
    /// The boot-up message came.
    booted: bool,
    /// Optional objects the node does not have ([`Step::Try`] answered "no such object").
    skipped: u8,
}

impl NodeBoot {
    /// Not booted, with an SDO client for `node`.
    pub fn new(node: u8, sdo_timeout_us: u64) -> NodeBoot {
        NodeBoot { step: 0, sdo: SdoClient::new(node, sdo_timeout_us), outcome: None, booted: false, skipped: 0 }
    }

    /// A new boot. A transfer left pending by a boot that failed is forgotten: the node is
    /// reset and will not answer it, and its age would fail the new boot at its first step.
    pub fn restart(&mut self) {
        self.step = 0;
        self.outcome = None;
        self.booted = false;
        self.skipped = 0;
        self.sdo.cancel();
    }

    /// The node sent its boot-up message.
    pub fn on_boot_up(&mut self) {
        self.booted = true;
    }

    /// Optional objects of the configuration the node does not have.
    pub fn skipped(&self) -> u8 {
        self.skipped
    }

    /// An SDO response from the node.
    pub fn on_sdo(&mut self, f: &crate::bus::Frame) {
        if let Some(outcome) = self.sdo.on_frame(f) {
            self.outcome = Some(outcome);
        }
    }
}

fn object(step: Step) -> (u16, u8) {
    match step {
        Step::Write { index, sub, .. }
        | Step::Try { index, sub, .. }
        | Step::Check { index, sub, .. }
        | Step::Read { index, sub, .. } => (index, sub),
    }
}

impl CanopenMaster {
    /// Advances the boot sequence by one cycle; call it once per cycle until it returns
    /// [`BootProgress::Ready`] (or an error). Non-blocking; the timeouts of the description
    /// bound it. Calling it again after `Ready` or an error starts a new boot.
    pub fn poll_boot<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) -> Result<BootProgress, BootError> {
        if matches!(self.sequencer.phase, Phase::Idle | Phase::Running) {
            // Frames from before the reset (an earlier boot-up) must not count.
            while let Ok(Some(_)) = bus.recv() {}
            for n in &mut self.nodes {
                n.restart();
            }
            for n in &self.nodes {
                let f = nmt::nmt_frame(NmtCommand::ResetNode, n.setup.id);
                self.counters.send(bus, &f).map_err(BootError::Bus)?;
            }
            self.sequencer.enter(Phase::WaitBootUp, now_us);
            return Ok(BootProgress::Resetting);
        }
        self.drain(bus, now_us);
        self.produce_heartbeat(bus, now_us);
        let elapsed = now_us.saturating_sub(self.sequencer.phase_since_us);
        match self.sequencer.phase {
            Phase::WaitBootUp => {
                let mut missing = NodeSet::EMPTY;
                for n in self.nodes.iter().filter(|n| !n.boot.booted) {
                    missing.insert(n.setup.id);
                }
                if missing.is_empty() {
                    self.sequencer.enter(Phase::Configure, now_us);
                    return self.configure(bus, now_us);
                }
                if elapsed > u64::from(self.timeouts.boot_ms) * 1000 {
                    self.sequencer.phase = Phase::Idle;
                    return Err(BootError::NoBootUp(missing));
                }
                Ok(BootProgress::Resetting)
            }
            Phase::Configure => self.configure(bus, now_us),
            Phase::Enable => {
                self.write(bus, &Commands::default()).map_err(BootError::Bus)?;
                let mut not_enabled = NodeSet::EMPTY;
                for n in self.nodes.iter().filter(|n| n.profile.state() != Some(DriveState::OperationEnabled)) {
                    not_enabled.insert(n.setup.id);
                }
                if not_enabled.is_empty() {
                    self.sequencer.enter(Phase::Running, now_us);
                    self.sequencer.running_since_us = now_us;
                    return Ok(BootProgress::Ready);
                }
                if elapsed > u64::from(self.timeouts.enable_ms) * 1000 {
                    self.sequencer.phase = Phase::Idle;
                    return Err(BootError::NotEnabled(not_enabled));
                }
                Ok(BootProgress::Enabling)
            }
            Phase::Idle | Phase::Running => unreachable!("handled above"),
        }
    }

    /// Runs the whole boot, calling `next_cycle` before every step; it waits for the next cycle
    /// (or, in a single-threaded simulation, runs the emulated drives and advances the clock)
    /// and returns the time in µs. For start-up, not for the cyclic path.
    pub fn boot<B: CanBus + ?Sized>(
        &mut self,
        bus: &mut B,
        mut next_cycle: impl FnMut() -> u64,
    ) -> Result<(), BootError> {
        self.sequencer.phase = Phase::Idle;
        loop {
            let now = next_cycle();
            if self.poll_boot(bus, now)? == BootProgress::Ready {
                return Ok(());
            }
        }
    }

    /// One step of every node's script, then, with all done, NMT start.
    fn configure<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) -> Result<BootProgress, BootError> {
        if let Err(e) = self.configure_step(bus, now_us) {
            // A failed transfer ends the boot: the next poll starts a new one.
            self.sequencer.phase = Phase::Idle;
            return Err(e);
        }
        let done: usize = self.nodes.iter().map(|n| n.boot.step).sum();
        let total: usize = self.nodes.iter().map(|n| n.setup.script.len()).sum();
        if done == total {
            for n in &mut self.nodes {
                self.counters.send(bus, &nmt::nmt_frame(NmtCommand::Start, n.setup.id)).map_err(BootError::Bus)?;
                n.monitor.on_started();
            }
            self.sequencer.enter(Phase::Enable, now_us);
            return Ok(BootProgress::Enabling);
        }
        Ok(BootProgress::Configuring { done, total })
    }

    /// Per node: takes the outcome of its transfer, fails it on its timeout, starts its next.
    fn configure_step<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) -> Result<(), BootError> {
        for n in &mut self.nodes {
            let (id, script, b, profile) = (n.setup.id, &n.setup.script, &mut n.boot, &mut n.profile);
            if let Some(outcome) = b.outcome.take() {
                let step = script[b.step];
                let (index, sub) = object(step);
                let outcome = match (step, outcome) {
                    // An optional object the node does not have: skipped, counted.
                    (Step::Try { .. }, Err(SdoError::Abort(code))) if code.is_missing_object() => {
                        b.skipped += 1;
                        Ok(SdoResponse::Downloaded { index, sub })
                    }
                    (_, outcome) => outcome,
                };
                let response = outcome.map_err(|error| BootError::Sdo { node: id, index, sub, error })?;
                match (step, response) {
                    (Step::Check { mask, expect, what, .. }, SdoResponse::Uploaded { value, .. })
                        if value & mask != expect =>
                    {
                        return Err(BootError::Mismatch {
                            node: id,
                            index,
                            what,
                            expected: expect,
                            found: value & mask,
                        });
                    }
                    (Step::Read { what, .. }, SdoResponse::Uploaded { value, .. })
                        if !profile.on_upload(index, sub, value) =>
                    {
                        return Err(BootError::Unusable { node: id, index, sub, what, found: value });
                    }
                    _ => {}
                }
                b.step += 1;
            }
            if let Some(error) = b.sdo.poll_timeout(bus, now_us) {
                let (index, sub) = object(script[b.step]);
                return Err(BootError::Sdo { node: id, index, sub, error });
            }
            if !b.sdo.busy() && b.step < script.len() {
                let request = match script[b.step] {
                    Step::Write { index, sub, value, len } | Step::Try { index, sub, value, len } => {
                        SdoRequest::Download { index, sub, value, len }
                    }
                    Step::Check { index, sub, .. } | Step::Read { index, sub, .. } => SdoRequest::Upload { index, sub },
                };
                if let Err(SdoError::Bus(e)) = b.sdo.start(bus, request, now_us) {
                    self.counters.send_failures += 1;
                    return Err(BootError::Bus(e));
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{desc, Rig, Wire};
    use super::*;
    use crate::bus::Frame;
    use crate::canopen::nmt::NmtState;
    use crate::canopen::sdo::AbortCode;

    /// The master of bus 0 of the shipped description on a wire the test plays, reset and with
    /// every node booted up.
    fn booted_up(wire: &mut Wire) -> (CanopenMaster, u64) {
        let mut m = CanopenMaster::new(&desc(), 0).unwrap();
        assert_eq!(m.poll_boot(wire, 0), Ok(BootProgress::Resetting));
        let resets: Vec<_> = wire.sent.drain(..).map(|f| (f.id(), f.data().to_vec())).collect();
        assert_eq!(resets, [(0, vec![0x81, 1]), (0, vec![0x81, 2]), (0, vec![0x81, 3])], "NMT reset node, each");
        for id in 1..=3 {
            wire.inbox.push_back(nmt::heartbeat_frame(id, NmtState::BootUp));
        }
        (m, 1000)
    }

    #[test]
    fn a_node_that_never_answers_an_sdo_times_out_with_its_first_step() {
        let mut wire = Wire::default();
        let (mut m, t0) = booted_up(&mut wire);
        let timeout_us = u64::from(desc().timeouts.sdo_ms) * 1000;
        let first = m.poll_boot(&mut wire, t0).unwrap();
        assert!(matches!(first, BootProgress::Configuring { done: 0, .. }), "{first:?}");
        // Each node was asked for its first object, the device type.
        let asked: Vec<_> = wire.sent.drain(..).map(|f| (f.id(), f.data()[0..4].to_vec())).collect();
        assert_eq!(asked, [0x601, 0x602, 0x603].map(|id| (id, vec![0x40, 0x00, 0x10, 0x00])));
        assert!(m.poll_boot(&mut wire, t0 + timeout_us - 1).is_ok(), "not before the timeout");
        let e = m.poll_boot(&mut wire, t0 + timeout_us).unwrap_err();
        assert_eq!(e, BootError::Sdo { node: 1, index: 0x1000, sub: 0, error: SdoError::Timeout });
        // The server is told (abort "SDO protocol timed out"), and the next poll starts anew.
        let abort = Frame::classic(0x601, &[0x80, 0x00, 0x10, 0x00, 0x00, 0x00, 0x04, 0x05]);
        assert_eq!(wire.sent, [abort]);
        assert_eq!(AbortCode(0x0504_0000), AbortCode::TIMEOUT);
        assert_eq!(m.poll_boot(&mut wire, t0 + timeout_us + 1000), Ok(BootProgress::Resetting));
    }

    #[test]
    fn nodes_without_a_boot_up_are_named_after_the_boot_timeout() {
        let mut wire = Wire::default();
        let mut m = CanopenMaster::new(&desc(), 0).unwrap();
        m.poll_boot(&mut wire, 0).unwrap();
        wire.inbox.push_back(nmt::heartbeat_frame(1, NmtState::BootUp));
        wire.inbox.push_back(nmt::heartbeat_frame(3, NmtState::BootUp));
        let boot_us = u64::from(desc().timeouts.boot_ms) * 1000;
        assert_eq!(m.poll_boot(&mut wire, boot_us), Ok(BootProgress::Resetting));
        let mut two = NodeSet::EMPTY;
        two.insert(2);
        assert_eq!(m.poll_boot(&mut wire, boot_us + 1), Err(BootError::NoBootUp(two)));
    }

    #[test]
    fn a_wrong_device_type_is_a_mismatch_naming_what_was_found() {
        let mut wire = Wire::default();
        let (mut m, t0) = booted_up(&mut wire);
        m.poll_boot(&mut wire, t0).unwrap();
        // Node 2 says it is a CiA 401 (I/O) device; the others answer 402.
        for (id, profile) in [(1u16, 402u16), (2, 401), (3, 402)] {
            let p = profile.to_le_bytes();
            wire.inbox.push_back(Frame::classic(0x580 + id, &[0x43, 0x00, 0x10, 0x00, p[0], p[1], 0x02, 0x00]));
        }
        let e = m.poll_boot(&mut wire, t0 + 1000).unwrap_err();
        assert_eq!(
            e,
            BootError::Mismatch { node: 2, index: 0x1000, what: "device profile", expected: 402, found: 401 }
        );
    }

    #[test]
    fn the_emulated_drives_boot_to_operation_enabled_through_every_phase() {
        let mut r = Rig::new();
        let (mut seen, mut last_done) = (Vec::new(), 0);
        loop {
            let p = r.poll_boot().expect("boot");
            let phase = match p {
                BootProgress::Configuring { .. } => "configuring",
                BootProgress::Resetting => "resetting",
                BootProgress::Enabling => "enabling",
                BootProgress::Ready => "ready",
            };
            if seen.last() != Some(&phase) {
                seen.push(phase);
            }
            if let BootProgress::Configuring { done, total } = p {
                assert!(last_done <= done && done < total, "{last_done} then {done} of {total}");
                last_done = done;
            }
            if p == BootProgress::Ready {
                break;
            }
        }
        assert_eq!(seen, ["resetting", "configuring", "enabling", "ready"]);
        assert!(r.master.is_running());
    }

    /// A boot that failed at one node leaves the other nodes' transfers pending; the next boot
    /// starts every node's script afresh (the reset drives will never answer the old requests,
    /// and their age would fail the new boot with a timeout).
    #[test]
    fn a_boot_after_a_failed_transfer_starts_every_node_afresh() {
        let mut wire = Wire::default();
        let (mut m, t0) = booted_up(&mut wire);
        m.poll_boot(&mut wire, t0).unwrap();
        wire.sent.clear();
        // Node 1 answers its device type, node 2 aborts, node 3 has not answered yet.
        wire.inbox.push_back(Frame::classic(0x581, &[0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00]));
        wire.inbox.push_back(SdoResponse::Abort { index: 0x1000, sub: 0, code: AbortCode::NO_OBJECT }.frame(2));
        let e = m.poll_boot(&mut wire, t0 + 1000).unwrap_err();
        assert_eq!(e, BootError::Sdo { node: 2, index: 0x1000, sub: 0, error: SdoError::Abort(AbortCode::NO_OBJECT) });
        // The next boot, after more than an SDO timeout.
        let t1 = t0 + 1000 + u64::from(desc().timeouts.sdo_ms) * 1000;
        wire.sent.clear();
        assert_eq!(m.poll_boot(&mut wire, t1), Ok(BootProgress::Resetting));
        for id in 1..=3 {
            wire.inbox.push_back(nmt::heartbeat_frame(id, NmtState::BootUp));
        }
        wire.sent.clear();
        let p = m.poll_boot(&mut wire, t1 + 1000);
        assert!(matches!(p, Ok(BootProgress::Configuring { done: 0, .. })), "{p:?}");
        let asked: Vec<_> = wire.sent.iter().map(|f| (f.id(), f.data()[0..4].to_vec())).collect();
        assert_eq!(asked, [0x601, 0x602, 0x603].map(|id| (id, vec![0x40, 0x00, 0x10, 0x00])), "device type, each");
    }

    /// The master's heartbeat goes out from the first step after the reset, every period of
    /// the description, while the drives are configured and enabled.
    #[test]
    fn the_master_heartbeat_runs_through_the_boot() {
        let mut wire = Wire::default();
        let (mut m, t0) = booted_up(&mut wire);
        let period_us = desc().master.heartbeat_us();
        for k in 0..100 {
            let _ = m.poll_boot(&mut wire, t0 + 1000 * k);
        }
        let expected = 100u64.div_ceil(period_us / 1000) as usize;
        assert_eq!(wire.heartbeats.len(), expected, "one per {period_us} µs over 100 ms");
        let hb = nmt::heartbeat_frame(desc().master.node_id, NmtState::Operational);
        assert!(wire.heartbeats.iter().all(|f| *f == hb), "{:?}", wire.heartbeats);
    }

    /// A node that went quiet in its configuration boots on the next try once it is back.
    #[test]
    fn a_node_back_on_the_bus_boots_on_the_next_try() {
        let mut r = Rig::new();
        while !matches!(r.poll_boot().unwrap(), BootProgress::Configuring { .. }) {}
        // Node 2 goes quiet in the middle of its configuration.
        r.bus.silence_node(2, true);
        let e = loop {
            match r.poll_boot() {
                Ok(_) => assert!(r.now_us < 5_000_000),
                Err(e) => break e,
            }
        };
        assert!(matches!(e, BootError::Sdo { node: 2, error: SdoError::Timeout, .. }), "{e}");
        // Back on the bus, a new boot succeeds.
        r.bus.silence_node(2, false);
        loop {
            match r.poll_boot() {
                Ok(BootProgress::Ready) => break,
                Ok(_) => assert!(r.now_us < 10_000_000, "boot ends"),
                Err(e) => panic!("second boot: {e}"),
            }
        }
    }
}
