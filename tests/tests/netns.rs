//! The swarm across hosts (issue 16), on one machine: the orchestrator in one network
//! namespace, every agent in a namespace of its own, real TCP over `veth` pairs and a bridge
//! between them (`arson_tests::netns`). Needs root and iproute2 (`.ci/run` installs it); every
//! namespace is made by the test under a unique prefix and removed when it ends, also when it
//! fails.

use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use arson_tests::ipc::{Guard, arson_command, eventually, unique_name};
use arson_tests::netns::{Hosts, ORCHESTRATOR_ADDR};

/// `arson run ARGS --transport zenoh` in the orchestrator's namespace, its agents launched one
/// per agent namespace, traced to `trace`; started, not waited for.
fn across(hosts: &Hosts, args: &[&str], trace: &Path) -> Guard {
    let listen = format!("tcp/{ORCHESTRATOR_ADDR}:7447");
    let mut cmd = arson_command();
    cmd.arg("run")
        .args(args)
        .args(["--transport", "zenoh", "--listen", &listen, "--json"])
        .args(["--ipc-name", &unique_name("ns")])
        .arg("--agent-launch")
        .arg(hosts.launch_template(&arson_tests::agent_bin()))
        .arg("--trace")
        .arg(trace);
    let mut wrapped = hosts.in_orchestrator(&cmd);
    wrapped.stdout(Stdio::piped()).stderr(Stdio::piped());
    Guard::spawn(wrapped)
}

fn hosts(tag: &str, agents: u32) -> Hosts {
    Hosts::new(tag, agents).unwrap_or_else(|e| {
        panic!("cannot make network namespaces (root and iproute2 are needed): {e}")
    })
}

#[test]
fn agents_in_four_namespaces_give_the_runs_and_traces_of_inproc() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let hosts = hosts("same", 4);
    let plain = ["--agents", "4", "--runs", "3", "--seed", "2"];
    let mut cases: Vec<(String, Vec<&str>)> = Vec::new();
    for policy in ["greedy-fee", "odds-time-pair"] {
        let mut args = plain.to_vec();
        args.extend(["--policy", policy]);
        cases.push((format!("plain-{policy}"), args));
    }
    let mut channel = plain.to_vec();
    channel.extend([
        "--policy",
        "greedy-fee",
        "--drop",
        "0.2",
        "--latency-s",
        "7.5",
    ]);
    cases.push(("channel".into(), channel));
    cases.push((
        "kills".into(),
        arson_tests::ipc::kills_and_restarts("greedy-fee"),
    ));
    for (tag, args) in cases {
        let trace = dir.path().join(format!("{tag}-ns.jsonl"));
        let run = across(&hosts, &args, &trace);
        let zenoh = run.finished_json(Duration::from_secs(120), &tag);
        let (inproc, inproc_events) = arson_tests::trace::traced(
            &args,
            "inproc",
            &dir.path().join(format!("{tag}-inproc.jsonl")),
        );
        assert_eq!(zenoh["runs"], inproc["runs"], "{tag}: runs differ");
        assert_eq!(
            arson_tests::trace::events(&trace),
            inproc_events,
            "{tag}: traces differ"
        );
    }
}

#[test]
fn a_cut_link_loses_its_uav_within_the_lease_and_the_search_goes_on() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let hosts = hosts("cut", 3);
    let trace = dir.path().join("cut.jsonl");
    // One long run (a weak sensor on a large grid), so that the cut falls inside it: the cut
    // comes after 64 KiB of trace, a few hundred decisions, and the run is censored at 4 h,
    // some 8 000 decisions (it went on to 1 000 h, 77 s of the suite's time after the cut:
    // issue 30).
    let args = [
        "--agents",
        "3",
        "--runs",
        "1",
        "--seed",
        "1",
        "--grid",
        "30x30",
        "--ptp",
        "0.7",
        "--pfp",
        "0.3",
        "--max-time-h",
        "4",
        "--ipc-timeout-s",
        "60",
    ];
    let run = across(&hosts, &args, &trace);
    // Under way: decisions in the trace.
    let started = eventually(Duration::from_secs(60), || {
        std::fs::metadata(&trace).is_ok_and(|m| m.len() > 64 * 1024)
    });
    assert!(started, "the run did not start");
    let cut_at = Instant::now();
    hosts.cut(1).unwrap_or_else(|e| panic!("{e}"));
    let json = run.finished_json(Duration::from_secs(300), "cut");
    let waited = cut_at.elapsed();
    let run0 = &json["runs"][0];
    let lost: Vec<u64> = run0["lost"]
        .as_array()
        .map(|l| l.iter().filter_map(|x| x["uav"].as_u64()).collect())
        .unwrap_or_default();
    assert_eq!(lost, vec![1], "{run0}");
    // Found by the other two, or censored: the search went on without UAV 1.
    assert!(
        run0["search_time_s"].as_f64().is_some_and(|t| t > 0.0),
        "{run0}"
    );
    eprintln!("cut link: experiment over {waited:?} after the cut");
    // The cut host's agent saw the orchestrator vanish and left: nothing runs in it.
    let gone = eventually(Duration::from_secs(30), || {
        Command::new("ip")
            .args(["netns", "pids", &hosts.agent(1)])
            .output()
            .is_ok_and(|o| o.stdout.is_empty())
    });
    assert!(gone, "the cut agent did not exit by itself");
}

