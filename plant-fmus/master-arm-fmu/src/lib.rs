//! The `master_arm` FMU: the tendon-pulley master arm of `plant_fmus::models` as an FMI 2.0
//! co-simulation slave, with the variables of the interface contract (`docs/interface.md`), among them
//! the parameters `counterbalance`, `rig`, `h_internal` and `integrator` and the output `limits`.
//!
//! Each `fmi2DoStep(t, h)` integrates `ceil(h / h_internal)` equal steps (ROS2 by default,
//! RK4 if `integrator` = 2) with the inputs held as they were set before the step. Outputs depend on the state only (no direct
//! feedthrough): `q` as the encoders read it, `qd` the true rates, the stick's pose and twist
//! from the true state and geometry (the operator's hand holds the real stick). `rig` (fixed,
//! default true) makes the plant the true rig of its data file's `rig` object, false the
//! nominal model exactly. The rig in force and the true joint state are the hidden state
//! saved with the FMU state.
//!
//! One step takes at most [`MAX_INTERNAL_STEPS`] internal steps (10 s at the default 1 ms): a
//! longer `h` is refused with fmi2Error and changes nothing. Start values and restored states
//! must lie in the arm's plausible envelope (`plausible` in its geometry file).
//!
//! Data: `resources/master_arm.json` (Table 1, limits; `teleop-core/data/`) and
//! `resources/master_arm_dynamics.json` (`plant-fmus/data/`), each checked when read (a missing
//! or invalid file fails `fmi2Instantiate`), or the compiled-in copies when the importer gives
//! no resource location.
// Scalar functions from the pure-Rust libm only (clippy.toml says why).
#![cfg_attr(not(test), deny(clippy::disallowed_methods))]

use modeldescription::codec::{Reader, Record, Writer};
use modeldescription::{export_fmi2, Declarations, DefaultExperiment, Experiment};
use modeldescription::{Model, ModelInfo, Setup, StepError};
use plant_fmus::dynamics::JointState;
use plant_fmus::fmu::{check_plausible, declare_integration, internal_steps, MAX_INTERNAL_STEPS};
use plant_fmus::models::defaults::{self, load_or, MASTER_ARM_DYNAMICS_JSON};
use plant_fmus::models::{Integrator, MasterArmData, MasterArmPlant, MasterInputs};
use teleop_core::kinematics::master::{JOINT_EFFORT_UNITS, JOINT_RATE_UNITS, JOINT_UNITS};
use teleop_core::kinematics::MasterArmParams;
use teleop_core::params::MASTER_ARM_JSON;

/// The model's own FMU-state bytes: the rig in force and the true joint state.
const STATE: Record = Record { tag: "master arm state", version: 2 };

/// The FMU's values; [`Model::declare`] maps each variable to a field.
pub struct MasterArmFmu {
    time: f64,
    tau: [f64; 6],
    hand_f: [f64; 3],
    hand_m: [f64; 3],
    q0: [f64; 6],
    counterbalance: f64,
    rig: bool,
    h_internal: f64,
    integrator: i32,
    q: [f64; 6],
    qd: [f64; 6],
    x: [f64; 3],
    v: [f64; 3],
    r: [f64; 9],
    w: [f64; 3],
    limits: i32,
    arm: MasterArmParams,
    data: MasterArmData,
    plant: MasterArmPlant,
}

impl MasterArmFmu {
    fn publish(&mut self) {
        let o = self.plant.outputs();
        (self.q, self.qd, self.x, self.v, self.r, self.w) = (o.q, o.qd, o.x, o.v, o.r, o.w);
        self.limits = i32::from(o.limits);
    }

    /// The plant for `rig`, rebuilt only when it changes (at initialization or a restored
    /// state; the true state is kept).
    fn with_rig(&mut self, rig: bool) -> Result<(), String> {
        if rig != self.plant.rig() {
            let state = *self.plant.state();
            self.plant = MasterArmPlant::new(self.arm, self.data, rig).map_err(|e| e.to_string())?;
            self.plant.set_state(state);
        }
        Ok(())
    }

    fn apply_parameters(&mut self) -> Result<(), String> {
        self.plant.set_counterbalance(self.counterbalance).map_err(|e| e.to_string())?;
        let integrator = Integrator::from_fmu(self.integrator)?;
        self.plant.set_integration(integrator, self.h_internal).map_err(|e| e.to_string())
    }
}

impl Model for MasterArmFmu {
    const INFO: ModelInfo = ModelInfo {
        model_name: "master_arm",
        model_identifier: "master_arm",
        description: "Tendon-pulley 6-DOF master arm (Table 1, 5R + 1P): rigid-body dynamics, reflected motor \
                      inertia, joint friction, end stops, gravity counterbalance, encoder quantization",
        author: "teleop project",
        version: "0.1.0",
        default_experiment: DefaultExperiment::fixed_step(10.0, 0.001),
        max_internal_steps: Some(MAX_INTERNAL_STEPS),
    };

