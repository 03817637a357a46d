//! A small SVG plotter: panels with axes, "nice" ticks, labels, a legend and polylines; paths
//! with start and end marks and direction arrows. Enough for the paper's figures; no
//! dependencies.
//!
//! Every text is laid out here with a box that bounds it ([`Text::bounds`]), so the layout can
//! keep texts apart (margins sized to the tick labels, as many x ticks as fit) and a test can
//! check that no two overlap. The legend goes into a corner of the plot with no data under it;
//! when every corner has data, the y range grows upwards to free a band for it.

use std::fmt::Write as _;

/// The colours series take in turn.
pub const PALETTE: [&str; 6] = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b"];

/// The colour of reference lines (bounds, boundaries).
pub const GREY: &str = "#7f7f7f";

/// How a series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Style {
    /// A solid line.
    Solid,
    /// A dashed line.
    Dashed,
    /// A dotted line (bounds and other reference lines).
    Dotted,
}

impl Style {
    fn dash(self) -> &'static str {
        match self {
            Style::Solid => "",
            Style::Dashed => " stroke-dasharray=\"6 4\"",
            Style::Dotted => " stroke-dasharray=\"2 3\"",
        }
    }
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
    /// A path: its start is marked with an open circle, its end with a filled one, and
    /// arrows along it show the direction.
    pub path: bool,
}

impl Series {
    /// A line through `points`.
    pub fn line(label: impl Into<String>, points: Vec<(f64, f64)>, color: &str, style: Style) -> Series {
        Series { label: label.into(), points, color: color.to_owned(), style, path: false }
    }

    /// A horizontal reference line at `y` over `[x0, x1]` (a bound).
    pub fn hline(label: impl Into<String>, y: f64, (x0, x1): (f64, f64)) -> Series {
        Series::line(label, vec![(x0, y), (x1, y)], GREY, Style::Dotted)
    }

    /// A vertical reference line at `x` over `[y0, y1]` (a time limit).
    pub fn vline(label: impl Into<String>, x: f64, (y0, y1): (f64, f64), color: &str) -> Series {
        Series::line(label, vec![(x, y0), (x, y1)], color, Style::Dotted)
    }

    /// The same series drawn as a path (start and end marks, direction arrows).
    pub fn as_path(self) -> Series {
        Series { path: true, ..self }
    }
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
    /// Same scale on both axes (paths in a plane).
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

/// A tick label with as many decimals as the step needs: steps of 0.01 show two, steps of
/// 10 none.
///
/// ```
/// use cosim::svg::tick_label;
/// assert_eq!(tick_label(0.35, 0.05), "0.35");
/// assert_eq!(tick_label(350.0, 10.0), "350");
/// assert_eq!(tick_label(-0.0, 0.5), "0.0");
/// ```
pub fn tick_label(v: f64, step: f64) -> String {
    // The step's first significant digit decides (0.05 is 5e-2: two decimals); the small
    // slack keeps 0.1 (0.09999...) at one.
    let decimals = if step >= 1.0 { 0 } else { (-(step * (1.0 + 1e-9)).log10().floor()) as usize };
    let v = if v == 0.0 { 0.0 } else { v }; // no "-0"
    format!("{v:.decimals$}")
}

/// Where a text's anchor point sits on it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Anchor {
    /// The left end.
    Start,
    /// The middle.
    Middle,
    /// The right end.
    End,
}

/// A text of the figure, where it is drawn.
#[derive(Clone, Debug, PartialEq)]
pub struct Text {
    /// The anchor point's x, px.
    pub x: f64,
    /// The baseline's y, px.
    pub y: f64,
    /// Font size, px.
    pub size: f64,
    /// Which point of the text (x, y) is.
    pub anchor: Anchor,
    /// Turned by -90 degrees about (x, y) (reads bottom to top).
    pub vertical: bool,
    /// The text.
    pub text: String,
}

/// An axis-aligned box `(x0, y0, x1, y1)`, px.
pub type Rect = (f64, f64, f64, f64);

