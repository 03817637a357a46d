//! What each FMU carries for the people importing it: `documentation/index.html` (the layer's
//! page of the model's own table, with its place in the closed loop as an SVG diagram drawn
//! from the system file, the assumed values of its data files and a minimal fmpy session
//! added) and the icon `model.png`, drawn here and written by a small PNG encoder.

use std::collections::BTreeMap;
use std::fmt::Write;
use std::path::PathBuf;

use serde_json::Value;

use crate::ssp::System;
use crate::xmlscan;

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// The FMU's page: the layer's `html` with the sections below inserted before its variable
/// table. `system` is the closed loop (the FMU's component in it, if any, is highlighted).
pub fn page(
    html: &str,
    xml: &str,
    model_identifier: &str,
    system: Option<&System>,
    resources: &[(String, PathBuf)],
) -> Result<String, String> {
    let mut extra = String::new();
    let fmu_file = format!("{model_identifier}.fmu");
    let component = system.and_then(|s| s.components.iter().find(|c| c.fmu == fmu_file).map(|c| c.name.clone()));
    if let (Some(system), Some(name)) = (system, &component) {
        extra += &loop_section(system, name);
    }
    extra += &assumptions(resources)?;
    extra += &fmpy_section(xml, model_identifier, component.is_some())?;
    let at = html.find("<h2>Variables</h2>").ok_or("the layer's page has no variable table")?;
    Ok(format!("{}{extra}{}", &html[..at], &html[at..]))
}

/// The closed loop as an SVG: the components in a row, every connection between two of them
/// one arc labelled with its variables (forward arcs above, backward below).
fn loop_section(system: &System, me: &str) -> String {
    let (w, gap, y, h) = (130.0, 190.0, 230.0, 46.0);
    let x0 = |i: usize| 20.0 + i as f64 * (w + gap);
    let index: BTreeMap<&str, usize> =
        system.components.iter().enumerate().map(|(i, c)| (c.name.as_str(), i)).collect();
    // (from, to) -> labels, in the file's order of first appearance.
    let mut arcs: Vec<((usize, usize), Vec<String>)> = Vec::new();
    for wire in &system.wires {
        let (Some(&a), Some(&b)) = (index.get(wire.from.0.as_str()), index.get(wire.to.0.as_str())) else { continue };
        let label =
            if wire.from.1 == wire.to.1 { wire.from.1.clone() } else { format!("{} → {}", wire.from.1, wire.to.1) };
        match arcs.iter_mut().find(|(k, _)| *k == (a, b)) {
            Some((_, l)) => l.push(label),
            None => arcs.push(((a, b), vec![label])),
        }
    }
    let width = x0(system.components.len()) - gap + 20.0;
    let mut s = format!(
        "<svg xmlns=\"http://www.w3.org/2000/svg\" width=\"{width}\" height=\"{}\" viewBox=\"0 0 {width} {}\" \
         font-family=\"sans-serif\" font-size=\"11\">\n<defs><marker id=\"arrow\" viewBox=\"0 0 10 10\" refX=\"9\" \
         refY=\"5\" markerWidth=\"7\" markerHeight=\"7\" orient=\"auto\"><path d=\"M0,0L10,5L0,10z\" fill=\"#333\"/>\
         </marker></defs>\n",
        2.0 * y,
        2.0 * y
    );
    for (i, c) in system.components.iter().enumerate() {
        let fill = if c.name == me { "#ffd27f" } else { "#e8eef7" };
        let _ = writeln!(
            s,
            "<rect x=\"{}\" y=\"{}\" width=\"{w}\" height=\"{h}\" rx=\"6\" fill=\"{fill}\" stroke=\"#335\"/>\
             <text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-weight=\"bold\">{}</text>\
             <text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
            x0(i),
            y - h / 2.0,
            x0(i) + w / 2.0,
            y - 4.0,
            esc(&c.name),
            x0(i) + w / 2.0,
            y + 12.0,
            esc(&c.fmu)
        );
    }
    for ((a, b), labels) in &arcs {
        let forward = b > a;
        let span = a.abs_diff(*b) as f64;
        let sign = if forward { -1.0 } else { 1.0 };
        // Leave a box right of its centre and enter the next left of it (backward: mirrored),
        // longer arcs further out, so that no two arcs share an end.
        let off = (25.0 + 30.0 * (span - 1.0)).min(w / 2.0 - 5.0);
        let (xa, xb) = (x0(*a) + w / 2.0 - sign * off, x0(*b) + w / 2.0 + sign * off);
        let (ya, yb) = (y + sign * h / 2.0, y + sign * h / 2.0);
        let lift = 60.0 + 100.0 * (span - 1.0) + 12.0 * labels.len() as f64;
        // A cubic leaving and entering vertically: its apex is 3/4 of the control points' lift.
        let (c, cx) = (ya + sign * lift / 0.75, (xa + xb) / 2.0);
        let _ = writeln!(
            s,
            "<path d=\"M{xa},{ya} C{xa},{c} {xb},{c} {xb},{yb}\" fill=\"none\" stroke=\"#333\" marker-end=\"url(#arrow)\"/>"
        );
        let apex = ya + sign * lift;
        for (k, l) in labels.iter().enumerate() {
            let ly =
                if forward { apex - 4.0 - 13.0 * (labels.len() - 1 - k) as f64 } else { apex + 13.0 + 13.0 * k as f64 };
            let _ = writeln!(s, "<text x=\"{cx}\" y=\"{ly}\" text-anchor=\"middle\">{}</text>", esc(l));
        }
    }
    s += "</svg>\n";
    let mut h = String::from(
        "<h2>In the closed loop</h2>\n<p>The system the FMUs form (<code>teleop.ssp</code>, SSP 1.0; this FMU \
         highlighted): every arrow is a set of connections from outputs to inputs, wired element by element.</p>\n",
    );
    h += &s;
    h += "<table>\n<tr><th>output</th><th>drives input</th><th>elements</th></tr>\n";
    for wire in system.wires.iter().filter(|w| w.from.0 == me || w.to.0 == me) {
        let _ = writeln!(
            h,
            "<tr><td><code>{}.{}</code></td><td><code>{}.{}</code></td><td>{}</td></tr>",
            esc(&wire.from.0),
            esc(&wire.from.1),
            esc(&wire.to.0),
            esc(&wire.to.1),
            wire.size.map_or("scalar".to_owned(), |n| format!("[1..{n}]"))
        );
    }
    h += "</table>\n";
    h
}

