//! `teleop-cosim`: the closed-loop co-simulation of the teleoperation FMUs.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Instant;

use cosim::{metrics, paper, sweep, table, Error, Record, Result, Scenario, Simulation, System, Trace};

// `println!` and friends panic when stdout or stderr is closed (`teleop-cosim --help | head -1`):
// these lose the text instead, and the command goes on to its own exit status.
macro_rules! outln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let mut o = std::io::stdout().lock();
        let _ = write!(o, $($arg)*).and_then(|()| o.flush());
    }};
}
macro_rules! errln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stderr().lock(), $($arg)*);
    }};
}
macro_rules! err {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stderr().lock(), $($arg)*);
    }};
}

mod cli;

use clap::Parser as _;
use cli::{BenchCmd, CalibrateCmd, Cli, Command as Cmd, ContactCmd, PaperCmd, ReplayCmd, RunCmd, SweepCmd};

fn main() -> ExitCode {
    let args = match Cli::try_parse() {
        Ok(a) => a,
        Err(e) => {
            // `--help` and `--version` go to stdout (status 0), bad arguments to stderr; a
            // closed stream loses the text, not the status.
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(cli::BAD_ARGUMENTS) } else { ExitCode::SUCCESS };
        }
    };
    let result = match &args.command {
        Cmd::Run(c) => cmd_run(c, &args.fmu_dir),
        Cmd::Paper(c) => cmd_paper(c, &args.fmu_dir),
        Cmd::Contact(c) => cmd_contact(c, &args.fmu_dir),
        Cmd::Sweep(c) => cmd_sweep(c, &args.fmu_dir),
        Cmd::Bench(c) => cmd_bench(c, &args.fmu_dir),
        Cmd::Calibrate(c) => cmd_calibrate(c, &args.fmu_dir),
        Cmd::Replay(c) => cmd_replay(c, &args.fmu_dir),
    };
    match result {
        Ok(true) => ExitCode::SUCCESS,
        Ok(false) => ExitCode::FAILURE,
        Err(e) => {
            errln!("teleop-cosim: {e}");
            ExitCode::FAILURE
        }
    }
}

/// What the calibration's parameter set says of itself.
const CALIBRATION_NOTES: &str = "The kinematic calibration of the plants' true rig, identified by `teleop-cosim calibrate` \
(cosim/src/calibrate.rs): each arm posed at Halton-spread configurations within the middle 80 % of its joint ranges, \
its true pose measured (the plant FMUs' x and R, as a laser tracker would), its encoders read (quantized), and the \
controller's nominal geometry fitted by least squares. Corrections in m and rad. Regenerate it after changing a plant's \
rig (the test command checks it is current).";

/// `calibrate`: identify the plants' calibration, print the residuals, write the parameter set.
fn cmd_calibrate(args: &CalibrateCmd, fmu_dir: &Path) -> Result<bool> {
    let n = args.samples as usize;
    let c = cosim::calibrate::calibrate(fmu_dir, n)?;
    out!("{}", cosim::calibrate::report(&c, n));
    let set = cosim::calibrate::parameter_set(&c.calibration, CALIBRATION_NOTES);
    if let Some(dir) = args.out.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|e| Error::file(dir, e))?;
    }
    let text = serde_json::to_string_pretty(&set).map_err(|e| Error::Spec(e.to_string()))? + "\n";
    std::fs::write(&args.out, text).map_err(|e| Error::file(&args.out, e))?;
    outln!("wrote {}", args.out.display());
    Ok(true)
}

