//! A small SVG plotter: panels with axes, "nice" ticks, labels, a legend and polylines.
//! Enough for the paper's figures; no dependencies.

use std::fmt::Write as _;

/// The colours series take in turn.
pub const PALETTE: [&str; 6] = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"];

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A solid line.
    Solid,
    /// A dashed line.
    Dashed,
}

/// One line of a panel.
#[derive(Clone, Debug, PartialEq)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// The points, in data units.
    pub points: Vec<(f64, f64)>,
    /// Stroke colour (CSS).
    pub color: String,
    /// Line style.
    pub style: Style,
}

/// One set of axes.
#[derive(Clone, Debug, PartialEq, Default)]
pub struct Panel {
    /// Title above the axes.
    pub title: String,
    /// Label of the x axis.
    pub x_label: String,
    /// Label of the y axis.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Same scale on both axes (paths in a plane: each path's start is marked with an open
    /// circle, its end with a filled one).
    pub equal_aspect: bool,
}

/// At most this many points of a series are drawn (evenly picked, ends kept).
pub const MAX_POINTS: usize = 600;

/// Tick positions inside `[lo, hi]` at a step of 1, 2 or 5 times a power of ten: the one
/// nearest (in ratio) to `(hi - lo) / target`.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
        return vec![lo];
    }
    let raw = (hi - lo) / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .min_by(|a, b| (a / raw).ln().abs().total_cmp(&(b / raw).ln().abs()))
        .unwrap_or(mag);
    let first = (lo / step).ceil() as i64;
    let last = (hi / step).floor() as i64;
    (first..=last).map(|k| k as f64 * step).map(|v| if v.abs() < step * 1e-9 { 0.0 } else { v }).collect()
}

/// A tick label: as few decimals as the step needs.
pub fn tick_label(v: f64, step: f64) -> String {
    let decimals = if step >= 1.0 { 0 } else { (-step.log10().floor()) as usize };
    format!("{v:.decimals$}")
}

/// The range of values, widened when flat, then padded by 5 %.
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let (lo, hi) = if hi - lo < 1e-12 * lo.abs().max(1.0) { (lo - 0.5, hi + 0.5) } else { (lo, hi) };
    let pad = 0.05 * (hi - lo);
    (lo - pad, hi + pad)
}

/// Picks at most [`MAX_POINTS`] points evenly, keeping the first and last.
pub fn thin(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    if points.len() <= MAX_POINTS {
        return points.to_vec();
    }
    let n = MAX_POINTS - 1;
    (0..=n).map(|i| points[i * (points.len() - 1) / n]).collect()
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

/// The SVG document of `panels` stacked in `columns` columns, each `w` x `h` pixels.
pub fn render(title: &str, panels: &[Panel], columns: usize, w: f64, h: f64) -> String {
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns);
    let head = if title.is_empty() { 0.0 } else { 30.0 };
    let (width, height) = (w * columns as f64, head + h * rows as f64);
    let mut s = String::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" \
         font-family=\"sans-serif\" font-size=\"12\">"
    );
    let _ = writeln!(s, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    if !title.is_empty() {
        let _ = writeln!(
            s,
            "<text x=\"{}\" y=\"20\" text-anchor=\"middle\" font-size=\"15\">{}</text>",
            width / 2.0,
            esc(title)
        );
    }
    for (i, p) in panels.iter().enumerate() {
        let (x0, y0) = ((i % columns) as f64 * w, head + (i / columns) as f64 * h);
        panel(&mut s, p, x0, y0, w, h);
    }
    s.push_str("</svg>\n");
    s
}

