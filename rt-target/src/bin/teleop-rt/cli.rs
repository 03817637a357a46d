//! Command-line parsing (no dependencies: a few flags).

use rt_target::teleop::ranges::{OVERRUN_LIMIT, RATE_HZ, RUN_TIME_S};
use rt_target::teleop::Injection;

pub const USAGE: &str = "\
usage:
  teleop-rt [run] [options]        the rig: the virtual rig on in-process buses by default
  teleop-rt emulate --bus FILE     only the emulated drives, on the SocketCAN interfaces of FILE
  teleop-rt watch [--connect EP] [--rig NAME] [--duration S]
                                   print a rig's live telemetry
  teleop-rt bench [--seconds S] [run options]
                                   the default run for S s (60), then its loop timing
  teleop-rt soak [--minutes M | --seconds S] [--seed N] [--bus FILE] [--config FILE]
                                   the virtual rig for M min (1) under random faults, bad stdin
                                   lines, toggles and resets; reactions vs bounds, RSS

run options:
  --duration S          end after S seconds (default: until Ctrl-C or `quit` on stdin)
  --bus FILE            bus description (default: the shipped data/bus.json, in-process);
                        interfaces other than \"inproc\" (vcan0, can0...) use SocketCAN
  --config FILE         settings (default: the shipped data/teleop.json)
  --rate HZ             loop and SYNC rate (default: the settings', else the description's)
  --inject FAULT@T      at T s: silence:NODE, restore:NODE, corrupt:ID[,N], bus-off[:BUS],
                        bus-on[:BUS] (repeatable)
  --listen EP           zenoh listen endpoint (repeatable; default tcp/127.0.0.1:7447)
  --connect EP          zenoh endpoint to connect to (repeatable)
  --zenoh-config FILE   a zenoh JSON5 configuration (client/router mode at a site)
  --rig NAME            <rig> of the telemetry keys teleop/<rig>/...
  --no-telemetry        publish nothing (events are still logged)
  --no-script           no scripted operator: drive the switches with stdin commands
  --quiet               do not log events
  --overrun-limit N     missed deadlines in a row that stop the rig (default: the settings')
stdin commands (run): enable, disable, deadman on|off, clutch on|off, reset, gain G,
  inject FAULT, quit. A bad line is reported and skipped; the end of stdin changes nothing.
signals: SIGINT, SIGTERM, SIGHUP, SIGQUIT stop safely (exit report); SIGPIPE is ignored.
exit status: 0 no fault, 3 after a fault, 2 refused (arguments, settings, description,
  explicit telemetry unavailable); a closed stdout loses the output, not the run
emulate options: --duration S, --inject silence:NODE@T (restore:NODE@T), --ready FILE (written
  once the sockets are open)";

/// Options of `run` and `bench`.
#[derive(Clone, Debug, Default)]
pub struct RunArgs {
    pub duration_s: Option<f64>,
    pub bus: Option<String>,
    pub config: Option<String>,
    pub rate_hz: Option<f64>,
    pub injections: Vec<(f64, Injection)>,
    pub listen: Vec<String>,
    pub connect: Vec<String>,
    pub zenoh_config: Option<String>,
    pub rig: Option<String>,
    pub no_telemetry: bool,
    pub no_script: bool,
    pub quiet: bool,
    pub ready: Option<String>,
    pub overrun_limit: Option<u32>,
    pub seed: Option<u64>,
}

/// What to do.
#[derive(Clone, Debug)]
pub enum Mode {
    Run(RunArgs),
    Bench(RunArgs),
    Soak(RunArgs),
    Emulate(RunArgs),
    Watch { connect: Vec<String>, rig: String, duration_s: Option<f64> },
    Help,
}

fn seconds(v: &str, what: &str) -> Result<f64, String> {
    let s: f64 = v.parse().map_err(|_| format!("{what}: `{v}` is not a number of seconds"))?;
    RUN_TIME_S.check(what, s)?;
    Ok(s)
}

pub fn parse(args: &[String]) -> Result<Mode, String> {
    let (verb, rest) = match args.first().map(String::as_str) {
        Some("run") | Some("emulate") | Some("watch") | Some("bench") | Some("soak") => (args[0].as_str(), &args[1..]),
        Some("-h") | Some("--help") | Some("help") => return Ok(Mode::Help),
        _ => ("run", args),
    };
    let mut a = RunArgs::default();
    let (mut watch_connect, mut watch_rig) = (Vec::new(), "*".to_string());
    let mut it = rest.iter();
    while let Some(flag) = it.next() {
        let mut value = || it.next().cloned().ok_or_else(|| format!("{flag} needs a value"));
        match flag.as_str() {
            "--duration" => a.duration_s = Some(seconds(&value()?, "--duration")?),
            "--seconds" if verb == "bench" || verb == "soak" => a.duration_s = Some(seconds(&value()?, "--seconds")?),
            "--minutes" if verb == "soak" => {
                let m = value()?;
                let m: f64 = m.parse().map_err(|_| format!("--minutes: `{m}` is not a number"))?;
                a.duration_s = Some(seconds(&(m * 60.0).to_string(), "--minutes (as seconds)")?);
            }
            "--seed" if verb == "soak" => {
                let v = value()?;
                a.seed = Some(v.parse().map_err(|_| format!("--seed: `{v}` is not a number"))?);
            }
            "--bus" => a.bus = Some(value()?),
            "--config" => a.config = Some(value()?),
            "--rate" => {
                let v = value()?;
                let r: f64 = v.parse().map_err(|_| format!("--rate: `{v}` is not a number"))?;
                RATE_HZ.check("--rate", r)?;
                a.rate_hz = Some(r);
            }
            "--inject" => a.injections.push(Injection::parse_scheduled(&value()?)?),
            "--listen" => a.listen.push(value()?),
            "--connect" if verb == "watch" => watch_connect.push(value()?),
            "--connect" => a.connect.push(value()?),
            "--zenoh-config" => a.zenoh_config = Some(value()?),
            "--rig" if verb == "watch" => watch_rig = value()?,
            "--rig" => a.rig = Some(value()?),
            "--ready" => a.ready = Some(value()?),
            "--overrun-limit" => {
                let v = value()?;
                let n: u32 = v.parse().map_err(|_| format!("--overrun-limit: `{v}` is not a count"))?;
                OVERRUN_LIMIT.check("--overrun-limit", n)?;
                a.overrun_limit = Some(n);
            }
            "--no-telemetry" => a.no_telemetry = true,
            "--no-script" => a.no_script = true,
            "--quiet" => a.quiet = true,
            "-h" | "--help" => return Ok(Mode::Help),
            other => return Err(format!("unknown argument `{other}` for `{verb}`")),
        }
    }
    Ok(match verb {
        "watch" => {
            if watch_connect.is_empty() {
                watch_connect.push("tcp/127.0.0.1:7447".into());
            }
            Mode::Watch { connect: watch_connect, rig: watch_rig, duration_s: a.duration_s }
        }
        "emulate" => {
            if a.bus.is_none() {
                return Err("emulate needs --bus FILE (a description with SocketCAN interfaces)".into());
            }
            Mode::Emulate(a)
        }
        "bench" => {
            a.duration_s.get_or_insert(60.0);
            Mode::Bench(a)
        }
        "soak" => {
            a.duration_s.get_or_insert(60.0);
            Mode::Soak(a)
        }
        _ => Mode::Run(a),
    })
}
