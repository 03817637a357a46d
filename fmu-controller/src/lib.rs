//! The `teleop_controller` FMU: the master–slave controller of `teleop-core` as an FMI 2.0
//! co-simulation slave. The variables are those of the interface contract (design.md §4) plus
//! a few more (PID gains, orientation outputs, the teleoperation mode).
//!
//! # Sampling
//!
//! The controller is a sampled system with period `Ts`: it ticks at `t_k = startTime + k Ts`.
//! `fmi2DoStep(t, h)` runs every tick with `t <= t_k < t + h` (within the layer's time
//! tolerance), each with the inputs as they were set before the step (held over the step);
//! the outputs are those of the last tick run, held until the next. So
//! - `h = Ts` (the default experiment): one tick per step, at its start;
//! - `h = n Ts`: n ticks per step, on the same inputs;
//! - `h < Ts`, or `h` not a multiple of `Ts`: ticks fall on their own grid, and steps that
//!   contain no `t_k` leave the outputs unchanged.
//!
//! One step runs at most [`MAX_TICKS_PER_STEP`] ticks (100 s at `Ts` = 1 ms): a longer `h`
//! is refused with fmi2Error and changes nothing, so no call costs more than a bounded time.
//!
//! No output changes without a step, so no output depends directly on an input at the same
//! communication point: every output declares `dependencies=""`, and loops through this FMU
//! have no algebraic loop.
//!
//! # Data
//!
//! The arms and gains come from `resources/master_arm.json`, `chula3.json` and
//! `controller.json` (the files of `teleop-core/data/`; edit them inside the FMU to match a
//! real rig), each checked when read (a missing or invalid file fails `fmi2Instantiate`), or
//! from the compiled-in copies when the importer gives no resource location at all. FMU
//! parameters (`Gp`, `Ts`, walls, PID gains...) override the files, within the same ranges.

mod params;
mod state;

use modeldescription::{export_fmi2, Declarations, DefaultExperiment, Experiment};
use modeldescription::{Model, ModelInfo, Setup, StepError};
use params::{Data, Parameters};
use teleop_core::kinematics::master::{JOINT_EFFORT_UNITS, JOINT_RATE_UNITS, JOINT_UNITS};
use teleop_core::{Controller, TickInputs, TickOutputs};

/// The most controller ticks one `fmi2DoStep` runs: 100 s of controller time at the default
/// `Ts` = 1 ms, about 0.2 s of computing. A longer step is refused (fmi2Error, nothing changes).
pub const MAX_TICKS_PER_STEP: u64 = 100_000;

/// The FMU's values; [`Model::declare`] maps each variable to a field.
pub struct TeleopController {
    time: f64,
    // inputs
    master_q: [f64; 6],
    master_qd: [f64; 6],
    slave_theta: [f64; 6],
    slave_thetad: [f64; 6],
    enable: bool,
    clutch: bool,
    // parameters
    pub(crate) p: params::Parameters,
    // outputs
    master_tau: [f64; 6],
    slave_tau: [f64; 6],
    slave_theta_des: [f64; 6],
    slave_q_des: [f64; 6],
    x_sd: [f64; 3],
    x_m: [f64; 3],
    x_s: [f64; 3],
    r_sd: [f64; 9],
    r_m: [f64; 9],
    r_s: [f64; 9],
    euler_m: [f64; 3],
    euler_sd: [f64; 3],
    euler_s: [f64; 3],
    err_pos: f64,
    err_rot: f64,
    wall_f: [f64; 3],
    wall_contact: bool,
    wall_penetration: f64,
    mode: i32,
    status: i32,
    ticks: i32,
    // not variables
    data: Data,
    ctl: Option<Controller>,
    applied: Parameters,
    start_time: f64,
    next_tick: u64,
}

impl TeleopController {
    fn inputs(&self) -> TickInputs {
        TickInputs {
            master_q: self.master_q,
            master_qd: self.master_qd,
            slave_theta: self.slave_theta,
            slave_thetad: self.slave_thetad,
            enable: self.enable,
            clutch: self.clutch,
        }
    }

    fn publish(&mut self, out: &TickOutputs) {
        self.master_tau = out.master_tau;
        self.slave_tau = out.slave_tau;
        self.slave_theta_des = out.slave_theta_des;
        self.slave_q_des = out.slave_q_des;
        self.x_sd = out.x_sd;
        self.x_m = out.x_m;
        self.x_s = out.x_s;
        self.r_sd = out.r_sd;
        self.r_m = out.r_m;
        self.r_s = out.r_s;
        self.err_pos = out.err_pos;
        self.err_rot = out.err_rot;
        self.wall_f = out.wall_f;
        self.wall_contact = out.wall_contact;
        self.wall_penetration = out.wall_penetration;
        self.mode = out.mode.code();
        self.status = out.status.0 as i32;
    }

