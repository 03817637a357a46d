//! The command line of `teleop-cosim`: one clap struct per command, so an option a command
//! does not take (a typo) is refused with status 2 instead of being ignored, and every number
//! is parsed before anything runs.

use std::path::PathBuf;

use clap::{Args, Parser, Subcommand, ValueEnum};

/// The documented status of bad arguments.
pub const BAD_ARGUMENTS: u8 = 2;

const EXIT_STATUS: &str = "\
exit status: 0 done and the metrics pass, 1 an error or metrics out of bounds, 2 bad
arguments. A closed stdout or stderr (a pipe into `head`) loses the text, not the work: the
status is the command's.";

/// The closed-loop co-simulation of the teleoperation FMUs.
#[derive(Parser, Debug)]
#[command(name = "teleop-cosim", version, after_help = EXIT_STATUS, arg_required_else_help = true)]
pub struct Cli {
    /// Where the FMUs of system.json are
    #[arg(long, global = true, value_name = "DIR", default_value = "dist")]
    pub fmu_dir: PathBuf,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Run one scenario; write its CSV (and plots), print its metrics
    #[command(after_help = EXIT_STATUS)]
    Run(RunCmd),
    /// The paper's experiments: table, CSVs and plots
    #[command(after_help = EXIT_STATUS)]
    Paper(PaperCmd),
    /// The contact experiments (force feedback on a table): table, CSVs
    #[command(after_help = EXIT_STATUS)]
    Contact(ContactCmd),
    /// Every combination of the sweep's values, in parallel; table on stdout and a CSV
    #[command(after_help = EXIT_STATUS)]
    Sweep(SweepCmd),
    /// Wall time of a scenario (the 10 s general motion), median of several runs
    #[command(after_help = EXIT_STATUS)]
    Bench(BenchCmd),
    /// Calibrate the plants' kinematics from measured poses; write the controller's parameter set
    #[command(after_help = EXIT_STATUS)]
    Calibrate(CalibrateCmd),
    /// A rig's recording (`teleop-rt --record`) through the controller FMU: every output compared
    #[command(after_help = REPLAY_EXIT)]
    Replay(ReplayCmd),
}

const REPLAY_EXIT: &str = "\
exit status: 0 every output of every cycle the same bits as recorded, 1 a difference (the
first by cycle and signal on stdout) or an error, 2 bad arguments.";

#[derive(Args, Debug)]
pub struct ReplayCmd {
    /// The MCAP file `teleop-rt --record` wrote
    #[arg(value_name = "FILE.mcap")]
    pub file: PathBuf,
}

/// `--init`: how connected inputs start.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum InitArg {
    /// Outputs after initialization passed along the connections
    Propagate,
    /// Inputs 0 / false in the first step, as fmpy.ssp.simulate_ssp
    Zero,
}

impl From<InitArg> for cosim::Init {
    fn from(i: InitArg) -> cosim::Init {
        match i {
            InitArg::Propagate => cosim::Init::Propagate,
            InitArg::Zero => cosim::Init::Zero,
        }
    }
}

#[derive(Args, Debug)]
pub struct RunCmd {
    /// The scenario file
    #[arg(value_name = "SCENARIO.json")]
    pub scenario: PathBuf,
    /// CSV file (default out/<name>.csv)
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
    /// Record only these (component.variable; `x_sd` = x_sd[1..3]; default: every output)
    #[arg(long, value_name = "A,B,...", value_delimiter = ',')]
    pub signals: Option<Vec<String>>,
    /// system.json, an .ssd or an .ssp instead of the scenario's
    #[arg(long, value_name = "FILE")]
    pub system: Option<PathBuf>,
    /// How connected inputs start (default: the scenario's, else propagate)
    #[arg(long, value_enum, value_name = "HOW")]
    pub init: Option<InitArg>,
    /// Override the scenario's stop time, s
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    pub stop: Option<f64>,
    /// Override the scenario's communication step, s
    #[arg(long, value_name = "H", allow_negative_numbers = true)]
    pub step: Option<f64>,
    /// Also write the run as MCAP next to the CSV (same name, .mcap): the rig's channels and
    /// Foxglove frames, for Foxglove, PlotJuggler, rosbag2
    #[arg(long)]
    pub mcap: bool,
}

#[derive(Args, Debug)]
pub struct PaperCmd {
    /// Run `cargo xtask dist` first (done anyway when an FMU is missing)
    #[arg(long)]
    pub build: bool,
    /// Also copy the plots the list names under `docs` into DIR
    #[arg(long, value_name = "DIR")]
    pub docs: Option<PathBuf>,
    /// The list of experiments
    #[arg(long, value_name = "FILE", default_value = "cosim/data/paper.json")]
    pub list: PathBuf,
    /// Where the table, CSVs and plots go
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Also write every output of each run as <name>.npz (NumPy's zip of one array per
    /// signal); the CSVs hold the selected signals
    #[arg(long)]
    pub full: bool,
}

#[derive(Args, Debug)]
pub struct ContactCmd {
    /// Run `cargo xtask dist` first (done anyway when an FMU is missing)
    #[arg(long)]
    pub build: bool,
    /// The list of experiments
    #[arg(long, value_name = "FILE", default_value = "cosim/data/contact.json")]
    pub list: PathBuf,
    /// Where the table and CSVs go
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out: PathBuf,
    /// Also write every output of each run as <name>.npz (NumPy's zip of one array per
    /// signal); the CSVs hold the selected signals
    #[arg(long)]
    pub full: bool,
}

#[derive(Args, Debug)]
pub struct SweepCmd {
    /// The sweep file
    #[arg(value_name = "SWEEP.json")]
    pub sweep: PathBuf,
    /// Worker threads (default: available cores)
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..))]
    pub jobs: Option<u32>,
    /// The table as CSV (default out/<name>.csv)
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct BenchCmd {
    /// Runs
    #[arg(long, value_name = "N", default_value_t = 7, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(1..))]
    pub runs: u32,
    /// The scenario timed
    #[arg(long, value_name = "FILE", default_value = "cosim/data/scenarios/general_gp1.json")]
    pub scenario: PathBuf,
    /// Also time the fmpy loop (cosim/python/bench_fmpy.py, .venv/bin/python)
    #[arg(long)]
    pub fmpy: bool,
}

#[derive(Args, Debug)]
pub struct CalibrateCmd {
    /// Poses measured per arm for the fit (as many again check it)
    #[arg(long, value_name = "N", default_value_t = 60, allow_negative_numbers = true, value_parser = clap::value_parser!(u32).range(4..10000))]
    pub samples: u32,
    /// The parameter set written (scenarios include it)
    #[arg(long, value_name = "FILE", default_value = "out/calibration.json")]
    pub out: PathBuf,
}
