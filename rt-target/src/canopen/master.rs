//! The CANopen master of one bus: boot (NMT reset, SDO configuration, NMT start, CiA 402
//! enable, driven over cycles), then per cycle [`CanopenMaster::read`] (TPDOs, heartbeats,
//! EMCYs → SI feedback) and [`CanopenMaster::write`] (RPDOs, then SYNC).
//!
//! Everything after [`CanopenMaster::new`] works in fixed-size state: `read`, `write`,
//! `poll_boot` and `health` never allocate, block or log. Time is passed in (`now_us`, a
//! monotonic clock in µs), so the same code runs against a real clock or a simulated one.

use super::cia402::{self, Command, DriveState, OperationMode};
use super::cob::{self, Cob};
use super::configure::{self, Step};
use super::emcy::Emcy;
use super::health::{BootError, HealthReport, NodeHealth, NodeSet};
use super::nmt::{self, NmtCommand, NmtState};
use super::od::PdoObject;
use super::pdo::{PdoLayout, MAX_PDOS};
use super::sdo::{SdoClient, SdoError, SdoRequest, SdoResponse};
use super::units::Scaling;
use crate::bus::description::{Arm, BusDescription, DescriptionError, Limits, Timeouts, MAX_AXES};
use crate::bus::frame::fd_padded_len;
use crate::bus::load::{bus_load, LoadError};
use crate::bus::{BusError, BusStatus, CanBus, Frame};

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

/// Feedback of one bus for one cycle.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Feedback {
    axes: [AxisFeedback; MAX_AXES],
    len: usize,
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
        Feedback { axes: [blank; MAX_AXES], len: 0 }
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

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Phase {
    Idle,
    WaitBootUp,
    Configure,
    Enable,
    Running,
}

/// A description that the master refuses.
#[derive(Clone, Debug, PartialEq)]
pub enum ConfigError {
    /// Invalid description.
    Description(DescriptionError),
    /// Bus load above the limit.
    Load(LoadError),
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ConfigError::Description(e) => e.fmt(f),
            ConfigError::Load(e) => e.fmt(f),
        }
    }
}

impl std::error::Error for ConfigError {}

struct Node {
    id: u8,
    arm: Arm,
    joint: u8,
    mode: OperationMode,
    scaling: Scaling,
    limits: Limits,
    heartbeat_timeout_us: u64,
    rpdo: [PdoLayout; MAX_PDOS],
    tpdo: [PdoLayout; MAX_PDOS],
    n_rpdo: usize,
    n_tpdo: usize,
    has_velocity: bool,
    has_torque: bool,
    // Boot.
    script: Vec<Step>,
    step: usize,
    sdo: SdoClient,
    sdo_outcome: Option<Result<SdoResponse, SdoError>>,
    booted: bool,
    // Cyclic.
    nmt: Option<NmtState>,
    rebooted: bool,
    last_heartbeat_us: Option<u64>,
    statusword: u16,
    state: Option<DriveState>,
    position: i32,
    velocity: i32,
    torque: i16,
    previous_position: Option<(i32, u64)>,
    finite_difference_velocity: f64,
    last_tpdo_cycle: Option<u64>,
    fresh: bool,
    new_emcy: Option<Emcy>,
    last_emcy: Option<Emcy>,
    emcy_count: u32,
    malformed: u64,
    intent: Intent,
    fault_reset: bool,
    last_cw: u16,
}

/// The CANopen master of one bus.
pub struct CanopenMaster {
    name: String,
    fd: bool,
    brs: bool,
    cycle_us: u64,
    timeouts: Timeouts,
    nodes: Vec<Node>,
    by_id: [u8; 128],
    phase: Phase,
    phase_since_us: u64,
    cycle: u64,
    running_since_us: u64,
    unknown_frames: u64,
    send_failures: u64,
    invalid_commands: u64,
    clipped_commands: u64,
    bus_status: BusStatus,
}

const NO_NODE: u8 = u8::MAX;

