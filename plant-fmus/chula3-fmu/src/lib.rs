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
// Scalar functions from the pure-Rust libm only (clippy.toml says why).
#![cfg_attr(not(test), deny(clippy::disallowed_methods))]

use modeldescription::codec::{Reader, Record, Writer};
use modeldescription::{export_fmi2, Declarations, DefaultExperiment, EnumType, Experiment};
use modeldescription::{Description, Model, ModelInfo, Setup, StepError, Value};
use plant_fmus::dynamics::JointState;
use plant_fmus::fmu::{check_plausible, declare_integration, internal_steps, MAX_INTERNAL_STEPS};
use plant_fmus::models::defaults::{self, load_or, CHULA3_DYNAMICS_JSON};
use plant_fmus::models::environment::{Environment, ObjectSpec, Primitive, MAX_OBJECTS};
use plant_fmus::models::ft_sensor::{FtReading, FtSensor};
use plant_fmus::models::{Chula3Data, Chula3Plant, Integrator};
use teleop_core::codes::{CodeList, Coded};
use teleop_core::kinematics::Chula3Params;
use teleop_core::params::CHULA3_JSON;

/// The model's own FMU-state bytes: the payload and the rig in force, the true joint state
/// and the wrist sensor's filter and noise generator.
const STATE: Record = Record { tag: "Chula III state", version: 3 };

/// Largest `env[k].center` coordinate and `env[k].size`, m.
const ENV_EXTENT: f64 = 10.0;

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
    env: [ObjectSpec; MAX_OBJECTS],
    ft_seed: i32,
    ft_ideal: bool,
    contact_f: [f64; 3],
    contact_active: bool,
    ft_f: [f64; 3],
    ft_m: [f64; 3],
    ft_saturated: bool,
    sensor: FtSensor,
    geometry: Chula3Params,
    data: Chula3Data,
    plant: Chula3Plant,
}

impl Chula3Fmu {
    /// The outputs after a step of `h` seconds (0 at initialization: the sensor's filter
    /// starts at its input).
    fn publish(&mut self, h: f64) {
        let o = self.plant.outputs();
        (self.theta, self.thetad, self.x, self.r, self.q) = (o.theta, o.thetad, o.x, o.r, o.q);
        self.limits = i32::from(o.limits);
        self.saturated = i32::from(self.plant.saturation_bits(&self.tau));
        (self.contact_f, self.contact_active) = (o.contact_force, o.contact);
        let truth = self.plant.wrist_wrench(&self.tau);
        let reading = match self.ft_ideal {
            true => FtReading { wrench: truth, saturated: false },
            false => self.sensor.sample(&truth, h),
        };
        let w = reading.wrench;
        (self.ft_f, self.ft_m, self.ft_saturated) = ([w[0], w[1], w[2]], [w[3], w[4], w[5]], reading.saturated);
    }

    /// The objects of the `env[k].*` parameters.
    fn environment(&self) -> Result<Environment, String> {
        Environment::from_specs(&self.env).map_err(|e| e.to_string())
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
        t.real("time", |m| &mut m.time)
            .clock()
            .unit("s")
            .describe("simulation time, kept by the FMU (a local: no independent variable)");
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
        for k in 0..MAX_OBJECTS {
            declare_object(t, k);
        }
        t.integer("ft.seed", |m| &mut m.ft_seed)
            .parameter()
            .fixed()
            .start(1)
            .min(0.0)
            .describe("seed of the wrist sensor's noise (the same seed, the same noise on every run)");
        t.boolean("ft.ideal", |m| &mut m.ft_ideal)
            .parameter()
            .fixed()
            .start(false)
            .describe("true: the wrist sensor reads the true wrench (no bias, noise, filter, range or counts)");
        t.real_array("contact.F", |m| &mut m.contact_f)
            .output()
            .unit("N")
            .depends_on(none)
            .describe("force of the environment (env[k]) on the tool point, base frame (true)");
        t.boolean("contact.active", |m| &mut m.contact_active)
            .output()
            .depends_on(none)
            .describe("some object of the environment pushes on the tool");
        t.real_array("ft.F", |m| &mut m.ft_f).output().unit("N").depends_on(none).describe(
            "wrist sensor force: what the tool side applies to the sensor (contact, payload weight and inertia), sensor frame (the tool frame's axes), with the sensor's bias, noise, low-pass and counts",
        );
        t.real_array("ft.M", |m| &mut m.ft_m).output().unit("N.m").depends_on(none).describe(
            "wrist sensor moment about the sensor's origin (the tool point at ft_sensor.tip in it), sensor frame",
        );
        t.boolean("ft.saturated", |m| &mut m.ft_saturated)
            .output()
            .depends_on(none)
            .describe("some axis of the wrist sensor is at its range (its reading clipped)");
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
            env: [ObjectSpec::default(); MAX_OBJECTS],
            ft_seed: 1,
            ft_ideal: false,
            contact_f: [0.0; 3],
            contact_active: false,
            ft_f: [0.0; 3],
            ft_m: [0.0; 3],
            ft_saturated: false,
            sensor: FtSensor::new(data.ft_sensor, 1),
            geometry,
            data,
            plant,
        })
    }

    fn initialize(&mut self, _: &Experiment) -> Result<(), String> {
        self.check_parameters()?;
        self.with_payload(self.payload, self.rig)?;
        self.plant.set_state(JointState { q: self.theta0, qd: [0.0; 6] });
        self.plant.set_environment(self.environment()?);
        self.sensor = FtSensor::new(self.data.ft_sensor, self.ft_seed as u64);
        self.publish(0.0);
        Ok(())
    }

    fn check_parameters(&self) -> Result<(), String> {
        self.plausible("theta0", &self.theta0, &[0.0; 6])?;
        self.environment().map(|_| ())
    }

    fn internal_steps(&self, h: f64) -> f64 {
        internal_steps(h, self.h_internal)
    }

    fn do_step(&mut self, _t: f64, h: f64) -> Result<(), StepError> {
        // A restored FMU state rebuilt the plant for its payload already; h_internal is kept
        // within its min/max by the layer, so this neither allocates nor fails here.
        let integrator = Integrator::from_fmu(self.integrator).map_err(StepError::Discard)?;
        self.plant.set_integration(integrator, self.h_internal).map_err(|e| StepError::Discard(e.to_string()))?;
        // The env[k] parameters are tunable (and checked when changed).
        self.plant.set_environment(self.environment().map_err(StepError::Discard)?);
        self.plant.advance(&self.tau, h).map_err(|e| StepError::Discard(e.to_string()))?;
        self.publish(h);
        Ok(())
    }

    fn save_state(&self, out: &mut Vec<u8>) {
        let s = self.plant.state();
        let (filtered, rng) = self.sensor.state();
        Writer::new(out, STATE)
            .f64(self.plant.payload())
            .bool(self.plant.rig())
            .f64s(&s.q)
            .f64s(&s.qd)
            .bool(filtered.is_some())
            .f64s(&filtered.unwrap_or([0.0; 6]))
            .u64(rng);
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut r = Reader::new(bytes, STATE)?;
        let payload = r.f64("payload in force")?;
        let rig = r.bool("rig in force")?;
        let state = JointState { q: r.f64s("q")?, qd: r.f64s("qd")? };
        let started = r.bool("sensor filter started")?;
        let filtered: [f64; 6] = r.f64s("sensor filter")?;
        let rng = r.u64("sensor noise state")?;
        r.finish()?;
        if !filtered.iter().all(|v| v.is_finite()) {
            return Err(format!("sensor filter: {filtered:?} is not finite"));
        }
        // The payload in force is a copy of the parameter: checked as fmi2Set* checks it.
        let desc = Description::<Self>::of_model().map_err(|e| e.to_string())?;
        desc.check_value("payload", &Value::Real(payload)).map_err(|e| format!("payload in force: {e}"))?;
        self.plausible("Chula III state", &state.q, &state.qd)?;
        self.with_payload(payload, rig)?;
        self.plant.set_state(state);
        self.sensor.set_state(started.then_some(filtered), rng);
        Ok(())
    }
}

