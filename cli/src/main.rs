//! `arson`: the orchestrator command line.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
                tracing_subscriber::EnvFilter::new("warn,usvg=error,tiny_skia=error")
            }),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = arson_cli::Cli::parse();
    match arson_cli::run_cli(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
