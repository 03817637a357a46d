//! `teleop-cosim`: the closed-loop co-simulation of the teleoperation FMUs.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};
use std::time::Instant;

use cosim::{metrics, paper, sweep, table, Error, Init, Record, Result, Scenario, Simulation, System};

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

const USAGE: &str = "\
usage: teleop-cosim <command> [options]

commands:
  run <scenario.json>     run one scenario; write its CSV (and plots), print its metrics
      --out FILE          CSV file (default out/<name>.csv)
      --signals A,B,...   record only these (component.variable; `x_sd` = x_sd[1..3]); default: every output
      --system FILE       system.json, an .ssd or an .ssp instead of the scenario's
      --init zero         inputs 0 / false in the first step, as fmpy.ssp.simulate_ssp (default propagate)
      --stop T --step H   override the scenario's stop time / communication step
  paper                   the paper's experiments (cosim/data/paper.json): table, CSVs and plots in out/
      --build             run `cargo xtask dist` first (done anyway when an FMU is missing)
      --docs DIR          also copy the plots the list names under `docs` into DIR
  sweep <sweep.json>      every combination of the sweep's values, in parallel; table on stdout and out/<name>.csv
      --jobs N            worker threads (default: available cores)
  bench                   wall time of the 10 s general-motion scenario, median of several runs
      --runs N            runs (default 7)
      --scenario FILE     default cosim/data/scenarios/general_gp1.json
      --fmpy              also time the fmpy loop (cosim/python/bench_fmpy.py, .venv/bin/python)

common options:
  --fmu-dir DIR           where the FMUs of system.json are (default dist)

exit status: 0 done and the metrics pass, 1 an error or metrics out of bounds, 2 bad
arguments. A closed stdout or stderr (a pipe into `head`) loses the text, not the work: the
status is the command's.";

struct Args {
    positional: Vec<String>,
    options: HashMap<String, String>,
    flags: Vec<String>,
}

const FLAGS: [&str; 3] = ["--build", "--fmpy", "--help"];

impl Args {
    fn parse(raw: impl Iterator<Item = String>) -> std::result::Result<Args, String> {
        let mut a = Args { positional: Vec::new(), options: HashMap::new(), flags: Vec::new() };
        let mut raw = raw.peekable();
        while let Some(x) = raw.next() {
            if FLAGS.contains(&x.as_str()) {
                a.flags.push(x);
            } else if let Some(key) = x.strip_prefix("--") {
                let v = raw.next().ok_or_else(|| format!("--{key} needs a value"))?;
                a.options.insert(key.to_owned(), v);
            } else {
                a.positional.push(x);
            }
        }
        Ok(a)
    }

    fn get(&self, key: &str) -> Option<&str> {
        self.options.get(key).map(String::as_str)
    }

    fn number(&self, key: &str) -> std::result::Result<Option<f64>, String> {
        self.get(key).map(|v| v.parse::<f64>().map_err(|_| format!("--{key} {v}: not a number"))).transpose()
    }

    fn flag(&self, f: &str) -> bool {
        self.flags.iter().any(|x| x == f)
    }

    fn fmu_dir(&self) -> PathBuf {
        PathBuf::from(self.get("fmu-dir").unwrap_or("dist"))
    }
}