/// One vector of an object's settings as a parameter: name, field, start, range, meaning.
struct VectorParam {
    field: &'static str,
    get: fn(&mut ObjectSpec) -> &mut [f64; 3],
    start: [f64; 3],
    range: (f64, f64),
    what: &'static str,
}

/// A number of an object's settings.
type ScalarField = fn(&mut ObjectSpec) -> &mut f64;

/// The parameters of object `k` (0-based), `env[k+1].*`.
fn declare_object(t: &mut Declarations<Chula3Fmu>, k: usize) {
    let name = |field: &str| format!("env[{}].{field}", k + 1);
    let describe = |what: &str| format!("object {}: {what}", k + 1);
    t.integer_with(&name("shape"), move |m| &mut m.env[k].shape)
        .parameter()
        .tunable()
        .start(0)
        .min(0.0)
        .max(f64::from(Primitive::max_code()))
        .enumeration(EnumType::new(
            Primitive::TYPE_NAME,
            std::iter::once((0, "none", "no object")).chain(teleop_core::codes::items::<Primitive>()),
        ))
        .describe(&describe(&format!("0 none, {}", CodeList::<Primitive>::new())));
    let vectors = [
        VectorParam {
            field: "center",
            get: |o| &mut o.center,
            start: [0.0; 3],
            range: (-ENV_EXTENT, ENV_EXTENT),
            what: "centre (a point of the plane), slave base frame",
        },
        VectorParam {
            field: "axis",
            get: |o| &mut o.axis,
            start: [0.0, 0.0, 1.0],
            range: (-1.0, 1.0),
            what: "plane normal (out of the solid), box's third edge, cylinder axis; slave base frame",
        },
        VectorParam {
            field: "size",
            get: |o| &mut o.size,
            start: [0.0; 3],
            range: (0.0, ENV_EXTENT),
            what: "box edges; sphere radius; cylinder radius and length",
        },
    ];
    for v in vectors {
        let get = v.get;
        let d = t.real_slice(&name(v.field), 3, move |m| &mut get(&mut m.env[k])[..]);
        d.parameter().tunable().start_each(&v.start).min(v.range.0).max(v.range.1).describe(&describe(v.what));
        if v.field != "axis" {
            d.unit("m").display_unit("mm");
        }
    }
    let scalars: [(&str, ScalarField, f64, &str, &str); 3] = [
        ("stiffness", |o| &mut o.stiffness, 1e7, "N/m", "contact stiffness"),
        ("damping", |o| &mut o.damping, 1e5, "N.s/m", "contact damping on the speed into the object"),
        ("friction", |o| &mut o.friction, 2.0, "", "Coulomb friction coefficient (no unit)"),
    ];
    for (field, get, max, unit, what) in scalars {
        let d = t.real_slice(&name(field), 1, move |m| core::slice::from_mut(get(&mut m.env[k])));
        d.parameter().tunable().start(0.0).min(0.0).max(max).describe(&describe(what));
        if !unit.is_empty() {
            d.unit(unit);
        }
    }
}

export_fmi2!(Chula3Fmu);
