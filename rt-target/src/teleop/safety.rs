//! The safety monitor: every cycle it checks the drives, the buses, the feedback, the
//! controller's outputs and the loop's timing, and names the first fault it finds. The reaction
//! (the safe stop) is the cycle's business; this only detects. Allocation-free.

use super::config::SafetySettings;
use super::state::TeleopState;
use crate::bus::description::{Arm, BusDescription, PerArm};
use crate::hw::{HwCommands, HwFeedback};
use crate::rt::LoopTiming;

/// What went wrong.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaultKind {
    /// The drives could not be booted (NMT, SDO configuration, enable).
    BootFailed,
    /// Enabling took longer than allowed.
    EnableTimeout,
    /// A CAN controller went bus-off.
    BusOff,
    /// No heartbeat from a drive within its consumer timeout.
    HeartbeatLost,
    /// No feedback (TPDO) from a drive for too many cycles.
    FeedbackLost,
    /// A drive reports Fault (its EMCY code in `code`).
    DriveFault,
    /// A drive left "operation enabled" by itself.
    DriveNotEnabled,
    /// A drive's NMT state is wrong (rebooted: its configuration is lost; stopped).
    NmtLost,
    /// A NaN or infinite number in the feedback or the controller's outputs.
    NonFinite,
    /// A joint beyond its position limit.
    PositionLimit,
    /// A joint faster than its limit.
    VelocityLimit,
    /// A torque held at its limit for too long.
    TorqueLimit,
    /// The slave too far from its target.
    FollowingError,
    /// Too many missed deadlines in a row.
    Overruns,
    /// With force feedback on: no complete reading from the wrist sensor for its timeout (or
    /// its heartbeat or NMT state lost).
    FtSensorLost,
    /// With force feedback on: the wrist sensor's reading is clipped at its range.
    FtSaturated,
}

impl FaultKind {
    /// The name used in telemetry and logs.
    pub fn name(self) -> &'static str {
        match self {
            FaultKind::BootFailed => "boot_failed",
            FaultKind::EnableTimeout => "enable_timeout",
            FaultKind::BusOff => "bus_off",
            FaultKind::HeartbeatLost => "heartbeat_lost",
            FaultKind::FeedbackLost => "feedback_lost",
            FaultKind::DriveFault => "drive_fault",
            FaultKind::DriveNotEnabled => "drive_not_enabled",
            FaultKind::NmtLost => "nmt_lost",
            FaultKind::NonFinite => "non_finite",
            FaultKind::PositionLimit => "position_limit",
            FaultKind::VelocityLimit => "velocity_limit",
            FaultKind::TorqueLimit => "torque_limit",
            FaultKind::FollowingError => "following_error",
            FaultKind::Overruns => "overruns",
            FaultKind::FtSensorLost => "ft_sensor_lost",
            FaultKind::FtSaturated => "ft_saturated",
        }
    }

    /// True when the slave's feedback can still be trusted, so that it may hold position
    /// instead of quick-stopping. A lost or clipped wrist sensor leaves the joints' feedback
    /// as it was.
    pub fn feedback_trusted(self) -> bool {
        matches!(
            self,
            FaultKind::PositionLimit
                | FaultKind::VelocityLimit
                | FaultKind::TorqueLimit
                | FaultKind::FollowingError
                | FaultKind::FtSensorLost
                | FaultKind::FtSaturated
        )
    }
}

/// A fault, with where and how much.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Fault {
    /// What.
    pub kind: FaultKind,
    /// The arm concerned, if one.
    pub arm: Option<Arm>,
    /// The joint concerned (1..=6), 0 if none.
    pub joint: u8,
    /// The drive concerned, 0 if none.
    pub node: u8,
    /// The value that broke the limit (cycles, rad, rad/s, N·m...).
    pub value: f64,
    /// The limit.
    pub limit: f64,
    /// A code: the EMCY error code of a drive fault, the bus of a bus-off.
    pub code: u32,
    /// The cycle it was detected in.
    pub cycle: u64,
}

impl Fault {
    /// A fault of `kind` without details.
    pub fn new(kind: FaultKind, cycle: u64) -> Fault {
        Fault { kind, arm: None, joint: 0, node: 0, value: 0.0, limit: 0.0, code: 0, cycle }
    }

    fn at(kind: FaultKind, cycle: u64, arm: Arm, joint: usize, node: u8, value: f64, limit: f64) -> Fault {
        Fault { kind, arm: Some(arm), joint: joint as u8 + 1, node, value, limit, code: 0, cycle }
    }
}

