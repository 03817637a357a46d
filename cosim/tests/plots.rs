//! The plots of real runs (the FMUs in `dist/`): no two texts overlap, in the plotter's own
//! layout and as resvg lays them out with the real font; the legend sits where no data is;
//! paths have start and end marks and direction arrows; the error plots draw the scenario's
//! bounds; the documents render to PNG with ink in them. `PLOTS_PNG=DIR` also writes the PNGs.

mod render;

use std::path::{Path, PathBuf};

use cosim::metrics::Region;
use cosim::svg::{self, overlap, Figure, Text};
use cosim::{paper, plots, Scenario, Trace};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A scenario run for `stop` seconds.
fn run(name: &str, stop: f64) -> (Scenario, Trace) {
    let dist = root().join("dist");
    assert!(dist.join("teleop_controller.fmu").exists(), "dist/ is missing: run `cargo xtask dist`");
    let mut s = Scenario::load(&root().join(format!("cosim/data/scenarios/{name}.json"))).unwrap();
    s.grid.stop = stop;
    let (trace, _) = paper::run(&s, &dist, false).unwrap();
    (s, trace)
}

fn texts(svg_text: &str) -> Vec<Text> {
    // The plotter's layout of the same document (the texts are its last elements, in order).
    let doc = roxmltree::Document::parse(svg_text).unwrap();
    doc.descendants()
        .filter(|n| n.has_tag_name("text"))
        .map(|n| {
            let num = |a: &str| n.attribute(a).unwrap().parse::<f64>().unwrap();
            Text {
                x: num("x"),
                y: num("y"),
                size: n.attribute("font-size").map_or(12.0, |v| v.parse().unwrap()),
                anchor: match n.attribute("text-anchor") {
                    Some("middle") => svg::Anchor::Middle,
                    Some("end") => svg::Anchor::End,
                    _ => svg::Anchor::Start,
                },
                vertical: n.attribute("transform").is_some(),
                text: n.text().unwrap_or("").to_owned(),
            }
        })
        .collect()
}

/// No two texts overlap, by the plotter's boxes and by the font's; every text is inside the
/// image; the plotter's boxes hold the font's; the image is not blank.
fn check(name: &str, svg_text: &str) {
    let ours = texts(svg_text);
    let doc = roxmltree::Document::parse(svg_text).unwrap();
    let size = |a: &str| doc.root_element().attribute(a).unwrap().parse::<f64>().unwrap();
    let (w, h) = (size("width"), size("height"));
    for (i, a) in ours.iter().enumerate() {
        let b = a.bounds();
        assert!(b.0 >= 0.0 && b.1 >= 0.0 && b.2 <= w && b.3 <= h, "{name}: `{}` leaves the image: {b:?}", a.text);
        for c in &ours[i + 1..] {
            assert!(!overlap(b, c.bounds()), "{name}: `{}` overlaps `{}`", a.text, c.text);
        }
    }
    if !render::have_font() {
        eprintln!("{name}: DejaVu Sans is not installed (Debian: fonts-dejavu-core): the font's layout is not checked");
        return;
    }
    let real = render::text_boxes(svg_text).unwrap();
    assert_eq!(real.len(), ours.len(), "{name}: resvg laid out every text");
    for (i, (t, b)) in real.iter().enumerate() {
        let mine = ours[i].bounds();
        assert!(
            mine.0 <= b.0 + 0.5 && mine.2 >= b.2 - 0.5 && mine.1 <= b.1 + 0.5 && mine.3 >= b.3 - 0.5,
            "{name}: `{t}`: the font's box {b:?} is not within the plotter's {mine:?}"
        );
        for (u, c) in &real[i + 1..] {
            assert!(!overlap(*b, *c), "{name}: `{t}` overlaps `{u}` as rendered");
        }
    }
    let (pw, ph, rgba) = render::pixels(svg_text).unwrap();
    assert_eq!((f64::from(pw), f64::from(ph)), (w, h));
    let dark = rgba.chunks_exact(4).filter(|p| p[0] < 128 && p[1] < 128 && p[2] < 128).count();
    assert!(dark > 2000, "{name}: the rendered image has ink ({dark} dark pixels)");
    if let Some(dir) = std::env::var_os("PLOTS_PNG") {
        let path = Path::new(&dir).join(format!("{name}.png"));
        std::fs::write(&path, render::png(svg_text).unwrap()).unwrap();
    }
}

fn labels(svg_text: &str) -> Vec<String> {
    texts(svg_text).into_iter().map(|t| t.text).collect()
}