/// Every leaf of a JSON document as `path = value`, the `notes` texts apart.
fn leaves(v: &Value, path: &str, values: &mut Vec<(String, String)>, notes: &mut Vec<(String, String)>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                let p = if path.is_empty() { k.clone() } else { format!("{path}.{k}") };
                match x {
                    Value::String(t) if k == "notes" => notes.push((path.to_owned(), t.clone())),
                    _ => leaves(x, &p, values, notes),
                }
            }
        }
        Value::Array(a) if a.iter().all(|x| !x.is_object() && !x.is_array()) => {
            let items: Vec<String> = a.iter().map(Value::to_string).collect();
            values.push((path.to_owned(), format!("[{}]", items.join(", "))));
        }
        Value::Array(a) => {
            for (i, x) in a.iter().enumerate() {
                leaves(x, &format!("{path}[{i}]"), values, notes);
            }
        }
        x => values.push((path.to_owned(), x.to_string())),
    }
}

/// The data files the FMU reads from `resources/`, each with its notes and every value in it:
/// the numbers a user with the real arms replaces.
fn assumptions(resources: &[(String, PathBuf)]) -> Result<String, String> {
    let json: Vec<_> = resources.iter().filter(|(n, _)| n.ends_with(".json")).collect();
    if json.is_empty() {
        return Ok(String::new());
    }
    let mut h = String::from(
        "<h2>Assumptions</h2>\n<p>The model computes with the data files in <code>resources/</code>: every number \
         below is an assumption of this build (the source is silent on it, or it is a nominal value) that a user \
         replaces with the real rig's by editing the file inside the FMU. Each value is checked when the file is \
         read; an invalid file makes <code>fmi2Instantiate</code> fail naming the field.</p>\n",
    );
    for (name, path) in json {
        let raw = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let v: Value = serde_json::from_str(&raw).map_err(|e| format!("{}: {e}", path.display()))?;
        let (mut values, mut notes) = (Vec::new(), Vec::new());
        leaves(&v, "", &mut values, &mut notes);
        let _ = writeln!(h, "<h3><code>resources/{}</code></h3>", esc(name));
        for (p, t) in &notes {
            let at = if p.is_empty() { String::new() } else { format!("<code>{}</code>: ", esc(p)) };
            let _ = writeln!(h, "<p>{at}{}</p>", esc(t));
        }
        h += "<details><summary>every value</summary>\n<table>\n<tr><th>field</th><th>value</th></tr>\n";
        for (p, x) in &values {
            let _ = writeln!(h, "<tr><td><code>{}</code></td><td>{}</td></tr>", esc(p), esc(x));
        }
        h += "</table>\n</details>\n";
    }
    Ok(h)
}

