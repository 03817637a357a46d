//! One cycle of the rig: read → update → write, as ros2_control structures it.
//!
//! read: [`Hardware::read`]; update: operator inputs (script or commands), the controller core's
//! tick, the safety monitor, the state machine, the safe stop; write: [`Hardware::write`]; then
//! a sample into the telemetry ring. Nothing here allocates, locks, blocks or logs: events go
//! into a ring and the telemetry thread logs them.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use teleop_core::control::PidGains;
use teleop_core::controller::{Controller, Status, TickInputs, TickOutputs};
use teleop_core::mapping::PositionGain;

use super::config::{SlaveStop, TeleopConfig};
use super::hold::{Hold, TrustedFeedback};
use super::input::{Command, Injection, OperatorInputs, OperatorScript};
use super::safety::{Fault, SafetyMonitor};
use super::state::{StateInputs, StateMachine, TeleopState};
use crate::bus::description::{Arm, BusDescription, PerArm};
use crate::hw::{Hardware, HwCommands, HwFeedback};
use crate::rt::{Consumer, Control, CycleTask, LoopTiming, Producer};
use crate::telemetry::{Event, EventKind, Sample, TimingSample};

/// The loop's ends of the rings (each optional: a test may leave them out).
#[derive(Default)]
pub struct Outlets {
    /// Samples out, every `decimation` cycles.
    pub samples: Option<Producer<Sample>>,
    /// Events out.
    pub events: Option<Producer<Event>>,
    /// Per-cycle timing out.
    pub timing: Option<Producer<TimingSample>>,
    /// Commands in (from stdin).
    pub commands: Option<Consumer<Command>>,
    /// Commands from the network, each acknowledged on `acks`.
    pub requests: Option<Consumer<crate::remote::Request>>,
    /// Acknowledgements of `requests` out.
    pub acks: Option<Producer<crate::remote::Ack>>,
}

/// How a run is set up, besides the settings file.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Loop rate, Hz.
    pub rate_hz: f64,
    /// End after this many seconds (None: until stopped).
    pub duration_s: Option<f64>,
    /// Faults to inject, at seconds after the start.
    pub injections: Vec<(f64, Injection)>,
    /// Drive the switches from the scripted operator (commands still override it).
    pub script: bool,
}

/// Injections the exit report lists one by one (later ones are counted, and each one's
/// reaction is an event either way).
pub const RECORDED_INJECTIONS: usize = 16;

/// One injection and the safe stop after it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct InjectionRecord {
    /// What was injected.
    pub injection: Injection,
    /// The cycle it was injected in.
    pub cycle: u64,
    /// Whether the rig was running (aligned or enabled) then: only then is a safe stop owed.
    pub supervised: bool,
    /// Whether the injection owes a safe stop while the rig runs (a silence of the wrist
    /// sensor owes none when force feedback does not rely on it).
    pub owed: bool,
    /// Cycles from it to the first safe stop after it, for an injection that owes one.
    pub reaction_cycles: Option<u64>,
}

/// Counters for the exit report.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunRecord {
    /// The first fault of the run.
    pub first_fault: Option<Fault>,
    /// Faults latched.
    pub faults: u32,
    /// Cycles from the injections before the first fault to it (the first fault's reaction
    /// time, from the latest of them).
    pub reaction_cycles: Option<u64>,
    /// The first [`RECORDED_INJECTIONS`] injections, each with its own reaction.
    pub injections: [Option<InjectionRecord>; RECORDED_INJECTIONS],
    /// Injections made.
    pub injections_total: u64,
    /// Cycles spent in "enabled".
    pub enabled_cycles: u64,
    /// Highest state reached (by code).
    pub furthest: TeleopState,
}

/// Switches set by stdin commands, each overriding the script's until the run ends.
#[derive(Clone, Copy, Debug, Default)]
struct Overrides {
    enable: Option<bool>,
    deadman: Option<bool>,
    clutch: Option<bool>,
}

