//! `dist/teleop_controller.fmu` imported with the crates.io `fmi` crate (a second, independent
//! importer beside fmpy): 1000 co-simulation steps of 1 ms must give, bit for bit, what
//! teleop-core's own `Controller` gives on the same inputs; FMU state saved and restored
//! through the crate must continue identically; a refused call must come back as an error
//! with a log line.

use std::sync::Mutex;

use fmi::fmi2::import::Fmi2Import;
use fmi::fmi2::instance::{CoSimulation, Common, InstanceCS};
use fmi::fmi2::Fmi2Error;
use fmi::traits::{FmiImport, FmiStatus};
use fmi_import_tests::{array_references, import_controller, value_reference};
use teleop_core::guidance::spec::PAPER_CYLINDER_JSON;
use teleop_core::guidance::WallSetSpec;
use teleop_core::{Controller, TickInputs, TickOutputs};

const TS: f64 = 0.001;

/// The real outputs compared, in the order of [`real_outputs`]; a length of 0 is a scalar.
const REAL_OUTPUTS: [(&str, usize); 17] = [
    ("master.tau", 6),
    ("slave.tau", 6),
    ("slave.theta_des", 6),
    ("slave.q_des", 6),
    ("x_sd", 3),
    ("x_m", 3),
    ("x_s", 3),
    ("R_sd", 9),
    ("R_m", 9),
    ("R_s", 9),
    ("euler_m", 3),
    ("euler_sd", 3),
    ("euler_s", 3),
    ("err.pos", 0),
    ("err.rot", 0),
    ("wall.F", 3),
    ("wall.penetration", 0),
];

/// teleop-core's outputs in the order of [`REAL_OUTPUTS`].
fn real_outputs(o: &TickOutputs) -> Vec<f64> {
    let mut v = Vec::new();
    for a in [&o.master_tau, &o.slave_tau, &o.slave_theta_des, &o.slave_q_des] {
        v.extend_from_slice(a);
    }
    for a in [&o.x_sd, &o.x_m, &o.x_s] {
        v.extend_from_slice(a);
    }
    for a in [&o.r_sd, &o.r_m, &o.r_s] {
        v.extend_from_slice(a);
    }
    for a in [o.euler_m(), o.euler_sd(), o.euler_s()] {
        v.extend_from_slice(&a);
    }
    v.extend([o.err_pos, o.err_rot]);
    v.extend_from_slice(&o.wall_f);
    v.push(o.wall_penetration);
    v
}

/// Value references of the inputs and outputs, from the model description.
struct Io {
    inputs: Vec<u32>,
    switches: [u32; 2],
    reals: Vec<u32>,
    names: Vec<String>,
    contact: u32,
    integers: [u32; 3],
}

impl Io {
    fn new(import: &Fmi2Import) -> Io {
        let mut inputs = Vec::new();
        for name in ["master.q", "master.qd", "slave.theta", "slave.thetad"] {
            inputs.extend(array_references::<6>(import, name));
        }
        let mut names = Vec::new();
        for (name, n) in REAL_OUTPUTS {
            match n {
                0 => names.push(name.to_string()),
                n => names.extend((1..=n).map(|i| format!("{name}[{i}]"))),
            }
        }
        let reals = names.iter().map(|n| value_reference(import, n)).collect();
        let vr = |n| value_reference(import, n);
        Io {
            inputs,
            switches: [vr("enable"), vr("clutch")],
            reals,
            names,
            contact: vr("wall.contact"),
            integers: [vr("mode"), vr("status"), vr("ticks")],
        }
    }

    fn set(&self, fmu: &mut InstanceCS, inp: &TickInputs) {
        let mut values = Vec::with_capacity(24);
        for a in [&inp.master_q, &inp.master_qd, &inp.slave_theta, &inp.slave_thetad] {
            values.extend_from_slice(a);
        }
        fmu.set_real(&self.inputs, &values).expect("inputs");
        fmu.set_boolean(&self.switches, &[inp.enable as i32, inp.clutch as i32]).expect("switches");
    }

