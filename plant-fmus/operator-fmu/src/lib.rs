//! The `operator` FMU: the scripted hand of `plant_fmus::models::Operator` as an FMI 2.0
//! co-simulation slave, with the variables of the interface contract (`docs/interface.md`), among them
//! `K_rot`, `B_rot`, `amplitude_rot`, `ramp`, `direction`, `axis`, `x0`, `R0`,
//! `start_at_stick` and the outputs `R_ref` and `deadman`.
//!
//! The hand force depends directly on the stick's state: `hand.F = K (x_ref - x) - B v`,
//! `hand.M = K_rot log(R_ref R^T) - B_rot w`, evaluated at the end of each step (time
//! `t + h`) with the inputs set before the step. The reference starts at the stick's pose as
//! given by the inputs when the first step is taken (`start_at_stick`, the default: no force
//! step at the start, whatever the master's `q0`), or at `x0`/`R0`. Hidden state saved with the
//! FMU state: the start time, whether the start pose is taken, and the start pose.
//!
//! The hand holds only a stick it can see: while the stick inputs are not a pose (non-finite,
//! or `R` not a rotation, as when an importer such as `fmpy.ssp.simulate_ssp` starts every
//! connection at 0), the hand lets go (`hand.F` = `hand.M` = 0, `deadman` = false) and the
//! reference waits for the first valid pose. `deadman` is the operator's enable switch, wired
//! to the controller's `enable`: the controller anchors its mapping when it turns true, at the
//! stick's real pose.
//!
//! The hand also lets go of stick inputs no master arm can produce: farther from the base than
//! the arm's reach, or faster than its joint rate limits allow (`master_arm.json`'s `plausible`).
//!
//! Data: `resources/operator.json` (script and hand; `plant-fmus/data/`) and
//! `resources/master_arm.json` (the master's reach and rate limits, bounding the stick inputs),
//! each read and checked at `fmi2Instantiate` (a missing or invalid file fails it); the
//! compiled-in copies only when the importer gives no resource location. The start values of
//! `x`, `R`, `x0` and `R0` are the compiled-in master's home (a model description is fixed).
// Scalar functions from the pure-Rust libm only (clippy.toml says why).
#![cfg_attr(not(test), deny(clippy::disallowed_methods))]

use modeldescription::codec::{Reader, Record, Writer};
use modeldescription::{export_fmi2, Declarations, DefaultExperiment, EnumType, Experiment};
use modeldescription::{Model, ModelInfo, Setup, StepError};
use plant_fmus::models::{defaults, HandWrench, Operator, OperatorData, StickState, Task};
use teleop_core::codes::Coded;
use teleop_core::kinematics::MasterArm;
use teleop_core::math::{rot_from_row_major, rot_to_row_major, Pose, Vec3};

/// The model's own FMU-state bytes: when and where the script started.
const STATE: Record = Record { tag: "operator state", version: 1 };

/// The grid the script's time is read on, s: far below any motion's time scale, far above the
/// rounding of communication points (10 s in 1 ms steps added up: about 1e-13 s).
const SCRIPT_TIME_RESOLUTION: f64 = 1e-9;

/// The FMU's values; [`Model::declare`] maps each variable to a field.
pub struct OperatorFmu {
    time: f64,
    x: [f64; 3],
    v: [f64; 3],
    r: [f64; 9],
    w: [f64; 3],
    task: i32,
    amplitude: f64,
    amplitude_rot: f64,
    period: f64,
    ramp: f64,
    k: f64,
    b: f64,
    k_rot: f64,
    b_rot: f64,
    force: f64,
    wander: f64,
    direction: [f64; 3],
    axis: [f64; 3],
    x0: [f64; 3],
    r0: [f64; 9],
    start_at_stick: bool,
    hand_f: [f64; 3],
    hand_m: [f64; 3],
    deadman: bool,
    x_ref: [f64; 3],
    r_ref: [f64; 9],
    /// The data file (its numbers are the parameters' start values; the rest is notes).
    base: OperatorData,
    /// The stick inputs a master arm can produce (from `master_arm.json`).
    stick_limits: StickLimits,
    /// Not variables: saved through `save_state`.
    t_start: f64,
    started: bool,
    start: Pose,
}

