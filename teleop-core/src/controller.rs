//! The controller tick: the paper's Fig. 10 as one function.
//!
//! Slave path: master encoders → master FK → mapping (`G_p`, orientation) → slave IK →
//! five-bar → one PID per actuator → actuator torques.
//! Master path: virtual walls (`F = K1 dr n + K2 V n`) and free-space damping → `J^T F` →
//! plus friction compensation → master joint torques.
//!
//! Gravity: the master's joint torques include `(1 - c) g(q)` of its nominal model (`c` the
//! fraction its counterweights carry, `master_counterbalance`), and the slave's PIDs get a
//! feed-forward of gravity (arm and payload) or the full inverse dynamics
//! ([`SlaveFeedForward`]), both from the `dynamics` of the arms' data files ([`ArmModels`]).
//!
//! Teleoperation modes, and what each arm does in them:
//! - [`Mode::Enabled`]: the slave follows the mapped master; the master renders walls, damping,
//!   friction compensation and gravity compensation.
//! - [`Mode::Clutched`] (`clutch = true`), or a target the slave cannot take (unreachable,
//!   beyond a joint limit): the slave holds its last target; the master moves freely (no walls).
//!   Releasing the clutch re-anchors at the held target.
//! - [`Mode::Disabled`] (`enable = false`): the slave holds the pose it was measured at when the
//!   controller was disabled (PID with feed-forward on that target); the master gets only its
//!   gravity compensation, free-space damping and static friction, so the stick stays where the
//!   hand left it.
//!
//! In every mode the master's virtual static friction ([`Stiction`], `master_stiction`) holds
//! each joint near rest against what the gravity model misses, up to a breakaway torque.
//!   Enabling re-anchors the mapping at the held pose, so nothing moves.
//!
//! A gain or mode change re-anchors too, so `X_sd` never jumps. Non-finite inputs give zero
//! torques on both arms, [`Status::NON_FINITE_INPUT`] and, once the inputs are good again, a
//! hold at the pose then measured (a hold only ever holds a target taken from trusted
//! feedback); so do measurements no arm can produce (outside its joint range plus margin, or
//! faster than its largest rate), with [`Status::IMPLAUSIBLE_INPUT`].
//!
//! The tick allocates nothing, locks nothing and logs nothing.

use crate::control::{FrictionCompensation, Pid, PidGains, Stiction, StictionSettings};
use crate::force::{ContactEstimate, ForceFeedback, PassivityController};
use crate::guidance::{
    stick_damping, stick_damping_exceeds, Approach, PassivityReport, WallEnergy, WallError, WallSet, WallSpec,
};
use crate::kinematics::{Calibration, Chula3, IkError, MasterArm, MasterState};
use crate::mapping::{Mapping, MappingFrames, OrientationMode, PositionGain};
use crate::math::{rot_to_row_major, rotation_angle, Pose, Vec3};
pub use crate::tick::{Mode, Status, TickInputs, TickOutputs};
use serde::Deserialize;

mod dynamics;
mod feedback;
use feedback::ReflectionGains;
mod snapshot;
pub use dynamics::{ArmModels, SlaveFeedForward};
pub use snapshot::{Snapshot, StateVisitor};

/// Master free-space damping.
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MasterDamping {
    /// On the stick's linear velocity, N·s/m.
    pub translational: f64,
    /// On the stick's angular velocity, N·m·s/rad.
    pub rotational: f64,
}

/// The slave-side constraint of the walls ([`crate::guidance::set`]).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlaveConstraint {
    /// The slave's target is the walls' proxy, not the stick's image.
    pub enabled: bool,
    /// How fast a target that is not yet at the proxy is brought to it, m/s.
    pub entry_speed: f64,
}

impl Default for SlaveConstraint {
    fn default() -> Self {
        SlaveConstraint { enabled: true, entry_speed: 0.05 }
    }
}

