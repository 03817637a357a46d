//! Health: per node what its heartbeats, NMT states and EMCYs said and how many of its frames
//! were bad; per bus the frame counters; and the report of both
//! ([`CanopenMaster::health`], the types in [`crate::canopen::health`]).

use super::CanopenMaster;
use crate::bus::description::MAX_AXES;
use crate::bus::{BusError, BusStatus, CanBus, Frame};
use crate::canopen::cia402::DriveState;
use crate::canopen::emcy::Emcy;
use crate::canopen::health::{HealthReport, NodeHealth};
use crate::canopen::nmt::NmtState;
use crate::canopen::profile::CommandCounters;

/// What one node's heartbeats and EMCYs said, and its bad PDOs.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct NodeMonitor {
    /// NMT state from the last heartbeat (`None`: not known since boot or NMT start).
    nmt: Option<NmtState>,
    /// A boot-up came while running: the node lost its configuration.
    rebooted: bool,
    last_heartbeat_us: Option<u64>,
    /// The last EMCY since the previous `read`.
    new_emcy: Option<Emcy>,
    last_emcy: Option<Emcy>,
    emcy_count: u32,
    malformed: u64,
}

impl NodeMonitor {
    /// A new boot: no heartbeat of this boot yet, no reboot.
    pub fn restart(&mut self) {
        self.rebooted = false;
        self.nmt = None;
        self.last_heartbeat_us = None;
    }

    /// A heartbeat (or boot-up, when `state` says so) at `now_us`; `running`: after the boot.
    pub fn on_heartbeat(&mut self, state: Option<NmtState>, now_us: u64, running: bool) {
        if state == Some(NmtState::BootUp) {
            self.rebooted |= running;
        }
        self.nmt = state;
        self.last_heartbeat_us = Some(now_us);
    }

    /// The master started the node: the last heartbeat said pre-operational, which is no NMT
    /// problem once started; unknown until the next heartbeat tells.
    pub fn on_started(&mut self) {
        self.nmt = None;
    }

    /// An emergency message.
    pub fn on_emcy(&mut self, e: Emcy) {
        self.new_emcy = Some(e);
        self.last_emcy = Some(e);
        self.emcy_count += 1;
    }

    /// A PDO that was dropped (wrong length, damaged values).
    pub fn on_malformed(&mut self) {
        self.malformed += 1;
    }

    /// The EMCY that came since the last call, if any.
    pub fn take_new_emcy(&mut self) -> Option<Emcy> {
        self.new_emcy.take()
    }
}

/// The bus's counters.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Counters {
    /// Frames no node or service of the bus accounts for.
    pub unknown_frames: u64,
    /// Frames the bus refused.
    pub send_failures: u64,
    /// Commands the profiles corrected.
    pub commands: CommandCounters,
    /// The bus endpoint's status at the last drain.
    pub bus_status: BusStatus,
}

impl Counters {
    /// Sends `f`, counting a refusal.
    pub fn send<B: CanBus + ?Sized>(&mut self, bus: &mut B, f: &Frame) -> Result<(), BusError> {
        bus.send(f).inspect_err(|_| self.send_failures += 1)
    }
}