    /// Reals, then `wall.contact`, `mode`, `status`, `ticks`.
    fn get(&self, fmu: &mut InstanceCS) -> (Vec<f64>, [i32; 4]) {
        let mut reals = vec![f64::NAN; self.reals.len()];
        fmu.get_real(&self.reals, &mut reals).expect("real outputs");
        let mut contact = [0];
        fmu.get_boolean(&[self.contact], &mut contact).expect("wall.contact");
        let mut ints = [0; 3];
        fmu.get_integer(&self.integers, &mut ints).expect("integer outputs");
        (reals, [contact[0], ints[0], ints[1], ints[2]])
    }
}

/// Inputs of tick k: the master moving on every joint (far enough to press into the paper's
/// cylinder), the slave off its target and moving, enabled from tick 50, clutched over
/// 500..600.
fn inputs(ctl: &Controller, k: usize) -> TickInputs {
    let qm = ctl.master().params.home;
    let qs = ctl.slave().home_joints().expect("home is reachable").q;
    let th0 = ctl.slave().five_bar().actuators_from_joints(&qs);
    let amp = [0.03, 0.02, 0.012, 0.1, 0.1, 0.1];
    let w = 2.0 * std::f64::consts::PI * 1.5;
    let t = k as f64 * TS;
    let mut inp = TickInputs { enable: k >= 50, clutch: (500..600).contains(&k), ..Default::default() };
    for i in 0..6 {
        let phase = i as f64;
        inp.master_q[i] = qm[i] + amp[i] * ((w * t + phase).sin() - phase.sin());
        inp.master_qd[i] = amp[i] * w * (w * t + phase).cos();
        inp.slave_theta[i] = th0[i] + 0.01 * (1.0 + (3.0 * t + phase).sin());
        inp.slave_thetad[i] = 0.03 * (3.0 * t + phase).cos();
    }
    inp
}

fn paper_cylinder() -> WallSetSpec {
    WallSetSpec::from_json(PAPER_CYLINDER_JSON).expect("shipped wall file")
}

/// An initialized instance with the paper's cylinder as its wall.
fn ready(import: &Fmi2Import, name: &str) -> InstanceCS {
    let mut fmu = import.instantiate_cs(name, false, true).expect("fmi2Instantiate");
    let wall = paper_cylinder().walls.as_slice()[0];
    let vr = |n| value_reference(import, n);
    fmu.set_integer(&[vr("wall.shape")], &[1]).expect("wall.shape");
    let center = array_references::<3>(import, "wall.center");
    let axis = array_references::<3>(import, "wall.axis");
    fmu.set_real(&center, &wall.center).expect("wall.center");
    fmu.set_real(&axis, &wall.axis).expect("wall.axis");
    fmu.set_real(&[vr("wall.radius"), vr("wall.K1"), vr("wall.K2")], &[wall.radius, wall.k1, wall.k2])
        .expect("wall.radius, K1, K2");
    fmu.setup_experiment(None, 0.0, None).expect("fmi2SetupExperiment");
    fmu.enter_initialization_mode().expect("fmi2EnterInitializationMode");
    fmu.exit_initialization_mode().expect("fmi2ExitInitializationMode");
    fmu
}

/// teleop-core's controller with the same wall.
fn reference_controller() -> Controller {
    let mut ctl = Controller::from_defaults();
    ctl.set_walls(paper_cylinder().walls.as_slice()).expect("paper cylinder");
    ctl
}

/// Steps `fmu` over ticks `range` and checks every output against `ctl`, bit for bit.
fn run_and_compare(io: &Io, fmu: &mut InstanceCS, ctl: &mut Controller, range: std::ops::Range<usize>) -> Stats {
    let mut stats = Stats::default();
    for k in range {
        let inp = inputs(ctl, k);
        io.set(fmu, &inp);
        fmu.do_step(k as f64 * TS, TS, true).unwrap_or_else(|e| panic!("fmi2DoStep at tick {k}: {e}"));
        let (reals, ints) = io.get(fmu);
        let want = ctl.step(&inp);
        for (i, (got, exp)) in reals.iter().zip(real_outputs(&want)).enumerate() {
            assert_eq!(got.to_bits(), exp.to_bits(), "tick {k}, {}: FMU {got:e}, teleop-core {exp:e}", io.names[i]);
        }
        let exp = [want.wall_contact as i32, want.mode.code(), i32::from(want.status), k as i32 + 1];
        assert_eq!(ints, exp, "tick {k}: (wall.contact, mode, status, ticks)");
        stats.contacts += want.wall_contact as usize;
        stats.modes[want.mode.code() as usize] += 1;
    }
    stats
}

