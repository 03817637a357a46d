//! The cost of one controller tick through the FMU's C ABI, as an importer pays it: the built
//! `libteleop_controller.so` loaded with libloading, instantiated through `fmi2Instantiate`,
//! and per call `fmi2SetReal` (24 inputs) + `fmi2SetBoolean` (enable, clutch) +
//! `fmi2DoStep(t, 1 ms)` (one tick) + `fmi2GetReal`/`fmi2GetInteger`/`fmi2GetBoolean` of
//! every output. Beside it, teleop-core's bare `Controller::step` on the same inputs, so the
//! overhead of the FMU is a ratio measured in one run.
//!
//! `cargo bench -p fmu-controller --bench do_step` (the bench build also builds the cdylib;
//! it is loaded from the same profile folder as the bench binary).

use std::ffi::{c_char, c_void, CStr, CString};
use std::hint::black_box;
use std::path::PathBuf;
use std::ptr;

use criterion::{criterion_group, criterion_main, Criterion};
use libloading::Library;
use modeldescription::ffi::*;
use modeldescription::Description;
use teleop_controller::TeleopController;
use teleop_core::{Controller, TickInputs};

const TS: f64 = 0.001;

type Instantiate = unsafe extern "C" fn(
    fmi2String,
    fmi2Type,
    fmi2String,
    fmi2String,
    *const fmi2CallbackFunctions,
    fmi2Boolean,
    fmi2Boolean,
) -> fmi2Component;
type Setup = unsafe extern "C" fn(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real, fmi2Boolean, fmi2Real) -> fmi2Status;
type Component = unsafe extern "C" fn(fmi2Component) -> fmi2Status;
type FreeInstance = unsafe extern "C" fn(fmi2Component);
type SetReal = unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Real) -> fmi2Status;
type GetReal = unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Real) -> fmi2Status;
type SetInt = unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *const fmi2Integer) -> fmi2Status;
type GetInt = unsafe extern "C" fn(fmi2Component, *const fmi2ValueReference, usize, *mut fmi2Integer) -> fmi2Status;
type DoStep = unsafe extern "C" fn(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean) -> fmi2Status;

/// Prints what the FMU logs (only refusals reach it with logging off). Rust cannot define a
/// C-variadic function; on x86-64 System V a fixed-argument function receives the layer's
/// `(env, instance, status, category, "%s", message)` in the same registers.
unsafe extern "C" fn print_log(
    _env: *mut c_void,
    _instance: *const c_char,
    status: fmi2Status,
    _category: *const c_char,
    _format: *const c_char,
    message: *const c_char,
) {
    if !message.is_null() {
        // SAFETY: the layer passes a NUL-terminated message.
        eprintln!("teleop_controller [status {status}]: {}", unsafe { CStr::from_ptr(message) }.to_string_lossy());
    }
}

type FixedLogger =
    unsafe extern "C" fn(*mut c_void, *const c_char, fmi2Status, *const c_char, *const c_char, *const c_char);

/// `target/<profile>/libteleop_controller.so`: beside the folder of this bench binary
/// (`target/<profile>/deps/`).
fn library_path() -> PathBuf {
    let exe = std::env::current_exe().expect("bench binary path");
    let profile_dir = exe.parent().and_then(|deps| deps.parent()).expect("target/<profile>/deps/");
    profile_dir.join(format!("{}teleop_controller{}", std::env::consts::DLL_PREFIX, std::env::consts::DLL_SUFFIX))
}

/// The functions of the loaded library.
struct Api {
    instantiate: Instantiate,
    setup: Setup,
    enter: Component,
    exit: Component,
    free: FreeInstance,
    set_real: SetReal,
    get_real: GetReal,
    set_boolean: SetInt,
    get_integer: GetInt,
    get_boolean: GetInt,
    do_step: DoStep,
    _lib: Library,
}

