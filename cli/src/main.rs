//! `arson`: the orchestrator command line.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = arson_cli::Cli::parse();
    cli.ui.init_logging();
    match arson_cli::run_cli(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
