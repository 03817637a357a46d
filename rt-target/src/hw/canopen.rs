//! [`Hardware`] over CANopen: one [`CanopenMaster`] per bus of the description, each on its
//! own [`CanBus`]; optionally a [`Peer`] (the emulated drives of the virtual rig) stepped at
//! the start of every read, so master and drives can share one thread and one clock.

use super::faulty::FaultyBus;
use super::{ArmFeedback, FtFeedback, Hardware, HwCommands, HwFeedback, HwHealth};
use crate::bus::description::{Arm, BusDescription, PerArm};
use crate::bus::CanBus;
use crate::canopen::cia402::DriveState;
use crate::canopen::{BootProgress, CanopenMaster, Commands, Feedback, NodeSet};
use crate::teleop::Injection;

/// Something on the far side of the buses that runs once per cycle, before the master reads
/// (the virtual rig's drive emulators).
pub trait Peer {
    /// One cycle of the far side, at `now_us`.
    fn step(&mut self, now_us: u64);
    /// The far side's emulated wrist sensor, if it has one (to load it or silence it).
    fn ft_sensor_mut(&mut self) -> Option<&mut crate::emulator::FtSensorEmulator> {
        None
    }
}

struct Link<B> {
    master: CanopenMaster,
    bus: FaultyBus<B>,
    feedback: Feedback,
    commands: Commands,
    ready: bool,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Boot {
    Needed,
    Running,
    Done,
    Failed,
}

/// The rig's drives over CANopen.
pub struct CanopenHardware<B> {
    links: Vec<Link<B>>,
    /// `map[arm][joint - 1]` = (bus, axis index on it).
    map: PerArm<[(u8, u8); 6]>,
    /// The bus of the wrist sensor, with its node id.
    ft: Option<(usize, u8)>,
    boot: Boot,
    boot_requested: bool,
    boot_error: Option<crate::canopen::BootError>,
    peer: Option<Box<dyn Peer + Send>>,
    now_us: u64,
}

impl<B: CanBus> CanopenHardware<B> {
    /// The masters of every bus of `desc`, on `buses` (in the description's order). Refuses a
    /// description that does not drive all six joints of both arms, or that a master refuses
    /// (invalid, bus load above the limit).
    pub fn new(desc: &BusDescription, buses: Vec<B>) -> Result<CanopenHardware<B>, String> {
        if buses.len() != desc.buses.len() {
            return Err(format!("{} buses given for a description of {}", buses.len(), desc.buses.len()));
        }
        crate::bus::load::check_load(desc).map_err(|e| e.to_string())?;
        let mut found: PerArm<[Option<(u8, u8)>; 6]> = PerArm::default();
        let mut links = Vec::with_capacity(buses.len());
        for (i, bus) in buses.into_iter().enumerate() {
            let master = CanopenMaster::new(desc, i).map_err(|e| e.to_string())?;
            for n in &desc.buses[i].nodes {
                let axis = master.axis_index(n.arm, n.joint).expect("node of this bus");
                found[n.arm][usize::from(n.joint - 1)] = Some((i as u8, axis as u8));
            }
            links.push(Link {
                master,
                bus: FaultyBus::new(bus),
                feedback: Feedback::default(),
                commands: Commands::default(),
                ready: false,
            });
        }
        for (arm, joints) in found.iter() {
            if let Some(j) = joints.iter().position(Option::is_none) {
                return Err(format!("the bus description drives no {} joint {}", arm.name(), j + 1));
            }
        }
        let map = PerArm::new(|arm| found[arm].map(|m| m.expect("checked above")));
        Ok(CanopenHardware {
            links,
            map,
            ft: desc.ft_sensor().map(|(bus, s)| (bus, s.node_id)),
            boot: Boot::Needed,
            boot_requested: false,
            boot_error: None,
            peer: None,
            now_us: 0,
        })
    }

    /// Adds the far side to step at the start of every read.
    pub fn with_peer(mut self, peer: Box<dyn Peer + Send>) -> CanopenHardware<B> {
        self.peer = Some(peer);
        self
    }

    /// The far side, when there is one in this process.
    pub fn peer_mut(&mut self) -> Option<&mut (dyn Peer + Send + 'static)> {
        self.peer.as_deref_mut()
    }

    /// The bus of index `i`, with its fault switches.
    pub fn bus_mut(&mut self, i: usize) -> Option<&mut FaultyBus<B>> {
        self.links.get_mut(i).map(|l| &mut l.bus)
    }

    /// Number of buses.
    pub fn bus_count(&self) -> usize {
        self.links.len()
    }

    /// The master of bus `i`.
    pub fn master(&self, i: usize) -> Option<&CanopenMaster> {
        self.links.get(i).map(|l| &l.master)
    }

    fn poll_boot(&mut self, now_us: u64) {
        let mut all = true;
        for l in &mut self.links {
            if l.ready {
                l.master.keep_alive(&mut l.bus, now_us);
                continue;
            }
            match l.master.poll_boot(&mut l.bus, now_us) {
                Ok(BootProgress::Ready) => l.ready = true,
                Ok(_) => all = false,
                Err(e) => {
                    self.boot_error = Some(e);
                    self.boot = Boot::Failed;
                    return;
                }
            }
        }
        if all {
            self.boot = Boot::Done;
        }
    }

    fn fill_ft(&self, out: &mut FtFeedback) {
        let Some((bus, node)) = self.ft else {
            *out = FtFeedback::default();
            return;
        };
        let w = self.links[bus].feedback.wrench.unwrap_or_default();
        (out.present, out.node, out.fresh) = (true, node, w.fresh);
        if let Some(r) = w.reading.filter(|r| r.complete) {
            (out.wrench, out.saturated) = (r.wrench, r.saturated);
        }
    }