/// Controller settings (the `data/controller.json` file).
#[derive(Clone, Copy, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerParams {
    /// Free text for people editing the file.
    #[serde(default)]
    pub notes: serde::de::IgnoredAny,
    /// Sample period, s.
    pub ts: f64,
    /// Position gain `G_p` (scalar).
    pub gp: f64,
    /// Orientation gain `G_r`; `null` follows `G_p` as in the paper.
    pub gr: Option<f64>,
    /// The orientation mapping (its code in the file: 1 paper Z-Y-Z, 2 SO(3)).
    pub orientation_mode: OrientationMode,
    /// One PID per slave actuator.
    pub slave_pid: [PidGains; 6],
    /// Master friction compensation.
    pub master_friction: FrictionCompensation,
    /// The master's virtual static friction (holds the stick against what the gravity model
    /// misses).
    pub master_stiction: StictionSettings,
    /// Master free-space damping.
    pub master_damping: MasterDamping,
    /// Physical damping at the stick that the joint friction model (`master_friction`) does
    /// not hold (a damper on the handle, say), N·s/m; added to the joints' damping mapped to
    /// the stick for the walls' passivity check. 0 when the model holds all there is.
    pub device_damping: f64,
    /// Damping of the least-squares solve for the slave's reference joint rates.
    pub reference_rate_damping: f64,
    /// Whether the master's joint torques include its gravity compensation.
    pub master_gravity_compensation: bool,
    /// The fraction of the master's gravity torque its counterweights already carry (0..1):
    /// the compensation adds the rest, `(1 - c) g(q)`.
    pub master_counterbalance: f64,
    /// The slave PIDs' feed-forward.
    pub slave_feedforward: SlaveFeedForward,
    /// The payload the controller assumes at the slave's tool point, kg.
    pub slave_payload: f64,
    /// The mapping frames of the Z-Y-Z orientation mode (absent: identity, the paper's angles).
    #[serde(default)]
    pub mapping: MappingFrames,
    /// The arms' kinematic calibration, applied on top of their data files' geometry (absent:
    /// none, the nominal geometry).
    #[serde(default)]
    pub calibration: Calibration,
    /// The walls' slave-side constraint (absent: on, at 0.05 m/s).
    #[serde(default)]
    pub slave_constraint: SlaveConstraint,
    /// Force feedback from the slave's wrist sensor (absent: off, the paper).
    #[serde(default)]
    pub force_feedback: ForceFeedback,
}

#[cfg(feature = "std")]
impl crate::params::DataFile for ControllerParams {
    const RANGES: &'static [crate::params::FieldRange] = {
        use crate::params::range;
        &crate::params::join::<34, 6, 40>(
            [
                range("ts", 1e-5, 1.0),
                range("gp", 0.01, 100.0),
                range("gr", -100.0, 100.0),
                // The codes of OrientationMode (a test holds them to its table).
                range("orientation_mode", 1.0, 2.0),
                range("kp", 0.0, 1e6),
                range("ki", 0.0, 1e7),
                range("kd", 0.0, 1e5),
                range("tf", 0.0, 1.0),
                range("setpoint_rate_weight", 0.0, 1.0),
                range("integral_limit", 0.0, 1e4),
                range("output_limit", 0.0, 1e4),
                range("fraction", 0.0, 1.5),
                range("coulomb", 0.0, 100.0),
                range("viscous", 0.0, 100.0),
                range("smoothing_velocity", 0.0, 10.0),
                range("stiffness", 0.0, 1e5),
                range("damping", 0.0, 1e3),
                range("breakaway", 0.0, 100.0),
                range("translational", 0.0, 1e4),
                range("rotational", 0.0, 1e3),
                range("device_damping", 0.0, 1e4),
                // A damping of the least-squares solve well above the Jacobian's singular values
                // (about 1 m, 1 rad) only slows the reference rates; a huge one overflows.
                range("reference_rate_damping", 0.0, 10.0),
                range("master_counterbalance", 0.0, 1.0),
                // The codes of SlaveFeedForward (a test holds them to its table).
                range("slave_feedforward", 0.0, 2.0),
                range("slave_payload", 0.0, 20.0),
                // Entries of rotation matrices (MappingFrame checks that they are one).
                range("frame_m", -1.0, 1.0),
                range("frame_s", -1.0, 1.0),
                // Below 1 mm/s a slave beyond a wall takes minutes to come in; above 1 m/s it
                // is thrown.
                range("entry_speed", 1e-3, 1.0),
                // The codes of FeedbackMode (a test holds them to its table).
                range("mode", 0.0, 2.0),
                range("kf", 0.0, 100.0),
                range("payload_com", -0.5, 0.5),
                range("cutoff", 1.0, 1e4),
                range("max_damping", 0.0, 1e4),
                range("contact_damping", 0.0, 1e3),
            ],
            crate::kinematics::calibration::RANGES,
        )
    };
}

