//! `arson-agent`: one UAV as its own process. Started by `arson run --transport ipc` or
//! `zenoh` (or by hand, `--transport zenoh --wait-for-agents`). The agent is
//! `arson_agents::process`; this program gives it ARSOn's policies and its version with the
//! commit it was built from.

fn main() -> std::process::ExitCode {
    arson_agents::process::entry::main_with_version(&[], arson_cli::build_info::LONG_VERSION)
}
