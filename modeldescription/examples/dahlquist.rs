//! The export layer's test FMU: `x' = -k x + u + w[1] + w[2]`, solved exactly over each
//! communication step (the forcing is held constant over a step), so results can be checked
//! against the closed form `x(t) = x0 e^{-k t}`. It has a variable of every type, an array,
//! the independent variable, a hidden state (the integral behind `mean_x`) and an input
//! `fault` that makes a step fail on purpose. `cargo xtask dist --examples` packages it into
//! `target/test-fmus/dahlquist.fmu`.

use modeldescription::codec::{Reader, Record, Writer};
use modeldescription::{export_fmi2, Declarations, DefaultExperiment, Experiment};
use modeldescription::{Model, ModelInfo, Setup, StepError};

/// The model's own FMU-state bytes: the integral behind `mean_x` and the start time.
const STATE: Record = Record { tag: "dahlquist state", version: 1 };

/// The model's values; the table below maps each FMU variable to one field.
#[derive(Default)]
pub struct Dahlquist {
    /// The independent variable: kept at the communication point by the layer.
    time: f64,
    k: f64,
    x0: f64,
    u: f64,
    w: [f64; 2],
    frozen: bool,
    fault: i32,
    label: String,
    x: f64,
    der_x: f64,
    mean_x: f64,
    steps: i32,
    status: String,
    /// Not an FMU variable: saved through `save_state`.
    integral: f64,
    t_start: f64,
    /// Read from `resources/label.txt` when the importer gave a resource location.
    resource_note: Option<String>,
}

impl Dahlquist {
    fn forcing(&self) -> f64 {
        self.u + self.w[0] + self.w[1]
    }

    fn update_outputs(&mut self, now: f64) {
        self.der_x = -self.k * self.x + self.forcing();
        let elapsed = now - self.t_start;
        self.mean_x = if elapsed > 0.0 { self.integral / elapsed } else { self.x };
    }
}

impl Model for Dahlquist {
    const INFO: ModelInfo = ModelInfo {
        model_name: "dahlquist",
        model_identifier: "dahlquist",
        description: "x' = -k x + u + w[1] + w[2], solved exactly per step: the export layer's test model",
        author: "teleop project",
        version: "1.0",
        default_experiment: DefaultExperiment {
            start_time: 0.0,
            stop_time: Some(10.0),
            step_size: Some(0.1),
            tolerance: None,
        },
        max_internal_steps: None,
    };

    fn declare(t: &mut Declarations<Self>) {
        t.real("time", |m| &mut m.time).independent().unit("s").describe("simulation time");
        t.real("k", |m| &mut m.k).parameter().tunable().start(1.0).min(0.0).unit("1/s").describe("decay rate");
        t.real("x0", |m| &mut m.x0).parameter().start(1.0).unit("m").display_unit("mm").describe("x at startTime");
        t.real("u", |m| &mut m.u).input().start(0.0).unit("m/s").describe("forcing");
        t.real_array("w", |m| &mut m.w).input().start(0.0).unit("m/s").describe("more forcing");
        t.boolean("frozen", |m| &mut m.frozen).input().start(false).describe("holds x while true");
        t.integer("fault", |m| &mut m.fault)
            .input()
            .start(0)
            .min(0.0)
            .max(3.0)
            .describe("makes the next step fail: 1 discard, 2 error, 3 terminate");
        t.string("label", |m| &mut m.label).parameter().start("dahlquist").describe("prefix of status");
        t.real("x", |m| &mut m.x).output().unit("m").display_unit("mm").depends_on(&[]).describe("the state");
        t.real("der_x", |m| &mut m.der_x).output().unit("m/s").depends_on(&["u", "w"]).describe("x'");
        t.real("mean_x", |m| &mut m.mean_x).output().unit("m").depends_on(&[]).describe("mean of x since start");
        t.integer("steps", |m| &mut m.steps).output().depends_on(&[]).describe("steps taken");
        t.string("status", |m| &mut m.status).output().depends_on(&[]).describe("label and resource note");
    }

    fn new(setup: &Setup<'_>) -> Result<Self, String> {
        let resource_note = match setup.resource_dir.map(|d| d.join("label.txt")) {
            Some(path) if path.exists() => {
                let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
                Some(text.trim().to_owned())
            }
            _ => None,
        };
        Ok(Dahlquist { resource_note, ..Default::default() })
    }

    fn initialize(&mut self, experiment: &Experiment) -> Result<(), String> {
        self.t_start = experiment.start_time;
        self.x = self.x0;
        self.integral = 0.0;
        self.steps = 0;
        self.update_outputs(experiment.start_time);
        // Only here: a step must not allocate.
        self.status = match &self.resource_note {
            Some(note) => format!("{} ok ({note})", self.label),
            None => format!("{} ok", self.label),
        };
        Ok(())
    }

    fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError> {
        match self.fault {
            1 => return Err(StepError::Discard("fault = 1 asks to discard this step".into())),
            2 => return Err(StepError::Error("fault = 2 asks for an error".into())),
            3 => return Err(StepError::Terminate("fault = 3 asks to end the simulation".into())),
            _ => {}
        }
        if !self.frozen {
            let (k, f, x) = (self.k, self.forcing(), self.x);
            // Exact solution with constant forcing: x(h) = x e^{-kh} + f (1 - e^{-kh}) / k.
            let (x_new, integral) = if (k * h).abs() < 1e-8 {
                (x + f * h, x * h + 0.5 * f * h * h)
            } else {
                let decay = -(-k * h).exp_m1() / k; // (1 - e^{-kh}) / k
                let x_inf = f / k;
                (x_inf + (x - x_inf) * (-k * h).exp(), x_inf * h + (x - x_inf) * decay)
            };
            self.x = x_new;
            self.integral += integral;
        } else {
            self.integral += self.x * h;
        }
        self.steps += 1;
        self.update_outputs(t + h);
        Ok(())
    }

    fn save_state(&self, out: &mut Vec<u8>) {
        Writer::new(out, STATE).f64(self.integral).f64(self.t_start);
    }

    fn load_state(&mut self, bytes: &[u8]) -> Result<(), String> {
        let mut r = Reader::new(bytes, STATE)?;
        let (integral, t_start) = (r.f64("integral")?, r.f64("start time")?);
        r.finish()?;
        self.integral = integral;
        self.t_start = t_start;
        Ok(())
    }
}

export_fmi2!(Dahlquist);
