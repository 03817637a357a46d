//! The FMU's parameters: their declarations, the data files they override, and how changes
//! between steps reach the controller.

use crate::TeleopController;
use modeldescription::{Declarations, Description, EnumType, Model};
use std::path::Path;
use std::sync::OnceLock;
use teleop_core::codes::{self, CodeList, Coded};
use teleop_core::controller::{ControllerParams, SlaveConstraint, SlaveFeedForward};
use teleop_core::force::{FeedbackMode, ForceFeedback};
use teleop_core::guidance::{ShapeKind, WallError, WallSpec};
use teleop_core::kinematics::calibration::{Calibration, Chula3Calibration, Chula3Lengths, MasterCalibration};
use teleop_core::kinematics::{Chula3, Chula3Params, MasterArm, MasterArmParams};
use teleop_core::mapping::{MappingFrame, OrientationMode};
use teleop_core::math::rot_to_row_major;
use teleop_core::params::{self, defaults};
use teleop_core::Controller;

/// Start values of `master.q`: the master's home of the compiled-in data (Table 1:
/// θ2 = 90°, d3 = 425 mm).
pub fn master_home() -> [f64; 6] {
    defaults::master_arm().home
}

/// Start values of `slave.theta`: the Chula III's home actuator angles (tool at
/// [357, 0, 182] mm pointing down) of the compiled-in data.
pub fn slave_home_actuators() -> [f64; 6] {
    let slave = Chula3::new(defaults::chula3());
    let home = slave.home_joints().expect("the shipped home pose is reachable (teleop-core tests it)");
    slave.five_bar().actuators_from_joints(&home.q)
}

/// Largest wall centre coordinate and radius, m: far beyond any workspace of the arms.
const WALL_EXTENT: f64 = 10.0;
/// Largest wall stiffness, N/m: a hundred times the paper's, far past passivity at 1 ms.
const WALL_K1_MAX: f64 = 1e5;
/// Largest wall damping, N·s/m.
const WALL_K2_MAX: f64 = 1e4;
/// Largest speed limit along a guide, m/s: beyond any hand.
const WALL_SPEED_MAX: f64 = 10.0;

/// Fixtures the FMU's parameters describe: `wall.*` and `wall[2..4].*`.
pub const MAX_FMU_WALLS: usize = 4;

/// One fixture's parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FmuWall {
    pub shape: i32,
    pub center: [f64; 3],
    pub axis: [f64; 3],
    pub radius: f64,
    pub k1: f64,
    pub k2: f64,
    pub k1_along: f64,
    pub speed_limit: f64,
}

impl Default for FmuWall {
    fn default() -> Self {
        FmuWall {
            shape: 0,
            center: [0.357, 0.0, 0.182],
            axis: [0.0, 0.0, 1.0],
            radius: 0.010,
            k1: 1000.0,
            k2: 1.0,
            k1_along: 0.0,
            speed_limit: 0.0,
        }
    }
}

/// The FMU parameters (fields of the model).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Parameters {
    pub gp: f64,
    pub gr: f64,
    pub gr_follows_gp: bool,
    pub orientation_mode: OrientationMode,
    pub ts: f64,
    /// `wall.*` (fixture 1) and `wall[k].*`, k = 2..4.
    pub walls: [FmuWall; MAX_FMU_WALLS],
    pub wall_count: i32,
    pub slave_constraint: bool,
    pub entry_speed: f64,
    pub kp: [f64; 6],
    pub ki: [f64; 6],
    pub kd: [f64; 6],
    pub friction_fraction: f64,
    pub damping: f64,
    pub device_damping: f64,
    pub gravity_compensation: bool,
    pub counterbalance: f64,
    pub stiction: bool,
    pub feedforward: SlaveFeedForward,
    pub payload: f64,
    pub frame_m: [f64; 9],
    pub frame_s: [f64; 9],
    pub master_d_error: [f64; 6],
    pub master_zero_offset: [f64; 6],
    pub slave_length_error: [f64; 4],
    pub slave_zero_offset: [f64; 6],
    pub force_feedback: ForceFeedback,
}

