//! `teleop-rt`: the real-time binary of the teleoperation rig. See `teleop-rt --help` and
//! `rt-target/README.md`.

use rt_target::{errln, outln};
mod check;
mod cli;
mod emulate;
#[cfg(feature = "telemetry")]
mod remote;
mod run;
mod soak;

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};

static STOP: OnceLock<Arc<AtomicBool>> = OnceLock::new();

extern "C" fn on_signal(_: libc::c_int) {
    // Only an atomic store: async-signal-safe.
    if let Some(s) = STOP.get() {
        s.store(true, Ordering::SeqCst);
    }
}

/// The signals that stop the rig safely (safe stop, exit report), as Ctrl-C does: SIGTERM (a
/// service manager), SIGHUP (the terminal or ssh session closed), SIGQUIT (Ctrl-\, which would
/// otherwise dump core with the drives still on).
pub const STOP_SIGNALS: [libc::c_int; 4] = [libc::SIGINT, libc::SIGTERM, libc::SIGHUP, libc::SIGQUIT];

/// The flag that the [`STOP_SIGNALS`] set. SIGPIPE is ignored: a reader of stdout that goes
/// away costs the output (see `rt_target::console`), never the safe stop.
pub fn stop_flag() -> Arc<AtomicBool> {
    let flag = STOP.get_or_init(|| Arc::new(AtomicBool::new(false)));
    let handler = on_signal as extern "C" fn(libc::c_int) as libc::sighandler_t;
    // SAFETY: the handler only does an atomic store; the sigaction structure is zeroed (an empty
    // mask) and filled before use. SA_RESTART: reads of stdin resume after the signal.
    unsafe {
        let mut action: libc::sigaction = std::mem::zeroed();
        action.sa_sigaction = handler;
        action.sa_flags = libc::SA_RESTART;
        libc::sigemptyset(&mut action.sa_mask);
        for sig in STOP_SIGNALS {
            libc::sigaction(sig, &action, std::ptr::null_mut());
        }
        libc::signal(libc::SIGPIPE, libc::SIG_IGN);
    }
    Arc::clone(flag)
}

fn main() {
    let outcome = match cli::parse(std::env::args_os()) {
        Ok(cli::Mode::Run(a)) => run::run(&a, false),
        Ok(cli::Mode::Bench(a)) => run::run(&a, true),
        Ok(cli::Mode::Soak(a, seed)) => soak::soak(&a, seed),
        Ok(cli::Mode::Emulate(a)) => emulate::emulate(&a),
        Ok(cli::Mode::Check(a)) => check::check(&a),
        Ok(cli::Mode::Watch { connect, rig, duration_s }) => watch(connect, rig, duration_s),
        Ok(cli::Mode::Record { connect, rig, duration_s, file }) => record(connect, rig, duration_s, file),
        Ok(cli::Mode::Command(c)) => command(&c),
        Ok(cli::Mode::Dashboard { connect, rig, http, duration_s }) => dashboard(connect, rig, http, duration_s),
        Err(e) => {
            // `--help` and `--version` go to stdout (status 0), refusals to stderr; a closed
            // stream loses the text, not the status.
            let _ = e.print();
            std::process::exit(if e.use_stderr() { cli::REFUSED } else { 0 });
        }
    };
    match outcome {
        Ok(code) => std::process::exit(code),
        Err(e) => {
            errln!("teleop-rt: {e}");
            outln!("TELEOP-RT-ERROR {}", e.lines().next().unwrap_or(""));
            std::process::exit(cli::REFUSED);
        }
    }
}

#[cfg(feature = "telemetry")]
fn watch(connect: Vec<String>, rig: String, duration_s: Option<f64>) -> Result<i32, String> {
    let opts = rt_target::telemetry::watch::WatchOptions { connect, rig, duration_s };
    let s = rt_target::telemetry::watch::watch(&opts, &stop_flag())?;
    outln!("watched: {} messages, {} missing by sequence number", s.messages, s.gaps);
    Ok(if s.messages > 0 { 0 } else { 1 })
}

#[cfg(feature = "telemetry")]
fn record(connect: Vec<String>, rig: String, duration_s: Option<f64>, file: String) -> Result<i32, String> {
    let opts = rt_target::telemetry::recorder::RecordOptions { connect, rig, duration_s, file: file.clone().into() };
    let s = rt_target::telemetry::recorder::record(&opts, &stop_flag())?;
    outln!(
        "recorded: {} messages on {} channels to {file}, {} missing by sequence number",
        s.messages,
        s.channels,
        s.gaps
    );
    Ok(if s.messages > 0 { 0 } else { 1 })
}

/// A network command and its reply (printed as JSON): 0 accepted, 1 refused.
#[cfg(feature = "telemetry")]
fn command(c: &cli::CommandArgs) -> Result<i32, String> {
    use rt_target::remote::client::{send, ClientOptions};
    let payload = match (&c.set, &c.file) {
        (Some((name, value)), _) => {
            // A value that is no JSON number goes as text: the rig refuses it with its reason.
            let v = serde_json::from_str::<serde_json::Value>(value)
                .ok()
                .filter(serde_json::Value::is_number)
                .unwrap_or_else(|| serde_json::Value::String(value.clone()));
            serde_json::json!({ "name": name, "value": v }).to_string().into_bytes()
        }
        (None, Some(f)) => std::fs::read(f).map_err(|e| format!("fixtures `{f}`: {e}"))?,
        (None, None) => vec![],
    };
    let o = ClientOptions {
        connect: c.connect.clone(),
        zenoh_config: c.zenoh_config.clone(),
        rig: c.rig.clone(),
        timeout: std::time::Duration::from_secs_f64(c.timeout_s),
    };
    let reply = send(&o, c.verb, payload)?;
    outln!("{reply}");
    Ok(if reply["accepted"] == serde_json::Value::Bool(true) { 0 } else { 1 })
}

#[cfg(not(feature = "telemetry"))]
fn command(_: &cli::CommandArgs) -> Result<i32, String> {
    Err("built without the `telemetry` feature: no zenoh, no network commands".into())
}

#[cfg(feature = "telemetry")]
fn dashboard(connect: Vec<String>, rig: String, http: SocketAddr, duration_s: Option<f64>) -> Result<i32, String> {
    let opts = rt_target::telemetry::dashboard::DashboardOptions { connect, rig, http, duration_s };
    let s = rt_target::telemetry::dashboard::dashboard(&opts, &stop_flag())?;
    outln!("dashboard: {} messages, {} browsers served", s.messages, s.clients);
    Ok(if s.messages > 0 { 0 } else { 1 })
}

#[cfg(not(feature = "telemetry"))]
fn dashboard(_: Vec<String>, _: String, _: SocketAddr, _: Option<f64>) -> Result<i32, String> {
    Err("built without the `telemetry` feature: no zenoh, nothing to show".into())
}

#[cfg(not(feature = "telemetry"))]
fn record(_: Vec<String>, _: String, _: Option<f64>, _: String) -> Result<i32, String> {
    Err("built without the `telemetry` feature: no zenoh, nothing to record".into())
}

#[cfg(not(feature = "telemetry"))]
fn watch(_: Vec<String>, _: String, _: Option<f64>) -> Result<i32, String> {
    Err("built without the `telemetry` feature: no zenoh, nothing to watch".into())
}
