//! The `teleop_controller` FMU: the master–slave controller of `teleop-core` as an FMI 2.0
//! co-simulation slave. The variables are those of the interface contract (`docs/interface.md`),
//! among them PID gains, orientation outputs and the teleoperation mode.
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
// Scalar functions from the pure-Rust libm only (clippy.toml says why).
#![cfg_attr(not(test), deny(clippy::disallowed_methods))]

mod params;
mod state;

use modeldescription::{export_fmi2, Declarations, DefaultExperiment, EnumType, Experiment};
use modeldescription::{Model, ModelInfo, Setup, StepError};
use params::{Data, Parameters};
use teleop_core::codes::Coded;
use teleop_core::controller::Mode;
use teleop_core::kinematics::master::{JOINT_RATE_UNITS, JOINT_UNITS};
use teleop_core::tick::{Field, Units, OUTPUTS};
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
    slave_ft_f: [f64; 3],
    slave_ft_m: [f64; 3],
    // parameters
    pub(crate) p: params::Parameters,
    // outputs: the core's table, and the FMU's own tick count
    out: TickOutputs,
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
            slave_ft: [
                self.slave_ft_f[0],
                self.slave_ft_f[1],
                self.slave_ft_f[2],
                self.slave_ft_m[0],
                self.slave_ft_m[1],
                self.slave_ft_m[2],
            ],
        }
    }

    /// Shows the last tick's outputs, with the Z-Y-Z angles; only when the importer may look
    /// (after a step), never inside the tick loop.
    fn publish(&mut self, out: &TickOutputs) {
        self.out = out.with_euler();
    }
}

/// Declares the outputs of the core's table, each at its field of `m.out`.
fn declare_outputs(t: &mut Declarations<TeleopController>) {
    let none: &[&str] = &[];
    for o in OUTPUTS {
        let d = match o.field {
            Field::Reals(get) => t.real_slice(o.name, o.len(), move |m| get(&mut m.out)),
            Field::Boolean(get) => t.boolean_with(o.name, move |m| get(&mut m.out)),
            Field::Mode(get) => t
                .coded(o.name, move |m| get(&mut m.out))
                .enumeration(EnumType::new(Mode::TYPE_NAME, teleop_core::codes::items::<Mode>())),
            Field::Status(get) => t.coded(o.name, move |m| get(&mut m.out)),
        };
        d.output().depends_on(none).describe(&o.description().to_string());
        match o.units {
            Units::None => d,
            Units::All(unit, "") => d.unit(unit),
            Units::All(unit, display) => d.unit(unit).display_unit(display),
            Units::Each(each) => d.unit_each(each),
        };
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
        t.real("time", |m| &mut m.time)
            .clock()
            .unit("s")
            .describe("simulation time, kept by the FMU (a local: no independent variable)");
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
        t.real_array("slave.ft.F", |m| &mut m.slave_ft_f).input().start(0.0).unit("N").describe(
            "the slave's wrist sensor force, its frame (the tool frame's axes): what the tool side applies to it",
        );
        t.real_array("slave.ft.M", |m| &mut m.slave_ft_m)
            .input()
            .start(0.0)
            .unit("N.m")
            .describe("the slave's wrist sensor moment about its origin, its frame");
        params::declare(t);
        declare_outputs(t);
        let none: &[&str] = &[];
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
            slave_ft_f: [0.0; 3],
            slave_ft_m: [0.0; 3],
            p: params::Parameters::default(),
            out: TickOutputs::default(),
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
        }
        self.ticks = self.next_tick.min(i32::MAX as u64) as i32;
        Ok(())
    }
}

export_fmi2!(TeleopController);