/// Why a parameter change was refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ParamError {
    /// A non-finite or out-of-range number.
    Invalid(&'static str),
    /// A wall that cannot be built.
    Wall(WallError),
}

impl core::fmt::Display for ParamError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            ParamError::Invalid(why) => f.write_str(why),
            ParamError::Wall(e) => write!(f, "{e}"),
        }
    }
}

/// The controller: kinematics of both arms, the mapping, the walls, the PIDs and the state
/// that carries from tick to tick.
#[derive(Clone, Debug)]
pub struct Controller {
    master: MasterArm,
    slave: Chula3,
    params: ControllerParams,
    mapping: Mapping,
    walls: WallSet,
    pids: [Pid; 6],
    mode: Mode,
    reanchor: bool,
    /// The damping the walls and the free-space damper need, `K1 T / 2 + |K2| + B`, N·s/m.
    wall_damping_needed: f64,
    wall_energy: WallEnergy,
    /// The slave's target joint angles (the mapped target, or the pose held).
    q_des: [f64; 6],
    /// Whether `q_des` is a target the PIDs hold: false until the first good tick, and after
    /// a fault (the next good tick takes the measured pose).
    holding: bool,
    /// The reference actuator rates of the last tick (the inverse dynamics' accelerations).
    thetad_des: [f64; 6],
    models: ArmModels,
    stiction: Stiction,
    /// The slave target's approach to the walls' proxy.
    approach: Approach,
    /// The contact force estimate from the wrist sensor.
    contact: ContactEstimate,
    /// The force-feedback channel's passivity observer and controller.
    passivity: PassivityController,
    /// What the reflection takes from the settings and the gain, kept while they stay.
    reflection: ReflectionGains,
}

fn arr3(v: &Vec3) -> [f64; 3] {
    [v.x, v.y, v.z]
}

fn all_finite(xs: &[f64]) -> bool {
    xs.iter().all(|v| v.is_finite())
}

