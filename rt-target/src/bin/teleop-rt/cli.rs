//! Command-line parsing: one clap struct per subcommand, so each takes only the options it uses
//! (anything else is refused, not ignored), and numbers are checked against the ranges of
//! `rt_target::teleop::ranges` while parsing: a bad value is a usage error, exit status 2.

use std::ffi::OsString;
use std::marker::PhantomData;

use clap::builder::TypedValueParser;
use clap::error::ErrorKind;
use clap::{Args, Parser, Subcommand};
use rt_target::remote::verbs as remote;
use rt_target::teleop::ranges::{Range, Value, OVERRUN_LIMIT, RATE_HZ, RUN_TIME_S};
use rt_target::teleop::{Injection, TeleopConfig};

/// The documented status of a refusal: arguments, settings, a description, telemetry asked for
/// that cannot start.
pub const REFUSED: i32 = 2;

/// The run length of `bench` and `soak` without `--seconds` or `--minutes`.
const DEFAULT_SECONDS: f64 = 60.0;

const STDIN_SIGNALS_EXIT: &str = "\
stdin commands (run): enable, disable, deadman on|off, clutch on|off, reset, gain G,
  inject FAULT, walls FILE|none (swap the fixtures; the slave is brought in, never thrown), quit. A bad line is reported and skipped; the end of stdin changes nothing.
signals: SIGINT, SIGTERM, SIGHUP, SIGQUIT stop safely (exit report); SIGPIPE is ignored.
exit status: 0 no fault, 3 after a fault, 2 refused (arguments, settings, description,
  explicit telemetry unavailable); a closed stdout loses the output, not the run";

const EMULATE_EXIT: &str =
    "exit status: 0 stopped (its duration or a signal), 2 refused (arguments, settings, description, sockets)";

const CHECK_EXIT: &str = "\
exit status: 0 everything checked is ok, 1 something to fix (each FIX line says what), 2 refused
  (arguments, settings, description). docs/rig.md walks through each step";

const WATCH_EXIT: &str = "exit status: 0 messages received, 1 none, 2 refused (arguments, telemetry)";

const RECORD_EXIT: &str = "\
The file is MCAP: one JSON-schema channel per key, Foxglove frames and poses, zstd chunks
  flushed every 0.5 s (a killed recorder leaves the file readable up to there), the summary
  and index written at the end (SIGINT, SIGTERM, --duration).
exit status: 0 messages recorded, 1 none, 2 refused (arguments, telemetry, the file)";

const COMMAND_EXIT: &str = "\
The reply is printed as JSON: accepted, the value in force and the cycle it took effect in, or
  why it was refused. Credentials: a zenoh config with transport.auth.usrpwd.user and password.
exit status: 0 accepted, 1 refused, 2 no reply (not reachable, not allowed) or bad arguments";
const DASHBOARD_EXIT: &str = "\
The page (everything embedded, nothing fetched from elsewhere) plots the slave tool's position,
  err.pos and err.rot, the wall's force and the slave's torques, shows the state and the faults,
  and draws both arms from above and from the side from their URDF models and joint angles.
exit status: 0 messages received, 1 none, 2 refused (arguments, telemetry, the HTTP address)";

const SOAK_EXIT: &str = "\
exit status: 0 every fault stopped within its bound and RSS flat, 1 else, 2 refused (arguments,
  settings, description)";

/// The real-time binary of the teleoperation rig. Without a subcommand it runs the rig
/// (`teleop-rt --duration 5` is `teleop-rt run --duration 5`).
#[derive(Parser, Debug)]
#[command(name = "teleop-rt", version, after_help = STDIN_SIGNALS_EXIT, args_conflicts_with_subcommands = true)]
struct Cli {
    #[command(subcommand)]
    verb: Option<Verb>,
    #[command(flatten)]
    run: RunCmd,
}

