//! The reference the controller FMU is tested against: teleop-core's own
//! `Controller::from_defaults()`, ticked once per input line, without the FMU.
//!
//! ```text
//! cargo run -p fmu-controller --example reference_ticks -- [ticks.jsonl]   (default: stdin)
//! ```
//!
//! Each input line is one tick: a JSON object with every input of the tick (`master_q`,
//! `master_qd`, `slave_theta`, `slave_thetad`: 6 numbers each; `enable`, `clutch`: booleans)
//! and, optionally, settings to change before the tick: `ts` (s), `gp`, `gr` (a number, or
//! `null` to follow `gp`), `orientation_mode` (1 or 2), `walls` (an array of walls in teleop-core's JSON
//! form, e.g. the `walls` of `teleop-core/data/walls/paper_cylinder.json`; `[]` removes them).
//! Each output line has every field of `TickOutputs` (`mode` as its code, `status` and `near`
//! as their bits) plus the Z-Y-Z angles `euler_m`, `euler_sd`, `euler_s`. Numbers are printed
//! in shortest round-trip form, so a reader gets the same `f64` bits.
//!
//! A line that cannot be used stops the program with its line number (exit status 1).

use serde::Deserialize;
use serde_json::json;
use std::io::{BufRead, BufReader, Write};
use std::process::ExitCode;
use teleop_core::guidance::WallSpecList;
use teleop_core::mapping::OrientationMode;
use teleop_core::{Controller, TickInputs, TickOutputs};

/// One input line.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Line {
    master_q: [f64; 6],
    master_qd: [f64; 6],
    slave_theta: [f64; 6],
    slave_thetad: [f64; 6],
    enable: bool,
    clutch: bool,
    /// The wrist sensor's reading (absent: zeros).
    #[serde(default)]
    slave_ft: [f64; 6],
    #[serde(default)]
    ts: Option<f64>,
    #[serde(default)]
    gp: Option<f64>,
    /// Absent: unchanged; `null`: follow `gp`; a number: that `G_r`.
    #[serde(default, deserialize_with = "present")]
    gr: Option<Option<f64>>,
    #[serde(default)]
    orientation_mode: Option<i32>,
    #[serde(default)]
    walls: Option<WallSpecList>,
}

/// Tells a field given as `null` (`Some(None)`) from an absent one (`None`).
fn present<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<Option<f64>>, D::Error> {
    Option::<f64>::deserialize(d).map(Some)
}

/// One output line: every field of [`TickOutputs`] and the Z-Y-Z angles.
fn output_line(o: &TickOutputs) -> serde_json::Value {
    json!({
        "master_tau": o.master_tau, "slave_tau": o.slave_tau,
        "slave_theta_des": o.slave_theta_des, "slave_q_des": o.slave_q_des,
        "x_sd": o.x_sd, "r_sd": o.r_sd, "x_m": o.x_m, "r_m": o.r_m, "x_s": o.x_s, "r_s": o.r_s,
        "err_pos": o.err_pos, "err_rot": o.err_rot,
        "wall_f": o.wall_f, "wall_contact": o.wall_contact, "wall_penetration": o.wall_penetration,
        "wall_energy": o.wall_energy,
        "mode": i32::from(o.mode), "near": o.near.bits(), "status": o.status.bits(),
        "euler_m": o.euler_m(), "euler_sd": o.euler_sd(), "euler_s": o.euler_s(),
    })
}

/// Applies the line's setting changes, through teleop-core's own setters.
fn apply_settings(ctl: &mut Controller, line: &Line) -> Result<(), String> {
    if line.ts.is_some() || line.gp.is_some() || line.gr.is_some() || line.orientation_mode.is_some() {
        let mut p = *ctl.params();
        if let Some(ts) = line.ts {
            p.ts = ts;
        }
        if let Some(gp) = line.gp {
            p.gp = gp;
        }
        if let Some(gr) = line.gr {
            p.gr = gr;
        }
        if let Some(code) = line.orientation_mode {
            p.orientation_mode =
                OrientationMode::from_code(code).ok_or(format!("orientation_mode {code}: not a code"))?;
        }
        ctl.set_params(p).map_err(|e| format!("settings refused: {e}"))?;
    }
    if let Some(walls) = &line.walls {
        ctl.set_walls(walls.as_slice()).map_err(|e| format!("walls refused: {e}"))?;
    }
    Ok(())
}

fn run(input: impl BufRead, mut output: impl Write) -> Result<(), String> {
    let mut ctl = Controller::from_defaults();
    for (n, text) in input.lines().enumerate() {
        let at = |e: &dyn std::fmt::Display| format!("line {}: {e}", n + 1);
        let text = text.map_err(|e| at(&e))?;
        if text.trim().is_empty() {
            continue;
        }
        let line: Line = serde_json::from_str(&text).map_err(|e| at(&e))?;
        apply_settings(&mut ctl, &line).map_err(|e| at(&e))?;
        let inputs = TickInputs {
            master_q: line.master_q,
            master_qd: line.master_qd,
            slave_theta: line.slave_theta,
            slave_thetad: line.slave_thetad,
            enable: line.enable,
            clutch: line.clutch,
            slave_ft: line.slave_ft,
        };
        writeln!(output, "{}", output_line(&ctl.step(&inputs))).map_err(|e| at(&e))?;
    }
    output.flush().map_err(|e| e.to_string())
}

fn main() -> ExitCode {
    let stdout = std::io::stdout().lock();
    let result = match std::env::args_os().nth(1) {
        Some(path) => match std::fs::File::open(&path) {
            Ok(f) => run(BufReader::new(f), stdout),
            Err(e) => Err(format!("{}: {e}", path.to_string_lossy())),
        },
        None => run(std::io::stdin().lock(), stdout),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("reference_ticks: {e}");
            ExitCode::FAILURE
        }
    }
}
