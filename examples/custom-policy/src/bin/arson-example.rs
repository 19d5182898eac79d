//! `arson-example`: ARSOn's command line with the policies of this crate.

fn main() -> std::process::ExitCode {
    arson_cli::main_with(arson_example_policy::POLICIES)
}
