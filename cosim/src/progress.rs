//! A progress line per run on stderr: `name  [#####.....]  45 %`, rewritten in place, and a
//! final line with the wall time. When stderr is not a terminal (a CI log, a pipe), only the
//! final line is written: a hundred carriage-return redraws per run would fill the log.

use std::io::{IsTerminal as _, Write as _};
use std::time::Instant;

/// The progress display of one run.
pub struct Progress {
    label: String,
    started: Instant,
    last: i64,
    live: bool,
}

const WIDTH: usize = 30;

impl Progress {
    /// Starts the line for `label`.
    pub fn new(label: &str) -> Progress {
        let live = std::io::stderr().is_terminal();
        let p = Progress { label: label.to_owned(), started: Instant::now(), last: -1, live };
        p.draw(0.0);
        p
    }

    fn draw(&self, fraction: f64) {
        if !self.live {
            return;
        }
        let filled = ((fraction * WIDTH as f64).round() as usize).min(WIDTH);
        let bar: String = "#".repeat(filled) + &".".repeat(WIDTH - filled);
        let _ = write!(std::io::stderr(), "\r{:<24} [{bar}] {:>3.0} %", self.label, 100.0 * fraction);
    }

    /// Shows `fraction` done (redraws only when the whole percent changes).
    pub fn update(&mut self, fraction: f64) {
        let pct = (100.0 * fraction).floor() as i64;
        if pct != self.last {
            self.last = pct;
            self.draw(fraction);
        }
    }

    /// Ends the line with the wall time and a note.
    pub fn finish(self, note: &str) {
        let elapsed = self.started.elapsed().as_secs_f64();
        if self.live {
            self.draw(1.0);
            let _ = writeln!(std::io::stderr(), "  {elapsed:.2} s  {note}");
        } else {
            let _ = writeln!(std::io::stderr(), "{:<24} done  {elapsed:.2} s  {note}", self.label);
        }
    }
}
