//! `arson`: the orchestrator command line.

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    use tracing_subscriber::prelude::*;
    // Zenoh's TLS listener logs each refused connection with a misleading hint: the count and
    // reasons are reported with the experiment instead (`refusal_layer`).
    let filter = tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
        tracing_subscriber::EnvFilter::new(
            "warn,usvg=error,tiny_skia=error,zenoh_link_commons::quic=error",
        )
    });
    tracing_subscriber::registry()
        .with(
            tracing_subscriber::fmt::layer()
                .with_writer(std::io::stderr)
                .with_filter(filter),
        )
        .with(arson_protocol::zenoh_link::refusal_layer())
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