impl Default for Parameters {
    fn default() -> Self {
        Parameters {
            gp: 1.0,
            gr: 1.0,
            gr_follows_gp: true,
            orientation_mode: OrientationMode::So3,
            ts: 0.001,
            walls: [FmuWall::default(); MAX_FMU_WALLS],
            wall_count: 1,
            slave_constraint: SlaveConstraint::default().enabled,
            entry_speed: SlaveConstraint::default().entry_speed,
            kp: [0.0; 6],
            ki: [0.0; 6],
            kd: [0.0; 6],
            friction_fraction: 0.0,
            damping: 0.0,
            device_damping: 0.0,
            gravity_compensation: true,
            counterbalance: 1.0,
            stiction: true,
            feedforward: SlaveFeedForward::Gravity,
            payload: 0.0,
            frame_m: rot_to_row_major(MappingFrame::identity().rotation()),
            frame_s: rot_to_row_major(MappingFrame::identity().rotation()),
            master_d_error: [0.0; 6],
            master_zero_offset: [0.0; 6],
            slave_length_error: [0.0; 4],
            slave_zero_offset: [0.0; 6],
            force_feedback: ForceFeedback::default(),
        }
    }
}

/// What holds a [`Parameters`]: the model (its parameter variables) and [`Parameters`] itself
/// (the parameters in force, saved through the same declarations).
pub trait HasParameters: 'static {
    /// The parameters.
    fn parameters(&mut self) -> &mut Parameters;
}

impl HasParameters for Parameters {
    fn parameters(&mut self) -> &mut Parameters {
        self
    }
}

impl HasParameters for TeleopController {
    fn parameters(&mut self) -> &mut Parameters {
        &mut self.p
    }
}

/// The parameter declarations alone, over a [`Parameters`]: the table through which the
/// parameters in force are saved and checked (names, types, min/max as the model's own).
pub fn table() -> &'static Description<Parameters> {
    static TABLE: OnceLock<Description<Parameters>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = Declarations::default();
        declare(&mut t);
        // The same declarations pass within the model's whole table (its tests build it).
        Description::build(TeleopController::INFO, t).expect("the parameter declarations form a valid table")
    })
}

