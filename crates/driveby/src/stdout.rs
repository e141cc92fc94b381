//! Standard output and error that never panic: `println!` and `eprintln!` panic when the
//! reader has gone (`| head`), so every command prints through [`outln!`], which returns the
//! failure as a [`StdoutError`] (`main` ends a command whose reader closed the pipe quietly
//! with status 141), and through [`errln!`], which drops what a closed standard error cannot
//! take: there is nowhere left to say it.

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

/// `eprintln!` that ignores a closed or failing standard error instead of panicking.
macro_rules! errln {
    ($($arg:tt)*) => {
        $crate::stdout::err_line(format_args!($($arg)*))
    };
}

/// Writes one line to standard error, ignoring failure.
pub fn err_line(args: fmt::Arguments<'_>) {
    let mut err = std::io::stderr().lock();
    let _ = err.write_fmt(args).and_then(|()| err.write_all(b"\n"));
}

/// Writes one line to standard output.
pub fn line(args: fmt::Arguments<'_>) -> Result<(), StdoutError> {
    let mut out = std::io::stdout().lock();
    out.write_fmt(args)
        .and_then(|()| out.write_all(b"\n"))
        .map_err(StdoutError)
}