/// The master's home stick pose of the compiled-in `master_arm.json` (the start values of
/// `x`, `R`, `x0`, `R0`: the model description is fixed at build time).
fn master_home() -> Pose {
    let arm = teleop_core::params::defaults::master_arm();
    MasterArm::new(arm).forward(&arm.home)
}

/// Bounds of the stick inputs a master arm can produce, from its data: positions within its
/// reach, speeds within its reach times its joint rate limits (the sum over the joints: an
/// upper bound of any stick twist). Inputs beyond them are not a stick: the hand lets go.
#[derive(Clone, Copy, Debug)]
struct StickLimits {
    reach: f64,
    speed: f64,
    rate: f64,
}

impl StickLimits {
    fn of(arm: &MasterArm) -> StickLimits {
        let rate: f64 = arm.params.plausible.max_rate.iter().sum();
        let reach = arm.reach();
        StickLimits { reach, speed: rate * (1.0 + reach), rate }
    }
}

/// Largest `x0` coordinate, m: far beyond the master's workspace.
const X0_EXTENT: f64 = 10.0;

impl OperatorFmu {
    fn stick(&self) -> StickState {
        StickState {
            x: Vec3::from(self.x),
            v: Vec3::from(self.v),
            r: rot_from_row_major(&self.r),
            w: Vec3::from(self.w),
        }
    }

    fn script(&self) -> OperatorData {
        let mut d = self.base;
        d.task = self.task;
        (d.amplitude, d.amplitude_rot, d.period, d.ramp) = (self.amplitude, self.amplitude_rot, self.period, self.ramp);
        (d.k, d.b, d.k_rot, d.b_rot) = (self.k, self.b, self.k_rot, self.b_rot);
        (d.direction, d.axis) = (self.direction, self.axis);
        (d.force, d.wander) = (self.force, self.wander);
        d
    }

    /// The hand for the current parameters, starting at `self.start`.
    fn hand(&self) -> Result<Operator, String> {
        Operator::new(self.script(), self.start).map_err(|e| e.to_string())
    }

    /// Seconds from the start to communication point `t`, on a grid of
    /// [`SCRIPT_TIME_RESOLUTION`]: importers that reach the same point by other arithmetic
    /// (`t0 + k h`, or `h` added up step by step, a few ulps apart) drive the same motion, so
    /// the closed loop does not amplify rounding into differences between them.
    fn elapsed(&self, t: f64) -> f64 {
        let elapsed = t - self.t_start;
        let ticks = elapsed / SCRIPT_TIME_RESOLUTION;
        // Beyond 2^52 ticks (52 days) the doubles are coarser than the grid: as they are.
        if ticks.abs() < 4_503_599_627_370_496.0 {
            ticks.round() * SCRIPT_TIME_RESOLUTION
        } else {
            elapsed
        }
    }

    /// Outputs at `elapsed` seconds after the start.
    fn publish(&mut self, hand: &Operator, elapsed: f64) {
        let reference = hand.reference(elapsed);
        let HandWrench { force, moment } = hand.wrench(elapsed, &reference, &self.stick());
        self.hand_f = force.into();
        self.hand_m = moment.into();
        self.x_ref = reference.p.into();
        self.r_ref = rot_to_row_major(&reference.r);
    }

    fn stick_pose(&self) -> Pose {
        Pose { p: Vec3::from(self.x), r: rot_from_row_major(&self.r) }
    }

    /// Are the stick inputs a pose and a twist (finite, `R` orthonormal and proper)?
    fn stick_valid(&self) -> bool {
        let finite = self.x.iter().chain(&self.v).chain(&self.r).chain(&self.w).all(|x| x.is_finite());
        let l = &self.stick_limits;
        let norm = |a: &[f64; 3]| Vec3::from(*a).norm();
        let plausible = norm(&self.x) <= l.reach && norm(&self.v) <= l.speed && norm(&self.w) <= l.rate;
        finite && plausible && is_rotation(&self.r)
    }