/// `arson-agent` in namespace `ns`, started by hand: `--connect` to the orchestrator's address,
/// `--key-file key`, plus `extra`.
fn agent_in(ns: &str, name: &str, uav: u32, key: &Path, extra: &[&str]) -> Command {
    let mut cmd = Command::new("ip");
    cmd.args(["netns", "exec", ns])
        .arg(arson_tests::agent_bin())
        .args(["--connect", &format!("tcp/{ORCHESTRATOR_ADDR}:7447")])
        .args(["--experiment", name, "--uav", &uav.to_string()])
        .arg("--key-file")
        .arg(key)
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::null());
    cmd
}

#[test]
fn a_stranger_on_another_host_is_refused_counted_and_changes_nothing() {
    // Three member hosts and a stranger's host. The orchestrator waits for the members; before
    // they come, the stranger finds nothing listening in the clear (TCP) and sends plain text
    // to its QUIC port across the bridge, then runs an agent of another experiment (another
    // secret) as UAV 1 until it gives up. The members then run the experiment: the runs and the
    // trace are those of inproc, the refusals are counted.
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let hosts = hosts("stranger", 4);
    let stranger = hosts.agent(3);
    let key = arson_tests::ipc::new_secret(&dir.path().join("exp.key"));
    let foreign = arson_tests::ipc::new_secret(&dir.path().join("foreign.key"));
    let name = unique_name("nsx");
    let args = [
        "--agents",
        "3",
        "--runs",
        "3",
        "--seed",
        "5",
        "--policy",
        "greedy-fee",
    ];
    let trace = dir.path().join("stranger-ns.jsonl");
    let mut cmd = arson_command();
    cmd.arg("run")
        .args(args)
        .args(["--transport", "zenoh", "--json", "--experiment", &name])
        .args(["--listen", &format!("tcp/{ORCHESTRATOR_ADDR}:7447")])
        .args(["--wait-for-agents", "90s"])
        .arg("--key-file")
        .arg(&key)
        .arg("--trace")
        .arg(&trace);
    let mut wrapped = hosts.in_orchestrator(&cmd);
    wrapped.stdout(Stdio::piped()).stderr(Stdio::piped());
    let run = Guard::spawn(wrapped);
    // From the stranger's host: nothing answers TCP; plain text to the QUIC port.
    let plain = Command::new("ip")
        .args(["netns", "exec", &stranger, "bash", "-c"])
        .arg(format!(
            "(echo > /dev/tcp/{ORCHESTRATOR_ADDR}/7447) 2>/dev/null && exit 1; \
             for i in 1 2 3; do printf 'PUT arson/** HTTP/1.0\\r\\n\\r\\n' > \
             /dev/udp/{ORCHESTRATOR_ADDR}/7447; done; exit 0"
        ))
        .status()
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(plain.success(), "something listens in the clear");
    let impostor = agent_in(&stranger, &name, 1, &foreign, &["--connect-timeout-s", "5"])
        .stderr(Stdio::piped())
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let said = String::from_utf8_lossy(&impostor.stderr);
    assert_eq!(impostor.status.code(), Some(1), "{said}");
    assert!(said.contains("no orchestrator of experiment"), "{said}");
    let _members: Vec<Guard> = (0..3)
        .map(|uav| Guard::spawn(agent_in(&hosts.agent(uav), &name, uav, &key, &[])))
        .collect();
    let zenoh = run.finished_json(Duration::from_secs(120), "stranger");
    let (inproc, inproc_events) =
        arson_tests::trace::traced(&args, "inproc", &dir.path().join("stranger-inproc.jsonl"));
    assert_eq!(zenoh["runs"], inproc["runs"], "the runs changed");
    assert_eq!(
        arson_tests::trace::events(&trace),
        inproc_events,
        "the trace changed"
    );
    let refused = zenoh["strangers"]["refused"].as_u64().unwrap_or(0);
    assert!(refused >= 1, "{}", zenoh["strangers"]);
}