impl CanopenMaster {
    /// The master of bus `bus` of `desc`; refuses an invalid description or a bus above the
    /// load limit. This is the only call that allocates.
    pub fn new(desc: &BusDescription, bus: usize) -> Result<CanopenMaster, ConfigError> {
        desc.validate().map_err(ConfigError::Description)?;
        let cfg = desc
            .buses
            .get(bus)
            .ok_or_else(|| ConfigError::Description(DescriptionError(format!("no bus number {bus}"))))?;
        let load = bus_load(cfg, desc.cycle_hz);
        if load.load > desc.load_limit {
            return Err(ConfigError::Load(LoadError { limit: desc.load_limit, loads: vec![load] }));
        }
        let cycle_us = desc.cycle_us();
        let max_bytes = if cfg.is_fd() { 64 } else { 8 };
        let mut by_id = [NO_NODE; 128];
        let mut nodes = Vec::with_capacity(cfg.nodes.len());
        for (i, n) in cfg.nodes.iter().enumerate() {
            by_id[usize::from(n.node_id)] = i as u8;
            let layouts = |pdos: &Vec<Vec<PdoObject>>| {
                let mut l = [PdoLayout::EMPTY; MAX_PDOS];
                for (k, objs) in pdos.iter().enumerate() {
                    l[k] = PdoLayout::from_objects(objs, max_bytes).expect("validated PDO sizes");
                }
                l
            };
            let mapped = |o: PdoObject| n.tpdo.iter().flatten().any(|&x| x == o);
            nodes.push(Node {
                id: n.node_id,
                arm: n.arm,
                joint: n.joint,
                mode: n.mode,
                scaling: Scaling::of(n),
                limits: n.limits,
                heartbeat_timeout_us: u64::from(n.heartbeat_timeout_ms) * 1000,
                rpdo: layouts(&n.rpdo),
                tpdo: layouts(&n.tpdo),
                n_rpdo: n.rpdo.len(),
                n_tpdo: n.tpdo.len(),
                has_velocity: mapped(PdoObject::VelocityActual),
                has_torque: mapped(PdoObject::TorqueActual),
                script: configure::script(n, cob::SYNC, cycle_us as u32),
                step: 0,
                sdo: SdoClient::new(n.node_id, u64::from(desc.timeouts.sdo_ms) * 1000),
                sdo_outcome: None,
                booted: false,
                nmt: None,
                rebooted: false,
                last_heartbeat_us: None,
                statusword: 0,
                state: None,
                position: 0,
                velocity: 0,
                torque: 0,
                previous_position: None,
                finite_difference_velocity: 0.0,
                last_tpdo_cycle: None,
                fresh: false,
                new_emcy: None,
                last_emcy: None,
                emcy_count: 0,
                malformed: 0,
                intent: Intent::Enabled,
                fault_reset: false,
                last_cw: 0,
            });
        }
        Ok(CanopenMaster {
            name: cfg.name.clone(),
            fd: cfg.is_fd(),
            brs: cfg.brs(),
            cycle_us,
            timeouts: desc.timeouts,
            nodes,
            by_id,
            phase: Phase::Idle,
            phase_since_us: 0,
            cycle: 0,
            running_since_us: 0,
            unknown_frames: 0,
            send_failures: 0,
            invalid_commands: 0,
            clipped_commands: 0,
            bus_status: BusStatus::default(),
        })
    }

    /// The bus name.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// Number of axes on this bus.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// True for a bus without axes (never, after validation).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }

    /// The index in [`Commands::axes`] / [`Feedback::axes`] of the axis driving `joint` of
    /// `arm`, if it is on this bus.
    pub fn axis_index(&self, arm: Arm, joint: u8) -> Option<usize> {
        self.nodes.iter().position(|n| n.arm == arm && n.joint == joint)
    }

    /// True once every drive reached "operation enabled" at boot.
    pub fn is_running(&self) -> bool {
        self.phase == Phase::Running
    }

    /// SYNC cycles sent so far.
    pub fn cycles(&self) -> u64 {
        self.cycle
    }