/// Checks settings; returns the orientation mode they name.
fn validate(p: &ControllerParams) -> Result<OrientationMode, ParamError> {
    let mode = p.orientation_mode;
    if !(p.ts.is_finite() && p.ts > 0.0) {
        return Err(ParamError::Invalid("ts must be finite and > 0"));
    }
    if !p.gp.is_finite() || p.gp == 0.0 {
        return Err(ParamError::Invalid("Gp must be finite and non-zero"));
    }
    if p.gr.is_some_and(|g| !g.is_finite()) {
        return Err(ParamError::Invalid("Gr must be finite"));
    }
    let pid_ok = p.slave_pid.iter().all(|g| {
        [g.kp, g.ki, g.kd, g.tf, g.setpoint_rate_weight, g.integral_limit, g.output_limit]
            .iter()
            .all(|v| v.is_finite() && *v >= 0.0)
    });
    if !pid_ok {
        return Err(ParamError::Invalid("PID gains and limits must be finite and >= 0"));
    }
    if !p.master_stiction.valid() {
        return Err(ParamError::Invalid("master stiction numbers must be finite and >= 0"));
    }
    if !(p.master_counterbalance.is_finite() && (0.0..=1.0).contains(&p.master_counterbalance)) {
        return Err(ParamError::Invalid("master counterbalance must be within [0, 1]"));
    }
    if !p.calibration.is_valid() {
        return Err(ParamError::Invalid(
            "calibration: every length correction within 10 mm, every zero offset within 0.1 rad, all finite",
        ));
    }
    let rest = [
        p.master_friction.fraction,
        p.master_damping.translational,
        p.master_damping.rotational,
        p.device_damping,
        p.reference_rate_damping,
        p.slave_constraint.entry_speed,
    ];
    if !rest.iter().all(|v| v.is_finite() && *v >= 0.0) {
        return Err(ParamError::Invalid("friction fraction, dampings, entry speed must be finite and >= 0"));
    }
    let ff = &p.force_feedback;
    let ff_ok = [ff.kf, ff.max_damping, ff.contact_damping].iter().all(|v| v.is_finite() && *v >= 0.0)
        && ff.cutoff.is_finite()
        && ff.cutoff > 0.0
        && all_finite(&ff.payload_com);
    if !ff_ok {
        return Err(ParamError::Invalid(
            "force feedback: Kf and the dampings finite and >= 0, the cut-off > 0, the payload's centre finite",
        ));
    }
    Ok(mode)
}

impl Controller {
    /// A controller for these arms with these settings (the arms calibrated with the settings'
    /// `calibration`, in place of any they had); disabled until the first tick with
    /// `enable = true`.
    pub fn new(master: MasterArm, slave: Chula3, params: ControllerParams) -> Result<Self, ParamError> {
        let mode = validate(&params)?;
        let master = master.calibrated(&params.calibration.master);
        let slave = slave.calibrated(&params.calibration.slave);
        let gr = params.gr.unwrap_or(params.gp);
        let pids = params.slave_pid.map(Pid::new);
        let models = ArmModels::new(&master, &slave, params.slave_payload)?;
        let mut mapping = Mapping::new(PositionGain::scalar(params.gp), gr, mode);
        mapping.set_frames(&params.mapping);
        let mut c = Controller {
            master,
            slave,
            params,
            mapping,
            walls: WallSet::new(),
            pids,
            mode: Mode::Disabled,
            reanchor: true,
            wall_damping_needed: 0.0,
            wall_energy: WallEnergy::RESET,
            q_des: [0.0; 6],
            holding: false,
            thetad_des: [0.0; 6],
            models,
            stiction: Stiction::default(),
            approach: Approach::at(Vec3::zeros()),
            contact: ContactEstimate::default(),
            passivity: PassivityController::default(),
            reflection: ReflectionGains::default(),
        };
        c.configure_walls();
        Ok(c)
    }

    /// Gives the walls the settings' constraint and period, and re-derives their bound.
    fn configure_walls(&mut self) {
        self.walls.set_slave_constraint(self.params.slave_constraint.enabled);
        self.walls.set_period(self.params.ts);
        self.wall_damping_needed = self.damping_needed();
    }