fn panel(s: &mut String, p: &Panel, x0: f64, y0: f64, w: f64, h: f64) {
    // Plot area inside the panel: room for ticks and labels left and below, title above.
    let (left, right, top, bottom) = (x0 + 62.0, x0 + w - 14.0, y0 + 26.0, y0 + h - 44.0);
    let all = || p.series.iter().flat_map(|s| s.points.iter());
    let (mut xlo, mut xhi) = range(all().map(|q| q.0));
    let (mut ylo, mut yhi) = range(all().map(|q| q.1));
    if p.equal_aspect {
        // Widen the narrower range so one data unit has the same length on both axes.
        let (pw, ph) = (right - left, bottom - top);
        let scale = ((xhi - xlo) / pw).max((yhi - ylo) / ph);
        let (cx, cy) = ((xlo + xhi) / 2.0, (ylo + yhi) / 2.0);
        (xlo, xhi) = (cx - scale * pw / 2.0, cx + scale * pw / 2.0);
        (ylo, yhi) = (cy - scale * ph / 2.0, cy + scale * ph / 2.0);
    }
    let sx = |x: f64| left + (x - xlo) / (xhi - xlo) * (right - left);
    let sy = |y: f64| bottom - (y - ylo) / (yhi - ylo) * (bottom - top);
    let _ = writeln!(s, "<g>");
    let _ = writeln!(
        s,
        "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-size=\"13\">{}</text>",
        (left + right) / 2.0,
        y0 + 17.0,
        esc(&p.title)
    );
    let xt = nice_ticks(xlo, xhi, 6);
    let yt = nice_ticks(ylo, yhi, 5);
    let step = |t: &[f64]| if t.len() > 1 { t[1] - t[0] } else { 1.0 };
    for &x in &xt {
        let _ = writeln!(
            s,
            "<line x1=\"{0:.1}\" y1=\"{top:.1}\" x2=\"{0:.1}\" y2=\"{bottom:.1}\" stroke=\"#e6e6e6\"/>\
             <text x=\"{0:.1}\" y=\"{1:.1}\" text-anchor=\"middle\">{2}</text>",
            sx(x),
            bottom + 15.0,
            tick_label(x, step(&xt))
        );
    }
    for &y in &yt {
        let _ = writeln!(
            s,
            "<line x1=\"{left:.1}\" y1=\"{0:.1}\" x2=\"{right:.1}\" y2=\"{0:.1}\" stroke=\"#e6e6e6\"/>\
             <text x=\"{1:.1}\" y=\"{2:.1}\" text-anchor=\"end\">{3}</text>",
            sy(y),
            left - 5.0,
            sy(y) + 4.0,
            tick_label(y, step(&yt))
        );
    }
    let _ = writeln!(
        s,
        "<rect x=\"{left:.1}\" y=\"{top:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" stroke=\"black\"/>",
        right - left,
        bottom - top
    );
    let _ = writeln!(
        s,
        "<text x=\"{:.1}\" y=\"{:.1}\" text-anchor=\"middle\">{}</text>",
        (left + right) / 2.0,
        bottom + 33.0,
        esc(&p.x_label)
    );
    let (lx, ly) = (x0 + 16.0, (top + bottom) / 2.0);
    let _ = writeln!(
        s,
        "<text x=\"{lx:.1}\" y=\"{ly:.1}\" text-anchor=\"middle\" transform=\"rotate(-90 {lx:.1} {ly:.1})\">{}</text>",
        esc(&p.y_label)
    );
    for series in &p.series {
        let pts: Vec<String> = thin(&series.points)
            .iter()
            .filter(|q| q.0.is_finite() && q.1.is_finite())
            .map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y)))
            .collect();
        let dash = if series.style == Style::Dashed { " stroke-dasharray=\"6 4\"" } else { "" };
        let _ = writeln!(
            s,
            "<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\"{dash} points=\"{}\"/>",
            series.color,
            pts.join(" ")
        );
        let finite: Vec<&(f64, f64)> = series.points.iter().filter(|q| q.0.is_finite() && q.1.is_finite()).collect();
        if let (true, Some(a), Some(b)) = (p.equal_aspect && finite.len() > 2, finite.first(), finite.last()) {
            if a != b {
                for (q, fill) in [(a, "white"), (b, series.color.as_str())] {
                    let _ = writeln!(
                        s,
                        "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4\" fill=\"{fill}\" stroke=\"{}\" stroke-width=\"1.5\"/>",
                        sx(q.0),
                        sy(q.1),
                        series.color
                    );
                }
            }
        }
    }
    // The legend, on a translucent box so the lines under it stay visible.
    let longest = p.series.iter().map(|s| s.label.chars().count()).max().unwrap_or(0) as f64;
    if !p.series.is_empty() {
        let _ = writeln!(
            s,
            "<rect x=\"{:.1}\" y=\"{:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"white\" fill-opacity=\"0.8\" stroke=\"#cccccc\"/>",
            left + 4.0,
            top + 4.0,
            40.0 + 6.8 * longest,
            6.0 + 16.0 * p.series.len() as f64
        );
    }
    for (k, series) in p.series.iter().enumerate() {
        let y = top + 14.0 + 16.0 * k as f64;
        let dash = if series.style == Style::Dashed { " stroke-dasharray=\"6 4\"" } else { "" };
        let _ = writeln!(
            s,
            "<line x1=\"{:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"{}\" stroke-width=\"2\"{dash}/>\
             <text x=\"{:.1}\" y=\"{:.1}\">{}</text>",
            left + 8.0,
            left + 30.0,
            series.color,
            left + 35.0,
            y + 4.0,
            esc(&series.label)
        );
    }
    let _ = writeln!(s, "</g>");
}