/// Declares the parameters. PID gains, friction and damping start at the compiled-in
/// `controller.json`'s values.
pub fn declare<M: HasParameters>(t: &mut Declarations<M>) {
    let d = Parameters::default();
    let c = defaults::controller();
    // The ranges of the parameters that override controller.json are that file's.
    let file = params::range_of::<ControllerParams>;
    t.real("Gp", |m| &mut m.parameters().gp)
        .parameter()
        .tunable()
        .start(d.gp)
        .min(file("gp").min)
        .max(file("gp").max)
        .describe("position gain G_p: X_sd = X_sr + G_p (X_m - X_mr); a change re-anchors");
    t.real("Gr", |m| &mut m.parameters().gr)
        .parameter()
        .tunable()
        .start(d.gr)
        .min(file("gr").min)
        .max(file("gr").max)
        .describe("orientation gain G_r (used when Gr_follows_Gp is false)");
    t.boolean("Gr_follows_Gp", |m| &mut m.parameters().gr_follows_gp)
        .parameter()
        .tunable()
        .start(d.gr_follows_gp)
        .describe("orientation gain equals G_p, as in the paper");
    t.coded("orientation_mode", |m| &mut m.parameters().orientation_mode)
        .parameter()
        .tunable()
        .start(d.orientation_mode.code())
        .min(f64::from(OrientationMode::min_code()))
        .max(f64::from(OrientationMode::max_code()))
        .enumeration(EnumType::new(OrientationMode::TYPE_NAME, codes::items::<OrientationMode>()))
        .describe(&format!("the orientation mapping: {}", CodeList::<OrientationMode>::meanings()));
    t.real("Ts", |m| &mut m.parameters().ts)
        .parameter()
        .start(d.ts)
        .min(file("ts").min)
        .max(file("ts").max)
        .unit("s")
        .describe("controller sample period; ticks at startTime + k Ts");
    for k in 0..MAX_FMU_WALLS {
        declare_wall(t, k);
    }
    t.integer("wall.count", |m| &mut m.parameters().wall_count)
        .parameter()
        .tunable()
        .start(d.wall_count)
        .min(1.0)
        .max(MAX_FMU_WALLS as f64)
        .describe(&format!(
            "fixtures in force: wall.* and wall[2..{MAX_FMU_WALLS}].* up to this count (a shape 0 among them is none)"
        ));
    t.boolean("wall.slave_constraint", |m| &mut m.parameters().slave_constraint)
        .parameter()
        .tunable()
        .start(d.slave_constraint)
        .describe("the slave's target is the walls' proxy, the allowed point nearest the stick's image: the slave stays in the working area (on a guide) while the master feels the spring");
    t.real("wall.entry_speed", |m| &mut m.parameters().entry_speed)
        .parameter()
        .tunable()
        .start(d.entry_speed)
        .min(file("entry_speed").min)
        .max(file("entry_speed").max)
        .unit("m/s")
        .describe("how fast a slave target not at the proxy (the slave beyond a wall at enabling, new walls) is brought to it");
    let kp = c.slave_pid.map(|g| g.kp);
    let ki = c.slave_pid.map(|g| g.ki);
    let kd = c.slave_pid.map(|g| g.kd);
    t.real_array("pid.kp", |m| &mut m.parameters().kp)
        .parameter()
        .tunable()
        .start_each(&kp)
        .min(file("kp").min)
        .max(file("kp").max)
        .unit("N.m/rad")
        .describe("slave PID proportional gains");
    t.real_array("pid.ki", |m| &mut m.parameters().ki)
        .parameter()
        .tunable()
        .start_each(&ki)
        .min(file("ki").min)
        .max(file("ki").max)
        .describe("slave PID integral gains, N.m/(rad.s)");
    t.real_array("pid.kd", |m| &mut m.parameters().kd)
        .parameter()
        .tunable()
        .start_each(&kd)
        .min(file("kd").min)
        .max(file("kd").max)
        .describe("slave PID derivative gains, N.m.s/rad");
    t.real("master.friction_fraction", |m| &mut m.parameters().friction_fraction)
        .parameter()
        .tunable()
        .start(c.master_friction.fraction)
        .min(file("fraction").min)
        .max(file("fraction").max)
        .describe("share of the master's modelled joint friction to compensate");
    t.real("master.damping", |m| &mut m.parameters().damping)
        .parameter()
        .tunable()
        .start(c.master_damping.translational)
        .min(file("translational").min)
        .max(file("translational").max)
        .unit("N.s/m")
        .describe("free-space viscous damping at the stick");
    t.real("master.device_damping", |m| &mut m.parameters().device_damping)
        .parameter()
        .tunable()
        .start(c.device_damping)
        .min(file("device_damping").min)
        .max(file("device_damping").max)
        .unit("N.s/m")
        .describe(
            "physical damping at the stick beyond the joints' modelled friction (a damper on the handle), counted by the walls' passivity check",
        );
    t.boolean("master.gravity_compensation", |m| &mut m.parameters().gravity_compensation)
        .parameter()
        .tunable()
        .start(c.master_gravity_compensation)
        .describe(
            "the master's torques include gravity compensation, (1 - master.counterbalance) g(q) of its nominal model",
        );
    t.real("master.counterbalance", |m| &mut m.parameters().counterbalance)
        .parameter()
        .tunable()
        .start(c.master_counterbalance)
        .min(file("master_counterbalance").min)
        .max(file("master_counterbalance").max)
        .describe("fraction of the master's gravity torque its counterweights already carry (1: fully; the compensation adds the rest)");
    t.boolean("master.stiction", |m| &mut m.parameters().stiction)
        .parameter()
        .tunable()
        .start(c.master_stiction.enabled)
        .describe("virtual static friction on the master's joints: near rest each joint is held, up to a breakaway torque, against what the gravity model misses");
    t.coded("slave.feedforward", |m| &mut m.parameters().feedforward)
        .parameter()
        .tunable()
        .start(c.slave_feedforward.code())
        .min(f64::from(SlaveFeedForward::min_code()))
        .max(f64::from(SlaveFeedForward::max_code()))
        .enumeration(EnumType::new(SlaveFeedForward::TYPE_NAME, codes::items::<SlaveFeedForward>()))
        .describe(&format!("the slave PIDs' feed-forward: {}", CodeList::<SlaveFeedForward>::meanings()));
    t.real("slave.payload", |m| &mut m.parameters().payload)
        .parameter()
        .tunable()
        .start(c.slave_payload)
        .min(file("slave_payload").min)
        .max(file("slave_payload").max)
        .unit("kg")
        .describe("payload the controller assumes at the slave's tool point (its gravity and inertia feed-forward; removed from the wrist sensor's reading)");
    declare_force_feedback(t, &c.force_feedback);
    // Fixed, not tunable: a rotation set one element at a time would pass through matrices
    // that are none and be refused midway.
    let frame =
        |t: &mut Declarations<M>, name: &str, field: fn(&mut M) -> &mut [f64; 9], start: &MappingFrame, what| {
            t.real_array(name, field)
                .parameter()
                .start_each(&rot_to_row_major(start.rotation()))
                .min(-1.0)
                .max(1.0)
                .describe(&format!("orientation_mode 1's mapping frame F, a rotation (row-major) fixed to the {what}"));
        };
    frame(
        t,
        "mapping.frame_m",
        |m| &mut m.parameters().frame_m,
        &c.mapping.frame_m,
        "stick: the angles are those of R_m F",
    );
    frame(
        t,
        "mapping.frame_s",
        |m| &mut m.parameters().frame_s,
        &c.mapping.frame_s,
        "tool: the angles are those of R_s F",
    );
    // The kinematic calibration (`teleop-cosim calibrate` identifies one); fixed: a new
    // geometry is set up before the run, not in it.
    let cal = &c.calibration;
    let length = file("d_error");
    let zero = file("zero_offset");
    t.real_array("master.calibration.d_error", |m| &mut m.parameters().master_d_error)
        .parameter()
        .fixed()
        .start_each(&cal.master.d_error)
        .min(length.min)
        .max(length.max)
        .unit("m")
        .describe(
            "correction of each master DH row's constant d (row 3: the slider's zero), added to master_arm.json's",
        );
    t.real_array("master.calibration.zero_offset", |m| &mut m.parameters().master_zero_offset)
        .parameter()
        .fixed()
        .start_each(&cal.master.zero_offset)
        .min(zero.min)
        .max(zero.max)
        .unit("rad")
        .describe("correction of each master DH row's constant theta (the joint zeros: true angle = encoder + offset)");
    t.real_array("slave.calibration.length_error", |m| &mut m.parameters().slave_length_error)
        .parameter()
        .fixed()
        .start_each(&cal.slave.length_error.to_array())
        .min(length.min)
        .max(length.max)
        .unit("m")
        .describe(
            "corrections of the Chula III's shoulder_height, upper_arm, forearm and tool, added to chula3.json's",
        );
    t.real_array("slave.calibration.zero_offset", |m| &mut m.parameters().slave_zero_offset)
        .parameter()
        .fixed()
        .start_each(&cal.slave.zero_offset)
        .min(zero.min)
        .max(zero.max)
        .unit("rad")
        .describe(
            "correction of each Chula III DH joint's zero (true angle = encoder's through the five-bar + offset)",
        );
}