/// The rig's cycle over hardware `H`.
pub struct Teleop<H> {
    hw: H,
    controller: Controller,
    sm: StateMachine,
    safety: SafetyMonitor,
    /// The wrist sensor's node when force feedback does not rely on it (its loss is no fault).
    unwatched_ft_node: Option<u8>,
    slave_stop: SlaveStop,
    hold_gains: [PidGains; 6],
    trusted: TrustedFeedback,
    hold: Option<Hold>,
    feedback_timeout: u32,
    safety_settings: super::config::SafetySettings,
    reaction_bound: u32,
    /// Injections owing a safe stop: (index in the run, injection, cycle).
    pending: [Option<(u64, Injection, u64)>; RECORDED_INJECTIONS],
    align_cycles: u32,
    enable_timeout_cycles: u64,
    shutdown_cycles: u32,
    decimation: u64,
    period_s: f64,
    alpha: f64,
    fb: HwFeedback,
    cmd: HwCommands,
    qd: PerArm<[f64; 6]>,
    /// The core's inputs this cycle.
    tick: TickInputs,
    out: TickOutputs,
    inputs: OperatorInputs,
    overrides: Overrides,
    script: Option<OperatorScript>,
    outlets: Outlets,
    schedule: Vec<(u64, Injection)>,
    next_injection: usize,
    stop: Arc<AtomicBool>,
    stop_at_cycle: Option<u64>,
    stopping: Option<u32>,
    pending_reset: bool,
    record: RunRecord,
    cycle: u64,
    t_ns: u64,
}

impl<H: Hardware> Teleop<H> {
    /// The cycle over `hw` with `controller` (its sample time is set to the loop's period),
    /// settings `cfg` and the joint limits of `desc`. `stop` ends the run (a signal handler sets
    /// it). Allocates; nothing after it does.
    pub fn new(
        hw: H,
        mut controller: Controller,
        cfg: &TeleopConfig,
        desc: &BusDescription,
        options: &RunOptions,
        outlets: Outlets,
        stop: Arc<AtomicBool>,
    ) -> Result<Teleop<H>, String> {
        let rate = options.rate_hz;
        cfg.validate()?;
        super::ranges::check_timing(cfg, rate)?;
        super::ranges::check_master_heartbeat(cfg, rate, &desc.master)?;
        for (t, i) in &options.injections {
            super::ranges::RUN_TIME_S.check(&format!("the time of `{i}`"), *t)?;
            i.check(desc)?;
        }
        let force_feedback = controller.params().force_feedback.mode != teleop_core::force::FeedbackMode::Off;
        if force_feedback && desc.ft_sensor().is_none() {
            // Force feedback would reflect a zero reading.
            return Err("controller: force feedback needs the slave's wrist force/torque sensor, and the bus \
                        description has none: add an `ft_sensor` (node_id, timeout_cycles, heartbeat_ms, \
                        heartbeat_timeout_ms) to one of its buses, as data/bus-ft.json does, or set \
                        force_feedback.mode to 0"
                .into());
        }
        let period = 1.0 / rate;
        let (gp, gr) = (*controller.mapping().gp(), controller.mapping().gr());
        let mut params = *controller.params();
        params.ts = period;
        controller.set_params(params).map_err(|e| format!("controller: {e}"))?;
        // `set_params` takes G_p and G_r from the parameters' scalars: keep the gains the
        // controller came with (a matrix G_p, or gains set after its parameters).
        controller.set_gains(gp, gr).map_err(|e| format!("controller: {e}"))?;
        let at_cycle = |t: f64| (t * rate).round() as u64;
        let mut schedule: Vec<(u64, Injection)> = options.injections.iter().map(|&(t, i)| (at_cycle(t), i)).collect();
        schedule.sort_by_key(|s| s.0);
        let fc = cfg.velocity_filter_hz;
        // The outputs of a disabled tick: what holds before the first cycle.
        let idle = controller.clone().step(&TickInputs::default());
        let hold_gains = controller.params().slave_pid;
        Ok(Teleop {
            hw,
            controller,
            sm: StateMachine::new(),
            safety: if force_feedback {
                SafetyMonitor::new(cfg.safety, desc).watching_ft_sensor(desc)
            } else {
                SafetyMonitor::new(cfg.safety, desc)
            },
            unwatched_ft_node: desc.ft_sensor().map(|(_, s)| s.node_id).filter(|_| !force_feedback),
            slave_stop: cfg.safety.slave_stop,
            hold_gains,
            trusted: TrustedFeedback::default(),
            hold: None,
            feedback_timeout: cfg.safety.feedback_timeout_cycles,
            safety_settings: cfg.safety,
            reaction_bound: Injection::reaction_bound_cycles(&cfg.safety),
            pending: [None; RECORDED_INJECTIONS],
            align_cycles: cfg.states.align_cycles,
            // Bounded by the ranges: at most 600 s at 10 kHz.
            enable_timeout_cycles: (cfg.states.enable_timeout_ms as f64 * rate / 1000.0).round() as u64,
            shutdown_cycles: cfg.states.shutdown_cycles,
            decimation: u64::from(cfg.telemetry.decimation),
            period_s: period,
            alpha: if fc > 0.0 { 1.0 - (-std::f64::consts::TAU * fc * period).exp() } else { 1.0 },
            fb: HwFeedback::default(),
            cmd: HwCommands::default(),
            qd: PerArm::default(),
            tick: TickInputs::default(),
            out: idle,
            inputs: OperatorInputs::default(),
            overrides: Overrides::default(),
            script: options.script.then(|| OperatorScript::new(cfg.operator)),
            outlets,
            schedule,
            next_injection: 0,
            stop,
            stop_at_cycle: options.duration_s.map(at_cycle),
            stopping: None,
            pending_reset: false,
            record: RunRecord::default(),
            cycle: 0,
            t_ns: 0,
        })
    }

