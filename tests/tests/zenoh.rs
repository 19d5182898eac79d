//! The multi-process engine over Zenoh (issue 16) with real `arson-agent` processes on loopback:
//! the same runs and traces as the in-process engine, for every policy, M in {1, 4, 8}, under
//! the channel options and through scheduled kills and restarts.
//!
//! Every test uses its own experiment name and its own port (the orchestrator picks a free
//! one), every wait has a bound, and no test asserts a run time.

use std::path::Path;

use arson_protocol::orchestrator_to_agent::PolicyKind;
use serde_json::Value;

/// `arson run ARGS --transport TRANSPORT` traced into `DIR/TAG-TRANSPORT.jsonl`.
fn traced(args: &[&str], transport: &str, tag: &str, dir: &Path) -> (Value, Vec<Value>) {
    arson_tests::trace::traced(
        args,
        transport,
        &dir.join(format!("{tag}-{transport}.jsonl")),
    )
}

/// Runs `args` in-process and over Zenoh and checks that the runs and the traces agree.
fn same(args: &[&str], tag: &str, dir: &Path) -> Value {
    let (inproc, inproc_events) = traced(args, "inproc", tag, dir);
    let (zenoh, zenoh_events) = traced(args, "zenoh", tag, dir);
    assert!(!inproc_events.is_empty(), "{tag}: no trace");
    assert_eq!(zenoh["runs"], inproc["runs"], "{tag}: runs differ");
    assert_eq!(zenoh_events, inproc_events, "{tag}: traces differ");
    zenoh
}

#[test]
fn zenoh_equals_inproc_for_every_policy_at_m_1_4_8() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    for policy in PolicyKind::ALL {
        for agents in ["1", "4", "8"] {
            let planned = matches!(policy, PolicyKind::Planned | PolicyKind::PlannedFee);
            let mut args = vec!["--policy", policy.name(), "--agents", agents, "--seed", "3"];
            args.extend(["--runs", if planned { "1" } else { "2" }]);
            if planned {
                args.extend(["--pso-iterations", "10"]);
            }
            same(&args, &format!("{}-{agents}", policy.name()), dir.path());
        }
    }
}

#[test]
fn zenoh_equals_inproc_under_the_channel_options() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    for policy in ["greedy-fee", "odds-time-pair"] {
        let args = [
            "--policy",
            policy,
            "--agents",
            "4",
            "--runs",
            "3",
            "--drop",
            "0.2",
            "--range-m",
            "400",
            "--latency-s",
            "7.5",
            "--bandwidth",
            "0.3",
        ];
        let zenoh = same(&args, &format!("channel-{policy}"), dir.path());
        let dropped: u64 = zenoh["runs"]
            .as_array()
            .map(|runs| {
                runs.iter()
                    .filter_map(|r| r["messages"]["dropped"].as_u64())
                    .sum()
            })
            .unwrap_or(0);
        assert!(dropped > 0, "{policy}: the channel dropped nothing");
    }
}

#[test]
fn zenoh_equals_inproc_through_scheduled_kills_and_restarts() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    for policy in ["greedy-fee", "planned-fee", "odds-time-pair"] {
        let mut args = arson_tests::ipc::kills_and_restarts(policy);
        args.extend(["--pso-iterations", "10"]);
        let zenoh = same(&args, &format!("kills-{policy}"), dir.path());
        let run0 = &zenoh["runs"][0];
        assert_eq!(run0["lost"][0]["uav"], 1, "{policy}");
        assert_eq!(run0["restarted"][0]["uav"], 1, "{policy}");
    }
}