/// The declarations of fixture `k` (0-based): `wall.*` for the first, `wall[k+1].*` after.
fn declare_wall<M: HasParameters>(t: &mut Declarations<M>, k: usize) {
    let d = FmuWall::default();
    let name = |field: &str| if k == 0 { format!("wall.{field}") } else { format!("wall[{}].{field}", k + 1) };
    fn wall_of<M: HasParameters>(m: &mut M, k: usize) -> &mut FmuWall {
        &mut m.parameters().walls[k]
    }
    t.integer_with(&name("shape"), move |m| &mut wall_of(m, k).shape)
        .parameter()
        .tunable()
        .start(d.shape)
        .min(f64::from(ShapeKind::NONE_CODE))
        .max(f64::from(ShapeKind::max_code()))
        .enumeration(EnumType::new(
            ShapeKind::TYPE_NAME,
            std::iter::once((ShapeKind::NONE_CODE, "none", "no wall")).chain(codes::items::<ShapeKind>()),
        ))
        .describe(&format!(
            "{} none, {} (all but the half-space allow their inside; 6 to 9 attract)",
            ShapeKind::NONE_CODE,
            CodeList::<ShapeKind>::new()
        ));
    t.real_slice(&name("center"), 3, move |m| &mut wall_of(m, k).center[..])
        .parameter()
        .tunable()
        .start_each(&d.center)
        .min(-WALL_EXTENT)
        .max(WALL_EXTENT)
        .unit("m")
        .display_unit("mm")
        .describe("wall centre (a point of the axis / plane, the line's midpoint), slave base frame");
    t.real_slice(&name("axis"), 3, move |m| &mut wall_of(m, k).axis[..])
        .parameter()
        .tunable()
        .start_each(&d.axis)
        .min(-1.0)
        .max(1.0)
        .describe("cylinder axis / plane normal / line direction, slave base frame");
    t.real_slice(&name("radius"), 1, move |m| core::slice::from_mut(&mut wall_of(m, k).radius))
        .parameter()
        .tunable()
        .start(d.radius)
        .min(0.0)
        .max(WALL_EXTENT)
        .unit("m")
        .display_unit("mm")
        .describe("wall radius (cylinder, circle, sphere, circular path, disc; box half-size; line half-length)");
    t.real_slice(&name("K1"), 1, move |m| core::slice::from_mut(&mut wall_of(m, k).k1))
        .parameter()
        .tunable()
        .start(d.k1)
        .min(0.0)
        .max(WALL_K1_MAX)
        .unit("N/m")
        .describe("wall stiffness, per metre of master-side penetration (across a guide)");
    t.real_slice(&name("K2"), 1, move |m| core::slice::from_mut(&mut wall_of(m, k).k2))
        .parameter()
        .tunable()
        .start(d.k2)
        .min(0.0)
        .max(WALL_K2_MAX)
        .unit("N.s/m")
        .describe("wall damping on the normal velocity into the wall (away from a guide)");
    t.real_slice(&name("K1_along"), 1, move |m| core::slice::from_mut(&mut wall_of(m, k).k1_along))
        .parameter()
        .tunable()
        .start(d.k1_along)
        .min(0.0)
        .max(WALL_K1_MAX)
        .unit("N/m")
        .describe("guides (6 to 9): stiffness along the fixture, felt where the proxy lags the stick (speed limit, a line's ends, a disc's rim)");
    t.real_slice(&name("speed_limit"), 1, move |m| core::slice::from_mut(&mut wall_of(m, k).speed_limit))
        .parameter()
        .tunable()
        .start(d.speed_limit)
        .min(0.0)
        .max(WALL_SPEED_MAX)
        .unit("m/s")
        .describe("guides (6 to 9): largest speed of the proxy along the fixture (0: none)");
}