#[derive(Subcommand, Debug)]
enum Verb {
    /// The rig: the virtual rig on in-process buses by default (the default subcommand)
    #[command(after_help = STDIN_SIGNALS_EXIT)]
    Run(RunCmd),
    /// Only the emulated drives, on the SocketCAN interfaces of the bus description
    #[command(after_help = EMULATE_EXIT)]
    Emulate(EmulateCmd),
    /// Print a rig's live telemetry
    #[command(after_help = WATCH_EXIT)]
    Watch(WatchCmd),
    /// Record a rig's telemetry from the network to an MCAP file
    #[command(after_help = RECORD_EXIT)]
    Record(RecordCmd),
    /// Set a parameter of a running rig over zenoh (guarded: see rt-target/README.md)
    #[command(after_help = COMMAND_EXIT)]
    Set(SetCmd),
    /// Replace a running rig's virtual fixtures with a wall-set file's, over zenoh
    #[command(after_help = COMMAND_EXIT)]
    Fixtures(FixturesCmd),
    /// Fault reset of a running rig over zenoh (with its local enable switch off)
    #[command(after_help = COMMAND_EXIT)]
    Reset(CommandTarget),
    /// Disable a running rig over zenoh (only its local enable switch enables it again)
    #[command(after_help = COMMAND_EXIT)]
    Disable(CommandTarget),
    /// Serve a web page of a rig's live telemetry: plots, state, faults, both arms drawn
    #[command(after_help = DASHBOARD_EXIT)]
    Dashboard(DashboardCmd),
    /// The default run for S s, then its loop timing
    #[command(after_help = STDIN_SIGNALS_EXIT)]
    Bench(BenchCmd),
    /// The virtual rig under random faults, bad stdin lines, toggles and resets; reactions vs
    /// bounds, RSS
    #[command(after_help = SOAK_EXIT)]
    Soak(SoakCmd),
    /// What this machine gives the rig: CAN interfaces up at the description's bit rates,
    /// rtprio and memlock limits, the kernel's preemption, CPU isolation; what to fix
    #[command(after_help = CHECK_EXIT)]
    Check(CheckCmd),
}

/// Where the rig's settings and timing come from.
#[derive(Args, Debug)]
struct Setup {
    /// Settings (default: the shipped data/teleop.json)
    #[arg(long, value_name = "FILE")]
    config: Option<String>,
    /// Loop and SYNC rate, Hz (default: the settings', else the bus description's)
    #[arg(long = "rate", value_name = "HZ", allow_negative_numbers = true, value_parser = within::<f64>(RATE_HZ))]
    rate_hz: Option<f64>,
}

/// The options of `run`, and of `bench` but for the run length.
#[derive(Args, Debug)]
struct Rig {
    /// Bus description (default: the shipped data/bus.json, in-process); interfaces other
    /// than "inproc" (vcan0, can0...) use SocketCAN
    #[arg(long, value_name = "FILE")]
    bus: Option<String>,
    #[command(flatten)]
    setup: Setup,
    /// At T s: silence:NODE, restore:NODE, corrupt:ID[,N], bus-off[:BUS], bus-on[:BUS]
    /// (repeatable)
    #[arg(long = "inject", value_name = "FAULT@T", value_parser = Injection::parse_scheduled)]
    injections: Vec<(f64, Injection)>,
    /// Zenoh listen endpoint (repeatable; default: the settings' telemetry.listen)
    #[arg(long, value_name = "EP")]
    listen: Vec<String>,
    /// Zenoh endpoint to connect to (repeatable)
    #[arg(long, value_name = "EP")]
    connect: Vec<String>,
    /// A zenoh JSON5 configuration (client/router mode at a site)
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<String>,
    /// <rig> of the telemetry keys teleop/<rig>/...
    #[arg(long, value_name = "NAME")]
    rig: Option<String>,
    /// Publish nothing (events are still logged)
    #[arg(long)]
    no_telemetry: bool,
    /// No scripted operator: drive the switches with stdin commands
    #[arg(long)]
    no_script: bool,
    /// Virtual fixtures from a wall-set file (teleop-core/data/walls/*.json), in force from the start
    #[arg(long, value_name = "FILE")]
    walls: Option<String>,
    /// Do not log events
    #[arg(long)]
    quiet: bool,
    /// Missed deadlines in a row that stop the rig (default: the settings')
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = within::<u32>(OVERRUN_LIMIT))]
    overrun_limit: Option<u32>,
    /// Record every cycle's telemetry, the faults, the timing and the controller's parameters
    /// to this MCAP file (written by the telemetry thread, never the loop)
    #[arg(long, value_name = "FILE.mcap")]
    record: Option<String>,
}