/// What a run went through, so the comparison is known to cover it.
#[derive(Default, Debug)]
struct Stats {
    contacts: usize,
    modes: [usize; 3],
}

#[test]
fn thousand_steps_equal_teleop_cores_controller_bit_for_bit() {
    let import = import_controller();
    let md = import.model_description();
    assert_eq!(md.model_name, "teleop_controller");
    assert!(md.co_simulation.is_some(), "a co-simulation FMU");
    let io = Io::new(&import);
    let mut fmu = ready(&import, "thousand");
    let mut ctl = reference_controller();
    let stats = run_and_compare(&io, &mut fmu, &mut ctl, 0..1000);
    assert_eq!(stats.modes, [50, 850, 100], "disabled, enabled, clutched ticks");
    assert!(stats.contacts > 10, "the run presses into the wall: {stats:?}");
    assert!((fmu.last_successful_time().expect("fmi2GetRealStatus") - 1.0).abs() < 1e-12);
    fmu.terminate().expect("fmi2Terminate");
}

#[test]
fn fmu_state_through_the_crate_continues_identically() {
    let import = import_controller();
    let io = Io::new(&import);
    let mut fmu = ready(&import, "state");
    let mut ctl = reference_controller();
    run_and_compare(&io, &mut fmu, &mut ctl, 0..450);
    let saved_ctl = ctl.clone();
    let state = fmu.get_fmu_state().expect("fmi2GetFMUstate");
    let blob = fmu.serialize_fmu_state(&state).expect("fmi2SerializeFMUstate");
    // The continuation crosses the clutch press and release and touches the wall.
    run_and_compare(&io, &mut fmu, &mut ctl, 450..700);

    let mut back = saved_ctl.clone();
    fmu.set_fmu_state(&state).ok().expect("fmi2SetFMUstate");
    run_and_compare(&io, &mut fmu, &mut back, 450..700);

    // The serialized bytes, into a second instance that has run elsewhere meanwhile.
    let mut other = ready(&import, "state_other");
    run_and_compare(&io, &mut other, &mut reference_controller(), 0..30);
    let restored = other.deserialize_fmu_state(&blob).expect("fmi2DeSerializeFMUstate");
    other.set_fmu_state(&restored).ok().expect("fmi2SetFMUstate");
    let mut again = saved_ctl;
    run_and_compare(&io, &mut other, &mut again, 450..700);
}

/// Records what the crate's logger forwards (the FMU's log lines arrive through `log`).
struct Recorder(Mutex<Vec<String>>);

impl log::Log for Recorder {
    fn enabled(&self, _: &log::Metadata) -> bool {
        true
    }
    fn log(&self, record: &log::Record) {
        self.0.lock().unwrap().push(format!("{}: {}", record.target(), record.args()));
    }
    fn flush(&self) {}
}

static LOG: Recorder = Recorder(Mutex::new(Vec::new()));

#[test]
fn a_refused_call_is_an_error_with_a_log_line_and_the_instance_goes_on() {
    log::set_logger(&LOG).expect("one logger per test binary");
    log::set_max_level(log::LevelFilter::Trace);
    let import = import_controller();
    let io = Io::new(&import);
    let mut fmu = ready(&import, "refused");
    let mut ctl = reference_controller();
    run_and_compare(&io, &mut fmu, &mut ctl, 0..10);
    assert!(matches!(fmu.do_step(0.5, TS, true), Err(Fmi2Error::Error)));
    let nan = fmu.set_real(&io.inputs[..1], &[f64::NAN]);
    assert!(matches!(nan, Err(Fmi2Error::Error)), "{nan:?}");
    let lines = LOG.0.lock().unwrap().clone();
    let mine: Vec<&String> = lines.iter().filter(|l| l.starts_with("refused: ")).collect();
    assert!(mine.iter().any(|l| l.contains("fmi2DoStep") && l.contains("is not the instance's time")), "{lines:?}");
    assert!(mine.iter().any(|l| l.contains("fmi2SetReal") && l.contains("is not finite")), "{lines:?}");
    run_and_compare(&io, &mut fmu, &mut ctl, 10..20);
}