    /// The hand off the stick: no wrench, deadman released.
    fn let_go(&mut self) {
        (self.hand_f, self.hand_m, self.deadman) = ([0.0; 3], [0.0; 3], false);
    }

    /// The wrench and reference at `elapsed` seconds after the start, or the hand off an
    /// invalid stick.
    fn hold(&mut self, elapsed: f64) -> Result<(), String> {
        if !self.stick_valid() {
            self.let_go();
            return Ok(());
        }
        if !self.started {
            if self.start_at_stick {
                self.start = self.stick_pose();
            }
            self.started = true;
        }
        let hand = self.hand()?;
        self.publish(&hand, elapsed);
        self.deadman = true;
        Ok(())
    }
}

/// How far from orthonormal a stick orientation may be and still count as one (the master
/// arm's outputs are orthonormal to rounding).
const ROTATION_TOL: f64 = 1e-6;

/// Is the row-major `r` a rotation (orthonormal within [`ROTATION_TOL`], proper)?
fn is_rotation(r: &[f64; 9]) -> bool {
    let m = teleop_core::Mat3::from_row_slice(r);
    (m * m.transpose() - teleop_core::Mat3::identity()).amax() < ROTATION_TOL && m.determinant() > 0.0
}

impl Model for OperatorFmu {
    const INFO: ModelInfo = ModelInfo {
        model_name: "operator",
        model_identifier: "operator",
        description: "Scripted operator hand: holds the master's stick as a translational and rotational \
                      spring-damper towards a scripted reference pose (hold, general motion, push, circle)",
        author: "teleop project",
        version: "0.1.0",
        default_experiment: DefaultExperiment::fixed_step(10.0, 0.001),
        // One evaluation of the script per step, whatever h.
        max_internal_steps: None,
    };