/// A minimal fmpy session: validate, simulate a second, read three outputs; and the system.
fn fmpy_section(xml: &str, id: &str, in_system: bool) -> Result<String, String> {
    let vars = xmlscan::variables(xml, id)?;
    let outputs: Vec<String> =
        xmlscan::names_in_order(xml).into_iter().filter(|n| vars[n].causality == "output").take(3).collect();
    let code = format!(
        "import fmpy\n\nfmpy.dump(\"{id}.fmu\")  # the variables, as modelDescription.xml declares them\n\
         result = fmpy.simulate_fmu(\"{id}.fmu\", stop_time=1.0, output_interval=1e-3,\n\
         \x20                          output={outputs:?})\nprint(result[-1])\n"
    );
    let mut h = format!(
        "<h2>Using it with fmpy</h2>\n<p>Enumeration variables are set and read as Integers (their items' \
         values); parameters are set as start values (<code>start_values={{...}}</code>).</p>\n\
         <pre><code class=\"fmu-example\">{}</code></pre>\n",
        esc(&code)
    );
    if in_system {
        let ssp = "from fmpy.ssp.ssd import read_ssv\nfrom fmpy.ssp.simulation import simulate_ssp\n\n\
                   # simulate_ssp applies a parameter set only when given one: here a paper scenario's\n\
                   params = read_ssv(\"teleop.ssp\", resource=\"resources/general_gp1.ssv\")\n\
                   r = simulate_ssp(\"teleop.ssp\", stop_time=10.0, step_size=1e-3, parameter_set=params)\n\
                   print(r[\"err.pos\"].max(), r[\"err.rot\"].max())\n";
        let _ = write!(
            h,
            "<p>The closed loop of the four FMUs, <code>teleop.ssp</code>, with a paper scenario's parameter set \
             (one <code>resources/&lt;scenario&gt;.ssv</code> per scenario in the package):</p>\n\
             <pre><code class=\"ssp-example\">{}</code></pre>\n",
            esc(ssp)
        );
    }
    Ok(h)
}