/// The width of a character in em of a sans-serif font, rounded up from DejaVu Sans (wider
/// than Helvetica and Arial, so a box that fits it fits those).
fn char_width(c: char) -> f64 {
    match c {
        'i' | 'j' | 'l' | '.' | ',' | ':' | ';' | '\'' | '|' | '!' | ' ' | 'I' => 0.33,
        'f' | 't' | 'r' | '(' | ')' | '[' | ']' | '-' | '/' => 0.44,
        'm' | 'w' | 'M' | 'W' | '@' | '%' => 1.0,
        'A'..='Z' | '_' => 0.8,
        '0'..='9' => 0.64,
        c if c.is_ascii() => 0.64,
        _ => 0.9, // Greek, arrows, dots
    }
}

impl Text {
    /// The text's width, px.
    pub fn width(&self) -> f64 {
        self.size * self.text.chars().map(char_width).sum::<f64>()
    }

    /// A box that holds the drawn text: its advance widths, from the font's ascent (0.93 em
    /// above the baseline) to its descent (0.24 em below).
    pub fn bounds(&self) -> Rect {
        let w = self.width();
        let (a, d) = (0.93 * self.size, 0.24 * self.size);
        let start = match self.anchor {
            Anchor::Start => 0.0,
            Anchor::Middle => -w / 2.0,
            Anchor::End => -w,
        };
        if self.vertical {
            // Along the text is up the page; the ascent is to the left of the baseline.
            (self.x - a, self.y - start - w, self.x + d, self.y - start)
        } else {
            (self.x + start, self.y - a, self.x + start + w, self.y + d)
        }
    }

    fn svg(&self) -> String {
        let anchor = match self.anchor {
            Anchor::Start => "",
            Anchor::Middle => " text-anchor=\"middle\"",
            Anchor::End => " text-anchor=\"end\"",
        };
        let turn = if self.vertical {
            format!(" transform=\"rotate(-90 {:.1} {:.1})\"", self.x, self.y)
        } else {
            String::new()
        };
        format!(
            "<text x=\"{:.1}\" y=\"{:.1}\" font-size=\"{}\"{anchor}{turn}>{}</text>",
            self.x,
            self.y,
            self.size,
            esc(&self.text)
        )
    }
}

