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

/// Why a command did not run to its end, for a program that embeds the command line (ARSOn's
/// Python package) and wants the refusal's words, not its exit code.
#[derive(Debug)]
pub enum Stop {
    /// Input refused (the command line prints `error: ...` and exits with
    /// [`EXIT_BAD_INPUT`]): what is wrong and what is allowed.
    Refused(String),
    /// A failure while running or writing.
    Failed(anyhow::Error),
}

impl Stop {
    /// The refusal of `err`.
    pub fn refused(err: impl std::fmt::Display) -> Self {
        Self::Refused(err.to_string())
    }
}

impl From<anyhow::Error> for Stop {
    fn from(e: anyhow::Error) -> Self {
        Self::Failed(e)
    }
}

impl From<std::io::Error> for Stop {
    fn from(e: std::io::Error) -> Self {
        Self::Failed(e.into())
    }
}

impl From<serde_json::Error> for Stop {
    fn from(e: serde_json::Error) -> Self {
        Self::Failed(e.into())
    }
}

/// The command line's exit of a command's end: a refusal printed (exit 2), a failure returned.
pub fn exit_of(end: Result<ExitCode, Stop>) -> anyhow::Result<ExitCode> {
    match end {
        Ok(code) => Ok(code),
        Err(Stop::Refused(message)) => Ok(refuse(&message)),
        Err(Stop::Failed(e)) => Err(e),
    }
}