#[derive(Args, Debug)]
struct RunCmd {
    /// End after S seconds (default: until Ctrl-C or `quit` on stdin)
    #[arg(long = "duration", value_name = "S", allow_negative_numbers = true, value_parser = within::<f64>(RUN_TIME_S))]
    duration_s: Option<f64>,
    #[command(flatten)]
    rig: Rig,
}

#[derive(Args, Debug)]
struct BenchCmd {
    /// Run length, s
    #[arg(long = "seconds", visible_alias = "duration", value_name = "S", default_value_t = DEFAULT_SECONDS,
          allow_negative_numbers = true, value_parser = within::<f64>(RUN_TIME_S))]
    seconds: f64,
    #[command(flatten)]
    rig: Rig,
}

#[derive(Args, Debug)]
struct SoakCmd {
    /// Run length, min (instead of --seconds)
    #[arg(long, value_name = "M", conflicts_with = "seconds", allow_negative_numbers = true, value_parser = minutes_as_seconds)]
    minutes: Option<f64>,
    /// Run length, s
    #[arg(long, visible_alias = "duration", value_name = "S", default_value_t = DEFAULT_SECONDS,
          allow_negative_numbers = true, value_parser = within::<f64>(RUN_TIME_S))]
    seconds: f64,
    /// Seed of the random faults, lines and toggles
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
    /// Bus description: every bus in-process (default: the shipped data/bus.json)
    #[arg(long, value_name = "FILE")]
    bus: Option<String>,
    #[command(flatten)]
    setup: Setup,
    /// Missed deadlines in a row that stop the rig (default: the settings')
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = within::<u32>(OVERRUN_LIMIT))]
    overrun_limit: Option<u32>,
    /// Do not log events
    #[arg(long)]
    quiet: bool,
}

#[derive(Args, Debug)]
struct EmulateCmd {
    /// Bus description with SocketCAN interfaces
    #[arg(long, value_name = "FILE")]
    bus: String,
    #[command(flatten)]
    setup: Setup,
    /// End after S seconds (default: until a signal)
    #[arg(long = "duration", value_name = "S", allow_negative_numbers = true, value_parser = within::<f64>(RUN_TIME_S))]
    duration_s: Option<f64>,
    /// At T s: silence:NODE or restore:NODE (repeatable)
    #[arg(long = "inject", value_name = "FAULT@T", value_parser = Injection::parse_scheduled)]
    injections: Vec<(f64, Injection)>,
    /// Written once the sockets are open
    #[arg(long, value_name = "FILE")]
    ready: Option<String>,
}

#[derive(Args, Debug)]
struct CheckCmd {
    /// Bus description of the rig (default: the shipped data/bus.json, in-process only)
    #[arg(long, value_name = "FILE")]
    bus: Option<String>,
    /// Settings (default: the shipped data/teleop.json): its `rt` section is checked
    #[arg(long, value_name = "FILE")]
    config: Option<String>,
}

/// Where a subscriber of a rig's telemetry (watch, record, dashboard) listens, and how long.
#[derive(Args, Debug)]
struct Feed {
    /// Zenoh endpoint to connect to (repeatable; the default is where the shipped settings listen)
    #[arg(long, value_name = "EP", default_values_t = TeleopConfig::defaults().telemetry.listen)]
    connect: Vec<String>,
    /// <rig> of the keys teleop/<rig>/... to read (`*`: every rig)
    #[arg(long, value_name = "NAME", default_value = "*")]
    rig: String,
    /// End after S seconds (default: until Ctrl-C)
    #[arg(long = "duration", value_name = "S", allow_negative_numbers = true, value_parser = within::<f64>(RUN_TIME_S))]
    duration_s: Option<f64>,
}

#[derive(Args, Debug)]
struct WatchCmd {
    #[command(flatten)]
    feed: Feed,
}

#[derive(Args, Debug)]
struct RecordCmd {
    #[command(flatten)]
    feed: Feed,
    /// The MCAP file to write (replaced)
    #[arg(value_name = "FILE.mcap")]
    file: String,
}