    /// Orientation outputs in Z-Y-Z form; only when the importer may look (after a step),
    /// never inside the tick loop.
    fn publish_euler(&mut self, out: &TickOutputs) {
        self.euler_m = out.euler_m();
        self.euler_sd = out.euler_sd();
        self.euler_s = out.euler_s();
    }
}

impl Model for TeleopController {
    const INFO: ModelInfo = ModelInfo {
        model_name: "teleop_controller",
        model_identifier: "teleop_controller",
        description: "Master-slave controller of a 6-DOF tendon-pulley master arm and the Chula III slave: \
                      G_p mapping, slave IK and PID, virtual walls rendered as J^T F, friction compensation",
        author: "teleop project",
        version: "0.1.0",
        default_experiment: DefaultExperiment::fixed_step(10.0, 0.001),
        max_internal_steps: Some(MAX_TICKS_PER_STEP),
    };

    fn declare(t: &mut Declarations<Self>) {
        t.real("time", |m| &mut m.time).independent().unit("s").describe("simulation time");
        t.real_array("master.q", |m| &mut m.master_q)
            .input()
            .unit_each(&JOINT_UNITS)
            .start_each(&params::master_home())
            .describe("master joint positions (rad; joint 3 prismatic, m)");
        t.real_array("master.qd", |m| &mut m.master_qd)
            .input()
            .start(0.0)
            .unit_each(&JOINT_RATE_UNITS)
            .describe("master joint rates (rad/s; joint 3 m/s)");
        t.real_array("slave.theta", |m| &mut m.slave_theta)
            .input()
            .start_each(&params::slave_home_actuators())
            .unit("rad")
            .display_unit("deg")
            .describe("slave actuator angles (joint 3: the five-bar's forearm angle)");
        t.real_array("slave.thetad", |m| &mut m.slave_thetad)
            .input()
            .start(0.0)
            .unit("rad/s")
            .describe("slave actuator rates");
        t.boolean("enable", |m| &mut m.enable).input().start(true).describe("teleoperation enabled (deadman)");
        t.boolean("clutch", |m| &mut m.clutch)
            .input()
            .start(false)
            .describe("clutch: the slave holds, the master moves freely");
        params::declare(t);
        let none: &[&str] = &[];
        t.real_array("master.tau", |m| &mut m.master_tau)
            .output()
            .unit_each(&JOINT_EFFORT_UNITS)
            .depends_on(none)
            .describe("master joint torques (N.m; joint 3: N)");
        t.real_array("slave.tau", |m| &mut m.slave_tau)
            .output()
            .unit("N.m")
            .depends_on(none)
            .describe("slave actuator torques");
        t.real_array("slave.theta_des", |m| &mut m.slave_theta_des)
            .output()
            .unit("rad")
            .display_unit("deg")
            .depends_on(none)
            .describe("desired slave actuator angles");
        t.real_array("slave.q_des", |m| &mut m.slave_q_des)
            .output()
            .unit("rad")
            .display_unit("deg")
            .depends_on(none)
            .describe("desired slave DH joint angles");
        t.real_array("x_sd", |m| &mut m.x_sd)
            .output()
            .unit("m")
            .display_unit("mm")
            .depends_on(none)
            .describe("desired slave tool position X_sd, slave base frame");
        t.real_array("x_m", |m| &mut m.x_m)
            .output()
            .unit("m")
            .display_unit("mm")
            .depends_on(none)
            .describe("master stick position X_m, master base frame");
        t.real_array("x_s", |m| &mut m.x_s)
            .output()
            .unit("m")
            .display_unit("mm")
            .depends_on(none)
            .describe("slave tool position from its encoders");
        t.real_array("R_sd", |m| &mut m.r_sd)
            .output()
            .depends_on(none)
            .describe("desired slave tool orientation, row-major");
        t.real_array("R_m", |m| &mut m.r_m).output().depends_on(none).describe("master stick orientation, row-major");
        t.real_array("R_s", |m| &mut m.r_s)
            .output()
            .depends_on(none)
            .describe("slave tool orientation from its encoders, row-major");
        t.real_array("euler_m", |m| &mut m.euler_m)
            .output()
            .unit("rad")
            .display_unit("deg")
            .depends_on(none)
            .describe("Z-Y-Z angles (alpha, beta, gamma) of R_m");
        t.real_array("euler_sd", |m| &mut m.euler_sd)
            .output()
            .unit("rad")
            .display_unit("deg")
            .depends_on(none)
            .describe("Z-Y-Z angles of R_sd");
        t.real_array("euler_s", |m| &mut m.euler_s)
            .output()
            .unit("rad")
            .display_unit("deg")
            .depends_on(none)
            .describe("Z-Y-Z angles of R_s");
        t.real("err.pos", |m| &mut m.err_pos)
            .output()
            .unit("m")
            .display_unit("mm")
            .depends_on(none)
            .describe("|X_sd - X_s|");
        t.real("err.rot", |m| &mut m.err_rot)
            .output()
            .unit("rad")
            .display_unit("deg")
            .depends_on(none)
            .describe("angle between R_sd and R_s");
        t.real_array("wall.F", |m| &mut m.wall_f)
            .output()
            .unit("N")
            .depends_on(none)
            .describe("wall force on the stick, master base frame");
        t.boolean("wall.contact", |m| &mut m.wall_contact)
            .output()
            .depends_on(none)
            .describe("the stick is beyond a wall");
        t.real("wall.penetration", |m| &mut m.wall_penetration)
            .output()
            .unit("m")
            .display_unit("mm")
            .depends_on(none)
            .describe("deepest wall penetration, slave workspace");
        t.integer("mode", |m| &mut m.mode).output().depends_on(none).describe("0 disabled, 1 enabled, 2 clutched");
        t.integer("status", |m| &mut m.status).output().depends_on(none).describe(
            "0 ok; bits: 1 non-finite input, 2 target unreachable (held), 4 beyond joint limits (held), \
             8 near a singularity, 16 walls not passive, 32 master torque saturated, 64 slave torque saturated, \
             128 Z-Y-Z mapping degenerate, 256 implausible measurement (outside the arms' joint range plus margin, \
             or faster than their largest rate: torques zero)",
        );
        t.integer("ticks", |m| &mut m.ticks).output().depends_on(none).describe("controller ticks run since start");
    }

