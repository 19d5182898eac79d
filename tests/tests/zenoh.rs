//! The multi-process engine over Zenoh (issue 16) with real `arson-agent` processes on loopback:
//! the same runs and traces as the in-process engine, for every policy, M in {1, 4, 8}, under
//! the channel options and through scheduled kills and restarts.
//!
//! Every test uses its own experiment name and its own port (the orchestrator picks a free
//! one), every wait has a bound, and no test asserts a run time.

use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

use arson_protocol::orchestrator_to_agent::PolicyKind;
use arson_protocol::zenoh_link::Endpoint;
use arson_tests::ipc::Guard;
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

/// `arson run ARGS --json` in the background with its output piped.
fn orchestrator(args: &[&str]) -> Guard {
    let mut cmd = arson_tests::ipc::arson_command();
    cmd.arg("run")
        .args(args)
        .arg("--json")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    Guard::spawn(cmd)
}

#[test]
fn launched_agents_restarted_without_their_journals_give_the_runs_of_inproc() {
    // Every launch gets a journal folder of its own, as on another host: a restarted agent
    // finds no journal, neither its own nor the lost UAVs', and rebuilds the run from what the
    // live agents hold.
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let template = format!(
        "exec {} {{args}} --journal-dir {}/launch-$$",
        arson_tests::agent_bin().display(),
        dir.path().display()
    );
    for policy in ["greedy-fee", "odds-time-pair"] {
        let args = arson_tests::ipc::kills_and_restarts(policy);
        let (inproc, _) = traced(&args, "inproc", policy, dir.path());
        let mut launched = args.clone();
        launched.extend(["--agent-launch", &template]);
        let (zenoh, _) = traced(&launched, "zenoh", policy, dir.path());
        assert_eq!(zenoh["runs"], inproc["runs"], "{policy}: runs differ");
        assert_eq!(zenoh["runs"][0]["restarted"][0]["uav"], 1, "{policy}");
    }
    // Each of the 4 first agents and every restart had its own folder.
    let launches = std::fs::read_dir(dir.path())
        .map(|d| {
            d.flatten()
                .filter(|e| e.file_name().to_string_lossy().starts_with("launch-"))
                .count()
        })
        .unwrap_or(0);
    assert!(launches > 2 * 4, "{launches} launch folders");
}

/// `arson-agent --connect AT --experiment NAME --uav UAV`, as a user starts it by hand.
fn hand_started(at: &str, name: &str, uav: u32) -> Guard {
    let mut cmd = std::process::Command::new(arson_tests::agent_bin());
    cmd.args([
        "--connect",
        at,
        "--experiment",
        name,
        "--uav",
        &uav.to_string(),
    ])
    .stdin(Stdio::null())
    .stdout(Stdio::null());
    Guard::spawn(cmd)
}

/// The flags of an orchestrator that waits at most `wait` for hand-started agents.
fn waiting<'a>(at: &'a str, name: &'a str, wait: &'a str) -> [&'a str; 8] {
    [
        "--transport",
        "zenoh",
        "--listen",
        at,
        "--experiment",
        name,
        "--wait-for-agents",
        wait,
    ]
}

#[test]
fn hand_started_agents_are_waited_for_and_give_the_runs_of_inproc() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let args = [
        "--policy",
        "greedy-fee",
        "--agents",
        "3",
        "--runs",
        "3",
        "--seed",
        "4",
    ];
    let (inproc, _) = traced(&args, "inproc", "hand", dir.path());
    let at = Endpoint::free_loopback()
        .unwrap_or_else(|e| panic!("{e}"))
        .0;
    let name = arson_tests::ipc::unique_name("hand");
    // Two agents before the orchestrator listens (they try again), one after.
    let mut agents = vec![hand_started(&at, &name, 0), hand_started(&at, &name, 2)];
    let mut all = args.to_vec();
    all.extend(waiting(&at, &name, "60s"));
    let orch = orchestrator(&all);
    agents.push(hand_started(&at, &name, 1));
    let zenoh = orch.finished_json(Duration::from_secs(240), "hand-started");
    assert_eq!(zenoh["runs"], inproc["runs"]);
    // Told to shut down at the end, every one exits by itself.
    for agent in &mut agents {
        let status = agent.wait_for(Duration::from_secs(10));
        assert!(status.is_some_and(|s| s.success()), "{status:?}");
    }
}

#[test]
fn a_hand_started_agent_that_never_comes_is_named_within_the_bound() {
    let at = Endpoint::free_loopback()
        .unwrap_or_else(|e| panic!("{e}"))
        .0;
    let name = arson_tests::ipc::unique_name("missing");
    let mut only = hand_started(&at, &name, 1);
    let mut all = vec!["run", "--agents", "3"];
    all.extend(waiting(&at, &name, "3s"));
    let orch = arson_tests::ipc::arson_output(&all);
    let stderr = String::from_utf8_lossy(&orch.stderr);
    assert!(!orch.status.success(), "{stderr}");
    assert!(
        stderr.contains("UAVs 0, 2 did not answer within 3s while waiting for the hand-started"),
        "{stderr}"
    );
    // The one that came sees the orchestrator go and exits by itself.
    assert!(only.wait_for(Duration::from_secs(20)).is_some());
}

#[test]
fn launch_options_are_refused_where_they_cannot_work() {
    let zenoh = ["--transport", "zenoh"];
    let listen = ["--listen", "tcp/127.0.0.1:7447"];
    let cases: [(Vec<&str>, &str); 5] = [
        (vec!["--agent-launch", "ssh h {args}"], "agent-launch = "),
        (
            [&zenoh[..], &["--agent-launch", "ssh h arson-agent"]].concat(),
            "{args}",
        ),
        ([&zenoh[..], &["--wait-for-agents"]].concat(), "--listen"),
        (
            [&zenoh[..], &listen, &["--wait-for-agents"]].concat(),
            "--experiment",
        ),
        (
            [
                &zenoh[..],
                &listen,
                &["--experiment", "x", "--wait-for-agents=-3s"],
            ]
            .concat(),
            "a positive duration",
        ),
    ];
    for (args, said) in cases {
        let mut all = vec!["run"];
        all.extend_from_slice(&args);
        let out = arson_tests::ipc::arson_output(&all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(said), "{args:?}: {stderr}");
    }
}
