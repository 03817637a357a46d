//! The `chula3` FMU: the Chula III slave of `plant_fmus::models` as an FMI 2.0 co-simulation
//! slave, with the variables of the interface contract (`docs/interface.md`), among them
//! `rig`, `h_internal`, `integrator` and the outputs `q` (DH joint angles), `limits` and
//! `saturated`.
//!
//! Inputs are the actuator torques at the link side (joint 3: the five-bar's forearm
//! actuator), clamped at the drives' limits; outputs are actuator angles as the encoders read
//! them, true rates and the tool pose from the true state and geometry. `rig` (fixed, default
//! true) makes the plant the true rig of its data file's `rig` object, false the nominal model
//! exactly. Each `fmi2DoStep(t, h)` integrates
//! `ceil(h / h_internal)` equal steps (ROS2 by default, RK4 if `integrator` = 2) with the
//! inputs held. The payload (kg; at the tool point in the nominal model, at the rig's
//! `payload_com` on the true rig) is fixed at initialization; the hidden state saved with the
//! FMU state is the payload and the rig in force and the true actuator state.
//!
//! One step takes at most [`MAX_INTERNAL_STEPS`] internal steps (10 s at the default 1 ms): a
//! longer `h` is refused with fmi2Error and changes nothing. Start values and restored states
//! must lie in the arm's plausible envelope (`plausible` in its geometry file).
//!
//! Data: `resources/chula3.json` (geometry, limits; `teleop-core/data/`) and
//! `resources/chula3_dynamics.json` (`plant-fmus/data/`), each checked when read
//! (a missing or invalid file fails `fmi2Instantiate`), or the compiled-in copies when the
//! importer gives no resource location.

use modeldescription::codec::{Reader, Record, Writer};
use modeldescription::{export_fmi2, Declarations, DefaultExperiment, Experiment};
use modeldescription::{Description, Model, ModelInfo, Setup, StepError, Value};
use plant_fmus::dynamics::JointState;
use plant_fmus::fmu::{check_plausible, declare_integration, internal_steps, MAX_INTERNAL_STEPS};
use plant_fmus::models::defaults::{self, load_or, CHULA3_DYNAMICS_JSON};
use plant_fmus::models::{Chula3Data, Chula3Plant, Integrator};
use teleop_core::kinematics::Chula3Params;
use teleop_core::params::CHULA3_JSON;

/// The model's own FMU-state bytes: the payload and the rig in force and the true joint state.
const STATE: Record = Record { tag: "Chula III state", version: 2 };

/// The FMU's values; [`Model::declare`] maps each variable to a field.
pub struct Chula3Fmu {
    time: f64,
    tau: [f64; 6],
    payload: f64,
    rig: bool,
    theta0: [f64; 6],
    h_internal: f64,
    integrator: i32,
    theta: [f64; 6],
    thetad: [f64; 6],
    x: [f64; 3],
    r: [f64; 9],
    q: [f64; 6],
    limits: i32,
    saturated: i32,
    geometry: Chula3Params,
    data: Chula3Data,
    plant: Chula3Plant,
}

impl Chula3Fmu {
    fn publish(&mut self) {
        let o = self.plant.outputs();
        (self.theta, self.thetad, self.x, self.r, self.q) = (o.theta, o.thetad, o.x, o.r, o.q);
        self.limits = i32::from(o.limits);
        self.saturated = i32::from(self.plant.saturation_bits(&self.tau));
    }

    /// `Err` if actuator angles `theta` and rates `thetad` are outside the arm's plausible
    /// envelope (its DH joint range plus margin, largest rate).
    fn plausible(&self, what: &str, theta: &[f64; 6], thetad: &[f64; 6]) -> Result<(), String> {
        let arm = self.plant.kinematics();
        check_plausible(what, arm.plausible(&arm.five_bar().joints_from_actuators(theta), thetad), theta, thetad)
    }

    /// The plant for `payload` and `rig`, rebuilt only when either changes (a new chain
    /// allocates).
    fn with_payload(&mut self, payload: f64, rig: bool) -> Result<(), String> {
        if payload != self.plant.payload() || rig != self.plant.rig() {
            let state = *self.plant.state();
            self.plant = Chula3Plant::new(self.geometry, self.data, payload, rig).map_err(|e| e.to_string())?;
            self.plant.set_state(state);
        }
        let integrator = Integrator::from_fmu(self.integrator)?;
        self.plant.set_integration(integrator, self.h_internal).map_err(|e| e.to_string())
    }
}

impl Model for Chula3Fmu {
    const INFO: ModelInfo = ModelInfo {
        model_name: "chula3",
        model_identifier: "chula3",
        description: "Chula III 6-DOF slave arm: joints 2 and 3 driven through a parallelogram five-bar, geared \
                      brushless (1-3) and DC (4-6) drives with torque limits, friction, end stops, a payload \
                      at the tool, encoder quantization",
        author: "teleop project",
        version: "0.1.0",
        default_experiment: DefaultExperiment::fixed_step(10.0, 0.001),
        max_internal_steps: Some(MAX_INTERNAL_STEPS),
    };