/// `replay`: a rig's recording through the controller FMU. Returns whether every output matched.
fn cmd_replay(args: &ReplayCmd, fmu_dir: &Path) -> Result<bool> {
    let fmu = fmu_dir.join("teleop_controller.fmu");
    let r = cosim::replay::replay(&args.file, &fmu)?;
    for w in &r.warnings {
        errln!("teleop-cosim: replay: warning: {w}");
    }
    outln!(
        "replay of rig `{}` through {}: {} cycles, {} outputs compared, {} differ ({} cycles)",
        r.rig,
        fmu.display(),
        r.cycles,
        r.compared,
        r.differing,
        r.differing_cycles
    );
    if let Some(d) = &r.first {
        outln!("first divergence: cycle {}, {}: recorded {}, FMU {}", d.cycle, d.signal, d.recorded, d.replayed);
        for (signal, n) in r.by_signal.iter().take(12) {
            outln!("  {signal}: {n} cycles differ");
        }
    }
    outln!("REPLAY cycles={} compared={} differing={}", r.cycles, r.compared, r.differing);
    Ok(r.differing == 0 && r.cycles > 0)
}

/// `run`: one scenario. Returns whether its metrics pass.
fn cmd_run(args: &RunCmd, fmu_dir: &Path) -> Result<bool> {
    let mut s = Scenario::load(&args.scenario)?;
    if let Some(stop) = args.stop {
        s.grid.stop = stop;
    }
    if let Some(step) = args.step {
        s.grid.step = step;
    }
    if let Some(init) = args.init {
        s.init = init.into();
    }
    let system_file = args.system.clone().unwrap_or_else(|| s.system.clone());
    let system = System::load(&system_file, fmu_dir)?;
    let record = match &args.signals {
        Some(list) => Record::Signals(list.clone()),
        None => Record::AllOutputs,
    };
    let mut sim = Simulation::new(&system, &record)?;
    let mut bar = cosim::progress::Progress::new(&s.name);
    let trace = sim.run(s.grid, &s.settings, s.init, &mut |f| bar.update(f))?;
    bar.finish("");
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("out/{}.csv", s.name)));
    trace.write_csv(&out)?;
    outln!("wrote {} ({} rows, {} signals)", out.display(), trace.len(), trace.names().len() - 1);
    if args.mcap {
        let file = out.with_extension("mcap");
        let r = cosim::recording::write_mcap(&trace, &file, &s.name)?;
        outln!("wrote {} ({} messages on {} channels)", file.display(), r.messages, r.channels);
    }
    if record != Record::AllOutputs {
        return Ok(true);
    }
    let outcome = metrics::evaluate(&trace, &s)?;
    let dir = out.parent().unwrap_or(Path::new("."));
    for p in paper::write_plots(&s, &trace, dir)? {
        outln!("wrote {}", p.display());
    }
    out!("{}", paper::render(&[paper::row(&s, &outcome)]));
    Ok(outcome.pass())
}

fn xtask_dist() -> Result<()> {
    errln!("teleop-cosim: cargo xtask dist");
    let status = Command::new(std::env::var_os("CARGO").unwrap_or_else(|| "cargo".into()))
        .args(["xtask", "dist"])
        .status()
        .map_err(|e| Error::Spec(format!("cannot run cargo xtask dist: {e}")))?;
    if !status.success() {
        return Err(Error::Spec("cargo xtask dist failed".into()));
    }
    Ok(())
}

/// `paper`: every scenario of the list. Returns whether all pass.
/// The scenarios of a list file, with their FMUs built first if asked or missing.
fn list_scenarios(list: &Path, build: bool, fmu_dir: &Path) -> Result<Vec<Scenario>> {
    let files = paper::scenario_files(list)?;
    let scenarios: Vec<Scenario> = files.iter().map(|f| Scenario::load(f)).collect::<Result<_>>()?;
    let missing = scenarios.iter().any(|s| {
        let system = System::load(&s.system, fmu_dir);
        system.map(|sys| sys.components.iter().any(|c| !c.fmu.exists())).unwrap_or(true)
    });
    if build || missing {
        xtask_dist()?;
    }
    Ok(scenarios)
}

