//! The per-policy equality tests: a policy's runs are the same in every engine. Made from a list
//! of policies (the registry's, or a program's own), so every registered policy gets them
//! without a test written by hand, and a crate that registers its own policies runs the same
//! checks against its own programs.

use std::path::Path;

use arson_agents::grid::Grid;
use arson_agents::policy::Policy;

use crate::trace::events;

pub use crate::programs::Programs;

/// The run options that keep a policy's equality test short: a costly one gets fewer runs and a
/// shorter swarm search (the paths it takes are the same).
fn short(policy: Policy, runs: u32) -> Vec<String> {
    let mut args = vec!["--policy".to_string(), policy.name().to_string()];
    if policy.spec().costly {
        args.extend(["--runs", "1", "--pso-iterations", "10"].map(String::from));
    } else {
        args.extend(["--runs".to_string(), runs.to_string()]);
    }
    args
}

/// Whether the policy allows `agents` UAVs on the default 10 x 10 grid.
fn allows(policy: Policy, agents: u32) -> bool {
    let grid = Grid {
        a: 10,
        b: 10,
        cell_m: 100.0,
    };
    policy.check(agents, &grid).is_ok()
}

/// `policy` over iceoryx2 (one process per UAV) equals it in-process, run for run, at every M of
/// {1, 2, 4, 8, 16} the policy allows, over 6 runs of seed 11.
///
/// The 6 runs are one experiment (runs 0 to 5), not two of 3 runs with seeds 11 and 12 (issue
/// 30): a run's seed is drawn from (seed, run index), so they are as many independent runs
/// through the same code, and one fleet of agent processes is started per M instead of two.
pub fn ipc_equals_inproc(programs: &Programs, policy: Policy) {
    for agents in [1, 2, 4, 8, 16].into_iter().filter(|&m| allows(policy, m)) {
        let m = agents.to_string();
        let mut args = short(policy, 6);
        args.extend(["--agents", &m, "--seed", "11"].map(String::from));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let ipc = programs.run(&args, "ipc", None);
        let inproc = programs.run(&args, "inproc", None);
        let expected = if policy.spec().costly { 1 } else { 6 };
        assert_eq!(ipc["runs"].as_array().map(Vec::len), Some(expected));
        assert_eq!(
            ipc["runs"], inproc["runs"],
            "{policy} M={agents}: ipc and inproc differ"
        );
    }
}

/// `policy` over Zenoh equals it in-process, runs and traces event by event, at M = 1 (no
/// peers) and M = 8 (every packet to seven others), over 2 runs of seed 3. M = 4 is left to
/// [`ipc_equals_inproc`]: over Zenoh it takes the very paths M = 8 takes (issue 30).
pub fn zenoh_equals_inproc(programs: &Programs, policy: Policy, dir: &Path) {
    for agents in [1, 8].into_iter().filter(|&m| allows(policy, m)) {
        let m = agents.to_string();
        let mut args = short(policy, 2);
        args.extend(["--agents", &m, "--seed", "3"].map(String::from));
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        let tag = format!("{policy}-{agents}");
        let [zenoh_trace, inproc_trace] =
            ["zenoh", "inproc"].map(|t| dir.join(format!("{tag}-{t}.jsonl")));
        let zenoh = programs.run(&args, "zenoh", Some(&zenoh_trace));
        let inproc = programs.run(&args, "inproc", Some(&inproc_trace));
        let (zenoh_events, inproc_events) = (events(&zenoh_trace), events(&inproc_trace));
        assert!(!inproc_events.is_empty(), "{tag}: no trace");
        assert_eq!(zenoh["runs"], inproc["runs"], "{tag}: runs differ");
        assert_eq!(zenoh_events, inproc_events, "{tag}: traces differ");
    }
}

/// A policy that is another one when alone ([`arson_agents::policy::PolicySpec::alone_as`])
/// gives that one's runs at M = 1, run for run (20 runs, in-process).
pub fn alone_equals_its_twin(programs: &Programs, policy: Policy) {
    let Some(twin) = policy.spec().alone_as else {
        return;
    };
    let common = ["--agents", "1", "--runs", "20", "--seed", "5"];
    let mine = programs.run(
        &[&["--policy", policy.name()], &common[..]].concat(),
        "inproc",
        None,
    );
    let theirs = programs.run(&[&["--policy", twin], &common[..]].concat(), "inproc", None);
    assert_eq!(mine["runs"], theirs["runs"], "{policy} alone is not {twin}");
}

/// The three checks above for each of `policies`, as tests named `ENGINE::POLICY`
/// (`ipc_equals_inproc::greedy`, `zenoh_equals_inproc::greedy`,
/// `alone_equals_its_twin::greedy-split`) for a `harness = false` test target (a panic fails its
/// trial only).
pub fn trials(
    programs: &Programs,
    policies: impl IntoIterator<Item = Policy>,
) -> Vec<libtest_mimic::Trial> {
    let mut trials = Vec::new();
    for policy in policies {
        let p = programs.clone();
        trials.push(libtest_mimic::Trial::test(
            format!("ipc_equals_inproc::{policy}"),
            move || {
                ipc_equals_inproc(&p, policy);
                Ok(())
            },
        ));
        let p = programs.clone();
        trials.push(libtest_mimic::Trial::test(
            format!("zenoh_equals_inproc::{policy}"),
            move || {
                let dir = tempfile::tempdir().map_err(|e| format!("a temporary folder: {e}"))?;
                zenoh_equals_inproc(&p, policy, dir.path());
                Ok(())
            },
        ));
        if policy.spec().alone_as.is_some() {
            let p = programs.clone();
            trials.push(libtest_mimic::Trial::test(
                format!("alone_equals_its_twin::{policy}"),
                move || {
                    alone_equals_its_twin(&p, policy);
                    Ok(())
                },
            ));
        }
    }
    trials
}
