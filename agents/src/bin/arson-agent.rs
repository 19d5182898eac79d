//! `arson-agent`: one UAV as its own process. Started by `arson run --transport ipc`.

use std::process::ExitCode;

use clap::Parser;

/// One ARSOn UAV: owns its belief and policy, talks to the orchestrator over iceoryx2.
#[derive(Debug, Parser)]
#[command(name = "arson-agent", version, about, args_override_self = true)]
struct Cli {
    #[command(flatten)]
    args: arson_agents::process::AgentArgs,
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| {
                tracing_subscriber::EnvFilter::new(
                    "warn,zenoh=error,zenoh_transport=error,zenoh_link_tcp=error",
                )
            }),
        )
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    arson_agents::process::main(&cli.args)
}