    fn new(setup: &Setup<'_>) -> Result<Self, String> {
        let data = Data::load(setup.resource_dir)?;
        Ok(TeleopController {
            time: 0.0,
            master_q: [0.0; 6],
            master_qd: [0.0; 6],
            slave_theta: [0.0; 6],
            slave_thetad: [0.0; 6],
            enable: true,
            clutch: false,
            p: params::Parameters::default(),
            master_tau: [0.0; 6],
            slave_tau: [0.0; 6],
            slave_theta_des: [0.0; 6],
            slave_q_des: [0.0; 6],
            x_sd: [0.0; 3],
            x_m: [0.0; 3],
            x_s: [0.0; 3],
            r_sd: [0.0; 9],
            r_m: [0.0; 9],
            r_s: [0.0; 9],
            euler_m: [0.0; 3],
            euler_sd: [0.0; 3],
            euler_s: [0.0; 3],
            err_pos: 0.0,
            err_rot: 0.0,
            wall_f: [0.0; 3],
            wall_contact: false,
            wall_penetration: 0.0,
            mode: 0,
            status: 0,
            ticks: 0,
            data,
            ctl: None,
            applied: Parameters::default(),
            start_time: 0.0,
            next_tick: 0,
        })
    }

    fn initialize(&mut self, experiment: &Experiment) -> Result<(), String> {
        let (ctl, applied) = params::build(&self.data, &self.p)?;
        self.start_time = experiment.start_time;
        self.next_tick = 0;
        self.ticks = 0;
        // The outputs at startTime are those of a tick on the current inputs; the tick that
        // counts runs in the first step (so calling this twice changes nothing).
        let mut preview = ctl.clone();
        let out = preview.step(&self.inputs());
        self.publish(&out);
        self.publish_euler(&out);
        self.ctl = Some(ctl);
        self.applied = applied;
        Ok(())
    }

    fn check_parameters(&self) -> Result<(), String> {
        match &self.ctl {
            Some(ctl) => params::check(ctl, &self.p),
            None => Ok(()),
        }
    }

    fn internal_steps(&self, h: f64) -> f64 {
        // Ts is fixed after initialization, so this is the tick count the loop below runs
        // (at most one more, where a tick falls on the step's end within tolerance).
        (h / self.applied.ts).ceil()
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError> {
        let Some(mut ctl) = self.ctl.take() else {
            return Err(StepError::Error("internal: no controller (initialization did not run)".into()));
        };
        let result = self.step_controller(&mut ctl, t, h);
        self.ctl = Some(ctl);
        result
    }

    fn save_state(&self, out: &mut Vec<u8>) {
        state::save(self, out);
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        state::load(self, bytes)
    }
}

impl TeleopController {
    fn step_controller(&mut self, ctl: &mut Controller, t: f64, h: f64) -> Result<(), StepError> {
        params::apply_changes(ctl, &self.p, &mut self.applied).map_err(StepError::Discard)?;
        let ts = self.applied.ts;
        let end = t + h - modeldescription::time_tolerance(t + h);
        let inputs = self.inputs();
        let mut last = None;
        // Bounded by the tick count the layer checked (plus one for rounding), whatever the
        // tick grid says.
        for _ in 0..=self.internal_steps(h) as u64 {
            let t_k = self.start_time + self.next_tick as f64 * ts;
            if t_k >= end {
                break;
            }
            last = Some(ctl.step(&inputs));
            self.next_tick += 1;
        }
        if let Some(out) = last {
            self.publish(&out);
            self.publish_euler(&out);
        }
        self.ticks = self.next_tick.min(i32::MAX as u64) as i32;
        Ok(())
    }
}

export_fmi2!(TeleopController);
