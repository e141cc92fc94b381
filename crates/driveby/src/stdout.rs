//! Standard output that never panics: `println!` panics when the reader has gone (`| head`),
//! so every command prints through [`outln!`], which returns the failure as a
//! [`StdoutError`]; `main` ends a command whose reader closed the pipe quietly with status 141.

use std::fmt;
use std::io::Write;

pub use crate::exit_code::StdoutError;

/// `println!` that returns `Result<(), StdoutError>` instead of panicking.
macro_rules! outln {
    () => {
        $crate::stdout::line(format_args!(""))
    };
    ($($arg:tt)*) => {
        $crate::stdout::line(format_args!($($arg)*))
    };
}

/// Writes one line to standard output.
pub fn line(args: fmt::Arguments<'_>) -> Result<(), StdoutError> {
    let mut out = std::io::stdout().lock();
    out.write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .map_err(StdoutError)
}