#[test]
fn positions_show_the_master_the_mapped_target_and_the_slave_without_overlaps() {
    let (_, trace) = run("general_gp0_5", 3.0);
    let svg_text = plots::positions(&trace, "General motion, G_p = 0.5").unwrap();
    check("general_gp0_5_positions", &svg_text);
    let l = labels(&svg_text);
    for want in ["master X_m (unscaled, from X_sd at enable)", "master, mapped: X_sd", "slave: X_s", "time (s)"] {
        assert!(l.iter().filter(|t| *t == want).count() == 3, "`{want}` on each panel: {l:?}");
    }
    // At G_p = 0.5 the target moves half as far as the stick.
    let col = |n: &str| trace.column(n).unwrap();
    let ptp = |v: &[f64]| {
        v.iter().cloned().fold(f64::NEG_INFINITY, f64::max) - v.iter().cloned().fold(f64::INFINITY, f64::min)
    };
    let (m, sd) = (ptp(&col("controller.x_m[2]")), ptp(&col("controller.x_sd[2]")));
    assert!((sd / m - 0.5).abs() < 0.02, "x_sd moves {sd}, x_m {m}");
}

#[test]
fn the_path_has_marks_and_arrows_and_its_legend_covers_no_data() {
    let (s, trace) = run("boundary_cylinder", 3.0);
    let svg_text = plots::path_xy(&trace, &Region::of(&s).unwrap(), "Cylinder boundary").unwrap();
    check("boundary_cylinder_path_xy", &svg_text);
    let doc = roxmltree::Document::parse(&svg_text).unwrap();
    let count = |tag: &str| doc.descendants().filter(|n| n.has_tag_name(tag)).count();
    // Three paths: a start and an end circle each, plus the legend's two; four arrows each.
    assert_eq!(count("circle"), 3 * 2 + 2);
    assert_eq!(count("path"), 3 * 4);
    let l = labels(&svg_text);
    assert!(l.iter().any(|t| t == "start (arrows: direction)") && l.iter().any(|t| t == "end"), "{l:?}");
    assert!(l.iter().any(|t| t == "x (mm)"), "{l:?}");
    // No polyline point lies inside the legend's box.
    let legend = doc.descendants().rfind(|n| n.has_tag_name("rect")).unwrap();
    let num = |a: &str| legend.attribute(a).unwrap().parse::<f64>().unwrap();
    let (x, y, w, h) = (num("x"), num("y"), num("width"), num("height"));
    for p in doc.descendants().filter(|n| n.has_tag_name("polyline")) {
        for xy in p.attribute("points").unwrap().split(' ') {
            let (px, py) = xy.split_once(',').unwrap();
            let (px, py): (f64, f64) = (px.parse().unwrap(), py.parse().unwrap());
            assert!(!(x <= px && px <= x + w && y <= py && py <= y + h), "data under the legend at {px},{py}");
        }
    }
}

#[test]
fn the_error_plots_draw_the_papers_bounds() {
    let (s, trace) = run("boundary_cylinder", 3.0);
    let svg_text = plots::errors(&trace, &s, "Cylinder boundary").unwrap();
    check("boundary_cylinder_errors", &svg_text);
    let l = labels(&svg_text);
    for want in
        ["translation error", "orientation error", "bound 5 mm", "bound 5 deg", "tolerance 1 mm", "reach within 2 s"]
    {
        assert!(l.iter().any(|t| t == want), "missing `{want}`: {l:?}");
    }
    // The tick labels of 0.2 mm steps have one decimal, of 1 s none.
    assert!(l.iter().any(|t| t == "0.5" || t == "1.5" || t == "0.2"), "{l:?}");
}

#[test]
fn crowded_axes_keep_their_labels_apart() {
    // Two-decimal ticks on a narrow x range, long legend texts, data in every corner.
    let wave: Vec<(f64, f64)> = (0..2000).map(|k| (0.3 + k as f64 * 1e-5, 357.0 + (k as f64 * 0.02).sin())).collect();
    let corners: Vec<(f64, f64)> = vec![(0.3, 356.0), (0.32, 358.0), (0.3, 358.0), (0.32, 356.0)];
    let panel = svg::Panel {
        title: "crowded".into(),
        x_label: "time (s)".into(),
        y_label: "x (mm)".into(),
        series: vec![
            svg::Series::line("a long legend text that takes room", wave, svg::PALETTE[0], svg::Style::Solid),
            svg::Series::line("corners", corners, svg::PALETTE[1], svg::Style::Dashed),
        ],
        equal_aspect: false,
    };
    let Figure { svg: svg_text, texts, .. } = svg::layout("", &[panel], 1, 420.0, 230.0);
    check("crowded", &svg_text);
    // At least three x ticks, with the decimals their step needs (0.005 or 0.01: three or two).
    let x_ticks: Vec<&str> = texts.iter().map(|t| t.text.as_str()).filter(|t| t.starts_with("0.3")).collect();
    assert!(x_ticks.len() >= 3, "{x_ticks:?}");
    assert!(x_ticks.iter().all(|t| t.len() == x_ticks[0].len() && t.len() >= 4), "{x_ticks:?}");
}