    /// Replaces the settings between ticks, keeping the tick-to-tick state (PID memories,
    /// target, mode). The mapping takes the settings' `G_p`, `G_r` and orientation mode only
    /// where they differ from the settings in force, so gains given by
    /// [`set_gains`](Self::set_gains) (a matrix `G_p`, say) or a mode given by
    /// [`set_orientation_mode`](Self::set_orientation_mode) survive a change of, say, the PID
    /// gains. A change of the mapping re-anchors, so the target does not jump.
    pub fn set_params(&mut self, params: ControllerParams) -> Result<(), ParamError> {
        let mode = validate(&params)?;
        let gr = |p: &ControllerParams| p.gr.unwrap_or(p.gp);
        if params.gp != self.params.gp || gr(&params) != gr(&self.params) {
            self.mapping.set_gains(PositionGain::scalar(params.gp), gr(&params));
            self.reanchor = true;
        }
        if params.orientation_mode != self.params.orientation_mode {
            self.mapping.set_mode(mode);
            self.reanchor = true;
        }
        if params.calibration != self.params.calibration {
            // New geometry: the pose estimates move, so the mapping re-anchors.
            let master = self.master.calibrated(&params.calibration.master);
            let slave = self.slave.calibrated(&params.calibration.slave);
            self.models = ArmModels::new(&master, &slave, params.slave_payload)?;
            (self.master, self.slave) = (master, slave);
            self.reanchor = true;
        }
        if params.slave_payload != self.models.payload() {
            self.models.set_payload(params.slave_payload)?;
        }
        if !params.mapping.same_as(&self.params.mapping) {
            self.mapping.set_frames(&params.mapping);
            self.reanchor = true;
        }
        for (pid, g) in self.pids.iter_mut().zip(&params.slave_pid) {
            pid.gains = *g;
        }
        self.params = params;
        self.configure_walls();
        Ok(())
    }

    /// The shipped arms and settings of `data/`.
    #[cfg(feature = "std")]
    pub fn from_defaults() -> Self {
        use crate::params::defaults;
        Controller::new(MasterArm::new(defaults::master_arm()), Chula3::new(defaults::chula3()), defaults::controller())
            .expect("shipped controller.json is valid")
    }

    /// The master arm.
    pub fn master(&self) -> &MasterArm {
        &self.master
    }

    /// The slave arm.
    pub fn slave(&self) -> &Chula3 {
        &self.slave
    }

    /// The settings.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// The controller's model of the arms' dynamics.
    pub fn models(&self) -> &ArmModels {
        &self.models
    }