/// Which rig to command, and as whom.
#[derive(Args, Debug)]
struct CommandTarget {
    /// Zenoh endpoint of the rig (repeatable; default: the zenoh config's, else where the
    /// shipped settings listen)
    #[arg(long, value_name = "EP")]
    connect: Vec<String>,
    /// A zenoh JSON5 configuration: the credentials (transport.auth.usrpwd), a router
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<String>,
    /// <rig> of the keys teleop/<rig>/cmd/...
    #[arg(long, value_name = "NAME", default_value_t = TeleopConfig::defaults().rig)]
    rig: String,
    /// Seconds to wait for the rig, then for its reply
    #[arg(long, value_name = "S", default_value_t = 5.0, value_parser = within::<f64>(RUN_TIME_S))]
    timeout: f64,
}

#[derive(Args, Debug)]
struct SetCmd {
    /// The parameter, by its FMU name (Gp)
    name: String,
    /// Its new value
    #[arg(allow_negative_numbers = true)]
    value: String,
    #[command(flatten)]
    target: CommandTarget,
}

#[derive(Args, Debug)]
struct FixturesCmd {
    /// A wall-set file (teleop-core/data/walls/*.json)
    file: String,
    #[command(flatten)]
    target: CommandTarget,
}

#[derive(Args, Debug)]
struct DashboardCmd {
    #[command(flatten)]
    feed: Feed,
    /// Where to serve the page (port 0: a free one, printed)
    #[arg(long, value_name = "ADDR:PORT", default_value = "127.0.0.1:8080")]
    http: std::net::SocketAddr,
}

/// A number of type `T` inside `range`; the message names the option, its value and the range.
#[derive(Clone, Copy)]
struct Within<T> {
    range: Range,
    _type: PhantomData<fn() -> T>,
}

fn within<T>(range: Range) -> Within<T> {
    Within { range, _type: PhantomData }
}

impl<T> TypedValueParser for Within<T>
where
    T: std::str::FromStr + Into<Value> + Clone + Send + Sync + 'static,
{
    type Value = T;

    fn parse_ref(
        &self,
        cmd: &clap::Command,
        arg: Option<&clap::Arg>,
        value: &std::ffi::OsStr,
    ) -> Result<T, clap::Error> {
        let name = arg.and_then(clap::Arg::get_long).map_or_else(|| "the value".to_owned(), |l| format!("--{l}"));
        let refuse = |m: String| clap::Error::raw(ErrorKind::ValueValidation, format!("{m}\n")).with_cmd(cmd);
        let text = value.to_string_lossy();
        let v: T = text.trim().parse().map_err(|_| refuse(format!("{name}: `{text}` is not a number")))?;
        self.range.check(&name, v.clone()).map_err(refuse)?;
        Ok(v)
    }
}

/// `--minutes M` as seconds, within [`RUN_TIME_S`].
fn minutes_as_seconds(text: &str) -> Result<f64, String> {
    let m: f64 = text.trim().parse().map_err(|_| format!("`{text}` is not a number"))?;
    let s = m * 60.0;
    RUN_TIME_S.check("--minutes (as seconds)", s)?;
    Ok(s)
}

/// Options of `run`, `bench`, `soak` and `emulate`, as the subcommands' code takes them.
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
    pub walls: Option<String>,
    pub quiet: bool,
    pub ready: Option<String>,
    pub overrun_limit: Option<u32>,
    pub record: Option<String>,
}

/// What to do.
#[derive(Clone, Debug)]
pub enum Mode {
    Run(RunArgs),
    Bench(RunArgs),
    /// The run and the seed.
    Soak(RunArgs, u64),
    Emulate(RunArgs),
    Check(RunArgs),
    Watch {
        connect: Vec<String>,
        rig: String,
        duration_s: Option<f64>,
    },
    Record {
        connect: Vec<String>,
        rig: String,
        duration_s: Option<f64>,
        file: String,
    },
    /// A network command: the verb, what its payload is made of, where.
    Command(CommandArgs),
    Dashboard {
        connect: Vec<String>,
        rig: String,
        http: std::net::SocketAddr,
        duration_s: Option<f64>,
    },
}