impl CanopenMaster {
    /// Health of every drive and of the bus, as of the last `read`/`poll_boot`, at `now_us`.
    pub fn health(&self, now_us: u64) -> HealthReport {
        let mut nodes = [None; MAX_AXES];
        let running = self.sequencer.is_running();
        for (n, out) in self.nodes.iter().zip(nodes.iter_mut()) {
            let m = &n.monitor;
            let state = n.profile.state();
            let since = m.last_heartbeat_us.unwrap_or(self.sequencer.running_since_us());
            let stale_cycles = self.cycle.saturating_sub(n.pdos.last_tpdo_cycle.unwrap_or(0));
            *out = Some(NodeHealth {
                node_id: n.setup.id,
                arm: n.setup.arm,
                joint: n.setup.joint,
                silent: running && now_us.saturating_sub(since) > n.setup.heartbeat_timeout_us,
                stale: running && stale_cycles > u64::from(self.timeouts.pdo_cycles),
                faulted: matches!(state, Some(DriveState::Fault | DriveState::FaultReactionActive)),
                not_enabled: state != Some(DriveState::OperationEnabled),
                nmt_problem: m.rebooted || (running && m.nmt.is_some_and(|s| s != NmtState::Operational)),
                state,
                nmt: m.nmt,
                heartbeat_age_us: m.last_heartbeat_us.map(|t| now_us.saturating_sub(t)),
                last_emcy: m.last_emcy,
                emcy_count: m.emcy_count,
                malformed_pdos: m.malformed,
                optional_missing: n.boot.skipped(),
            });
        }
        let c = &self.counters;
        HealthReport {
            nodes,
            bus: c.bus_status,
            unknown_frames: c.unknown_frames,
            send_failures: c.send_failures,
            invalid_commands: c.commands.invalid,
            clipped_commands: c.commands.clipped,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::testing::{desc, Rig};
    use super::super::Feedback;
    use crate::bus::CanBus;
    use crate::canopen::emcy::{code, register};
    use crate::canopen::health::NodeSet;
    use crate::canopen::nmt;

    fn set(ids: &[u8]) -> NodeSet {
        let mut s = NodeSet::EMPTY;
        ids.iter().for_each(|&i| s.insert(i));
        s
    }

    #[test]
    fn a_node_silent_past_its_heartbeat_timeout_is_reported() {
        let mut r = Rig::booted();
        let mut fb = Feedback::default();
        for _ in 0..100 {
            r.cycle(&mut fb);
        }
        assert!(r.master.health(r.now_us).ok(), "{}", r.master.health(r.now_us));
        let n2 = desc().buses[0].nodes[1].clone();
        let cut_us = r.now_us;
        r.bus.silence_node(n2.node_id, true);
        let timeout_us = u64::from(n2.heartbeat_timeout_ms) * 1000;
        let mut silent_at = None;
        while r.now_us < cut_us + 2 * timeout_us {
            r.cycle(&mut fb);
            let h = r.master.health(r.now_us);
            if silent_at.is_none() && !h.silent().is_empty() {
                assert_eq!(h.silent(), set(&[n2.node_id]), "only the silenced node");
                silent_at = Some(r.now_us);
            }
        }
        // Its last heartbeat came at most one heartbeat period before the cut; it is silent
        // once the timeout has passed since then, not before.
        let at = silent_at.expect("reported silent");
        let hb_us = u64::from(n2.heartbeat_ms) * 1000;
        assert!(at > cut_us + timeout_us - hb_us && at <= cut_us + timeout_us + r.cycle_us, "{at} vs cut {cut_us}");
        let h = r.master.health(r.now_us);
        assert!(h.stale().contains(n2.node_id), "no TPDO either");
        assert!(!h.nodes[0].unwrap().silent && !h.nodes[2].unwrap().silent);
        assert!(h.to_string().contains(&format!("node {}", n2.node_id)), "{h}");
    }

    #[test]
    fn an_emcy_is_counted_kept_and_in_the_feedback_of_one_read() {
        let mut r = Rig::booted();
        let mut fb = Feedback::default();
        let e = crate::canopen::emcy::Emcy {
            code: code::DRIVE_TEMPERATURE,
            register: register::GENERIC | register::TEMPERATURE,
            manufacturer: [1, 2, 3, 4, 5],
        };
        r.test_ep.send(&e.frame(3)).unwrap();
        r.master.read(&mut r.ep, r.now_us, &mut fb);
        assert_eq!(fb.axes()[2].emcy, Some(e));
        assert!(fb.axes()[..2].iter().all(|a| a.emcy.is_none()));
        r.master.read(&mut r.ep, r.now_us, &mut fb);
        assert_eq!(fb.axes()[2].emcy, None, "reported once");
        let h = r.master.health(r.now_us).nodes[2].unwrap();
        assert_eq!((h.emcy_count, h.last_emcy), (1, Some(e)));
    }

    #[test]
    fn a_boot_up_while_running_is_an_nmt_problem_until_the_next_boot() {
        let mut r = Rig::booted();
        let mut fb = Feedback::default();
        // Past a heartbeat period: every node has said it is operational.
        let hb_ms = desc().buses[0].nodes.iter().map(|n| n.heartbeat_ms).max().unwrap();
        for _ in 0..=u64::from(hb_ms) * 1000 / r.cycle_us {
            r.cycle(&mut fb);
        }
        r.test_ep.send(&nmt::heartbeat_frame(1, nmt::NmtState::BootUp)).unwrap();
        r.master.read(&mut r.ep, r.now_us, &mut fb);
        let h = r.master.health(r.now_us);
        assert!(h.nodes[0].unwrap().nmt_problem && !h.nodes[1].unwrap().nmt_problem);
        // The heartbeat's NMT state is reported as such (the rig's drives send operational).
        assert_eq!(h.nodes[1].unwrap().nmt, Some(nmt::NmtState::Operational));
        let mut r2 = Rig { master: r.master, ..Rig::new() };
        while r2.poll_boot().unwrap() != super::super::BootProgress::Ready {}
        assert!(!r2.master.health(r2.now_us).nodes[0].unwrap().nmt_problem, "a new boot configured it again");
    }
}
