//! The paper's figures from a trace: master and slave positions over time (Figs. 11-13) and
//! the path in the x-y plane against a boundary.

use crate::error::Result;
use crate::metrics::{signals, Region};
use crate::svg::{self, Panel, Series, Style};
use crate::trace::Trace;

/// A series of `(kx x, ky y)`.
fn series(label: &str, x: &[f64], y: &[f64], (kx, ky): (f64, f64), color: &str, style: Style) -> Series {
    Series {
        label: label.to_owned(),
        points: x.iter().zip(y).map(|(&a, &b)| (kx * a, ky * b)).collect(),
        color: color.to_owned(),
        style,
    }
}

/// x, y, z of the master's stick mapped into the slave frame (`x_sd`) and of the slave's tool
/// (`x_s`) over time, in mm: one panel per axis.
pub fn positions(trace: &Trace, title: &str) -> Result<String> {
    let t = trace.column("time")?;
    let mut panels = Vec::new();
    for (i, axis) in ["x", "y", "z"].iter().enumerate() {
        let sd = trace.column(signals::X_SD[i])?;
        let s = trace.column(signals::X_S[i])?;
        panels.push(Panel {
            title: format!("{axis} (slave base frame)"),
            x_label: "time (s)".into(),
            y_label: format!("{axis} (mm)"),
            series: vec![
                series("master, mapped: X_sd", &t, &sd, (1.0, 1e3), svg::PALETTE[0], Style::Dashed),
                series("slave: X_s", &t, &s, (1.0, 1e3), svg::PALETTE[1], Style::Solid),
            ],
            equal_aspect: false,
        });
    }
    Ok(svg::render(title, &panels, 1, 760.0, 230.0))
}

/// The path of the mapped stick point and of the slave's tool in the x-y plane, with the
/// boundary's circle, mm.
pub fn path_xy(trace: &Trace, region: &Region, title: &str) -> Result<String> {
    let col = |n: &str| trace.column(n);
    let (xd, yd) = (col(signals::X_SD[0])?, col(signals::X_SD[1])?);
    let (xs, ys) = (col(signals::X_S[0])?, col(signals::X_S[1])?);
    let (xi, yi) = (col(signals::X_MAPPED[0])?, col(signals::X_MAPPED[1])?);
    let panel = Panel {
        title: "path in the x-y plane".into(),
        x_label: "x (mm); o start, ● end".into(),
        y_label: "y (mm)".into(),
        series: vec![
            Series {
                label: format!("boundary (wall.shape {})", region.shape),
                points: region.outline_xy(),
                color: "#7f7f7f".into(),
                style: Style::Solid,
            },
            series("master, mapped", &xi, &yi, (1e3, 1e3), svg::PALETTE[2], Style::Dashed),
            series("target X_sd (the proxy)", &xd, &yd, (1e3, 1e3), svg::PALETTE[0], Style::Dashed),
            series("slave: X_s", &xs, &ys, (1e3, 1e3), svg::PALETTE[1], Style::Solid),
        ],
        equal_aspect: true,
    };
    Ok(svg::render(title, &[panel], 1, 760.0, 560.0))
}
