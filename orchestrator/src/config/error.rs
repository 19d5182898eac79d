//! How a configuration is refused ([`ConfigError`]), and the one way a refused value is shown.

use std::path::PathBuf;

/// A configuration that was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A parameter has a value outside what is allowed.
    #[error("invalid {key} = {value}: {allowed}")]
    Invalid {
        /// The parameter's name, as on the command line.
        key: &'static str,
        /// The value given.
        value: String,
        /// What is allowed.
        allowed: String,
    },
    /// The configuration file could not be read.
    #[error("cannot read config file {}: {message}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        message: String,
    },
    /// The configuration file is not valid TOML or has an unknown key or a wrongly typed value.
    #[error("config file {}: {message}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, from the TOML parser.
        message: String,
    },
    /// The options of a file, `--set` and the flags could not be combined (not expected: the
    /// combination goes through a form that holds every value).
    #[error("cannot combine the options ({message}); please report this")]
    Overlay {
        /// What failed.
        message: String,
    },
    /// An option given by a program (ARSOn's Python package) has a value of the wrong type.
    #[error("invalid {key} = {value}: {message}")]
    Typed {
        /// The option, as the program names it.
        key: String,
        /// The value given.
        value: String,
        /// What is wrong.
        message: String,
    },
    /// A `--set KEY=VALUE` names no key, or gives it a value of the wrong type.
    #[error("invalid --set {assignment}: {message}")]
    Set {
        /// The assignment as given.
        assignment: String,
        /// What is wrong.
        message: String,
    },
}

pub(crate) fn invalid(
    key: &'static str,
    value: impl std::fmt::Display,
    allowed: impl Into<String>,
) -> ConfigError {
    ConfigError::Invalid {
        key,
        value: readable_number(value.to_string()),
        allowed: allowed.into(),
    }
}

/// A number as the user would write it: `1e308`, not 309 digits (Rust prints an `f64` in full).
/// Any other text is kept as it is. Every message that shows a number the user gave goes
/// through it.
pub fn readable_number(text: String) -> String {
    match text.parse::<f64>() {
        Ok(v) if text.len() > 16 && v.is_finite() => format!("{v:e}"),
        _ => text,
    }
}
