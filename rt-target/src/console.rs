//! Printing that never panics: `println!` and `eprintln!` panic when stdout or stderr is closed
//! (`teleop-rt --help | head -1`, a terminal gone away). The rig must keep running and stop
//! safely whatever happens to its output, so a line that cannot be written is lost, silently.

/// As `println!`, losing the line when stdout is closed.
#[macro_export]
macro_rules! outln {
    ($($arg:tt)*) => {{
        use ::std::io::Write as _;
        let _ = ::std::writeln!(::std::io::stdout().lock(), $($arg)*);
    }};
}

/// As `eprintln!`, losing the line when stderr is closed.
#[macro_export]
macro_rules! errln {
    ($($arg:tt)*) => {{
        use ::std::io::Write as _;
        let _ = ::std::writeln!(::std::io::stderr().lock(), $($arg)*);
    }};
}