/// A network command as the client sends it.
#[derive(Clone, Debug)]
pub struct CommandArgs {
    pub verb: rt_target::remote::verbs::Verb,
    /// `set`: the name and the value as typed.
    pub set: Option<(String, String)>,
    /// `fixtures`: the file.
    pub file: Option<String>,
    pub connect: Vec<String>,
    pub zenoh_config: Option<String>,
    pub rig: String,
    pub timeout_s: f64,
}

impl CommandTarget {
    fn into_args(self, verb: rt_target::remote::verbs::Verb) -> CommandArgs {
        CommandArgs {
            verb,
            set: None,
            file: None,
            connect: match (self.connect.is_empty(), &self.zenoh_config) {
                (true, None) => TeleopConfig::defaults().telemetry.listen,
                _ => self.connect,
            },
            zenoh_config: self.zenoh_config,
            rig: self.rig,
            timeout_s: self.timeout,
        }
    }
}

impl Rig {
    fn into_args(self, duration_s: Option<f64>) -> RunArgs {
        RunArgs {
            duration_s,
            bus: self.bus,
            config: self.setup.config,
            rate_hz: self.setup.rate_hz,
            injections: self.injections,
            listen: self.listen,
            connect: match (self.connect.is_empty(), &self.zenoh_config) {
                (true, None) => TeleopConfig::defaults().telemetry.listen,
                _ => self.connect,
            },
            zenoh_config: self.zenoh_config,
            rig: self.rig,
            no_telemetry: self.no_telemetry,
            no_script: self.no_script,
            walls: self.walls,
            quiet: self.quiet,
            overrun_limit: self.overrun_limit,
            record: self.record,
            ..RunArgs::default()
        }
    }
}

/// The mode `args` (the program name first) ask for; `--help`, `--version` and refusals as
/// clap errors (to stdout, status 0, for the first two; a refusal, [`REFUSED`], else).
pub fn parse<I: IntoIterator<Item = T>, T: Into<OsString> + Clone>(args: I) -> Result<Mode, clap::Error> {
    let cli = Cli::try_parse_from(args)?;
    Ok(match cli.verb.unwrap_or(Verb::Run(cli.run)) {
        Verb::Run(r) => Mode::Run(r.rig.into_args(r.duration_s)),
        Verb::Bench(b) => Mode::Bench(b.rig.into_args(Some(b.seconds))),
        Verb::Soak(s) => Mode::Soak(
            RunArgs {
                duration_s: Some(s.minutes.unwrap_or(s.seconds)),
                bus: s.bus,
                config: s.setup.config,
                rate_hz: s.setup.rate_hz,
                quiet: s.quiet,
                overrun_limit: s.overrun_limit,
                ..RunArgs::default()
            },
            s.seed,
        ),
        Verb::Emulate(e) => Mode::Emulate(RunArgs {
            duration_s: e.duration_s,
            bus: Some(e.bus),
            config: e.setup.config,
            rate_hz: e.setup.rate_hz,
            injections: e.injections,
            ready: e.ready,
            ..RunArgs::default()
        }),
        Verb::Check(c) => Mode::Check(RunArgs { bus: c.bus, config: c.config, ..RunArgs::default() }),
        Verb::Watch(WatchCmd { feed: f }) => Mode::Watch { connect: f.connect, rig: f.rig, duration_s: f.duration_s },
        Verb::Record(RecordCmd { feed: f, file }) => {
            Mode::Record { connect: f.connect, rig: f.rig, duration_s: f.duration_s, file }
        }
        Verb::Set(c) => {
            Mode::Command(CommandArgs { set: Some((c.name, c.value)), ..c.target.into_args(remote::Verb::Set) })
        }
        Verb::Fixtures(c) => {
            Mode::Command(CommandArgs { file: Some(c.file), ..c.target.into_args(remote::Verb::Fixtures) })
        }
        Verb::Reset(t) => Mode::Command(t.into_args(remote::Verb::Reset)),
        Verb::Disable(t) => Mode::Command(t.into_args(remote::Verb::Disable)),
        Verb::Dashboard(d) => {
            Mode::Dashboard { connect: d.feed.connect, rig: d.feed.rig, http: d.http, duration_s: d.feed.duration_s }
        }
    })
}
