//! The paper's figures from a trace: master and slave positions over time (Figs. 11-13), the
//! path in the x-y plane against a boundary, and the tracking errors over time against the
//! scenario's bounds (the paper's 5 mm and 5 degrees). Plots show mm and degrees.

use crate::error::Result;
use crate::metrics::{signals, Region};
use crate::scenario::Scenario;
use crate::svg::{self, Panel, Series, Style};
use crate::trace::Trace;
use crate::truth;

/// A series of `(kx x, ky y)`.
fn series(label: &str, x: &[f64], y: &[f64], (kx, ky): (f64, f64), color: &str, style: Style) -> Series {
    Series::line(label, x.iter().zip(y).map(|(&a, &b)| (kx * a, ky * b)).collect(), color, style)
}

/// The master stick's own motion `X_m` moved onto the slave's frame at the first enabled row:
/// `x_mapped(k0) + (X_m - X_m(k0))`, the motion before the gain `G_p` (which `X_sd` has), per
/// axis. Before enable, the stick where it is at enable.
fn master_unscaled(trace: &Trace) -> Result<[Vec<f64>; 3]> {
    let mode = trace.column(truth::signals::MODE)?;
    let enabled = f64::from(teleop_core::tick::Mode::Enabled.code());
    let k0 = mode.iter().position(|&m| m == enabled).unwrap_or(0);
    let mut out: [Vec<f64>; 3] = Default::default();
    for (i, o) in out.iter_mut().enumerate() {
        let xm = trace.column(signals::X_M[i])?;
        let image = trace.column(signals::X_MAPPED[i])?;
        *o = xm.iter().enumerate().map(|(k, &x)| image[k0] + if k < k0 { 0.0 } else { x - xm[k0] }).collect();
    }
    Ok(out)
}

/// x, y, z over time, mm, one panel per axis: the master's stick mapped into the slave frame
/// (`X_sd`), the slave's tool (`X_s`), and the stick's own motion (`X_m`, unscaled; at
/// `G_p` != 1 it differs from `X_sd` by the gain).
pub fn positions(trace: &Trace, title: &str) -> Result<String> {
    let t = trace.column("time")?;
    let master = master_unscaled(trace)?;
    let mut panels = Vec::new();
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        let sd = trace.column(signals::X_SD[i])?;
        let s = trace.column(signals::X_S[i])?;
        panels.push(Panel {
            title: format!("{axis} (slave base frame)"),
            x_label: "time (s)".into(),
            y_label: format!("{axis} (mm)"),
            series: vec![
                series(
                    "master X_m (unscaled, from X_sd at enable)",
                    &t,
                    &master[i],
                    (1.0, 1e3),
                    svg::PALETTE[2],
                    Style::Dotted,
                ),
                series("master, mapped: X_sd", &t, &sd, (1.0, 1e3), svg::PALETTE[0], Style::Dashed),
                series("slave: X_s", &t, &s, (1.0, 1e3), svg::PALETTE[1], Style::Solid),
            ],
            equal_aspect: false,
        });
    }
    Ok(svg::render(title, &panels, 1, 760.0, 230.0))
}

/// The path of the mapped stick point and of the slave's tool in the x-y plane, with the
/// boundary's outline, mm; each path marked at its start and end, arrows along it.
pub fn path_xy(trace: &Trace, region: &Region, title: &str) -> Result<String> {
    let col = |n: &str| trace.column(n);
    let (xd, yd) = (col(signals::X_SD[0])?, col(signals::X_SD[1])?);
    let (xs, ys) = (col(signals::X_S[0])?, col(signals::X_S[1])?);
    let (xi, yi) = (col(signals::X_MAPPED[0])?, col(signals::X_MAPPED[1])?);
    let panel = Panel {
        title: "path in the x-y plane".into(),
        x_label: "x (mm)".into(),
        y_label: "y (mm)".into(),
        series: vec![
            Series::line(
                format!("boundary (wall.shape {})", region.shape),
                region.outline_xy(),
                svg::GREY,
                Style::Solid,
            ),
            series("master, mapped", &xi, &yi, (1e3, 1e3), svg::PALETTE[2], Style::Dashed).as_path(),
            series("target X_sd (the proxy)", &xd, &yd, (1e3, 1e3), svg::PALETTE[0], Style::Dashed).as_path(),
            series("slave: X_s", &xs, &ys, (1e3, 1e3), svg::PALETTE[1], Style::Solid).as_path(),
        ],
        equal_aspect: true,
    };
    Ok(svg::render(title, &[panel], 1, 760.0, 560.0))
}

/// The tracking errors over time from the plants' true poses (as the table takes them):
/// translation `|X_sd - X_s|` in mm and orientation in degrees, each with the scenario's bound
/// and its settling time (errors before it are not judged); with a boundary, the wall's
/// penetration with its tolerance and the time it must be reached by.
pub fn errors(trace: &Trace, s: &Scenario, title: &str) -> Result<String> {
    let e = truth::errors(trace, s)?;
    let t = &e.time;
    let span = (t[0], t[t.len() - 1]);
    let settle = t[0] + s.metrics.settle;
    let top = |v: &[f64], k: f64, bound: f64| v.iter().fold(bound, |m, &x| m.max(k * x));
    let mut panels = Vec::new();
    if let Some(b) = s.metrics.tracking {
        let rules = |label: &str, bound: f64, hi: f64| {
            vec![
                Series::hline(label, bound, span),
                Series::vline(format!("settled at {:.2} s", s.metrics.settle), settle, (0.0, hi), svg::PALETTE[3]),
            ]
        };
        let pos_top = top(&e.pos, 1e3, b.max_pos * 1e3);
        let mut pos = vec![series("|X_sd - X_s|, true poses", t, &e.pos, (1.0, 1e3), svg::PALETTE[1], Style::Solid)];
        pos.extend(rules(&format!("bound {} mm", b.max_pos * 1e3), b.max_pos * 1e3, pos_top));
        panels.push(Panel {
            title: "translation error".into(),
            x_label: "time (s)".into(),
            y_label: "error (mm)".into(),
            series: pos,
            equal_aspect: false,
        });
        let rot_top = top(&e.rot, 180.0 / std::f64::consts::PI, b.max_rot_deg);
        let mut rot = vec![series(
            "angle R_sd to R_s, true poses",
            t,
            &e.rot,
            (1.0, 180.0 / std::f64::consts::PI),
            svg::PALETTE[1],
            Style::Solid,
        )];
        rot.extend(rules(&format!("bound {} deg", b.max_rot_deg), b.max_rot_deg, rot_top));
        panels.push(Panel {
            title: "orientation error".into(),
            x_label: "time (s)".into(),
            y_label: "error (deg)".into(),
            series: rot,
            equal_aspect: false,
        });
    }
    if let Some(b) = s.metrics.boundary {
        let pen = trace.column(signals::PENETRATION)?;
        let hi = top(&pen, 1e3, b.tolerance * 1e3);
        panels.push(Panel {
            title: "wall penetration of the mapped stick point".into(),
            x_label: "time (s)".into(),
            y_label: "penetration (mm)".into(),
            series: vec![
                series("wall.penetration", t, &pen, (1.0, 1e3), svg::PALETTE[0], Style::Solid),
                Series::hline(format!("tolerance {} mm", b.tolerance * 1e3), b.tolerance * 1e3, span),
                Series::vline(
                    format!("reach within {} s", b.reach_within),
                    t[0] + b.reach_within,
                    (0.0, hi),
                    svg::PALETTE[3],
                ),
            ],
            equal_aspect: false,
        });
    }
    Ok(svg::render(title, &panels, 1, 760.0, 230.0))
}
