//! `arson`: the orchestrator command line.

fn main() -> std::process::ExitCode {
    arson_cli::main_with(&[])
}