    fn send<B: CanBus + ?Sized>(&mut self, bus: &mut B, f: &Frame) -> Result<(), BusError> {
        bus.send(f).inspect_err(|_| self.send_failures += 1)
    }

    /// Advances the boot sequence by one cycle; call it once per cycle until it returns
    /// [`BootProgress::Ready`] (or an error). Non-blocking; the timeouts of the description
    /// bound it. Calling it again after `Ready` or an error starts a new boot.
    pub fn poll_boot<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) -> Result<BootProgress, BootError> {
        match self.phase {
            Phase::Idle | Phase::Running => {
                // Frames from before the reset (an earlier boot-up) must not count.
                while let Ok(Some(_)) = bus.recv() {}
                for n in &mut self.nodes {
                    n.booted = false;
                    n.rebooted = false;
                    n.step = 0;
                    n.sdo_outcome = None;
                    n.nmt = None;
                    n.state = None;
                    n.last_heartbeat_us = None;
                    n.last_tpdo_cycle = None;
                    n.intent = Intent::Enabled;
                }
                for i in 0..self.nodes.len() {
                    let id = self.nodes[i].id;
                    self.send(bus, &nmt::nmt_frame(NmtCommand::ResetNode, id)).map_err(BootError::Bus)?;
                }
                self.enter(Phase::WaitBootUp, now_us);
                return Ok(BootProgress::Resetting);
            }
            _ => {}
        }
        self.drain(bus, now_us);
        let elapsed = now_us.saturating_sub(self.phase_since_us);
        match self.phase {
            Phase::WaitBootUp => {
                let mut missing = NodeSet::EMPTY;
                for n in self.nodes.iter().filter(|n| !n.booted) {
                    missing.insert(n.id);
                }
                if missing.is_empty() {
                    self.enter(Phase::Configure, now_us);
                    return self.configure(bus, now_us);
                }
                if elapsed > u64::from(self.timeouts.boot_ms) * 1000 {
                    self.phase = Phase::Idle;
                    return Err(BootError::NoBootUp(missing));
                }
                Ok(BootProgress::Resetting)
            }
            Phase::Configure => self.configure(bus, now_us),
            Phase::Enable => {
                self.write(bus, &Commands::default()).map_err(BootError::Bus)?;
                let mut not_enabled = NodeSet::EMPTY;
                for n in self.nodes.iter().filter(|n| n.state != Some(DriveState::OperationEnabled)) {
                    not_enabled.insert(n.id);
                }
                if not_enabled.is_empty() {
                    self.enter(Phase::Running, now_us);
                    self.running_since_us = now_us;
                    return Ok(BootProgress::Ready);
                }
                if elapsed > u64::from(self.timeouts.enable_ms) * 1000 {
                    self.phase = Phase::Idle;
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
        self.phase = Phase::Idle;
        loop {
            let now = next_cycle();
            if self.poll_boot(bus, now)? == BootProgress::Ready {
                return Ok(());
            }
        }
    }

    fn enter(&mut self, phase: Phase, now_us: u64) {
        self.phase = phase;
        self.phase_since_us = now_us;
    }

    fn configure<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) -> Result<BootProgress, BootError> {
        for i in 0..self.nodes.len() {
            let n = &mut self.nodes[i];
            let id = n.id;
            if let Some(outcome) = n.sdo_outcome.take() {
                let step = n.script[n.step];
                let (index, sub) = match step {
                    Step::Write { index, sub, .. } | Step::Check { index, sub, .. } => (index, sub),
                };
                let response = outcome.map_err(|error| BootError::Sdo { node: id, index, sub, error });
                let response = response.inspect_err(|_| self.phase = Phase::Idle)?;
                if let (Step::Check { mask, expect, what, .. }, SdoResponse::Uploaded { value, .. }) = (step, response)
                {
                    if value & mask != expect {
                        self.phase = Phase::Idle;
                        return Err(BootError::Mismatch {
                            node: id,
                            index,
                            what,
                            expected: expect,
                            found: value & mask,
                        });
                    }
                }
                n.step += 1;
            }
            if let Some(error) = n.sdo.poll_timeout(bus, now_us) {
                let (index, sub) = match n.script[n.step] {
                    Step::Write { index, sub, .. } | Step::Check { index, sub, .. } => (index, sub),
                };
                self.phase = Phase::Idle;
                return Err(BootError::Sdo { node: id, index, sub, error });
            }
            if !n.sdo.busy() && n.step < n.script.len() {
                let request = match n.script[n.step] {
                    Step::Write { index, sub, value, len } => SdoRequest::Download { index, sub, value, len },
                    Step::Check { index, sub, .. } => SdoRequest::Upload { index, sub },
                };
                if let Err(SdoError::Bus(e)) = n.sdo.start(bus, request, now_us) {
                    self.send_failures += 1;
                    self.phase = Phase::Idle;
                    return Err(BootError::Bus(e));
                }
            }
        }
        let done: usize = self.nodes.iter().map(|n| n.step).sum();
        let total: usize = self.nodes.iter().map(|n| n.script.len()).sum();
        if done == total {
            for i in 0..self.nodes.len() {
                let id = self.nodes[i].id;
                self.send(bus, &nmt::nmt_frame(NmtCommand::Start, id)).map_err(BootError::Bus)?;
                // The last heartbeat said pre-operational; that is no NMT problem once started.
                // Unknown until the next heartbeat tells.
                self.nodes[i].nmt = None;
            }
            self.enter(Phase::Enable, now_us);
            return Ok(BootProgress::Enabling);
        }
        Ok(BootProgress::Configuring { done, total })
    }

    fn drain<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64) {
        loop {
            match bus.recv() {
                Ok(Some(f)) => self.dispatch(&f, now_us),
                Ok(None) => break,
                // A receive error (e.g. the controller went bus-off) is reported by status().
                Err(_) => break,
            }
        }
        self.bus_status = bus.status();
    }

    fn node_of(&mut self, id: u8) -> Option<&mut Node> {
        let i = self.by_id[usize::from(id & 0x7F)];
        if i == NO_NODE {
            None
        } else {
            self.nodes.get_mut(usize::from(i))
        }
    }

    fn dispatch(&mut self, f: &Frame, now_us: u64) {
        let (fd, running, cycle) = (self.fd, self.phase == Phase::Running, self.cycle);
        let known = match Cob::classify(f.id()) {
            Cob::Heartbeat(id) => self.node_of(id).map(|n| {
                let state = nmt::decode_heartbeat(f);
                if state == Some(NmtState::BootUp) {
                    n.booted = true;
                    n.rebooted |= running;
                }
                n.nmt = state;
                n.last_heartbeat_us = Some(now_us);
            }),
            Cob::Emcy(id) => self.node_of(id).map(|n| {
                if let Some(e) = Emcy::decode(f) {
                    n.new_emcy = Some(e);
                    n.last_emcy = Some(e);
                    n.emcy_count += 1;
                }
            }),
            Cob::SdoTx(id) => self.node_of(id).map(|n| {
                if let Some(outcome) = n.sdo.on_frame(f) {
                    n.sdo_outcome = Some(outcome);
                }
            }),
            Cob::Tpdo(k, id) => self.node_of(id).and_then(|n| {
                if k >= n.n_tpdo {
                    return None;
                }
                n.receive_tpdo(k, f, fd, cycle);
                Some(())
            }),
            _ => None,
        };
        if known.is_none() {
            self.unknown_frames += 1;
        }
    }

    /// Drains the received frames and fills `feedback` (TPDO values in SI, states, EMCYs).
    /// Call once per cycle before [`CanopenMaster::write`]. Non-blocking, allocation-free.
    pub fn read<B: CanBus + ?Sized>(&mut self, bus: &mut B, now_us: u64, feedback: &mut Feedback) {
        self.drain(bus, now_us);
        feedback.len = self.nodes.len();
        let dt = self.cycle_us as f64 * 1e-6;
        for (n, out) in self.nodes.iter_mut().zip(feedback.axes.iter_mut()) {
            let s = n.scaling;
            *out = AxisFeedback {
                node_id: n.id,
                arm: n.arm,
                joint: n.joint,
                position: s.counts_to_position(n.position),
                velocity: if n.has_velocity {
                    s.counts_to_velocity(n.velocity)
                } else {
                    n.finite_difference_velocity / dt
                },
                torque: if n.has_torque { s.permille_to_torque(n.torque) } else { 0.0 },
                statusword: n.statusword,
                state: n.state,
                fresh: core::mem::take(&mut n.fresh),
                emcy: n.new_emcy.take(),
            };
        }
    }

    /// Sends every drive its RPDOs (controlword from the intent and the drive's state, targets
    /// clipped to the description's limits), then the SYNC. Non-blocking, allocation-free; a
    /// refused frame is counted and the rest still go out; the first error is returned.
    pub fn write<B: CanBus + ?Sized>(&mut self, bus: &mut B, commands: &Commands) -> Result<(), BusError> {
        let mut first_error = None;
        for i in 0..self.nodes.len() {
            let (cw, torque, position) =
                self.nodes[i].cyclic_values(&commands.axes[i], &mut self.invalid_commands, &mut self.clipped_commands);
            let (node_id, n_rpdo, layouts) = (self.nodes[i].id, self.nodes[i].n_rpdo, self.nodes[i].rpdo);
            for (k, layout) in layouts.iter().enumerate().take(n_rpdo) {
                let mut buf = [0u8; 64];
                layout.pack(&mut buf[..layout.len()], |o| match o {
                    PdoObject::Controlword => i64::from(cw),
                    PdoObject::TargetTorque => i64::from(torque),
                    PdoObject::TargetPosition => i64::from(position),
                    _ => 0,
                });
                let id = cob::rpdo(k, node_id);
                let f = if self.fd {
                    Frame::fd(id, &buf[..layout.len()], self.brs)
                } else {
                    Frame::classic(id, &buf[..layout.len()])
                };
                if let Err(e) = self.send(bus, &f) {
                    first_error.get_or_insert(e);
                }
            }
        }
        if let Err(e) = self.send(bus, &nmt::sync_frame(cob::SYNC)) {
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
    /// sequence over the next cycles. A faulted drive stays faulted until [`Self::fault_reset`].
    pub fn enable(&mut self) {
        self.set_intent(Intent::Enabled);
    }

    fn set_intent(&mut self, intent: Intent) {
        for n in &mut self.nodes {
            n.intent = intent;
        }
    }

    /// Requests a fault reset of `node` (a rising edge of controlword bit 7 on the next cycles);
    /// `false` when the node is not on this bus.
    pub fn fault_reset(&mut self, node: u8) -> bool {
        match self.node_of(node) {
            Some(n) => {
                n.fault_reset = true;
                true
            }
            None => false,
        }
    }

    /// Health of every drive and of the bus, as of the last `read`/`poll_boot`, at `now_us`.
    pub fn health(&self, now_us: u64) -> HealthReport {
        let mut nodes = [None; MAX_AXES];
        let running = self.phase == Phase::Running;
        for (n, out) in self.nodes.iter().zip(nodes.iter_mut()) {
            let since = n.last_heartbeat_us.unwrap_or(self.running_since_us);
            let age = n.last_heartbeat_us.map(|t| now_us.saturating_sub(t));
            let stale_cycles = self.cycle.saturating_sub(n.last_tpdo_cycle.unwrap_or(0));
            *out = Some(NodeHealth {
                node_id: n.id,
                arm: n.arm,
                joint: n.joint,
                silent: running && now_us.saturating_sub(since) > n.heartbeat_timeout_us,
                stale: running && stale_cycles > u64::from(self.timeouts.pdo_cycles),
                faulted: matches!(n.state, Some(DriveState::Fault | DriveState::FaultReactionActive)),
                not_enabled: n.state != Some(DriveState::OperationEnabled),
                nmt_problem: n.rebooted || (running && n.nmt.is_some_and(|s| s != NmtState::Operational)),
                state: n.state,
                nmt: n.nmt,
                heartbeat_age_us: age,
                last_emcy: n.last_emcy,
                emcy_count: n.emcy_count,
                malformed_pdos: n.malformed,
            });
        }
        HealthReport {
            nodes,
            bus: self.bus_status,
            unknown_frames: self.unknown_frames,
            send_failures: self.send_failures,
            invalid_commands: self.invalid_commands,
            clipped_commands: self.clipped_commands,
        }
    }
}

impl Node {
    fn receive_tpdo(&mut self, k: usize, f: &Frame, fd: bool, cycle: u64) {
        let layout = self.tpdo[k];
        let expected = if fd { fd_padded_len(layout.len()).unwrap_or(usize::MAX) } else { layout.len() };
        if f.len() != expected {
            self.malformed += 1;
            return;
        }
        // A statusword that codes no CiA 402 state is a damaged frame: drop the whole PDO
        // rather than act on it (an unknown state would make the master disable the drive).
        let mut statusword = None;
        layout.unpack(f.data(), |o, v| {
            if o == PdoObject::Statusword {
                statusword = Some(v as u16);
            }
        });
        if statusword.is_some_and(|w| DriveState::from_statusword(w).is_none()) {
            self.malformed += 1;
            return;
        }
        let mut position = None;
        layout.unpack(f.data(), |o, v| match o {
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
                self.finite_difference_velocity = self.scaling.counts_to_position(p.wrapping_sub(prev)) / cycles;
            }
            self.previous_position = Some((p, cycle));
            self.position = p;
        }
        self.last_tpdo_cycle = Some(cycle);
        self.fresh = true;
    }

    /// Controlword, target torque (per mille) and target position (counts) for this cycle.
    fn cyclic_values(&mut self, c: &AxisCommand, invalid: &mut u64, clipped: &mut u64) -> (u16, i16, i32) {
        let command = match (self.intent, self.state) {
            (Intent::QuickStop, _) => Command::QuickStop,
            (Intent::Disabled, _) | (Intent::Enabled, None) => Command::DisableVoltage,
            (Intent::Enabled, Some(DriveState::Fault))
                if self.fault_reset && self.last_cw & cia402::cw::FAULT_RESET == 0 =>
            {
                self.fault_reset = false;
                Command::FaultReset
            }
            (Intent::Enabled, Some(s)) => cia402::step_toward_enabled(s),
        };
        let cw = command.controlword();
        self.last_cw = cw;
        let live = self.intent == Intent::Enabled && self.state == Some(DriveState::OperationEnabled);
        let hold = self.position;
        if !live {
            // Outside operation: no torque, and a CSP target equal to where the axis is, so that
            // enabling never jumps.
            return (cw, 0, hold);
        }
        let s = self.scaling;
        let mut finite = |x: f64, fallback: f64| {
            if x.is_finite() {
                x
            } else {
                *invalid += 1;
                fallback
            }
        };
        let mut clip = |x: f64, lo: f64, hi: f64| {
            if x < lo || x > hi {
                *clipped += 1;
            }
            x.clamp(lo, hi)
        };
        let (torque, position) = match self.mode {
            OperationMode::Cst => {
                let t = finite(c.torque, 0.0);
                (clip(t, -self.limits.torque_max, self.limits.torque_max), s.counts_to_position(hold))
            }
            OperationMode::Csp => {
                let p = finite(c.position, s.counts_to_position(hold));
                let t = finite(c.torque, 0.0);
                (
                    t.clamp(-self.limits.torque_max, self.limits.torque_max),
                    clip(p, self.limits.position_min, self.limits.position_max),
                )
            }
        };
        (cw, s.torque_to_permille(torque), s.position_to_counts(position))
    }
}