impl core::fmt::Display for Fault {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        write!(f, "{}", self.kind.name())?;
        if let Some(arm) = self.arm {
            write!(f, " {} joint {}", arm.name(), self.joint)?;
        }
        if self.node != 0 {
            write!(f, " (node {})", self.node)?;
        }
        match self.kind {
            FaultKind::DriveFault => write!(f, " EMCY {:04X}", self.code)?,
            FaultKind::BusOff => write!(f, " bus {}", self.code)?,
            FaultKind::BootFailed | FaultKind::EnableTimeout | FaultKind::NmtLost | FaultKind::DriveNotEnabled => {}
            FaultKind::HeartbeatLost | FaultKind::FtSaturated => {}
            _ => write!(f, ": {:.6} beyond {:.6}", self.value, self.limit)?,
        }
        write!(f, " at cycle {}", self.cycle)
    }
}

impl SafetyMonitor {
    /// The wrist sensor's faults, when watched: silent past its timeout (counted as the drives'
    /// feedback is), its heartbeat or NMT state lost, or (while the rig runs) clipped.
    fn check_ft_sensor(&mut self, fb: &HwFeedback, live: bool, cycle: u64) -> Option<Fault> {
        let timeout = self.ft_timeout?;
        let (ft, h) = (&fb.ft, &fb.health);
        self.ft_missed = if ft.fresh { 0 } else { self.ft_missed.saturating_add(1) };
        let lost = self.ft_missed > timeout || h.silent.contains(ft.node) || h.nmt_problem.contains(ft.node);
        let kind = if lost {
            FaultKind::FtSensorLost
        } else if live && ft.saturated {
            FaultKind::FtSaturated
        } else {
            return None;
        };
        let mut f = Fault::new(kind, cycle);
        (f.node, f.value, f.limit) = (ft.node, f64::from(self.ft_missed), f64::from(timeout));
        Some(f)
    }
}

/// Per-joint limits of one arm, from the bus description.
#[derive(Clone, Copy, Debug)]
struct ArmLimits {
    position_min: [f64; 6],
    position_max: [f64; 6],
    torque_max: [f64; 6],
}

/// The monitor and its counters.
#[derive(Clone, Debug)]
pub struct SafetyMonitor {
    settings: SafetySettings,
    limits: PerArm<ArmLimits>,
    missed: PerArm<[u32; 6]>,
    saturated: PerArm<[u32; 6]>,
    /// The wrist sensor's timeout (cycles), when force feedback relies on it.
    ft_timeout: Option<u32>,
    ft_missed: u32,
}

impl SafetyMonitor {
    /// A monitor with these settings and the joint limits of `desc`.
    pub fn new(settings: SafetySettings, desc: &BusDescription) -> SafetyMonitor {
        let blank = ArmLimits { position_min: [f64::MIN; 6], position_max: [f64::MAX; 6], torque_max: [f64::MAX; 6] };
        let mut limits = PerArm { master: blank, slave: blank };
        for n in desc.buses.iter().flat_map(|b| &b.nodes) {
            let l = &mut limits[n.arm];
            let j = usize::from(n.joint - 1);
            (l.position_min[j], l.position_max[j], l.torque_max[j]) =
                (n.limits.position_min, n.limits.position_max, n.limits.torque_max);
        }
        SafetyMonitor {
            settings,
            limits,
            missed: PerArm::default(),
            saturated: PerArm::default(),
            ft_timeout: None,
            ft_missed: 0,
        }
    }

    /// Watches the wrist sensor of `desc` too (force feedback reflects it): its silence for
    /// its `timeout_cycles` and a clipped reading are faults. Without a sensor, nothing.
    pub fn watching_ft_sensor(mut self, desc: &BusDescription) -> SafetyMonitor {
        self.ft_timeout = desc.ft_sensor().map(|(_, s)| s.timeout_cycles);
        self
    }

    /// Forgets the counters (after a reset).
    pub fn clear(&mut self) {
        self.missed = PerArm::default();
        self.saturated = PerArm::default();
        self.ft_missed = 0;
    }

    /// True when every drive is enabled and its feedback is fresh, finite and within limits:
    /// what "aligned" waits for.
    pub fn drives_ready(&self, fb: &HwFeedback) -> bool {
        fb.health.running
            && Arm::BOTH.iter().all(|&a| {
                let (arm, l) = (fb.arm(a), &self.limits[a]);
                (0..6).all(|j| {
                    arm.enabled[j]
                        && arm.fresh[j]
                        && arm.q[j].is_finite()
                        && arm.qd[j].is_finite()
                        && (l.position_min[j]..=l.position_max[j]).contains(&arm.q[j])
                })
            })
    }