    fn declare(t: &mut Declarations<Self>) {
        let data = defaults::chula3();
        let home = Chula3Plant::from_defaults(data.payload).expect("shipped Chula III data is valid").home_actuators();
        let none: &[&str] = &[];
        t.real("time", |m| &mut m.time).independent().unit("s").describe("simulation time");
        t.real_array("tau", |m| &mut m.tau).input().start(0.0).unit("N.m").describe(
            "actuator torques at the link side (3: the forearm's five-bar actuator), clamped at the drives' limits",
        );
        t.real("payload", |m| &mut m.payload)
            .parameter()
            .start(data.payload)
            .min(0.0)
            .max(20.0)
            .unit("kg")
            .describe("payload mass: a point mass at the tool point (rig = false) or at the rig's payload_com");
        t.boolean("rig", |m| &mut m.rig).parameter().fixed().start(true).describe(
            "true: the true rig (gear friction, link masses, lengths, joint zeros and the payload's centre of mass deviate from the nominal model as the data file's rig object says); false: the nominal model exactly",
        );
        t.real_array("theta0", |m| &mut m.theta0)
            .parameter()
            .start_each(&home)
            .unit("rad")
            .display_unit("deg")
            .describe("start actuator angles, at rest; default home (tool at [357, 0, 182] mm pointing down)");
        declare_integration(t, &data.integration, |m| &mut m.h_internal, |m| &mut m.integrator);
        t.real_array("theta", |m| &mut m.theta)
            .output()
            .unit("rad")
            .display_unit("deg")
            .depends_on(none)
            .describe("actuator angles as the encoders read them (3: the forearm's absolute angle)");
        t.real_array("thetad", |m| &mut m.thetad)
            .output()
            .unit("rad/s")
            .depends_on(none)
            .describe("true actuator rates");
        t.real_array("x", |m| &mut m.x)
            .output()
            .unit("m")
            .display_unit("mm")
            .depends_on(none)
            .describe("tool position, base frame (true state)");
        t.real_array("R", |m| &mut m.r).output().depends_on(none).describe("tool orientation, row-major");
        t.real_array("q", |m| &mut m.q)
            .output()
            .unit("rad")
            .display_unit("deg")
            .depends_on(none)
            .describe("true DH joint angles (3: the elbow's relative angle)");
        t.integer("limits", |m| &mut m.limits)
            .output()
            .depends_on(none)
            .describe("bit i-1 set while DH joint i is beyond its limit (in its end stop)");
        t.integer("saturated", |m| &mut m.saturated)
            .output()
            .depends_on(none)
            .describe("bit i-1 set when tau[i] exceeded drive i's torque limit over the last step");
    }

    fn new(setup: &Setup<'_>) -> Result<Self, String> {
        let dir = setup.resource_dir;
        let geometry: Chula3Params = load_or(dir, "chula3.json", CHULA3_JSON).map_err(|e| e.to_string())?;
        let data: Chula3Data = load_or(dir, "chula3_dynamics.json", CHULA3_DYNAMICS_JSON).map_err(|e| e.to_string())?;
        let plant = Chula3Plant::new(geometry, data, data.payload, true).map_err(|e| e.to_string())?;
        Ok(Chula3Fmu {
            time: 0.0,
            tau: [0.0; 6],
            payload: data.payload,
            rig: true,
            theta0: [0.0; 6],
            h_internal: data.integration.h_internal,
            integrator: data.integration.integrator.code(),
            theta: [0.0; 6],
            thetad: [0.0; 6],
            x: [0.0; 3],
            r: [0.0; 9],
            q: [0.0; 6],
            limits: 0,
            saturated: 0,
            geometry,
            data,
            plant,
        })
    }

    fn initialize(&mut self, _: &Experiment) -> Result<(), String> {
        self.check_parameters()?;
        self.with_payload(self.payload, self.rig)?;
        self.plant.set_state(JointState { q: self.theta0, qd: [0.0; 6] });
        self.publish();
        Ok(())
    }

    fn check_parameters(&self) -> Result<(), String> {
        self.plausible("theta0", &self.theta0, &[0.0; 6])
    }

    fn internal_steps(&self, h: f64) -> f64 {
        internal_steps(h, self.h_internal)
    }

    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), StepError> {
        // A restored FMU state rebuilt the plant for its payload already; h_internal is kept
        // within its min/max by the layer, so this neither allocates nor fails here.
        let integrator = Integrator::from_fmu(self.integrator).map_err(StepError::Discard)?;
        self.plant.set_integration(integrator, self.h_internal).map_err(|e| StepError::Discard(e.to_string()))?;
        self.plant.advance(&self.tau, h).map_err(|e| StepError::Discard(e.to_string()))?;
        self.publish();
        Ok(())
    }

    fn save_state(&self, out: &mut Vec<u8>) {
        let s = self.plant.state();
        Writer::new(out, STATE).f64(self.plant.payload()).bool(self.plant.rig()).f64s(&s.q).f64s(&s.qd);
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut r = Reader::new(bytes, STATE)?;
        let payload = r.f64("payload in force")?;
        let rig = r.bool("rig in force")?;
        let state = JointState { q: r.f64s("q")?, qd: r.f64s("qd")? };
        r.finish()?;
        // The payload in force is a copy of the parameter: checked as fmi2Set* checks it.
        let desc = Description::<Self>::of_model().map_err(|e| e.to_string())?;
        desc.check_value("payload", &Value::Real(payload)).map_err(|e| format!("payload in force: {e}"))?;
        self.plausible("Chula III state", &state.q, &state.qd)?;
        self.with_payload(payload, rig)?;
        self.plant.set_state(state);
        Ok(())
    }
}

export_fmi2!(Chula3Fmu);