impl Api {
    fn load() -> Api {
        let path = library_path();
        // SAFETY: the library is this crate's own cdylib; loading runs no initializers of note.
        let lib = unsafe { Library::new(&path) }.unwrap_or_else(|e| {
            panic!(
                "{}: {e} (built by `cargo bench -p fmu-controller` / `cargo build --release -p fmu-controller`)",
                path.display()
            )
        });
        // SAFETY: each symbol is looked up with the signature of the FMI 2.0 header.
        unsafe {
            Api {
                instantiate: *lib.get(b"fmi2Instantiate\0").expect("fmi2Instantiate"),
                setup: *lib.get(b"fmi2SetupExperiment\0").expect("fmi2SetupExperiment"),
                enter: *lib.get(b"fmi2EnterInitializationMode\0").expect("fmi2EnterInitializationMode"),
                exit: *lib.get(b"fmi2ExitInitializationMode\0").expect("fmi2ExitInitializationMode"),
                free: *lib.get(b"fmi2FreeInstance\0").expect("fmi2FreeInstance"),
                set_real: *lib.get(b"fmi2SetReal\0").expect("fmi2SetReal"),
                get_real: *lib.get(b"fmi2GetReal\0").expect("fmi2GetReal"),
                set_boolean: *lib.get(b"fmi2SetBoolean\0").expect("fmi2SetBoolean"),
                get_integer: *lib.get(b"fmi2GetInteger\0").expect("fmi2GetInteger"),
                get_boolean: *lib.get(b"fmi2GetBoolean\0").expect("fmi2GetBoolean"),
                do_step: *lib.get(b"fmi2DoStep\0").expect("fmi2DoStep"),
                _lib: lib,
            }
        }
    }
}

/// Value references of the 24 real inputs, the switches and every output.
struct Refs {
    inputs: Vec<u32>,
    switches: [u32; 2],
    reals: Vec<u32>,
    integers: [u32; 3],
    contact: u32,
    guid: CString,
}

fn refs() -> Refs {
    let d = Description::<TeleopController>::of_model().expect("the model's table");
    let vr = |n: &str| d.value_reference(n).unwrap_or_else(|| panic!("no variable {n}"));
    let array = |n: &str, len: usize| (1..=len).map(|i| vr(&format!("{n}[{i}]"))).collect::<Vec<_>>();
    let mut inputs = Vec::new();
    for n in ["master.q", "master.qd", "slave.theta", "slave.thetad"] {
        inputs.extend(array(n, 6));
    }
    let mut reals = Vec::new();
    for (n, len) in [("master.tau", 6), ("slave.tau", 6), ("slave.theta_des", 6), ("slave.q_des", 6)] {
        reals.extend(array(n, len));
    }
    for (n, len) in [("x_sd", 3), ("x_m", 3), ("x_s", 3), ("R_sd", 9), ("R_m", 9), ("R_s", 9), ("wall.F", 3)] {
        reals.extend(array(n, len));
    }
    for (n, len) in [("euler_m", 3), ("euler_sd", 3), ("euler_s", 3)] {
        reals.extend(array(n, len));
    }
    reals.extend([vr("err.pos"), vr("err.rot"), vr("wall.penetration")]);
    Refs {
        inputs,
        switches: [vr("enable"), vr("clutch")],
        reals,
        integers: [vr("mode"), vr("status"), vr("ticks")],
        contact: vr("wall.contact"),
        guid: CString::new(d.guid()).expect("GUID"),
    }
}

/// 1000 ticks of a master moving on every joint and the slave off target, as the 24 reals
/// in value-reference order (computed before timing).
fn input_table(ctl: &Controller) -> Vec<[f64; 24]> {
    let qm = ctl.master().params.home;
    let qs = ctl.slave().home_joints().expect("home is reachable").q;
    let th0 = ctl.slave().five_bar().actuators_from_joints(&qs);
    (0..1000)
        .map(|k| {
            let t = k as f64 * TS;
            let mut row = [0.0; 24];
            for i in 0..6 {
                let ph = i as f64;
                row[i] = qm[i] + 0.01 * ((6.0 * t + ph).sin() - ph.sin());
                row[6 + i] = 0.06 * (6.0 * t + ph).cos();
                row[12 + i] = th0[i] + 0.005;
                row[18 + i] = 0.0;
            }
            row
        })
        .collect()
}