    fn declare(t: &mut Declarations<Self>) {
        let d = defaults::operator();
        let home = master_home();
        // The ranges of the parameters are those of operator.json's fields.
        let file = teleop_core::params::range_of::<OperatorData>;
        let (home_x, home_r): ([f64; 3], [f64; 9]) = (home.p.into(), rot_to_row_major(&home.r));
        let none: &[&str] = &[];
        t.real("time", |m| &mut m.time)
            .clock()
            .unit("s")
            .describe("simulation time, kept by the FMU (a local: no independent variable)");
        t.real_array("x", |m| &mut m.x)
            .input()
            .start_each(&home_x)
            .unit("m")
            .display_unit("mm")
            .describe("stick position (master_arm.x)");
        t.real_array("v", |m| &mut m.v).input().start(0.0).unit("m/s").describe("stick velocity (master_arm.v)");
        t.real_array("R", |m| &mut m.r)
            .input()
            .start_each(&home_r)
            .describe("stick orientation, row-major (master_arm.R)");
        t.real_array("w", |m| &mut m.w)
            .input()
            .start(0.0)
            .unit("rad/s")
            .describe("stick angular velocity (master_arm.w)");
        t.integer("task", |m| &mut m.task)
            .parameter()
            .start(d.task)
            .min(f64::from(Task::min_code()))
            .max(f64::from(Task::max_code()))
            .enumeration(EnumType::new(Task::TYPE_NAME, teleop_core::codes::items::<Task>()))
            .describe(&teleop_core::codes::CodeList::<Task>::meanings().to_string());
        t.real("amplitude", |m| &mut m.amplitude)
            .parameter()
            .start(d.amplitude)
            .min(file("amplitude").min)
            .max(file("amplitude").max)
            .unit("m")
            .display_unit("mm")
            .describe("motion amplitude (1), distance pushed per period (2, 6), circle radius (3, 4)");
        t.real("amplitude_rot", |m| &mut m.amplitude_rot)
            .parameter()
            .start(d.amplitude_rot)
            .min(file("amplitude_rot").min)
            .max(file("amplitude_rot").max)
            .unit("rad")
            .display_unit("deg")
            .describe("rotation amplitude about each axis (task 1)");
        t.real("period", |m| &mut m.period)
            .parameter()
            .start(d.period)
            .min(file("period").min)
            .max(file("period").max)
            .unit("s")
            .describe("period of the script");
        t.real("ramp", |m| &mut m.ramp)
            .parameter()
            .start(d.ramp)
            .min(file("ramp").min)
            .max(file("ramp").max)
            .unit("s")
            .describe("fade-in time of the motion (smooth start)");
        t.real("K", |m| &mut m.k)
            .parameter()
            .tunable()
            .start(d.k)
            .min(file("k").min)
            .max(file("k").max)
            .unit("N/m")
            .describe("hand stiffness");
        t.real("B", |m| &mut m.b)
            .parameter()
            .tunable()
            .start(d.b)
            .min(file("b").min)
            .max(file("b").max)
            .unit("N.s/m")
            .describe("hand damping");
        t.real("K_rot", |m| &mut m.k_rot)
            .parameter()
            .tunable()
            .start(d.k_rot)
            .min(file("k_rot").min)
            .max(file("k_rot").max)
            .unit("N.m/rad")
            .describe("hand rotational stiffness");
        t.real("B_rot", |m| &mut m.b_rot)
            .parameter()
            .tunable()
            .start(d.b_rot)
            .min(file("b_rot").min)
            .max(file("b_rot").max)
            .unit("N.m.s/rad")
            .describe("hand rotational damping");
        t.real_array("direction", |m| &mut m.direction)
            .parameter()
            .start_each(&d.direction)
            .min(file("direction").min)
            .max(file("direction").max)
            .describe("push direction (tasks 2, 5, 6, 7), base frame");
        t.real_array("axis", |m| &mut m.axis)
            .parameter()
            .start_each(&d.axis)
            .min(file("axis").min)
            .max(file("axis").max)
            .describe("circle axis (tasks 3, 4); stroke direction (task 7), base frame");
        t.real("force", |m| &mut m.force)
            .parameter()
            .start(d.force)
            .min(file("force").min)
            .max(file("force").max)
            .unit("N")
            .describe("pressing force along direction (task 5); the most the hand presses with along it (task 7)");
        t.real("wander", |m| &mut m.wander)
            .parameter()
            .start(d.wander)
            .min(file("wander").min)
            .max(file("wander").max)
            .unit("m")
            .display_unit("mm")
            .describe("how far the hand wanders across its path (task 6); stroke amplitude along axis (task 7)");
        t.real_array("x0", |m| &mut m.x0)
            .parameter()
            .start_each(&home_x)
            .min(-X0_EXTENT)
            .max(X0_EXTENT)
            .unit("m")
            .display_unit("mm")
            .describe("start position of the reference when start_at_stick is false (default: master home)");
        t.real_array("R0", |m| &mut m.r0)
            .parameter()
            .start_each(&home_r)
            .min(-1.0)
            .max(1.0)
            .describe("start orientation of the reference when start_at_stick is false, row-major");
        t.boolean("start_at_stick", |m| &mut m.start_at_stick)
            .parameter()
            .start(true)
            .describe("the reference starts at the stick's pose at the first step (else at x0, R0)");
        t.real_array("hand.F", |m| &mut m.hand_f)
            .output()
            .unit("N")
            .depends_on(&["x", "v"])
            .describe("hand force on the stick, K (x_ref - x) - B v");
        t.real_array("hand.M", |m| &mut m.hand_m)
            .output()
            .unit("N.m")
            .depends_on(&["R", "w"])
            .describe("hand moment on the stick, K_rot log(R_ref R^T) - B_rot w");
        t.boolean("deadman", |m| &mut m.deadman)
            .output()
            .depends_on(&["x", "v", "R", "w"])
            .describe("the hand holds the stick (its inputs are a valid pose): wire to the controller's enable");
        t.real_array("x_ref", |m| &mut m.x_ref)
            .output()
            .unit("m")
            .display_unit("mm")
            .depends_on(none)
            .describe("reference position of the hand");
        t.real_array("R_ref", |m| &mut m.r_ref).output().depends_on(none).describe("reference orientation, row-major");
    }

