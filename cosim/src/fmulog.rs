//! The FMUs' log messages. The `fmi` crate hands each message of an FMU's logger callback to
//! the `log` facade with the instance name as target. They are kept per thread (the callback
//! runs on the thread that made the FMI call), so that an error can quote what the FMU said,
//! and so that parallel sweeps do not mix their messages. Nothing is logged on a healthy step.

use std::cell::RefCell;

/// How many messages are kept per thread (the newest win).
const KEEP: usize = 64;

thread_local! {
    static MESSAGES: RefCell<Vec<(String, String)>> = const { RefCell::new(Vec::new()) };
}

struct Capture;

impl log::Log for Capture {
    fn enabled(&self, _: &log::Metadata<'_>) -> bool {
        true
    }

    fn log(&self, record: &log::Record<'_>) {
        if record.module_path() != Some("logger") {
            return; // only the FMUs' logger callback, not the fmi crate's own tracing
        }
        let entry = (record.target().to_owned(), format!("[{}] {}", record.level(), record.args()));
        MESSAGES.with(|m| {
            let mut m = m.borrow_mut();
            if m.len() == KEEP {
                m.remove(0);
            }
            m.push(entry);
        });
    }

    fn flush(&self) {}
}

static CAPTURE: Capture = Capture;

/// Installs the capture as the process's logger (once; later calls and other loggers already
/// installed are left alone).
pub fn install() {
    if log::set_logger(&CAPTURE).is_ok() {
        log::set_max_level(log::LevelFilter::Trace);
    }
}

/// Removes and returns this thread's messages of `instance`.
pub fn take(instance: &str) -> Vec<String> {
    MESSAGES.with(|m| {
        let mut m = m.borrow_mut();
        let (mine, rest): (Vec<_>, Vec<_>) = m.drain(..).partition(|(who, _)| who == instance);
        *m = rest;
        mine.into_iter().map(|(_, text)| text).collect()
    })
}

/// Forgets this thread's messages (before a run).
pub fn clear() {
    MESSAGES.with(|m| m.borrow_mut().clear());
}