/// Two boxes share more than a touching edge.
pub fn overlap(a: Rect, b: Rect) -> bool {
    a.0 < b.2 && b.0 < a.2 && a.1 < b.3 && b.1 < a.3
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

/// A laid-out figure: the SVG document and every text in it.
#[derive(Clone, Debug, PartialEq)]
pub struct Figure {
    /// The SVG document.
    pub svg: String,
    /// The texts, as drawn.
    pub texts: Vec<Text>,
    /// Width and height, px.
    pub size: (f64, f64),
}

/// The SVG document of `panels` stacked in `columns` columns, each `w` x `h` pixels.
pub fn render(title: &str, panels: &[Panel], columns: usize, w: f64, h: f64) -> String {
    layout(title, panels, columns, w, h).svg
}

/// [`render`], with the texts' layout.
pub fn layout(title: &str, panels: &[Panel], columns: usize, w: f64, h: f64) -> Figure {
    let columns = columns.max(1);
    let rows = panels.len().div_ceil(columns);
    let head = if title.is_empty() { 0.0 } else { 30.0 };
    let (width, height) = (w * columns as f64, head + h * rows as f64);
    let mut s = String::new();
    let mut texts = Vec::new();
    let _ = writeln!(
        s,
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" \
         font-family=\"sans-serif\" font-size=\"12\">"
    );
    let _ = writeln!(s, "<rect width=\"100%\" height=\"100%\" fill=\"white\"/>");
    if !title.is_empty() {
        texts.push(Text {
            x: width / 2.0,
            y: 20.0,
            size: 15.0,
            anchor: Anchor::Middle,
            vertical: false,
            text: title.to_owned(),
        });
    }
    for (i, p) in panels.iter().enumerate() {
        let (x0, y0) = ((i % columns) as f64 * w, head + (i / columns) as f64 * h);
        panel(&mut s, &mut texts, p, (x0, y0, w, h));
    }
    for t in &texts {
        s.push_str(&t.svg());
        s.push('\n');
    }
    s.push_str("</svg>\n");
    Figure { svg: s, texts, size: (width, height) }
}

const TICK: f64 = 12.0;
const LEGEND_ROW: f64 = 16.0;

/// The legend box's width and height, px.
fn legend_size(p: &Panel) -> (f64, f64) {
    let rows = legend_rows(p);
    let longest = rows.iter().map(|(label, _)| text(0.0, 0.0, TICK, Anchor::Start, label).width()).fold(0.0, f64::max);
    (40.0 + longest, 6.0 + LEGEND_ROW * rows.len() as f64)
}

/// What the legend lists: each series, then the path marks if any series is a path.
enum Key<'a> {
    Line(&'a Series),
    Start,
    End,
}

fn legend_rows(p: &Panel) -> Vec<(String, Key<'_>)> {
    let mut rows: Vec<(String, Key<'_>)> = p.series.iter().map(|s| (s.label.clone(), Key::Line(s))).collect();
    if p.series.iter().any(|s| s.path) {
        rows.push(("start (arrows: direction)".into(), Key::Start));
        rows.push(("end".into(), Key::End));
    }
    rows
}

fn text(x: f64, y: f64, size: f64, anchor: Anchor, t: &str) -> Text {
    Text { x, y, size, anchor, vertical: false, text: t.to_owned() }
}

fn panel(s: &mut String, texts: &mut Vec<Text>, p: &Panel, (x0, y0, w, h): (f64, f64, f64, f64)) {
    let all = || p.series.iter().flat_map(|s| s.points.iter());
    let data_x = range(all().map(|q| q.0));
    let mut data_y = range(all().map(|q| q.1));
    let (top, bottom) = (y0 + 26.0, y0 + h - 44.0);
    // The data ranges shown on a plot area from `left` to `right`.
    let fit = |left: f64, right: f64, data_y: (f64, f64)| -> (f64, f64, f64, f64) {
        if !p.equal_aspect {
            return (data_x.0, data_x.1, data_y.0, data_y.1);
        }
        // Widen the narrower range so one data unit has the same length on both axes.
        let (pw, ph) = (right - left, bottom - top);
        let scale = ((data_x.1 - data_x.0) / pw).max((data_y.1 - data_y.0) / ph);
        let (cx, cy) = ((data_x.0 + data_x.1) / 2.0, (data_y.0 + data_y.1) / 2.0);
        (cx - scale * pw / 2.0, cx + scale * pw / 2.0, cy - scale * ph / 2.0, cy + scale * ph / 2.0)
    };
    // The left margin holds the y label and the widest y tick label.
    let left_of = |(_, _, ylo, yhi): (f64, f64, f64, f64)| {
        let t = nice_ticks(ylo, yhi, 5);
        let st = step(&t);
        x0 + 30.0 + t.iter().map(|&v| text(0.0, 0.0, TICK, Anchor::End, &tick_label(v, st)).width()).fold(0.0, f64::max)
    };
    let (legend_w, legend_h) = legend_size(p);
    // The legend in the emptiest corner of the plot, or beside it when every corner has data.
    let free_corner = |left: f64, right: f64, (xlo, xhi, ylo, yhi): (f64, f64, f64, f64)| -> Option<(f64, f64)> {
        let sx = |x: f64| left + (x - xlo) / (xhi - xlo) * (right - left);
        let sy = |y: f64| bottom - (y - ylo) / (yhi - ylo) * (bottom - top);
        let pts: Vec<(f64, f64)> =
            p.series.iter().flat_map(|s| densify(&thin(&s.points))).map(|(x, y)| (sx(x), sy(y))).collect();
        let corners = [
            (left + 4.0, top + 4.0),
            (right - 4.0 - legend_w, top + 4.0),
            (left + 4.0, bottom - 4.0 - legend_h),
            (right - 4.0 - legend_w, bottom - 4.0 - legend_h),
        ];
        let fits = legend_w < right - left - 8.0 && legend_h < bottom - top - 8.0;
        corners.into_iter().filter(|_| fits).find(|&(cx, cy)| {
            let b = (cx - 6.0, cy - 6.0, cx + legend_w + 6.0, cy + legend_h + 6.0);
            !pts.iter().any(|&(x, y)| b.0 <= x && x <= b.2 && b.1 <= y && y <= b.3)
        })
    };
    let right = x0 + w - 24.0;
    let frame = |data_y: (f64, f64)| {
        let mut left = left_of(fit(x0 + 80.0, right, data_y));
        left = left.max(left_of(fit(left, right, data_y)));
        (left, fit(left, right, data_y))
    };
    let (mut left, mut ranges) = frame(data_y);
    let legend_at = match free_corner(left, right, ranges) {
        Some(c) => c,
        None => {
            // Every corner has data: room above it, the data kept below the legend's band.
            let band = legend_h + 14.0;
            data_y.1 += band / (bottom - top - band).max(1.0) * (data_y.1 - data_y.0);
            (left, ranges) = frame(data_y);
            free_corner(left, right, ranges).unwrap_or((left + 4.0, top + 4.0))
        }
    };
    let (xlo, xhi, ylo, yhi) = ranges;
    let sx = |x: f64| left + (x - xlo) / (xhi - xlo) * (right - left);
    let sy = |y: f64| bottom - (y - ylo) / (yhi - ylo) * (bottom - top);
    let _ = writeln!(s, "<g>");
    texts.push(text((left + right) / 2.0, y0 + 17.0, 13.0, Anchor::Middle, &p.title));
    // As many x ticks as their labels fit side by side with a gap.
    let x_ticks = (2..=7)
        .rev()
        .map(|n| nice_ticks(xlo, xhi, n))
        .find(|t| {
            let st = step(t);
            let widest =
                t.iter().map(|&v| text(0.0, 0.0, TICK, Anchor::Middle, &tick_label(v, st)).width()).fold(0.0, f64::max);
            t.len() < 2 || (sx(t[1]) - sx(t[0])) >= widest + 10.0
        })
        .unwrap_or_else(|| nice_ticks(xlo, xhi, 1));
    let y_ticks = nice_ticks(ylo, yhi, 5);
    let (x_step, y_step) = (step(&x_ticks), step(&y_ticks));
    for &x in &x_ticks {
        let _ = writeln!(
            s,
            "<line x1=\"{0:.1}\" y1=\"{top:.1}\" x2=\"{0:.1}\" y2=\"{bottom:.1}\" stroke=\"#e6e6e6\"/>",
            sx(x)
        );
        texts.push(text(sx(x), bottom + 15.0, TICK, Anchor::Middle, &tick_label(x, x_step)));
    }
    for &y in &y_ticks {
        let _ = writeln!(
            s,
            "<line x1=\"{left:.1}\" y1=\"{0:.1}\" x2=\"{right:.1}\" y2=\"{0:.1}\" stroke=\"#e6e6e6\"/>",
            sy(y)
        );
        texts.push(text(left - 5.0, sy(y) + 4.0, TICK, Anchor::End, &tick_label(y, y_step)));
    }
    let _ = writeln!(
        s,
        "<rect x=\"{left:.1}\" y=\"{top:.1}\" width=\"{:.1}\" height=\"{:.1}\" fill=\"none\" stroke=\"black\"/>",
        right - left,
        bottom - top
    );
    texts.push(text((left + right) / 2.0, bottom + 34.0, TICK, Anchor::Middle, &p.x_label));
    texts.push(Text { vertical: true, ..text(x0 + 15.0, (top + bottom) / 2.0, TICK, Anchor::Middle, &p.y_label) });
    for series in &p.series {
        let finite: Vec<(f64, f64)> =
            thin(&series.points).into_iter().filter(|q| q.0.is_finite() && q.1.is_finite()).collect();
        let pts: Vec<String> = finite.iter().map(|&(x, y)| format!("{:.1},{:.1}", sx(x), sy(y))).collect();
        let _ = writeln!(
            s,
            "<polyline fill=\"none\" stroke=\"{}\" stroke-width=\"1.5\"{} points=\"{}\"/>",
            series.color,
            series.style.dash(),
            pts.join(" ")
        );
        if series.path && finite.len() > 2 {
            let screen: Vec<(f64, f64)> = finite.iter().map(|&(x, y)| (sx(x), sy(y))).collect();
            for (x, y, angle) in arrows(&screen, 4) {
                let _ = writeln!(
                    s,
                    "<path d=\"M 0 0 L -9 -4.5 L -9 4.5 Z\" fill=\"{}\" transform=\"translate({x:.1} {y:.1}) rotate({angle:.1})\"/>",
                    series.color
                );
            }
            let (a, b) = (screen[0], screen[screen.len() - 1]);
            for (q, fill) in [(a, "white"), (b, series.color.as_str())] {
                let _ = writeln!(
                    s,
                    "<circle cx=\"{:.1}\" cy=\"{:.1}\" r=\"4.5\" fill=\"{fill}\" stroke=\"{}\" stroke-width=\"1.5\"/>",
                    q.0, q.1, series.color
                );
            }
        }
    }
    // The legend, on an opaque box (it sits where no data is).
    let (lx, ly) = legend_at;
    let _ = writeln!(
        s,
        "<rect x=\"{lx:.1}\" y=\"{ly:.1}\" width=\"{legend_w:.1}\" height=\"{legend_h:.1}\" fill=\"white\" stroke=\"#cccccc\"/>"
    );
    for (k, (label, key)) in legend_rows(p).into_iter().enumerate() {
        let y = ly + 10.0 + LEGEND_ROW * k as f64;
        match key {
            Key::Line(series) => {
                let _ = writeln!(
                    s,
                    "<line x1=\"{:.1}\" y1=\"{y:.1}\" x2=\"{:.1}\" y2=\"{y:.1}\" stroke=\"{}\" stroke-width=\"2\"{}/>",
                    lx + 4.0,
                    lx + 26.0,
                    series.color,
                    series.style.dash()
                );
            }
            Key::Start | Key::End => {
                let fill = if matches!(key, Key::Start) { "white" } else { "black" };
                let _ = writeln!(
                    s,
                    "<circle cx=\"{:.1}\" cy=\"{y:.1}\" r=\"4.5\" fill=\"{fill}\" stroke=\"black\" stroke-width=\"1.5\"/>",
                    lx + 15.0
                );
            }
        }
        texts.push(text(lx + 31.0, y + 4.0, TICK, Anchor::Start, &label));
    }
    let _ = writeln!(s, "</g>");
}

fn step(t: &[f64]) -> f64 {
    if t.len() > 1 {
        t[1] - t[0]
    } else {
        1.0
    }
}

/// The points of a polyline with more between those far apart (a two-point bound line counts
/// where it runs, not only at its ends), in data units: 50 per segment at most.
fn densify(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut out = Vec::with_capacity(points.len());
    for w in points.windows(2) {
        let n = if points.len() < 50 { 50 } else { 1 };
        out.extend((0..n).map(|k| {
            let f = k as f64 / n as f64;
            (w[0].0 + f * (w[1].0 - w[0].0), w[0].1 + f * (w[1].1 - w[0].1))
        }));
    }
    out.extend(points.last());
    out
}

/// `n` arrowheads spread evenly along a screen polyline (by length, none at the ends): their
/// tips and the direction of travel, degrees clockwise from +x (SVG's rotation).
fn arrows(screen: &[(f64, f64)], n: usize) -> Vec<(f64, f64, f64)> {
    let seg = |w: &[(f64, f64)]| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1);
    let total: f64 = screen.windows(2).map(seg).sum();
    if total < 1.0 {
        return Vec::new();
    }
    let mut out = Vec::new();
    let (mut walked, mut k) = (0.0, 1);
    for w in screen.windows(2) {
        let l = seg(w);
        while k <= n && walked + l >= total * k as f64 / (n + 1) as f64 {
            if l > 0.0 {
                let f = (total * k as f64 / (n + 1) as f64 - walked) / l;
                let (x, y) = (w[0].0 + f * (w[1].0 - w[0].0), w[0].1 + f * (w[1].1 - w[0].1));
                out.push((x, y, (w[1].1 - w[0].1).atan2(w[1].0 - w[0].0).to_degrees()));
            }
            k += 1;
        }
        walked += l;
    }
    out
}