    fn new(setup: &Setup<'_>) -> Result<Self, String> {
        let base: OperatorData = defaults::load_or(setup.resource_dir, "operator.json", defaults::OPERATOR_JSON)
            .map_err(|e| e.to_string())?;
        let arm = defaults::load_or(setup.resource_dir, "master_arm.json", teleop_core::params::MASTER_ARM_JSON)
            .map_err(|e| e.to_string())?;
        let arm = MasterArm::new(arm);
        Ok(OperatorFmu {
            time: 0.0,
            x: [0.0; 3],
            v: [0.0; 3],
            r: [0.0; 9],
            w: [0.0; 3],
            task: 0,
            amplitude: 0.0,
            amplitude_rot: 0.0,
            period: 1.0,
            ramp: 0.0,
            k: 0.0,
            b: 0.0,
            k_rot: 0.0,
            b_rot: 0.0,
            force: 0.0,
            wander: 0.0,
            direction: [0.0; 3],
            axis: [0.0; 3],
            x0: [0.0; 3],
            r0: [0.0; 9],
            start_at_stick: true,
            hand_f: [0.0; 3],
            hand_m: [0.0; 3],
            deadman: false,
            x_ref: [0.0; 3],
            r_ref: [0.0; 9],
            base,
            stick_limits: StickLimits::of(&arm),
            t_start: 0.0,
            started: false,
            start: arm.forward(&arm.params.home),
        })
    }

    fn check_parameters(&self) -> Result<(), String> {
        if !is_rotation(&self.r0) {
            return Err(format!("R0 = {:?} is not a rotation matrix", self.r0));
        }
        self.hand().map(|_| ())
    }

    fn initialize(&mut self, experiment: &Experiment) -> Result<(), String> {
        self.check_parameters()?;
        self.t_start = experiment.start_time;
        self.started = false;
        // The hand is on the stick from the start if it can see it; the reference's start is
        // taken at the first step, from the inputs the importer set before it.
        self.deadman = self.stick_valid();
        if self.start_at_stick && !self.deadman {
            self.let_go();
            return Ok(());
        }
        self.start = if self.start_at_stick {
            self.stick_pose()
        } else {
            Pose { p: Vec3::from(self.x0), r: rot_from_row_major(&self.r0) }
        };
        let hand = self.hand()?;
        self.publish(&hand, 0.0);
        if !self.deadman {
            self.let_go();
        }
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError> {
        self.hold(self.elapsed(t + h)).map_err(StepError::Discard)
    }

    fn refresh_outputs(&mut self, t: f64) -> Result<(), String> {
        // hand.F, hand.M and deadman depend on the stick directly: recompute them for the
        // stick just set. Before the first step the hand holds still at the stick: no force.
        if !self.stick_valid() {
            self.let_go();
            return Ok(());
        }
        self.deadman = true;
        if !self.started {
            return Ok(());
        }
        let hand = self.hand()?;
        self.publish(&hand, self.elapsed(t));
        Ok(())
    }

    fn save_state(&self, out: &mut Vec<u8>) {
        Writer::new(out, STATE)
            .f64(self.t_start)
            .bool(self.started)
            .f64s(self.start.p.as_slice())
            .f64s(&rot_to_row_major(&self.start.r));
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut rd = Reader::new(bytes, STATE)?;
        let t_start = rd.f64("start time")?;
        let started = rd.bool("started")?;
        let p = Vec3::from(rd.f64s::<3>("start position")?);
        let r: [f64; 9] = rd.f64s("start orientation")?;
        rd.finish()?;
        // The start is the experiment's, before the restored time (written already); the
        // start pose was the stick's or x0/R0.
        if t_start > self.time + modeldescription::time_tolerance(self.time) {
            return Err(format!("operator state: start time {t_start} is after the time {}", self.time));
        }
        if !(p.norm() <= X0_EXTENT * 3f64.sqrt() && is_rotation(&r)) {
            return Err(format!("operator state: the start pose {p:?}, {r:?} is not a stick pose"));
        }
        self.t_start = t_start;
        self.started = started;
        self.start = Pose { p, r: rot_from_row_major(&r) };
        Ok(())
    }
}

export_fmi2!(OperatorFmu);