    /// The mapping (gains, mode, anchors).
    pub fn mapping(&self) -> &Mapping {
        &self.mapping
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Sets `G_p` (scalar or matrix) and `G_r`; re-anchors at the next tick.
    pub fn set_gains(&mut self, gp: PositionGain, gr: f64) -> Result<(), ParamError> {
        if !all_finite(gp.0.as_slice()) || gp.inverse().is_none() {
            return Err(ParamError::Invalid("Gp must be finite and invertible"));
        }
        if !gr.is_finite() {
            return Err(ParamError::Invalid("Gr must be finite"));
        }
        self.mapping.set_gains(gp, gr);
        self.reanchor = true;
        Ok(())
    }

    /// Sets the orientation mapping; re-anchors at the next tick.
    pub fn set_orientation_mode(&mut self, mode: OrientationMode) {
        self.mapping.set_mode(mode);
        self.reanchor = true;
    }

    /// Replaces the virtual walls (slave workspace).
    pub fn set_walls(&mut self, walls: &[WallSpec]) -> Result<(), ParamError> {
        let mut walls = WallSet::from_specs(walls).map_err(ParamError::Wall)?;
        walls.set_slave_constraint(self.walls.slave_constraint());
        // Other walls, a new energy account and proxy (the FMU sets its walls again with
        // every tunable change: the same walls keep theirs).
        if walls.iter().eq(self.walls.iter()) {
            walls.set_proxy_state(self.walls.proxy_state());
        } else {
            let stick = self.wall_energy.stick;
            self.wall_energy.reset(&stick);
        }
        self.walls = walls;
        self.configure_walls();
        Ok(())
    }

    /// The damping the walls' bound needs: theirs ([`WallSet::passivity`]) plus the
    /// free-space damper's, a sampled virtual damper on the same velocity as `K2`
    /// ([`crate::guidance::passivity`]).
    fn damping_needed(&self) -> f64 {
        self.walls.passivity(self.params.ts, 0.0).required + self.params.master_damping.translational
    }

    /// The walls' passivity at the master configuration with Jacobian `jacobian`: the bound's
    /// `b` is the joints' viscous damping left after friction compensation, mapped to the stick
    /// ([`stick_damping`], its smallest over directions), plus `device_damping`.
    pub fn wall_passivity(&self, jacobian: &nalgebra::Matrix6<f64>) -> PassivityReport {
        let b = stick_damping(jacobian, &self.params.master_friction.net_viscous()) + self.params.device_damping;
        let required = self.wall_damping_needed;
        PassivityReport { required, available: b, margin: b - required }
    }

    /// [`Controller::wall_passivity`]`.passive()`, as the tick asks it (no eigenvalue).
    fn walls_passive(&self, jacobian: &nalgebra::Matrix6<f64>) -> bool {
        let needed = self.wall_damping_needed - self.params.device_damping;
        stick_damping_exceeds(jacobian, &self.params.master_friction.net_viscous(), needed)
    }

    /// The walls in force.
    pub fn walls(&self) -> &WallSet {
        &self.walls
    }

    /// One tick of period `ts`.
    pub fn step(&mut self, inp: &TickInputs) -> TickOutputs {
        let finite = all_finite(&inp.master_q)
            && all_finite(&inp.master_qd)
            && all_finite(&inp.slave_theta)
            && all_finite(&inp.slave_thetad)
            // The wrist sensor counts only where force feedback reads it.
            && (self.params.force_feedback.mode == crate::force::FeedbackMode::Off || all_finite(&inp.slave_ft));
        if !finite {
            return self.fault_outputs(Status::NON_FINITE_INPUT);
        }
        let q_s = self.slave.five_bar().joints_from_actuators(&inp.slave_theta);
        if !(self.master.plausible(&inp.master_q, &inp.master_qd) && self.slave.plausible(&q_s, &inp.slave_thetad)) {
            return self.fault_outputs(Status::IMPLAUSIBLE_INPUT);
        }

        let ms = self.master.state(&inp.master_q, &inp.master_qd);
        let slave_frames = self.slave.chain().frames(&q_s);
        let slave_pose = slave_frames.tool;

        let mode = match (inp.enable, inp.clutch) {
            (false, _) => Mode::Disabled,
            (true, false) => Mode::Enabled,
            (true, true) => Mode::Clutched,
        };
        let mut out = TickOutputs {
            mode,
            x_m: arr3(&ms.pose.p),
            r_m: rot_to_row_major(&ms.pose.r),
            x_s: arr3(&slave_pose.p),
            r_s: rot_to_row_major(&slave_pose.r),
            ..TickOutputs::default()
        };
        // Walls only: without one nothing renders a force (and the free-space damper alone is
        // no wall).
        if !self.walls.is_empty() && !self.walls_passive(&ms.jacobian) {
            out.status |= Status::WALL_NOT_PASSIVE;
        }

        let was = self.mode;
        if !self.holding || (mode == Mode::Disabled && was != Mode::Disabled) {
            // A new hold, where the slave is measured now: bumpless (the PIDs restart at the
            // measured rates) when no target was held, keeping the PIDs' memories (the
            // integrators carry what the feed-forward misses) when disabling.
            self.q_des = q_s;
            if !self.holding {
                for (pid, rate) in self.pids.iter_mut().zip(inp.slave_thetad) {
                    pid.reset(rate);
                }
                self.thetad_des = [0.0; 6];
            }
            self.holding = true;
        }
        if mode == Mode::Disabled {
            self.reanchor = true;
        } else if was == Mode::Disabled || self.reanchor || (was == Mode::Clutched && mode == Mode::Enabled) {
            // Enabled from rest with a free tool: the sensor's bias now.
            if was == Mode::Disabled {
                self.take_sensor_bias();
            }
            self.contact.restart();
            self.passivity.reset();
            let held = self.slave.forward(&self.q_des);
            self.mapping.anchor(&ms.pose, &held);
            self.walls.reset_proxy();
            self.approach = Approach::at(held.p);
            // The walls' master-side surfaces moved: a new energy account.
            self.wall_energy.reset(&ms.pose.p);
            self.reanchor = false;
        }
        self.mode = mode;

        // Walls (only while the mapping is live): the master's force and, with the slave-side
        // constraint, the slave's position target.
        let contact = match mode {
            Mode::Enabled => Some(self.walls.evaluate(&ms.pose.p, &ms.v, &self.mapping.affine())),
            _ => None,
        };

        // Slave target.
        let mut ref_twist = None;
        let target = if mode == Mode::Enabled {
            let mapped = self.mapping.map(&ms.pose);
            if mapped.euler_degenerate {
                out.status |= Status::EULER_DEGENERATE;
            }
            let image = mapped.pose.p;
            out.x_mapped = arr3(&image);
            out.wall_proxy = out.x_mapped;
            let (p, v) = match contact.and_then(|c| c.slave) {
                Some(proxy) => {
                    out.wall_proxy = arr3(&proxy.position);
                    let entry = self.params.slave_constraint.entry_speed * self.params.ts;
                    let was = self.approach.target;
                    match self.approach.follow(&proxy.position, &image, entry) {
                        (p, true) => (p, (p - was) / self.params.ts),
                        (p, false) => (p, proxy.velocity),
                    }
                }
                None => {
                    self.approach.track(&image);
                    (image, self.mapping.affine().velocity_to_slave(&ms.v))
                }
            };
            let pose = Pose { p, r: mapped.pose.r };
            match self.slave.inverse(&pose, &self.q_des) {
                Ok(sol) => {
                    self.q_des = sol.q;
                    out.near = sol.near;
                    // The target's own angular velocity (not G_r w_m: in the Z-Y-Z mode the two
                    // differ, and the PIDs' rate term would fight the target).
                    let w = mapped.angular_rate * ms.w;
                    ref_twist = Some((v, w));
                }
                Err(e) => {
                    out.status |= match e {
                        IkError::JointLimits => Status::JOINT_LIMIT,
                        _ => Status::UNREACHABLE,
                    };
                    // The slave keeps its last target: the approach starts from there.
                    self.approach.target = self.slave.forward(&self.q_des).p;
                }
            }
            pose
        } else {
            self.slave.forward(&self.q_des)
        };
        if !out.near.is_empty() {
            out.status |= Status::NEAR_SINGULARITY;
        }
        out.x_sd = arr3(&target.p);
        if mode != Mode::Enabled {
            (out.x_mapped, out.wall_proxy) = (out.x_sd, out.x_sd);
        }
        out.r_sd = rot_to_row_major(&target.r);
        out.err_pos = (target.p - slave_pose.p).norm();
        out.err_rot = rotation_angle(&target.r, &slave_pose.r);

        // Slave PIDs on the actuators.
        // Reference rates from the mapped master twist, with the Jacobian at the measured
        // configuration (the target's, to within the tracking error; its frames are at hand).
        let qd_des = match ref_twist {
            Some((v, w)) => self.slave.joint_rates(&slave_frames, &v, &w, self.params.reference_rate_damping),
            None => [0.0; 6],
        };
        let five_bar = *self.slave.five_bar();
        let theta_des = five_bar.actuators_from_joints(&self.q_des);
        let thetad_des = five_bar.actuator_rates(&qd_des);
        let ts = self.params.ts;
        let u_ff = match self.params.slave_feedforward {
            SlaveFeedForward::None => [0.0; 6],
            SlaveFeedForward::Gravity => self.models.slave_gravity(&slave_frames),
            SlaveFeedForward::InverseDynamics => {
                let thetadd_des: [f64; 6] = core::array::from_fn(|i| (thetad_des[i] - self.thetad_des[i]) / ts);
                self.models.slave_inverse_dynamics(&self.q_des, &qd_des, &thetadd_des)
            }
        };
        self.thetad_des = thetad_des;
        for i in 0..6 {
            let o =
                self.pids[i].update(theta_des[i], thetad_des[i], inp.slave_theta[i], inp.slave_thetad[i], u_ff[i], ts);
            out.slave_tau[i] = o.u;
            if o.saturated {
                out.status |= Status::SLAVE_SATURATED;
            }
        }
        out.slave_theta_des = theta_des;
        out.slave_q_des = self.q_des;

        // Master: walls (only while the mapping is live), damping, friction compensation.
        let mut force = -ms.v * self.params.master_damping.translational;
        let moment = -ms.w * self.params.master_damping.rotational;
        let mut wall_force = Vec3::zeros();
        if let Some(contact) = contact {
            force += contact.force;
            wall_force = contact.force;
            out.wall_f = arr3(&contact.force);
            out.wall_contact = contact.contact;
            out.wall_penetration = contact.penetration;
        }
        out.wall_energy = self.wall_energy.update(&ms.pose.p, &wall_force);
        // Force feedback adds to the walls, through the same torque limits.
        force += self.reflect(inp, &slave_frames, &ms, mode, &mut out);
        let tau = self.master.joint_torques(&ms.jacobian, &force, &moment);
        let fc = match mode {
            // Disabled, the master's own friction helps the stick stay where it was left.
            Mode::Disabled => [0.0; 6],
            _ => self.params.master_friction.torques(&inp.master_qd),
        };
        let gravity = match self.params.master_gravity_compensation {
            true => self.models.master_gravity_at(&ms.frames).map(|g| g * (1.0 - self.params.master_counterbalance)),
            false => [0.0; 6],
        };
        let hold = match self.params.master_stiction.enabled {
            true => self.stiction.torques(&self.params.master_stiction.joints, &inp.master_q, &inp.master_qd),
            false => {
                self.stiction.release();
                [0.0; 6]
            }
        };
        let limits = &self.master.params.torque_limit;
        for i in 0..6 {
            let t = tau[i] + fc[i] + gravity[i] + hold[i];
            out.master_tau[i] = t.clamp(-limits[i], limits[i]);
            if out.master_tau[i] != t {
                out.status |= Status::MASTER_SATURATED;
            }
        }
        out
    }

    fn fault_outputs(&mut self, bits: Status) -> TickOutputs {
        self.mode = Mode::Disabled;
        self.reanchor = true;
        // The target held so far was not checked against this feedback: the next good tick
        // holds where the slave is then measured.
        self.holding = false;
        self.stiction.release();
        self.wall_energy.release();
        TickOutputs { status: bits, wall_energy: self.wall_energy.energy, ..TickOutputs::default() }
    }

    /// The feed-forward of a slave held at rest at actuator angles `theta`: its gravity (arm
    /// and assumed payload) unless the feed-forward is off. For holds outside the tick (the
    /// real-time target's safe stop), so they hold as the controller's own holds do.
    pub fn slave_hold_feedforward(&self, theta: &[f64; 6]) -> [f64; 6] {
        match self.params.slave_feedforward {
            SlaveFeedForward::None => [0.0; 6],
            _ => {
                let q = self.slave.five_bar().joints_from_actuators(theta);
                self.models.slave_gravity(&self.slave.chain().frames(&q))
            }
        }
    }

    /// The master's Cartesian state at `q`, `qd` (for reports and tests).
    pub fn master_state(&self, q: &[f64; 6], qd: &[f64; 6]) -> MasterState {
        self.master.state(q, qd)
    }

    /// The slave tool pose at actuator angles `theta`.
    pub fn slave_pose(&self, theta: &[f64; 6]) -> Pose {
        self.slave.forward_actuators(theta)
    }
}