    /// The state.
    pub fn state(&self) -> TeleopState {
        self.sm.state()
    }
    /// The latched fault.
    pub fn fault(&self) -> Option<Fault> {
        self.sm.fault()
    }
    /// This cycle's feedback.
    pub fn feedback(&self) -> &HwFeedback {
        &self.fb
    }
    /// This cycle's commands, as written.
    pub fn commands(&self) -> &HwCommands {
        &self.cmd
    }
    /// The controller core's outputs of this cycle.
    pub fn outputs(&self) -> &TickOutputs {
        &self.out
    }
    /// The operator's switches of this cycle.
    pub fn inputs(&self) -> OperatorInputs {
        self.inputs
    }
    /// The hardware.
    pub fn hardware(&self) -> &H {
        &self.hw
    }
    /// The hardware, mutably (tests reach the virtual rig through it).
    pub fn hardware_mut(&mut self) -> &mut H {
        &mut self.hw
    }
    /// The controller core.
    pub fn controller(&self) -> &Controller {
        &self.controller
    }
    /// What the run did, for the exit report.
    pub fn record(&self) -> RunRecord {
        self.record
    }

    /// Applies a command now (as one from the command ring would be).
    pub fn command(&mut self, c: Command) {
        // A refusal is an event already.
        let _ = self.apply(c);
    }

    /// Applies a command from the network now and acknowledges it. Only what may stop the rig
    /// or retune it passes: the network never enables the rig, and a fault reset over it needs
    /// the local enable switch off (a reset with it on would start the rig again).
    pub fn request(&mut self, r: crate::remote::Request) {
        let refused = match r.command {
            Command::Enable(false) | Command::Gain(_) | Command::Walls(_) => None,
            Command::Reset if self.inputs.enable => {
                Some("a fault reset over the network needs the local enable switch off")
            }
            Command::Reset => None,
            Command::Enable(true) => Some("the network cannot enable the rig: that is the local enable switch's"),
            _ => Some("not a network command"),
        };
        let refused = match refused {
            Some(why) => self.refuse(why).err(),
            None => self.apply(r.command).err(),
        };
        let ack = crate::remote::Ack {
            id: r.id,
            cycle: self.cycle,
            refused,
            gp: self.controller.mapping().gp().0[(0, 0)],
            walls: self.controller.walls().len(),
        };
        if let Some(p) = &mut self.outlets.acks {
            p.push(ack);
        }
    }

