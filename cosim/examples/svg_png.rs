//! Renders SVG files to PNG with resvg and the system's fonts (sans-serif as DejaVu Sans, the
//! font the plotter's text boxes are sized for):
//!
//! ```sh
//! cargo run --release -p cosim --example svg_png -- out/general_gp0_5_positions.svg out/pos.png
//! ```

use std::process::ExitCode;

#[path = "../tests/render/mod.rs"]
mod render;

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [svg, png] = args.as_slice() else {
        eprintln!("usage: svg_png IN.svg OUT.png");
        return ExitCode::from(2);
    };
    let text = match std::fs::read_to_string(svg) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("svg_png: {svg}: {e}");
            return ExitCode::FAILURE;
        }
    };
    match render::png(&text).and_then(|bytes| std::fs::write(png, bytes).map_err(|e| e.to_string())) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("svg_png: {e}");
            ExitCode::FAILURE
        }
    }
}