/// The data files: from the FMU's resources, or the compiled-in copies when the importer gives
/// no resource location.
#[derive(Clone, Copy, Debug)]
pub struct Data {
    master: MasterArmParams,
    slave: Chula3Params,
    controller: ControllerParams,
}

impl Data {
    /// The files of `resource_dir`, each checked (a file given but missing or invalid is an
    /// error naming it, never the compiled-in copy); the compiled-in copies without one.
    pub fn load(resource_dir: Option<&Path>) -> Result<Data, String> {
        let Some(dir) = resource_dir else {
            return Ok(Data {
                master: defaults::master_arm(),
                slave: defaults::chula3(),
                controller: defaults::controller(),
            });
        };
        let e = |e: params::ParamError| e.to_string();
        Ok(Data {
            master: params::load(dir.join("master_arm.json")).map_err(e)?,
            slave: params::load(dir.join("chula3.json")).map_err(e)?,
            controller: params::load(dir.join("controller.json")).map_err(e)?,
        })
    }
}

/// The force-feedback parameters, starting at the data file's `force_feedback`.
fn declare_force_feedback<M: HasParameters>(t: &mut Declarations<M>, c: &ForceFeedback) {
    let file = params::range_of::<ControllerParams>;
    t.coded("force_feedback", |m| &mut m.parameters().force_feedback.mode)
        .parameter()
        .tunable()
        .start(c.mode.code())
        .min(f64::from(FeedbackMode::min_code()))
        .max(f64::from(FeedbackMode::max_code()))
        .enumeration(EnumType::new(FeedbackMode::TYPE_NAME, codes::items::<FeedbackMode>()))
        .describe(&format!("what the master feels of the slave's contact: {}", CodeList::<FeedbackMode>::meanings()));
    t.real("Kf", |m| &mut m.parameters().force_feedback.kf)
        .parameter()
        .tunable()
        .start(c.kf)
        .min(file("kf").min)
        .max(file("kf").max)
        .describe("force scale: the operator feels Kf times the contact force, its direction mapped as positions are");
    t.boolean("ft.bias_estimate", |m| &mut m.parameters().force_feedback.bias_estimate)
        .parameter()
        .tunable()
        .start(c.bias_estimate)
        .describe(
        "take the wrist sensor's bias at each enable (the tool free and at rest then); false keeps the last estimate",
    );
    t.real_array("ft.payload_com", |m| &mut m.parameters().force_feedback.payload_com)
        .parameter()
        .tunable()
        .start_each(&c.payload_com)
        .min(file("payload_com").min)
        .max(file("payload_com").max)
        .unit("m")
        .display_unit("mm")
        .describe("the payload's centre of mass in the wrist sensor's frame (its mass is slave.payload)");
    t.real("ft.cutoff", |m| &mut m.parameters().force_feedback.cutoff)
        .parameter()
        .tunable()
        .start(c.cutoff)
        .min(file("cutoff").min)
        .max(file("cutoff").max)
        .unit("Hz")
        .describe(
            "cut-off of the contact estimate's first-order low-pass (its delay at low frequency: 1 / (2 pi cut-off))",
        );
    t.real("passivity.max_damping", |m| &mut m.parameters().force_feedback.max_damping)
        .parameter()
        .tunable()
        .start(c.max_damping)
        .min(file("max_damping").min)
        .max(file("max_damping").max)
        .unit("N.s/m")
        .describe("largest damping the passivity controller (force_feedback 2) adds on the stick, and the contact damping gives");
    t.real("force.contact_damping", |m| &mut m.parameters().force_feedback.contact_damping)
        .parameter()
        .tunable()
        .start(c.contact_damping)
        .min(file("contact_damping").min)
        .max(file("contact_damping").max)
        .unit("s/m")
        .describe(
            "damping on the stick along the reflected force, per newton of it (N.s/m per N: it stops a stiff contact's bouncing)",
        );
}

