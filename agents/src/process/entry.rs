//! The body of an agent program: `arson-agent`'s `main`, and the `main` of an agent program of a
//! crate that registers policies of its own ([`main_with`]).

use std::io::IsTerminal as _;
use std::process::ExitCode;

use clap::{CommandFactory, FromArgMatches, Parser};

use super::AgentArgs;
use crate::policy::{PolicySpec, registry};

/// One ARSOn UAV: owns its belief and policy, talks to the orchestrator over iceoryx2 or Zenoh.
/// Started by `arson run`, or by hand for `--transport zenoh --agent-launch hand`.
#[derive(Debug, Parser)]
#[command(name = "arson-agent", version, about, args_override_self = true)]
struct AgentCli {
    #[command(flatten)]
    args: AgentArgs,
}

/// An agent program with ARSOn's policies and `policies` besides: installs them in the
/// registry, sets up the log, parses the command line and serves (see [`super::main`] for the
/// exit codes). `arson-agent` is `main_with(&[])`; an agent program that runs more policies
/// must be given the same ones as the `arson` program that starts it.
pub fn main_with(policies: &[&'static PolicySpec]) -> ExitCode {
    ExitCode::from(main_from(policies, std::env::args_os().collect(), None))
}

/// [`main_with`], `--version` printing `version` (the binary's own: `arson-agent`'s names its
/// commit, as `arson --version` does).
pub fn main_with_version(policies: &[&'static PolicySpec], version: &'static str) -> ExitCode {
    ExitCode::from(main_from(
        policies,
        std::env::args_os().collect(),
        Some(version),
    ))
}

/// [`main_with`] for an agent hosted by another runtime (ARSOn's Python package: `python -m
/// arson.agent`): `argv` is the command line (the program's name first), `version` what
/// `--version` prints (`None`: the crate's version), and the exit code is returned as a number
/// for the host to exit with.
pub fn main_from(
    policies: &[&'static PolicySpec],
    argv: Vec<std::ffi::OsString>,
    version: Option<&'static str>,
) -> u8 {
    let program = argv
        .first()
        .map(std::path::PathBuf::from)
        .and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_else(|| "arson-agent".to_string());
    if let Err(e) = registry::install(policies) {
        eprintln!("{program}: error: {e}");
        return 2;
    }
    // A host that serves more than once keeps the first logger.
    let _ = tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
                tracing_subscriber::EnvFilter::new(
                    "warn,zenoh=error,zenoh_transport=error,zenoh_link_tcp=error",
                )
            }),
        )
        .with_writer(std::io::stderr)
        .with_ansi(std::io::stderr().is_terminal())
        .try_init();
    let mut command = AgentCli::command().bin_name(&program);
    if let Some(version) = version {
        command = command.version(version);
    }
    let matches = match command.try_get_matches_from(argv) {
        Ok(m) => m,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() { 2 } else { 0 };
        }
    };
    match AgentCli::from_arg_matches(&matches) {
        Ok(cli) => super::exit_code(&cli.args),
        Err(e) => {
            let _ = e.print();
            2
        }
    }
}

/// The running program's file name without its extension, or `default`.
pub fn program_name(default: &str) -> String {
    std::env::args_os()
        .next()
        .map(std::path::PathBuf::from)
        .and_then(|p| p.file_stem().map(|s| s.to_string_lossy().into_owned()))
        .unwrap_or_else(|| default.to_string())
}
