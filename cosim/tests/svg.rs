//! The SVG plotter: ticks against hand-worked cases, thinning, and the document read back
//! with an XML parser.

use cosim::svg::{nice_ticks, render, thin, tick_label, Panel, Series, Style, MAX_POINTS};

fn assert_ticks(got: Vec<f64>, want: &[f64]) {
    assert_eq!(got.len(), want.len(), "{got:?} vs {want:?}");
    assert!(got.iter().zip(want).all(|(a, b)| (a - b).abs() < 1e-12), "{got:?} vs {want:?}");
}

#[test]
fn ticks_are_round_numbers_covering_the_range() {
    assert_ticks(nice_ticks(0.0, 10.0, 5), &[0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
    assert_ticks(nice_ticks(-0.3, 0.72, 5), &[-0.2, 0.0, 0.2, 0.4, 0.6]);
    assert_ticks(nice_ticks(347.0, 367.0, 4), &[350.0, 355.0, 360.0, 365.0]);
    let t = nice_ticks(0.0, 1e-3, 5);
    assert_eq!(t.len(), 6);
    assert!((t[1] - 2e-4).abs() < 1e-15);
    assert_eq!(tick_label(0.2, 0.2), "0.2");
    assert_eq!(tick_label(355.0, 5.0), "355");
    assert_eq!(tick_label(0.0004, 0.0002), "0.0004");
    // Automatic precision: 0.01 steps two decimals, 10 mm steps none, no "-0".
    assert_eq!(tick_label(0.3, 0.01), "0.30");
    assert_eq!(tick_label(0.1 + 0.2, 0.1), "0.3");
    assert_eq!(tick_label(350.0, 10.0), "350");
    assert_eq!(tick_label(-0.0, 0.01), "0.00");
}

#[test]
fn thinning_keeps_the_ends_and_the_limit() {
    let pts: Vec<(f64, f64)> = (0..10_001).map(|k| (k as f64, (k as f64).sin())).collect();
    let t = thin(&pts);
    assert_eq!(t.len(), MAX_POINTS);
    assert_eq!(t[0], pts[0]);
    assert_eq!(*t.last().unwrap(), *pts.last().unwrap());
    assert!(t.windows(2).all(|w| w[1].0 > w[0].0));
    let few = &pts[..10];
    assert_eq!(thin(few), few.to_vec());
}

#[test]
fn the_document_is_well_formed_with_every_series_and_label() {
    let line = |label: &str, k: f64, style| Series {
        label: label.into(),
        points: (0..3000).map(|i| (i as f64 * 1e-3, k * (i as f64 * 1e-3).cos())).collect(),
        color: "#123456".into(),
        style,
        path: false,
    };
    let panels = vec![
        Panel {
            title: "x <mm> & more".into(),
            x_label: "time (s)".into(),
            y_label: "x (mm)".into(),
            series: vec![line("master", 1.0, Style::Dashed), line("slave", 2.0, Style::Solid)],
            equal_aspect: false,
        },
        Panel {
            title: "path".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            series: vec![line("only", 3.0, Style::Solid)],
            equal_aspect: true,
        },
    ];
    let svg = render("two panels", &panels, 1, 600.0, 250.0);
    let doc = roxmltree::Document::parse(&svg).expect("well-formed XML");
    let root = doc.root_element();
    assert_eq!(root.tag_name().name(), "svg");
    assert_eq!(root.attribute("height"), Some("530"));
    let polylines: Vec<_> = doc.descendants().filter(|n| n.has_tag_name("polyline")).collect();
    assert_eq!(polylines.len(), 3);
    for p in &polylines {
        let n = p.attribute("points").unwrap().split(' ').count();
        assert_eq!(n, MAX_POINTS);
    }
    assert_eq!(polylines.iter().filter(|p| p.attribute("stroke-dasharray").is_some()).count(), 1);
    let texts: Vec<String> =
        doc.descendants().filter(|n| n.has_tag_name("text")).filter_map(|n| n.text()).map(String::from).collect();
    for want in ["two panels", "x <mm> & more", "time (s)", "x (mm)", "master", "slave", "only"] {
        assert!(texts.iter().any(|t| t == want), "missing text {want}");
    }
    // Every polyline point lies inside its panel's plot frame.
    for p in polylines {
        for xy in p.attribute("points").unwrap().split(' ') {
            let (x, y) = xy.split_once(',').unwrap();
            let (x, y): (f64, f64) = (x.parse().unwrap(), y.parse().unwrap());
            assert!((0.0..=600.0).contains(&x) && (30.0..=530.0).contains(&y), "{x},{y}");
        }
    }
}