/// The controller's settings for the parameters `p` on the data file's `base`, or why they
/// cannot be.
fn controller_params(p: &Parameters, base: &ControllerParams) -> Result<ControllerParams, String> {
    let frame = |name: &str, r: &[f64; 9]| {
        MappingFrame::from_row_major(r).map_err(|e| format!("controller parameters: {name} = {r:?}: {e}"))
    };
    let mut c = *base;
    c.mapping.frame_m = frame("mapping.frame_m", &p.frame_m)?;
    c.mapping.frame_s = frame("mapping.frame_s", &p.frame_s)?;
    c.ts = p.ts;
    c.gp = p.gp;
    c.gr = if p.gr_follows_gp { None } else { Some(p.gr) };
    c.orientation_mode = p.orientation_mode;
    for i in 0..6 {
        c.slave_pid[i].kp = p.kp[i];
        c.slave_pid[i].ki = p.ki[i];
        c.slave_pid[i].kd = p.kd[i];
    }
    c.master_friction.fraction = p.friction_fraction;
    c.master_damping.translational = p.damping;
    c.device_damping = p.device_damping;
    c.master_gravity_compensation = p.gravity_compensation;
    c.master_counterbalance = p.counterbalance;
    c.master_stiction.enabled = p.stiction;
    c.slave_feedforward = p.feedforward;
    c.slave_payload = p.payload;
    c.slave_constraint = SlaveConstraint { enabled: p.slave_constraint, entry_speed: p.entry_speed };
    c.force_feedback = p.force_feedback;
    c.calibration = Calibration {
        master: MasterCalibration { d_error: p.master_d_error, zero_offset: p.master_zero_offset },
        slave: Chula3Calibration {
            length_error: Chula3Lengths::from_array(p.slave_length_error),
            zero_offset: p.slave_zero_offset,
        },
    };
    Ok(c)
}