    /// The first fault this cycle, if any. `state`: where the rig is (fewer checks while it is
    /// disabled); `commands`: what the cycle is about to send (before the safe stop);
    /// `status`: the controller core's status bits; `following_error`: `theta_des - theta`.
    pub fn check(
        &mut self,
        state: TeleopState,
        timing: &LoopTiming,
        fb: &HwFeedback,
        commands: &HwCommands,
        core_non_finite: bool,
        following_error: &[f64; 6],
    ) -> Option<Fault> {
        let cycle = timing.cycle;
        let s = self.settings;
        if state == TeleopState::Fault {
            return None;
        }
        if timing.consecutive_misses >= s.overrun_limit {
            let mut f = Fault::new(FaultKind::Overruns, cycle);
            (f.value, f.limit) = (f64::from(timing.consecutive_misses), f64::from(s.overrun_limit));
            return Some(f);
        }
        if state == TeleopState::Disabled {
            self.missed = PerArm::default();
            self.ft_missed = 0;
            return None;
        }
        let h = &fb.health;
        if let Some(e) = h.boot_error {
            let mut f = Fault::new(FaultKind::BootFailed, cycle);
            use crate::canopen::BootError;
            if let BootError::Sdo { node, .. } | BootError::Mismatch { node, .. } | BootError::Unusable { node, .. } = e
            {
                f.node = node;
            }
            return Some(f);
        }
        if !h.running {
            self.missed = PerArm::default();
            self.ft_missed = 0;
            return None;
        }
        if let Some(bus) = h.bus_off {
            let mut f = Fault::new(FaultKind::BusOff, cycle);
            f.code = u32::from(bus);
            return Some(f);
        }
        let live = matches!(state, TeleopState::Aligned | TeleopState::Enabled);
        for a in Arm::BOTH {
            let arm = fb.arm(a);
            for j in 0..6 {
                let node = arm.node[j];
                self.missed[a][j] = if arm.fresh[j] { 0 } else { self.missed[a][j] + 1 };
                if self.missed[a][j] > s.feedback_timeout_cycles {
                    let (v, l) = (f64::from(self.missed[a][j]), f64::from(s.feedback_timeout_cycles));
                    return Some(Fault::at(FaultKind::FeedbackLost, cycle, a, j, node, v, l));
                }
                if h.silent.contains(node) {
                    return Some(Fault::at(FaultKind::HeartbeatLost, cycle, a, j, node, 0.0, 0.0));
                }
                if h.faulted.contains(node) {
                    let mut f = Fault::at(FaultKind::DriveFault, cycle, a, j, node, 0.0, 0.0);
                    f.code = h.emcy.filter(|(n, _)| *n == node).map_or(0, |(_, e)| u32::from(e.code));
                    return Some(f);
                }
                if h.nmt_problem.contains(node) {
                    return Some(Fault::at(FaultKind::NmtLost, cycle, a, j, node, 0.0, 0.0));
                }
                if live && !arm.enabled[j] {
                    return Some(Fault::at(FaultKind::DriveNotEnabled, cycle, a, j, node, 0.0, 0.0));
                }
            }
        }
        if let Some(f) = self.check_ft_sensor(fb, live, cycle) {
            return Some(f);
        }
        if !live {
            return None;
        }
        let finite = |xs: &[f64; 6]| xs.iter().all(|x| x.is_finite());
        if core_non_finite
            || !Arm::BOTH.iter().all(|&a| finite(&fb.arm(a).q) && finite(&fb.arm(a).qd))
            || !finite(&commands.master_tau)
            || !finite(&commands.slave_tau)
            || !finite(&commands.slave_position)
        {
            return Some(Fault::new(FaultKind::NonFinite, cycle));
        }
        let vmax = PerArm { master: &s.master_velocity_max, slave: &s.slave_velocity_max };
        let taus = PerArm { master: &commands.master_tau, slave: &commands.slave_tau };
        for a in Arm::BOTH {
            let (arm, l) = (fb.arm(a), &self.limits[a]);
            for j in 0..6 {
                let (q, node) = (arm.q[j], arm.node[j]);
                if q < l.position_min[j] || q > l.position_max[j] {
                    let limit = if q < l.position_min[j] { l.position_min[j] } else { l.position_max[j] };
                    return Some(Fault::at(FaultKind::PositionLimit, cycle, a, j, node, q, limit));
                }
                if arm.qd[j].abs() > vmax[a][j] {
                    return Some(Fault::at(FaultKind::VelocityLimit, cycle, a, j, node, arm.qd[j], vmax[a][j]));
                }
                let at_limit = taus[a][j].abs() >= l.torque_max[j];
                self.saturated[a][j] = if at_limit { self.saturated[a][j] + 1 } else { 0 };
                if self.saturated[a][j] > s.torque_saturation_cycles {
                    return Some(Fault::at(FaultKind::TorqueLimit, cycle, a, j, node, taus[a][j], l.torque_max[j]));
                }
            }
        }
        for j in 0..6 {
            if following_error[j].abs() > s.following_error_max[j] {
                let (v, l) = (following_error[j], s.following_error_max[j]);
                return Some(Fault::at(FaultKind::FollowingError, cycle, Arm::Slave, j, fb.slave.node[j], v, l));
            }
        }
        None
    }
}
