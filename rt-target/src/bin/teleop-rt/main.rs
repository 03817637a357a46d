//! `teleop-rt`: the real-time binary of the teleoperation rig. See `teleop-rt --help` and
//! `rt-target/README.md`.

mod cli;
mod emulate;
mod run;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();

extern "C" fn on_signal(_: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    if let Some(s) = STOP.get() {
        s.store(true, Ordering::SeqCst);
    }
}

/// The flag that SIGINT and SIGTERM set.
pub fn stop_flag() -> Arc<AtomicBool> {
    let flag = STOP.get_or_init(|| Arc::new(AtomicBool::new(false)));
    let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only does an atomic store.
    unsafe {
        libc::signal(libc::SIGINT, handler);
        libc::signal(libc::SIGTERM, handler);
    }
    Arc::clone(flag)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let outcome = match cli::parse(&args) {
        Ok(cli::Mode::Help) => {
            println!("{}", cli::USAGE);
            Ok(0)
        }
        Ok(cli::Mode::Run(a)) => run::run(&a, false),
        Ok(cli::Mode::Bench(a)) => run::run(&a, true),
        Ok(cli::Mode::Emulate(a)) => emulate::emulate(&a),
        Ok(cli::Mode::Watch { connect, rig, duration_s }) => watch(connect, rig, duration_s),
        Err(e) => {
            eprintln!("teleop-rt: {e}\n{}", cli::USAGE);
            std::process::exit(2);
        }
    };
    match outcome {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            eprintln!("teleop-rt: {e}");
            println!("TELEOP-RT-ERROR {}", e.lines().next().unwrap_or(""));
            std::process::exit(2);
        }
    }
}

#[cfg(feature = "telemetry")]
fn watch(connect: Vec<String>, rig: String, duration_s: Option<f64>) -> Result<i32, String> {
    let opts = rt_target::telemetry::watch::WatchOptions { connect, rig, duration_s };
    let s = rt_target::telemetry::watch::watch(&opts, &stop_flag())?;
    println!("watched: {} messages, {} missing by sequence number", s.messages, s.gaps);
    Ok(if s.messages > 0 { 0 } else { 1 })
}

#[cfg(not(feature = "telemetry"))]
fn watch(_: Vec<String>, _: String, _: Option<f64>) -> Result<i32, String> {
    Err("built without the `telemetry` feature: no zenoh, nothing to watch".into())
}