fn tick_inputs(row: &[f64; 24]) -> TickInputs {
    let part = |i: usize| -> [f64; 6] { row[6 * i..6 * i + 6].try_into().expect("6") };
    TickInputs {
        master_q: part(0),
        master_qd: part(1),
        slave_theta: part(2),
        slave_thetad: part(3),
        enable: true,
        clutch: false,
        slave_ft: [0.0; 6],
    }
}

fn check(status: fmi2Status, what: &str) {
    assert_eq!(status, FMI2_OK, "{what} returned {status}");
}

fn do_step(c: &mut Criterion) {
    let api = Api::load();
    let r = refs();
    let table = input_table(&Controller::from_defaults());
    let logger = print_log as FixedLogger;
    let callbacks = fmi2CallbackFunctions {
        // SAFETY: see `print_log`: the fixed arguments are passed alike on this platform.
        logger: Some(unsafe { std::mem::transmute::<FixedLogger, fmi2CallbackLogger>(logger) }),
        allocate_memory: None,
        free_memory: None,
        step_finished: None,
        component_environment: ptr::null_mut(),
    };
    let name = CString::new("bench").expect("name");
    // No resource location: the FMU uses its compiled-in copies of the data files, the same
    // files `Controller::from_defaults()` reads.
    // SAFETY: valid C strings and callbacks that outlive the instance.
    let fmu =
        unsafe { (api.instantiate)(name.as_ptr(), FMI2_CO_SIMULATION, r.guid.as_ptr(), ptr::null(), &callbacks, 0, 0) };
    assert!(!fmu.is_null(), "fmi2Instantiate failed (see the log line above)");
    // SAFETY: `fmu` is a live instance of this library for every call below.
    unsafe {
        check((api.setup)(fmu, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment");
        check((api.enter)(fmu), "fmi2EnterInitializationMode");
        check((api.exit)(fmu), "fmi2ExitInitializationMode");
    }
    let mut reals = vec![0.0; r.reals.len()];
    let mut integers = [0; 3];
    let mut contact = [0];
    let switches = [1, 0];
    let mut k = 0u64;

    let mut group = c.benchmark_group("controller_fmu");
    group.bench_function("do_step_1ms_with_24_inputs_and_all_outputs", |b| {
        b.iter(|| {
            let row = &table[(k % 1000) as usize];
            let t = k as f64 * TS;
            k += 1;
            // SAFETY: as above; the slices match the counts passed.
            unsafe {
                check((api.set_real)(fmu, r.inputs.as_ptr(), 24, row.as_ptr()), "fmi2SetReal");
                check((api.set_boolean)(fmu, r.switches.as_ptr(), 2, switches.as_ptr()), "fmi2SetBoolean");
                check((api.do_step)(fmu, t, TS, 1), "fmi2DoStep");
                check((api.get_real)(fmu, r.reals.as_ptr(), r.reals.len(), reals.as_mut_ptr()), "fmi2GetReal");
                check((api.get_integer)(fmu, r.integers.as_ptr(), 3, integers.as_mut_ptr()), "fmi2GetInteger");
                check((api.get_boolean)(fmu, &r.contact, 1, contact.as_mut_ptr()), "fmi2GetBoolean");
            }
            black_box((&reals, &integers, &contact));
        })
    });
    assert_eq!(integers[2] as u64, k.min(i32::MAX as u64), "one tick per 1 ms step");

    let mut ctl = Controller::from_defaults();
    let mut j = 0usize;
    group.bench_function("bare_controller_tick_same_inputs", |b| {
        b.iter(|| {
            let inp = tick_inputs(&table[j % 1000]);
            j += 1;
            black_box(ctl.step(black_box(&inp)))
        })
    });
    group.finish();
    // SAFETY: the instance is not used after this.
    unsafe { (api.free)(fmu) };
}

criterion_group!(benches, do_step);
criterion_main!(benches);