    fn fill(&self, arm: Arm, out: &mut ArmFeedback) {
        for j in 0..6 {
            let (b, i) = self.map[arm][j];
            let a = &self.links[usize::from(b)].feedback.axes()[usize::from(i)];
            out.q[j] = a.position;
            out.qd[j] = a.velocity;
            out.tau[j] = a.torque;
            out.fresh[j] = a.fresh;
            out.enabled[j] = a.state == Some(DriveState::OperationEnabled);
            out.quick_stopped[j] = a.state == Some(DriveState::QuickStopActive);
            out.node[j] = a.node_id;
        }
    }
}

impl<B: CanBus> Hardware for CanopenHardware<B> {
    fn read(&mut self, now_us: u64, fb: &mut HwFeedback) {
        self.now_us = now_us;
        // The far side first, at this cycle's time: it answers what the last write sent, and
        // its heartbeats carry the time the master checks them at (after a stall of the shared
        // thread the drives would otherwise look silent, which real drives would not).
        if let Some(p) = &mut self.peer {
            p.step(now_us);
        }
        let mut h = HwHealth { boot_error: self.boot_error, ..HwHealth::default() };
        if self.boot == Boot::Running {
            self.poll_boot(now_us);
            h.boot_error = self.boot_error;
        }
        if self.boot != Boot::Done {
            h.booting = self.boot == Boot::Running;
            fb.master.fresh = [false; 6];
            fb.slave.fresh = [false; 6];
            fb.ft.fresh = false;
            fb.health = h;
            return;
        }
        h.running = true;
        let (mut silent, mut faulted, mut nmt) = (NodeSet::EMPTY, NodeSet::EMPTY, NodeSet::EMPTY);
        for (i, l) in self.links.iter_mut().enumerate() {
            l.master.read(&mut l.bus, now_us, &mut l.feedback);
            if let Some(a) = l.feedback.axes().iter().find(|a| a.emcy.is_some()) {
                h.emcy = a.emcy.map(|e| (a.node_id, e));
            }
            let r = l.master.health(now_us);
            for n in r.nodes.iter().flatten() {
                if n.silent {
                    silent.insert(n.node_id);
                }
                if n.faulted {
                    faulted.insert(n.node_id);
                }
                if n.nmt_problem {
                    nmt.insert(n.node_id);
                }
                h.malformed += n.malformed_pdos;
            }
            if r.bus.bus_off && h.bus_off.is_none() {
                h.bus_off = Some(i as u8);
            }
            h.send_failures += r.send_failures;
            h.rx_lost += r.bus.rx_lost;
        }
        (h.silent, h.faulted, h.nmt_problem) = (silent, faulted, nmt);
        self.fill(Arm::Master, &mut fb.master);
        self.fill(Arm::Slave, &mut fb.slave);
        self.fill_ft(&mut fb.ft);
        fb.health = h;
    }

    fn write(&mut self, cmd: &HwCommands) {
        if self.boot == Boot::Done {
            let tau = PerArm { master: &cmd.master_tau, slave: &cmd.slave_tau };
            let position = PerArm { master: &cmd.master_position, slave: &cmd.slave_position };
            for arm in Arm::BOTH {
                for j in 0..6 {
                    let (b, i) = self.map[arm][j];
                    let c = &mut self.links[usize::from(b)].commands.axes[usize::from(i)];
                    (c.torque, c.position) = (tau[arm][j], position[arm][j]);
                }
            }
            for l in &mut self.links {
                // A refused frame is counted by the master and shows in the health report.
                let _ = l.master.write(&mut l.bus, &l.commands);
            }
        } else if self.boot == Boot::Needed && self.boot_requested {
            self.boot = Boot::Running;
        }
    }

    fn enable(&mut self) {
        match self.boot {
            Boot::Done => self.links.iter_mut().for_each(|l| l.master.enable()),
            Boot::Needed | Boot::Failed => {
                self.boot = Boot::Needed;
                self.boot_error = None;
                self.boot_requested = true;
                self.links.iter_mut().for_each(|l| l.ready = false);
            }
            Boot::Running => {}
        }
    }

    fn disable(&mut self) {
        self.boot_requested = false;
        if self.boot == Boot::Running {
            self.boot = Boot::Needed;
        }
        self.links.iter_mut().for_each(|l| l.master.disable());
    }

    fn quick_stop(&mut self, arm: Arm) {
        for l in &mut self.links {
            if (1..=6).any(|j| l.master.axis_index(arm, j).is_some()) {
                l.master.quick_stop();
            }
        }
    }

    fn fault_reset(&mut self) {
        let mut reboot = self.boot == Boot::Failed;
        for l in &mut self.links {
            let r = l.master.health(self.now_us);
            for n in r.nodes.iter().flatten() {
                reboot |= n.nmt_problem || n.silent || n.stale;
                l.master.fault_reset(n.node_id);
            }
        }
        if reboot && self.boot != Boot::Running {
            self.boot = Boot::Needed;
            self.boot_error = None;
        }
    }

    fn inject(&mut self, injection: Injection) -> bool {
        let links = &mut self.links;
        match injection {
            Injection::Silence(n) | Injection::Restore(n) => {
                links.iter_mut().for_each(|l| l.bus.silence(n, matches!(injection, Injection::Silence(_))));
                true
            }
            Injection::Corrupt { id, count } => {
                links.iter_mut().for_each(|l| l.bus.corrupt(id, count));
                true
            }
            Injection::BusOff(b) | Injection::BusOn(b) => match links.get_mut(usize::from(b)) {
                Some(l) => {
                    l.bus.set_bus_off(matches!(injection, Injection::BusOff(_)));
                    true
                }
                None => false,
            },
        }
    }
}