/// Writes a run's CSV of the selected signals into `out`, and with `full` every output as npz.
fn keep(s: &Scenario, trace: &Trace, out: &Path, full: bool) -> Result<()> {
    let started = Instant::now();
    let csv = out.join(format!("{}.csv", s.name));
    let kept = cosim::results::default_csv(trace, s);
    kept.write_csv(&csv)?;
    let bytes = std::fs::metadata(&csv).map_or(0, |m| m.len());
    errln!(
        "{:<24} wrote {} ({} signals, {:.1} MB) in {:.2} s",
        s.name,
        csv.display(),
        kept.names().len() - 1,
        bytes as f64 / 1e6,
        started.elapsed().as_secs_f64()
    );
    if full {
        cosim::results::write_npz(trace, &out.join(format!("{}.npz", s.name)), &format!("{} (npz)", s.name))?;
    }
    Ok(())
}

/// `contact`: the contact experiments' table. Returns whether every run passes.
fn cmd_contact(args: &ContactCmd, fmu_dir: &Path) -> Result<bool> {
    let scenarios = list_scenarios(&args.list, args.build, fmu_dir)?;
    let out = &args.out;
    let (mut rows, mut all) = (Vec::new(), true);
    for s in &scenarios {
        let (trace, outcome) = paper::run(s, fmu_dir, true)?;
        keep(s, &trace, out, args.full)?;
        paper::write_plots(s, &trace, out)?;
        let Some(c) = outcome.contact else {
            return Err(Error::Spec(format!(
                "scenario `{}` in {} has no contact metrics",
                s.name,
                args.list.display()
            )));
        };
        all &= outcome.pass();
        rows.push(cosim::contact::row(s, &c));
    }
    let text = cosim::contact::render(&rows);
    outln!("\nContact with force feedback in co-simulation: the hand presses with 5 N; the table pushes");
    outln!("back hand / Kf within 10 %, steady (standard deviation < 5 % of the mean), never left.\n");
    out!("{text}");
    let table_file = out.join("contact_table.txt");
    std::fs::write(&table_file, &text).map_err(|e| Error::file(&table_file, e))?;
    outln!("\nCSVs and this table are in {}/", out.display());
    Ok(all)
}

fn cmd_paper(args: &PaperCmd, fmu_dir: &Path) -> Result<bool> {
    let list = &args.list;
    let scenarios = list_scenarios(list, args.build, fmu_dir)?;
    let out = &args.out;
    let docs = &args.docs;
    let doc_plots = paper::doc_plots(list)?;
    let mut rows = Vec::new();
    let mut all = true;
    for s in &scenarios {
        let (trace, outcome) = paper::run(s, fmu_dir, true)?;
        keep(s, &trace, out, args.full)?;
        let plots = paper::write_plots(s, &trace, out)?;
        if let Some(d) = docs {
            std::fs::create_dir_all(d).map_err(|e| Error::file(d, e))?;
            for p in plots.iter().filter(|p| doc_plots.iter().any(|n| p.ends_with(n))) {
                let to = d.join(p.file_name().expect("a file"));
                std::fs::copy(p, &to).map_err(|e| Error::file(&to, e))?;
            }
        }
        all &= outcome.pass();
        rows.push(paper::row(s, &outcome));
    }
    let text = paper::render(&rows);
    outln!("\nThe paper's experiments (section 7) in co-simulation; bounds from the paper:");
    outln!("max translation error < 5 mm, max orientation error < 5 deg; boundary reached and kept.\n");
    out!("{text}");
    let table_file = out.join("paper_table.txt");
    std::fs::write(&table_file, &text).map_err(|e| Error::file(&table_file, e))?;
    outln!("\nCSVs, plots and this table are in {}/", out.display());
    Ok(all)
}

