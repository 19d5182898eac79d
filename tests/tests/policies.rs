//! Every registered policy is the same in every engine: over iceoryx2 and over Zenoh it gives
//! the in-process engine's runs (and, over Zenoh, its trace event by event), and a policy that
//! is another one when alone gives that one's runs. One test per policy and check, made from
//! the registry (`arson_tests::equality`), so a new policy gets them by being registered.

fn main() -> std::process::ExitCode {
    let args = libtest_mimic::Arguments::from_args();
    let programs = arson_tests::equality::Programs::checkout();
    let trials =
        arson_tests::equality::trials(&programs, arson_agents::policy::registry::policies());
    libtest_mimic::run(&args, trials).exit_code()
}