    fn declare(t: &mut Declarations<Self>) {
        let arm = teleop_core::params::defaults::master_arm();
        let data = defaults::master_arm();
        let none: &[&str] = &[];
        t.real("time", |m| &mut m.time)
            .clock()
            .unit("s")
            .describe("simulation time, kept by the FMU (a local: no independent variable)");
        t.real_array("tau", |m| &mut m.tau)
            .input()
            .start(0.0)
            .unit_each(&JOINT_EFFORT_UNITS)
            .describe("motor torques at the joints (N.m; joint 3: N)");
        t.real_array("hand.F", |m| &mut m.hand_f)
            .input()
            .start(0.0)
            .unit("N")
            .describe("the operator's force on the stick, base frame");
        t.real_array("hand.M", |m| &mut m.hand_m)
            .input()
            .start(0.0)
            .unit("N.m")
            .describe("the operator's moment on the stick about the stick point, base frame");
        t.real_array("q0", |m| &mut m.q0)
            .parameter()
            .unit_each(&JOINT_UNITS)
            .start_each(&arm.home)
            .describe("start joints (rad; joint 3: m), at rest; default home (stick at [425, 10, 0] mm)");
        t.real("counterbalance", |m| &mut m.counterbalance)
            .parameter()
            .tunable()
            .start(data.counterbalance)
            .min(0.0)
            .max(1.5)
            .describe("fraction of the arm's gravity torque balanced by counterweights (1: fully)");
        t.boolean("rig", |m| &mut m.rig).parameter().fixed().start(true).describe(
            "true: the true rig (friction, link masses, DH lengths and joint zeros deviate from the nominal model as the data file's rig object says); false: the nominal model exactly",
        );
        declare_integration(t, &data.integration, |m| &mut m.h_internal, |m| &mut m.integrator);
        t.real_array("q", |m| &mut m.q)
            .output()
            .unit_each(&JOINT_UNITS)
            .depends_on(none)
            .describe("joint positions as the encoders read them (rad; joint 3: m)");
        t.real_array("qd", |m| &mut m.qd)
            .output()
            .unit_each(&JOINT_RATE_UNITS)
            .depends_on(none)
            .describe("true joint rates (rad/s; joint 3: m/s)");
        t.real_array("x", |m| &mut m.x)
            .output()
            .unit("m")
            .display_unit("mm")
            .depends_on(none)
            .describe("stick position, base frame (true state)");
        t.real_array("v", |m| &mut m.v).output().unit("m/s").depends_on(none).describe("stick velocity, base frame");
        t.real_array("R", |m| &mut m.r).output().depends_on(none).describe("stick orientation, row-major");
        t.real_array("w", |m| &mut m.w)
            .output()
            .unit("rad/s")
            .depends_on(none)
            .describe("stick angular velocity, base frame");
        t.integer("limits", |m| &mut m.limits)
            .output()
            .depends_on(none)
            .describe("bit i-1 set while joint i is beyond its limit (in its end stop)");
    }

    fn new(setup: &Setup<'_>) -> Result<Self, String> {
        let dir = setup.resource_dir;
        let arm = load_or(dir, "master_arm.json", MASTER_ARM_JSON).map_err(|e| e.to_string())?;
        let data = load_or(dir, "master_arm_dynamics.json", MASTER_ARM_DYNAMICS_JSON).map_err(|e| e.to_string())?;
        let plant = MasterArmPlant::new(arm, data, true).map_err(|e| e.to_string())?;
        Ok(MasterArmFmu {
            time: 0.0,
            tau: [0.0; 6],
            hand_f: [0.0; 3],
            hand_m: [0.0; 3],
            q0: [0.0; 6],
            counterbalance: 0.0,
            rig: true,
            h_internal: 0.0,
            integrator: 1,
            q: [0.0; 6],
            qd: [0.0; 6],
            x: [0.0; 3],
            v: [0.0; 3],
            r: [0.0; 9],
            w: [0.0; 3],
            limits: 0,
            arm,
            data,
            plant,
        })
    }

    fn initialize(&mut self, _: &Experiment) -> Result<(), String> {
        self.check_parameters()?;
        self.with_rig(self.rig)?;
        self.apply_parameters()?;
        self.plant.set_state(JointState { q: self.q0, qd: [0.0; 6] });
        self.publish();
        Ok(())
    }

    fn check_parameters(&self) -> Result<(), String> {
        check_plausible("q0", self.plant.arm().plausible(&self.q0, &[0.0; 6]), &self.q0, &[0.0; 6])
    }

    fn internal_steps(&self, h: f64) -> f64 {
        internal_steps(h, self.h_internal)
    }

    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), StepError> {
        // Every step: counterbalance is tunable, and a restored FMU state may carry other
        // values. The layer keeps both within their min/max, so this cannot fail.
        self.apply_parameters().map_err(StepError::Discard)?;
        let inputs = MasterInputs { tau: self.tau, force: self.hand_f, moment: self.hand_m };
        self.plant.advance(&inputs, h).map_err(|e| StepError::Discard(e.to_string()))?;
        self.publish();
        Ok(())
    }

    fn save_state(&self, out: &mut Vec<u8>) {
        let s = self.plant.state();
        Writer::new(out, STATE).bool(self.plant.rig()).f64s(&s.q).f64s(&s.qd);
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut r = Reader::new(bytes, STATE)?;
        let rig = r.bool("rig in force")?;
        let (q, qd) = (r.f64s("q")?, r.f64s("qd")?);
        r.finish()?;
        check_plausible("master arm state", self.plant.arm().plausible(&q, &qd), &q, &qd)?;
        self.with_rig(rig)?;
        self.plant.set_state(JointState { q, qd });
        Ok(())
    }
}

export_fmi2!(MasterArmFmu);
