//! `arson-agent`: one UAV as its own process. Started by `arson run --transport ipc` or
//! `zenoh`.

fn main() -> std::process::ExitCode {
    arson_agents::process::entry::main_with(&[])
}