/// The icon: 64 × 64, a rounded tile in the model's colour with a white two-link arm (the
/// controller's tile a loop instead), as PNG bytes.
pub fn icon(model_identifier: &str) -> Vec<u8> {
    const N: usize = 64;
    let color = match model_identifier {
        "teleop_controller" => [0x2a, 0x6f, 0xb0],
        "master_arm" => [0x2e, 0x8b, 0x57],
        "chula3" => [0xb0, 0x5a, 0x2a],
        "operator" => [0x7a, 0x4e, 0xa8],
        _ => [0x55, 0x55, 0x55],
    };
    let seg = |p: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let t = (((p.0 - a.0) * dx + (p.1 - a.1) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
        ((p.0 - a.0 - t * dx).powi(2) + (p.1 - a.1 - t * dy).powi(2)).sqrt()
    };
    let mut rgb = Vec::with_capacity(N * N * 3);
    for y in 0..N {
        for x in 0..N {
            let p = (x as f64 + 0.5, y as f64 + 0.5);
            // The tile: a square with corners rounded by 10 px.
            let (qx, qy) = ((p.0 - 32.0).abs() - 20.0, (p.1 - 32.0).abs() - 20.0);
            let corner = (qx.max(0.0).powi(2) + qy.max(0.0).powi(2)).sqrt() + qx.max(qy).min(0.0) - 10.0;
            let white = if model_identifier == "teleop_controller" {
                let r = ((p.0 - 32.0).powi(2) + (p.1 - 32.0).powi(2)).sqrt();
                (r - 15.0).abs() < 3.0
                    || seg(p, (44.0, 20.0), (50.0, 28.0)) < 2.5
                    || seg(p, (44.0, 20.0), (53.0, 18.0)) < 2.5
            } else {
                let (base, elbow, tip) = ((18.0, 48.0), (30.0, 24.0), (48.0, 30.0));
                seg(p, base, elbow) < 3.0 || seg(p, elbow, tip) < 2.5 || seg(p, (12.0, 50.0), (24.0, 50.0)) < 2.5
            };
            let px = if corner > 0.0 || white { [0xff, 0xff, 0xff] } else { color };
            rgb.extend_from_slice(&px);
        }
    }
    png(N as u32, N as u32, &rgb)
}

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xffff_ffffu32;
    for &b in bytes {
        c ^= u32::from(b);
        for _ in 0..8 {
            c = if c & 1 != 0 { 0xedb8_8320 ^ (c >> 1) } else { c >> 1 };
        }
    }
    !c
}

fn adler32(bytes: &[u8]) -> u32 {
    let (mut a, mut b) = (1u32, 0u32);
    for &x in bytes {
        a = (a + u32::from(x)) % 65521;
        b = (b + a) % 65521;
    }
    (b << 16) | a
}

/// A PNG of 8-bit RGB pixels (`rgb`, rows top to bottom), its image data one zlib stream of
/// stored (uncompressed) blocks.
pub fn png(width: u32, height: u32, rgb: &[u8]) -> Vec<u8> {
    let row = width as usize * 3;
    let mut raw = Vec::with_capacity((row + 1) * height as usize);
    for r in rgb.chunks(row) {
        raw.push(0); // filter: none
        raw.extend_from_slice(r);
    }
    let mut z = vec![0x78, 0x01];
    let blocks: Vec<&[u8]> = raw.chunks(65535).collect();
    for (k, b) in blocks.iter().enumerate() {
        z.push(u8::from(k + 1 == blocks.len()));
        let n = b.len() as u16;
        z.extend_from_slice(&n.to_le_bytes());
        z.extend_from_slice(&(!n).to_le_bytes());
        z.extend_from_slice(b);
    }
    z.extend_from_slice(&adler32(&raw).to_be_bytes());
    let mut out = b"\x89PNG\r\n\x1a\n".to_vec();
    let mut chunk = |kind: &[u8; 4], data: &[u8]| {
        out.extend_from_slice(&(data.len() as u32).to_be_bytes());
        let mut body = kind.to_vec();
        body.extend_from_slice(data);
        out.extend_from_slice(&body);
        out.extend_from_slice(&crc32(&body).to_be_bytes());
    };
    let mut ihdr = Vec::new();
    ihdr.extend_from_slice(&width.to_be_bytes());
    ihdr.extend_from_slice(&height.to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]); // 8 bits, RGB, deflate, adaptive filters, no interlace
    chunk(b"IHDR", &ihdr);
    chunk(b"IDAT", &z);
    chunk(b"IEND", &[]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_checksums_are_the_standard_ones() {
        assert_eq!(crc32(b"123456789"), 0xcbf4_3926);
        assert_eq!(adler32(b"Wikipedia"), 0x11e6_0398);
    }

    #[test]
    fn an_icon_is_a_png_of_64_by_64() {
        let p = icon("chula3");
        assert_eq!(&p[..8], b"\x89PNG\r\n\x1a\n");
        assert_eq!(&p[12..16], b"IHDR");
        assert_eq!(u32::from_be_bytes(p[16..20].try_into().unwrap()), 64);
        assert_ne!(icon("chula3"), icon("operator"));
    }
}