    /// Applies `c`; `Err` says why it was refused (an event says so too).
    fn apply(&mut self, c: Command) -> Result<(), &'static str> {
        match c {
            Command::Enable(on) => self.overrides.enable = Some(on),
            Command::Deadman(on) => self.overrides.deadman = Some(on),
            Command::Clutch(on) => self.overrides.clutch = Some(on),
            Command::Reset => {
                self.pending_reset = true;
                self.event(EventKind::Reset);
            }
            Command::Gain(g) => {
                let gr = self.controller.params().gr.unwrap_or(g);
                // `set_gains` re-anchors at the next tick: the slave's target does not jump.
                match self.controller.set_gains(PositionGain::scalar(g), gr) {
                    Ok(()) => self.event(EventKind::Gain(g)),
                    Err(_) => return self.refuse("gain refused by the controller"),
                }
            }
            Command::Inject(i) => {
                if self.hw.inject(i) {
                    self.note_injection(i);
                    self.event(EventKind::Injected(i));
                } else {
                    return self.refuse("this hardware cannot inject that fault");
                }
            }
            // The controller re-targets the slave from where it is: no jump (its approach).
            Command::Walls(list) => match self.controller.set_walls(list.as_slice()) {
                Ok(()) => self.event(EventKind::Walls(list.len())),
                Err(_) => return self.refuse("fixtures refused by the controller"),
            },
            Command::Quit => self.stop.store(true, Ordering::Relaxed),
        }
        Ok(())
    }

    fn refuse(&mut self, why: &'static str) -> Result<(), &'static str> {
        self.event(EventKind::Refused(why));
        Err(why)
    }

    /// Records injection `i`, made this cycle; one that cuts feedback while the rig runs owes a
    /// safe stop within the bound.
    fn note_injection(&mut self, i: Injection) {
        let n = self.record.injections_total;
        self.record.injections_total += 1;
        let supervised = matches!(self.sm.state(), TeleopState::Aligned | TeleopState::Enabled);
        let unwatched = matches!(i, Injection::Silence(node) if Some(node) == self.unwatched_ft_node);
        let owed = i.owes_safe_stop(&self.safety_settings) && !unwatched;
        let rec = InjectionRecord { injection: i, cycle: self.cycle, supervised, owed, reaction_cycles: None };
        if let Some(slot) = self.record.injections.get_mut(n as usize) {
            *slot = Some(rec);
        }
        if supervised && owed {
            // A full list (16 injections and no stop) forgets the oldest.
            let slot = self.pending.iter().position(Option::is_none).unwrap_or(0);
            self.pending[slot] = Some((n, i, self.cycle));
        }
    }

    /// A safe stop now: the reaction of every injection that owed one.
    fn settle_injections(&mut self) {
        for k in 0..self.pending.len() {
            let Some((n, injection, at)) = self.pending[k].take() else { continue };
            let cycles = self.cycle - at;
            if let Some(Some(r)) = self.record.injections.get_mut(n as usize) {
                r.reaction_cycles = Some(cycles);
            }
            if self.record.faults == 1 {
                self.record.reaction_cycles = Some(self.record.reaction_cycles.map_or(cycles, |c| c.min(cycles)));
            }
            self.event(EventKind::Reaction { injection, cycles, bound: self.reaction_bound });
        }
    }

    /// The slave's safe stop for `fault`: a hold at trusted positions when asked for and
    /// possible, else the quick stop.
    fn stop_slave(&mut self, fault: Option<Fault>) {
        self.hold = None;
        if self.slave_stop == SlaveStop::Hold && fault.is_some_and(|f| f.kind.feedback_trusted()) {
            match self.trusted.target(self.feedback_timeout) {
                Ok(target) => self.hold = Some(Hold::new(target, &self.hold_gains, &self.qd.slave)),
                Err(joint) => self.event(EventKind::HoldLost { joint }),
            }
        }
        if self.hold.is_none() {
            self.hw.quick_stop(Arm::Slave);
        }
    }

    /// The slave's commands in a safe stop: the hold's, while every joint's feedback stays
    /// trusted; otherwise torque off (the drives are in quick stop).
    fn safe_stop_slave(&mut self) {
        if self.hold.is_some() {
            if let Err(joint) = self.trusted.target(self.feedback_timeout) {
                self.hold = None;
                self.hw.quick_stop(Arm::Slave);
                self.event(EventKind::HoldLost { joint });
            }
        }
        match &mut self.hold {
            Some(h) => {
                let ff = self.controller.slave_hold_feedforward(h.target());
                self.cmd.slave_tau = h.torques(&self.fb.slave.q, &self.qd.slave, &ff, self.period_s);
                self.cmd.slave_position = *h.target();
            }
            None => {
                self.cmd.slave_tau = [0.0; 6];
                self.cmd.slave_position = self.fb.slave.q;
            }
        }
    }

    fn event(&mut self, kind: EventKind) {
        let e = Event { cycle: self.cycle, t_ns: self.t_ns, wall_ns: teleop_telemetry::wall_clock_ns(), kind };
        if let Some(p) = &mut self.outlets.events {
            p.push(e);
        }
    }

    fn on_transition(&mut self, from: TeleopState, to: TeleopState) {
        match to {
            TeleopState::Enabling => self.hw.enable(),
            TeleopState::Disabled => {
                self.hold = None;
                if from == TeleopState::Fault {
                    self.hw.fault_reset();
                    self.safety.clear();
                }
                self.hw.disable();
            }
            TeleopState::Fault => {
                let fault = self.sm.fault();
                self.stop_slave(fault);
                self.record.faults += 1;
                self.record.first_fault = self.record.first_fault.or(fault);
                if let Some(f) = fault {
                    self.event(EventKind::Fault(f));
                }
                self.settle_injections();
            }
            TeleopState::Aligned | TeleopState::Enabled => {}
        }
        if to.code() > self.record.furthest.code() && to != TeleopState::Fault {
            self.record.furthest = to;
        }
        self.event(EventKind::State { from, to });
    }

    fn switches(&mut self, t_s: f64) -> OperatorInputs {
        let scripted = match &mut self.script {
            Some(s) => s.inputs(t_s, self.sm.state()),
            None => OperatorInputs::default(),
        };
        let pick = |o: Option<bool>, s: bool| o.unwrap_or(s);
        OperatorInputs {
            enable: pick(self.overrides.enable, scripted.enable) && self.stopping.is_none(),
            deadman: pick(self.overrides.deadman, scripted.deadman),
            clutch: pick(self.overrides.clutch, scripted.clutch),
        }
    }

    fn filter_velocities(&mut self) {
        let a = self.alpha;
        for (f, arm) in [(&mut self.qd.master, &self.fb.master), (&mut self.qd.slave, &self.fb.slave)] {
            for j in 0..6 {
                // A non-finite reading is passed through, so the NaN guard sees it.
                f[j] =
                    if arm.qd[j].is_finite() && f[j].is_finite() { f[j] + a * (arm.qd[j] - f[j]) } else { arm.qd[j] };
            }
        }
    }

    fn push_sample(&mut self, t: &LoopTiming) {
        let Some(p) = &mut self.outlets.samples else { return };
        let (fb, out, cmd) = (&self.fb, &self.out, &self.cmd);
        p.push(Sample {
            cycle: t.cycle,
            t_ns: self.t_ns,
            wall_ns: teleop_telemetry::wall_clock_ns(),
            state: self.sm.state(),
            enable: self.inputs.enable,
            deadman: self.inputs.deadman,
            clutch: self.inputs.clutch,
            fault: self.sm.fault(),
            inputs: self.tick,
            slave_tau: cmd.slave_tau,
            master_tau: cmd.master_tau,
            out: *out,
            latency_ns: t.latency_ns,
            misses: t.misses,
            consecutive_misses: t.consecutive_misses,
            malformed_pdos: fb.health.malformed,
            send_failures: fb.health.send_failures,
        });
    }
}