/// The fixtures of the parameters in force (shape 0: none), checked.
fn walls(p: &Parameters) -> Result<Vec<WallSpec>, String> {
    let count = usize::try_from(p.wall_count).unwrap_or(0).min(MAX_FMU_WALLS);
    let mut specs = Vec::with_capacity(count);
    for (k, w) in p.walls.iter().take(count).enumerate() {
        let which = if k == 0 { "wall".to_string() } else { format!("wall[{}]", k + 1) };
        let bad = |e: WallError| format!("{which} parameters: {e}");
        let Some(mut spec) = WallSpec::from_fmu(w.shape, w.center, w.axis, w.radius, w.k1, w.k2).map_err(bad)? else {
            continue;
        };
        (spec.k1_along, spec.speed_limit) = (w.k1_along, w.speed_limit);
        spec.wall().map_err(bad)?;
        specs.push(spec);
    }
    Ok(specs)
}

fn set_walls(ctl: &mut Controller, applied: &Parameters) -> Result<(), String> {
    ctl.set_walls(&walls(applied)?).map_err(|e| format!("wall parameters: {e}"))
}

/// A controller with the parameters `applied` on the data files.
pub fn rebuild(data: &Data, applied: &Parameters) -> Result<Controller, String> {
    let cp = controller_params(applied, &data.controller)?;
    let mut ctl = Controller::new(MasterArm::new(data.master), Chula3::new(data.slave), cp)
        .map_err(|e| format!("controller parameters: {e}"))?;
    set_walls(&mut ctl, applied)?;
    Ok(ctl)
}

/// The controller for the FMU's current parameters, and the parameters in force in it.
pub fn build(data: &Data, p: &Parameters) -> Result<(Controller, Parameters), String> {
    Ok((rebuild(data, p)?, *p))
}

/// The controller with the parameters `p` applied to `ctl`'s state, or why they are refused.
fn with_parameters(ctl: &Controller, p: &Parameters) -> Result<(Controller, Parameters), String> {
    let mut trial = ctl.clone();
    trial.set_params(controller_params(p, ctl.params())?).map_err(|e| format!("controller parameters: {e}"))?;
    set_walls(&mut trial, p)?;
    Ok((trial, *p))
}

/// Whether the parameters `p` can be applied to `ctl` (the layer asks after a tunable change
/// and puts the old values back if not).
pub fn check(ctl: &Controller, p: &Parameters) -> Result<(), String> {
    with_parameters(ctl, p).map(|_| ())
}

/// Applies tunable parameters changed since the last step. A refused change leaves the
/// controller and `applied` as they were (the layer's check refuses such values already at
/// `fmi2Set*`, so this only guards).
pub fn apply_changes(ctl: &mut Controller, p: &Parameters, applied: &mut Parameters) -> Result<(), String> {
    if p == applied {
        return Ok(());
    }
    let (next, now) = with_parameters(ctl, p)?;
    *ctl = next;
    *applied = now;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use modeldescription::{Causality, ScalarVariable};

    /// The parameters in force are saved and checked through [`table`]: it must be exactly
    /// the model's parameter variables, with their types, starts and ranges.
    #[test]
    fn the_table_of_the_parameters_in_force_is_the_models_parameters() {
        let key = |v: &ScalarVariable| (v.name.clone(), v.var_type, v.variability, v.start.clone(), v.min, v.max);
        let model = Description::<TeleopController>::of_model().unwrap();
        let want: Vec<_> = model.variables.iter().filter(|v| v.causality == Causality::Parameter).map(key).collect();
        let ours: Vec<_> = table().variables.iter().map(key).collect();
        assert_eq!(ours, want);
        assert!(want.len() > 30 && want.iter().any(|k| k.0 == "Ts") && want.iter().any(|k| k.0 == "pid.kd[6]"));
    }
}
