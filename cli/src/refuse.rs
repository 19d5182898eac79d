//! How the command line refuses input: the message on standard error and exit code 2.

use std::process::ExitCode;

/// Exit code for input that was refused.
pub const EXIT_BAD_INPUT: u8 = 2;

/// Exit code after Ctrl-C.
pub const EXIT_INTERRUPTED: u8 = 130;

/// Prints `error: {err}` to standard error and gives [`EXIT_BAD_INPUT`].
pub fn refuse(err: &dyn std::fmt::Display) -> ExitCode {
    eprintln!("error: {err}");
    ExitCode::from(EXIT_BAD_INPUT)
}