impl<H: Hardware> CycleTask for Teleop<H> {
    fn cycle(&mut self, t: &LoopTiming) -> Control {
        self.cycle = t.cycle;
        self.t_ns = t.wake_ns - t.start_ns;
        let now_us = t.since_start_us();
        while let Some(c) = self.outlets.commands.as_mut().and_then(Consumer::pop) {
            self.command(c);
        }
        while let Some(r) = self.outlets.requests.as_mut().and_then(Consumer::pop) {
            self.request(r);
        }
        while let Some(&(_, i)) = self.schedule.get(self.next_injection).filter(|s| s.0 <= t.cycle) {
            self.next_injection += 1;
            self.command(Command::Inject(i));
        }
        let stop_now = self.stop.load(Ordering::Relaxed) || self.stop_at_cycle.is_some_and(|c| t.cycle >= c);
        if stop_now && self.stopping.is_none() {
            self.stopping = Some(self.shutdown_cycles);
            self.event(EventKind::Stopping);
            self.hw.disable();
        }

        // read
        self.hw.read(now_us, &mut self.fb);
        self.filter_velocities();
        self.trusted.update(&self.fb.slave.q, &self.fb.slave.fresh);

        // update
        // The script runs on the loop's cycle clock, which is the virtual rig's plants' clock
        // (they step once per cycle): a stall of the host must not shift the clutch against
        // the operator's hand, or each press indexes the slave by a different stick travel.
        self.inputs = self.switches(t.cycle as f64 * self.period_s);
        let state = self.sm.state();
        // In a safe stop the controller is off: a hold is the cycle's own (`safe_stop_slave`).
        let (enable, clutch) = match state {
            TeleopState::Aligned => (true, true),
            TeleopState::Enabled => (true, self.inputs.clutch),
            _ => (false, false),
        };
        self.tick = TickInputs {
            master_q: self.fb.master.q,
            master_qd: self.qd.master,
            slave_theta: self.fb.slave.q,
            slave_thetad: self.qd.slave,
            enable,
            clutch,
            // The last complete reading (zero without a sensor): held while the sensor is late
            // within its timeout; past it, or clipped, the safety monitor stops the rig (master
            // torques zero, the slave held or quick-stopped), so no stale or clipped force is
            // reflected beyond that.
            slave_ft: self.fb.ft.wrench,
        };
        self.out = self.controller.step(&self.tick);
        self.cmd = HwCommands {
            master_tau: self.out.master_tau,
            slave_tau: self.out.slave_tau,
            slave_position: self.out.slave_theta_des,
            master_position: self.fb.master.q,
        };
        let mut following = [0.0; 6];
        for j in 0..6 {
            following[j] = self.out.slave_theta_des[j] - self.fb.slave.q[j];
        }
        let non_finite = self.out.status.contains(Status::NON_FINITE_INPUT);
        let fault = self.safety.check(state, t, &self.fb, &self.cmd, non_finite, &following);
        let si = StateInputs {
            enable: self.inputs.enable,
            deadman: self.inputs.deadman,
            reset: core::mem::take(&mut self.pending_reset),
            drives_ready: self.safety.drives_ready(&self.fb),
            fault,
        };
        if let Some(to) = self.sm.step(t.cycle, &si, self.align_cycles, self.enable_timeout_cycles) {
            self.on_transition(state, to);
        }
        let state = self.sm.state();
        match state {
            TeleopState::Aligned | TeleopState::Enabled => {}
            TeleopState::Fault => {
                // Safe stop: no torque on the master; the slave holds only when allowed.
                self.cmd.master_tau = [0.0; 6];
                self.safe_stop_slave();
            }
            TeleopState::Disabled | TeleopState::Enabling => {
                self.cmd.master_tau = [0.0; 6];
                self.cmd.slave_tau = [0.0; 6];
                self.cmd.slave_position = self.fb.slave.q;
            }
        }
        if state == TeleopState::Enabled {
            self.record.enabled_cycles += 1;
        }
        // A NaN never reaches a drive, whatever the state.
        for v in self.cmd.master_tau.iter_mut().chain(self.cmd.slave_tau.iter_mut()) {
            if !v.is_finite() {
                *v = 0.0;
            }
        }
        for (p, q) in self.cmd.slave_position.iter_mut().zip(self.fb.slave.q) {
            if !p.is_finite() {
                *p = if q.is_finite() { q } else { 0.0 };
            }
        }

        // write
        self.hw.write(&self.cmd);

        if t.cycle.is_multiple_of(self.decimation) {
            self.push_sample(t);
        }
        match &mut self.stopping {
            Some(0) => Control::Stop,
            Some(n) => {
                *n -= 1;
                Control::Continue
            }
            None => Control::Continue,
        }
    }

    fn finished(&mut self, latency_ns: u64, period_ns: u64, work_ns: u64, missed: bool) {
        if let Some(p) = &mut self.outlets.timing {
            let c = |v: u64| v.min(u64::from(u32::MAX)) as u32;
            p.push(TimingSample { latency_ns: c(latency_ns), period_ns: c(period_ns), work_ns: c(work_ns), missed });
        }
    }
}
