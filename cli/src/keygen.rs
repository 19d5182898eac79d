//! `arson keygen`: a new experiment secret, for agents started by hand on other hosts.

use std::path::PathBuf;
use std::process::ExitCode;

use arson_transport::secret::{Secret, SecretError};

use crate::refuse::refuse;

/// Arguments of `arson keygen`.
#[derive(Debug, clap::Args)]
pub struct KeygenArgs {
    /// The file to create (never overwritten), readable by its owner only: give it to
    /// `arson run --key-file` and to every `arson-agent --key-file`.
    #[arg(long, value_name = "FILE")]
    pub out: PathBuf,
}

/// Writes a new secret to `args.out`.
pub fn keygen_command(args: &KeygenArgs) -> anyhow::Result<ExitCode> {
    let secret = Secret::generate()?;
    match secret.write_new(&args.out) {
        Ok(()) => {}
        Err(e @ SecretError::Exists(_)) => return Ok(refuse(&e)),
        Err(e) => return Err(e.into()),
    }
    eprintln!(
        "wrote a new experiment secret to {path} (mode 0600): anyone holding it can join the \
         experiment. Give it to `arson run --transport zenoh --key-file {path}` and copy it to \
         each agent's host for `arson-agent --key-file FILE`.",
        path = args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