/// `sweep`: every combination, in parallel.
fn cmd_sweep(args: &SweepCmd, fmu_dir: &Path) -> Result<bool> {
    let sw = sweep::Sweep::load(&args.sweep)?;
    let jobs = match args.jobs {
        Some(j) => j as usize,
        None => std::thread::available_parallelism().map_or(2, |n| n.get()),
    };
    let n = sw.combinations().len();
    errln!("sweep {}: {n} runs on {jobs} threads", sw.name);
    let started = Instant::now();
    let runs = sw.run(fmu_dir, jobs, &|done, total| {
        err!("\rsweep {}: {done}/{total} runs ({:.0} %)", sw.name, 100.0 * done as f64 / total as f64);
    })?;
    errln!("  {:.1} s", started.elapsed().as_secs_f64());
    let header = sweep::header(&sw);
    let rows: Vec<Vec<String>> = runs.iter().map(sweep::cells).collect();
    out!("{}", table::text(&header, &rows));
    let out = args.out.clone().unwrap_or_else(|| PathBuf::from(format!("out/{}.csv", sw.name)));
    if let Some(d) = out.parent() {
        std::fs::create_dir_all(d).map_err(|e| Error::file(d, e))?;
    }
    std::fs::write(&out, table::csv(&header, &rows)).map_err(|e| Error::file(&out, e))?;
    outln!("wrote {}", out.display());
    Ok(runs.iter().all(|r| r.outcome.is_ok()))
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// `bench`: medians of wall times, as real-time factors.
fn cmd_bench(args: &BenchCmd, fmu_dir: &Path) -> Result<bool> {
    let file = &args.scenario;
    let s = Scenario::load(file)?;
    let runs = args.runs as usize;
    let simulated = s.grid.stop - s.grid.start;
    let t_load = Instant::now();
    let system = System::load(&s.system, fmu_dir)?;
    let mut sim = Simulation::new(&system, &Record::AllOutputs)?;
    let load = t_load.elapsed().as_secs_f64();
    let mut walls = Vec::new();
    sim.measure_steps();
    for k in 0..runs {
        let t = Instant::now();
        let trace = sim.run(s.grid, &s.settings, s.init, &mut |_| {})?;
        let wall = t.elapsed().as_secs_f64();
        errln!("run {}/{runs}: {wall:.4} s ({} rows x {} signals)", k + 1, trace.len(), trace.names().len());
        walls.push(wall);
    }
    let m = median(walls.clone());
    let (lo, hi) = walls.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &w| (a.min(w), b.max(w)));
    outln!("scenario {} ({simulated} s simulated, step {} s), {runs} runs", s.name, s.grid.step);
    outln!(
        "rust runner (fmi crate, every output recorded): median {m:.4} s wall (min {lo:.4}, max {hi:.4}) = {:.0}x real time; \
         loading and instantiating the FMUs {load:.3} s",
        simulated / m
    );
    let steps = sim.step_times();
    let in_fmus: f64 = steps.iter().map(|(_, t)| t).sum::<f64>() / runs as f64;
    let per: Vec<String> = steps.iter().map(|(n, t)| format!("{n} {:.4}", t / runs as f64)).collect();
    outln!(
        "  of which inside fmi2DoStep (mean per run, s): {} = {in_fmus:.4}; the runner itself (get/set, wiring, recording): {:.4} s",
        per.join(", "),
        walls.iter().sum::<f64>() / runs as f64 - in_fmus
    );
    if args.fmpy {
        let out = Command::new(".venv/bin/python")
            .args(["cosim/python/bench_fmpy.py", "--scenario"])
            .arg(file)
            .args(["--runs", &runs.to_string(), "--fmu-dir"])
            .arg(fmu_dir)
            .output()
            .map_err(|e| Error::Spec(format!("cannot run .venv/bin/python: {e}")))?;
        if !out.status.success() {
            return Err(Error::Spec(format!("bench_fmpy.py failed:\n{}", String::from_utf8_lossy(&out.stderr))));
        }
        let v: serde_json::Value =
            serde_json::from_slice(&out.stdout).map_err(|e| Error::Spec(format!("bench_fmpy.py output: {e}")))?;
        let fm = v["median"].as_f64().unwrap_or(f64::NAN);
        outln!(
            "fmpy loop (FMU2Slave, same Jacobi order, every output recorded): median {fm:.3} s wall (min {:.3}, max {:.3}) = {:.1}x real time",
            v["min"].as_f64().unwrap_or(f64::NAN),
            v["max"].as_f64().unwrap_or(f64::NAN),
            simulated / fm
        );
        outln!("rust runner / fmpy loop: {:.0}x faster", fm / m);
    }
    Ok(simulated / m >= 50.0)
}