fn main() -> ExitCode {
    let args = match Args::parse(std::env::args().skip(1)) {
        Ok(a) => a,
        Err(e) => {
            errln!("teleop-cosim: {e}\n{USAGE}");
            return ExitCode::from(2);
        }
    };
    if args.flag("--help") || args.positional.is_empty() {
        outln!("{USAGE}");
        return if args.flag("--help") { ExitCode::SUCCESS } else { ExitCode::from(2) };
    }
    let result = match args.positional[0].as_str() {
        "run" => cmd_run(&args),
        "paper" => cmd_paper(&args),
        "sweep" => cmd_sweep(&args),
        "bench" => cmd_bench(&args),
        other => Err(Error::Spec(format!("unknown command `{other}`\n{USAGE}"))),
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

fn spec(e: String) -> Error {
    Error::Spec(e)
}

fn nth(args: &Args, what: &str) -> Result<PathBuf> {
    args.positional.get(1).map(PathBuf::from).ok_or_else(|| Error::Spec(format!("missing {what}\n{USAGE}")))
}

/// `run`: one scenario. Returns whether its metrics pass.
fn cmd_run(args: &Args) -> Result<bool> {
    let mut s = Scenario::load(&nth(args, "the scenario file")?)?;
    if let Some(stop) = args.number("stop").map_err(spec)? {
        s.grid.stop = stop;
    }
    if let Some(step) = args.number("step").map_err(spec)? {
        s.grid.step = step;
    }
    match args.get("init") {
        None | Some("propagate") => {}
        Some("zero") => s.init = Init::Zero,
        Some(other) => return Err(Error::Spec(format!("--init {other}: expected propagate or zero"))),
    }
    let system_file = args.get("system").map(PathBuf::from).unwrap_or_else(|| s.system.clone());
    let system = System::load(&system_file, &args.fmu_dir())?;
    let record = match args.get("signals") {
        Some(list) => Record::Signals(list.split(',').map(str::to_owned).collect()),
        None => Record::AllOutputs,
    };
    let mut sim = Simulation::new(&system, &record)?;
    let mut bar = cosim::progress::Progress::new(&s.name);
    let trace = sim.run(s.grid, &s.settings, s.init, &mut |f| bar.update(f))?;
    bar.finish("");
    let out = args.get("out").map(PathBuf::from).unwrap_or_else(|| PathBuf::from(format!("out/{}.csv", s.name)));
    trace.write_csv(&out)?;
    outln!("wrote {} ({} rows, {} signals)", out.display(), trace.len(), trace.names().len() - 1);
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
fn cmd_paper(args: &Args) -> Result<bool> {
    let list = PathBuf::from(args.get("list").unwrap_or("cosim/data/paper.json"));
    let files = paper::scenario_files(&list)?;
    let scenarios: Vec<Scenario> = files.iter().map(|f| Scenario::load(f)).collect::<Result<_>>()?;
    let fmu_dir = args.fmu_dir();
    let missing = || -> Result<bool> {
        for s in &scenarios {
            let system = System::load(&s.system, &fmu_dir);
            if system.map(|sys| sys.components.iter().any(|c| !c.fmu.exists())).unwrap_or(true) {
                return Ok(true);
            }
        }
        Ok(false)
    };
    if args.flag("--build") || missing()? {
        xtask_dist()?;
    }
    let out = PathBuf::from(args.get("out").unwrap_or("out"));
    let docs = args.get("docs").map(PathBuf::from);
    let doc_plots = paper::doc_plots(&list)?;
    let mut rows = Vec::new();
    let mut all = true;
    for s in &scenarios {
        let (trace, outcome) = paper::run(s, &fmu_dir, true)?;
        trace.write_csv(&out.join(format!("{}.csv", s.name)))?;
        let plots = paper::write_plots(s, &trace, &out)?;
        if let Some(d) = &docs {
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
fn cmd_sweep(args: &Args) -> Result<bool> {
    let sw = sweep::Sweep::load(&nth(args, "the sweep file")?)?;
    let jobs = match args.number("jobs").map_err(spec)? {
        Some(j) => j as usize,
        None => std::thread::available_parallelism().map_or(2, |n| n.get()),
    };
    let n = sw.combinations().len();
    errln!("sweep {}: {n} runs on {jobs} threads", sw.name);
    let started = Instant::now();
    let runs = sw.run(&args.fmu_dir(), jobs, &|done, total| {
        err!("\rsweep {}: {done}/{total} runs ({:.0} %)", sw.name, 100.0 * done as f64 / total as f64);
    })?;
    errln!("  {:.1} s", started.elapsed().as_secs_f64());
    let header = sweep::header(&sw);
    let rows: Vec<Vec<String>> = runs.iter().map(sweep::cells).collect();
    out!("{}", table::text(&header, &rows));
    let out = PathBuf::from(args.get("out").map_or_else(|| format!("out/{}.csv", sw.name), str::to_owned));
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
fn cmd_bench(args: &Args) -> Result<bool> {
    let file = PathBuf::from(args.get("scenario").unwrap_or("cosim/data/scenarios/general_gp1.json"));
    let s = Scenario::load(&file)?;
    let runs = args.number("runs").map_err(spec)?.unwrap_or(7.0).max(1.0) as usize;
    let simulated = s.grid.stop - s.grid.start;
    let t_load = Instant::now();
    let system = System::load(&s.system, &args.fmu_dir())?;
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
    if args.flag("--fmpy") {
        let out = Command::new(".venv/bin/python")
            .args(["cosim/python/bench_fmpy.py", "--scenario"])
            .arg(&file)
            .args(["--runs", &runs.to_string(), "--fmu-dir"])
            .arg(args.fmu_dir())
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
