//! `arson-example-agent`: ARSOn's agent process with the policies of this crate, started by
//! `arson-example run --transport ipc` (or `zenoh`) from beside it.

fn main() -> std::process::ExitCode {
    arson_agents::process::entry::main_with(arson_example_policy::POLICIES)
}
