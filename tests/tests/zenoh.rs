//! The multi-process engine over Zenoh (issue 16) with real `arson-agent` processes on loopback:
//! the same runs and traces as the in-process engine (every policy: `tests/policies.rs`), under
//! the channel options and through scheduled kills and restarts.
//!
//! Every test uses its own experiment name and its own port (the orchestrator picks a free
//! one), every wait has a bound, and no test asserts a run time.

use std::path::Path;
use std::process::Stdio;
use std::time::Duration;

use arson_tests::ipc::Guard;
use arson_transport::zenoh_link::Endpoint;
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

// Every registered policy over Zenoh at M = 1 and 8 against inproc, runs and traces:
// `tests/policies.rs`, made from the registry. The channel, kill and restart tests below run at
// M = 4.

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

/// Issue 31 over Zenoh: three runs in flight through listed kills and restarts (each loss in its
/// own run, the process kept for the others) give the runs of the in-process engine.
#[test]
fn zenoh_runs_in_flight_through_kills_and_restarts_equal_inproc() {
    let mut args = vec!["run"];
    args.extend(arson_tests::ipc::kills_and_restarts("greedy-fee"));
    // Five runs instead of two, three of them in flight at once.
    let at = args
        .iter()
        .position(|a| *a == "--runs")
        .unwrap_or_else(|| panic!("kills_and_restarts names no --runs: {args:?}"));
    args[at + 1] = "5";
    args.push("--json");
    let mut inproc = args.clone();
    inproc.extend(["--transport", "inproc"]);
    let reference = arson_tests::ipc::runs_of(&arson_tests::ipc::arson_output(&inproc));
    let runs = reference.as_array().cloned().unwrap_or_default();
    assert_eq!(runs.len(), 5);
    assert!(
        runs.iter()
            .all(|r| r["restarted"].as_array().is_some_and(|a| !a.is_empty())),
        "every run has a restart to take up in flight"
    );
    let mut zenoh = args.clone();
    zenoh.extend(["--transport", "zenoh", "--in-flight", "3"]);
    let out = arson_tests::ipc::arson_output(&zenoh);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(v["config"]["in-flight"].as_u64(), Some(3));
    assert_eq!(
        arson_tests::ipc::runs_of(&out),
        reference,
        "zenoh, 3 in flight"
    );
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

/// `arson-agent --connect AT --experiment NAME --uav UAV --key-file KEY`, as a user starts it by
/// hand.
fn hand_started(at: &str, name: &str, uav: u32, key: &Path) -> Guard {
    Guard::spawn(hand_command(at, name, uav, key))
}

fn hand_command(at: &str, name: &str, uav: u32, key: &Path) -> std::process::Command {
    let mut cmd = std::process::Command::new(arson_tests::agent_bin());
    cmd.args([
        "--connect",
        at,
        "--experiment",
        name,
        "--uav",
        &uav.to_string(),
    ])
    .arg("--key-file")
    .arg(key)
    .stdin(Stdio::null())
    .stdout(Stdio::null());
    cmd
}

/// The flags of an orchestrator that waits at most `wait` for hand-started agents holding the
/// secret `key`.
fn waiting<'a>(at: &'a str, name: &'a str, wait: &'a str, key: &'a Path) -> [&'a str; 10] {
    [
        "--transport",
        "zenoh",
        "--listen",
        at,
        "--experiment",
        name,
        "--wait-for-agents",
        wait,
        "--key-file",
        key.to_str()
            .unwrap_or_else(|| panic!("not UTF-8: {}", key.display())),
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
    let key = arson_tests::ipc::new_secret(&dir.path().join("exp.key"));
    // Two agents before the orchestrator listens (they try again), one after.
    let mut agents = vec![
        hand_started(&at, &name, 0, &key),
        hand_started(&at, &name, 2, &key),
    ];
    let mut all = args.to_vec();
    all.extend(waiting(&at, &name, "60s", &key));
    let orch = orchestrator(&all);
    agents.push(hand_started(&at, &name, 1, &key));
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
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let name = arson_tests::ipc::unique_name("missing");
    let key = arson_tests::ipc::new_secret(&dir.path().join("exp.key"));
    let mut only = hand_started(&at, &name, 1, &key);
    let mut all = vec!["run", "--agents", "3"];
    all.extend(waiting(&at, &name, "3s", &key));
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
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let key = arson_tests::ipc::new_secret(&dir.path().join("exp.key"));
    let key = key.to_str().unwrap_or_else(|| panic!("not UTF-8"));
    let open_key = dir.path().join("open.key");
    std::fs::copy(key, &open_key).unwrap_or_else(|e| panic!("{e}"));
    let open_key = open_key.to_str().unwrap_or_else(|| panic!("not UTF-8"));
    {
        use std::os::unix::fs::PermissionsExt as _;
        std::fs::set_permissions(open_key, std::fs::Permissions::from_mode(0o644))
            .unwrap_or_else(|e| panic!("{e}"));
    }
    let not_a_key = dir.path().join("plain.txt");
    std::fs::write(&not_a_key, "hello").unwrap_or_else(|e| panic!("{e}"));
    {
        use std::os::unix::fs::PermissionsExt as _;
        std::fs::set_permissions(&not_a_key, std::fs::Permissions::from_mode(0o600))
            .unwrap_or_else(|e| panic!("{e}"));
    }
    let not_a_key = not_a_key.to_str().unwrap_or_else(|| panic!("not UTF-8"));
    let zenoh = ["--transport", "zenoh"];
    let listen = ["--listen", "tcp/127.0.0.1:7447"];
    let hand = ["--experiment", "x", "--wait-for-agents", "3s"];
    let cases: [(Vec<&str>, &str); 12] = [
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
        // The secret: hand-started agents need one, it must be private and be a secret.
        (
            [&zenoh[..], &listen, &hand].concat(),
            "only with --key-file FILE",
        ),
        (vec!["--key-file", key], "key-file = "),
        (
            [&zenoh[..], &["--key-file", open_key]].concat(),
            "chmod 600",
        ),
        (
            [&zenoh[..], &["--key-file", not_a_key]].concat(),
            "is not an ARSOn experiment secret",
        ),
        (
            [&zenoh[..], &["--key-file", "/nonexistent/exp.key"]].concat(),
            "reading the experiment secret",
        ),
        // The orchestrator's certificate names the address the agents connect to.
        (
            [&zenoh[..], &["--listen", "tcp/0.0.0.0:7447"]].concat(),
            "not 0.0.0.0",
        ),
        (
            [&zenoh[..], &["--listen", "udp/10.0.0.1:7447"]].concat(),
            "tcp/HOST:PORT",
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
    // `arson keygen` never overwrites a secret.
    let out = arson_tests::ipc::arson_output(&["keygen", "--out", key]);
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("never overwritten"));
    // An agent over Zenoh without a usable secret refuses to start.
    let agent = |extra: &[&str]| {
        let out = std::process::Command::new(arson_tests::agent_bin())
            .args([
                "--connect",
                "tcp/127.0.0.1:7447",
                "--experiment",
                "x",
                "--uav",
                "0",
            ])
            .args(extra)
            .stdin(Stdio::null())
            .output()
            .unwrap_or_else(|e| panic!("{e}"));
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, stderr) = agent(&[]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("needs the experiment's secret"), "{stderr}");
    let (code, stderr) = agent(&["--key-file", open_key]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(stderr.contains("chmod 600"), "{stderr}");
    let (code, stderr) = agent(&["--key-file", "-"]);
    assert_eq!(code, Some(2), "{stderr}");
    assert!(
        stderr.contains("standard input is not an ARSOn experiment secret"),
        "{stderr}"
    );
}

/// What a stranger without QUIC tries at `at` (`tcp/HOST:PORT`): TCP finds nothing listening
/// in the clear, and a datagram of plain text goes to the QUIC port (dropped, as it is not QUIC).
fn send_plain_text_to(at: &str) {
    let addr = at.trim_start_matches("tcp/");
    assert!(
        std::net::TcpStream::connect(addr).is_err(),
        "something listens in the clear at {addr}"
    );
    let udp = std::net::UdpSocket::bind("127.0.0.1:0").unwrap_or_else(|e| panic!("{e}"));
    for _ in 0..3 {
        udp.send_to(b"PUT arson/** HTTP/1.0\r\n\r\n", addr)
            .unwrap_or_else(|e| panic!("{e}"));
    }
}

#[test]
fn strangers_without_the_secret_are_refused_counted_and_change_nothing() {
    // The orchestrator waits for three agents started by hand. Before they come, a stranger
    // sends plain text to its port (TCP finds nothing, UDP datagrams are not QUIC), and an agent
    // of another experiment (another secret) tries to join as UAV 1 until it gives up (5 s, the
    // orchestrator listening within them); then the three members come. The stranger read
    // nothing and changed nothing: the runs and the trace are those of inproc, and every
    // refusal is counted in the report.
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let args = [
        "--policy",
        "greedy-fee",
        "--agents",
        "3",
        "--runs",
        "4",
        "--seed",
        "6",
    ];
    let (inproc, inproc_events) = traced(&args, "inproc", "strangers", dir.path());
    let at = Endpoint::free_loopback()
        .unwrap_or_else(|e| panic!("{e}"))
        .0;
    let name = arson_tests::ipc::unique_name("strangers");
    let key = arson_tests::ipc::new_secret(&dir.path().join("exp.key"));
    let foreign = arson_tests::ipc::new_secret(&dir.path().join("foreign.key"));
    let trace = dir.path().join("strangers-zenoh.jsonl");
    let mut all = args.to_vec();
    all.extend(waiting(&at, &name, "60s", &key));
    all.extend([
        "--trace",
        trace.to_str().unwrap_or_else(|| panic!("not UTF-8")),
    ]);
    let orch = orchestrator(&all);
    send_plain_text_to(&at);
    let mut impostor = hand_command(&at, &name, 1, &foreign);
    impostor
        .args(["--connect-timeout-s", "5"])
        .stderr(Stdio::piped());
    let impostor = impostor.output().unwrap_or_else(|e| panic!("{e}"));
    let said = String::from_utf8_lossy(&impostor.stderr);
    assert_eq!(impostor.status.code(), Some(1), "{said}");
    assert!(
        said.contains("no orchestrator of experiment") && said.contains("--key-file"),
        "{said}"
    );
    let _members: Vec<Guard> = (0..3)
        .map(|uav| hand_started(&at, &name, uav, &key))
        .collect();
    let zenoh = orch.finished_json(Duration::from_secs(120), "strangers");
    assert_eq!(zenoh["runs"], inproc["runs"], "the runs changed");
    assert_eq!(
        arson_tests::trace::events(&trace),
        inproc_events,
        "the trace changed"
    );
    let refused = zenoh["strangers"]["refused"].as_u64().unwrap_or(0);
    // At least one attempt of the impostor, each with its reason.
    assert!(refused >= 1, "{}", zenoh["strangers"]);
    let reasons = zenoh["strangers"]["reasons"].as_array().map_or(0, Vec::len);
    assert!(reasons >= 1, "{}", zenoh["strangers"]);
    // Nobody else was counted in a run with no stranger.
    assert_eq!(
        same(&args, "members-only", dir.path())["strangers"]["refused"],
        0
    );
}

/// Issue 32: the hostile tests restarted no one. Over Zenoh, while agents are killed and
/// started again (each restart a new session joining the experiment), a stranger keeps trying
/// to join as the UAV that is killed and restarted (an agent of another experiment, its own
/// secret) and sends plain text to the port, until the experiment ends. It is refused every
/// time and counted, and the runs are those of inproc.
#[test]
fn a_stranger_during_kills_and_restarts_is_refused_and_changes_nothing() {
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let args = arson_tests::ipc::kills_and_restarts("greedy-fee");
    let (inproc, _) = traced(&args, "inproc", "stranger-restarts", dir.path());
    let at = Endpoint::free_loopback()
        .unwrap_or_else(|e| panic!("{e}"))
        .0;
    let name = arson_tests::ipc::unique_name("stranger-restarts");
    let foreign = arson_tests::ipc::new_secret(&dir.path().join("foreign.key"));
    let mut all = args.clone();
    all.extend(["--transport", "zenoh", "--listen", &at, "--ipc-name", &name]);
    let orch = orchestrator(&all);
    let done = Arc::new(AtomicBool::new(false));
    let tries = Arc::new(AtomicU32::new(0));
    let stranger = {
        let (done, tries, at, name) = (
            Arc::clone(&done),
            Arc::clone(&tries),
            at.clone(),
            name.clone(),
        );
        std::thread::spawn(move || {
            // Bounded: the experiment ends within the orchestrator's own bound below.
            while !done.load(Ordering::SeqCst) && tries.load(Ordering::SeqCst) < 200 {
                send_plain_text_to(&at);
                let mut impostor = hand_command(&at, &name, 1, &foreign);
                impostor
                    .args(["--connect-timeout-s", "1"])
                    .stderr(Stdio::null());
                let status = impostor.status().unwrap_or_else(|e| panic!("{e}"));
                assert_eq!(status.code(), Some(1), "the impostor was let in");
                tries.fetch_add(1, Ordering::SeqCst);
            }
        })
    };
    let zenoh = orch.finished_json(Duration::from_secs(180), "stranger-restarts");
    done.store(true, Ordering::SeqCst);
    stranger
        .join()
        .unwrap_or_else(|_| panic!("the stranger's thread failed"));
    assert_eq!(zenoh["runs"], inproc["runs"], "the runs changed");
    assert_eq!(zenoh["runs"][0]["restarted"][0]["uav"], 1);
    let refused = zenoh["strangers"]["refused"].as_u64().unwrap_or(0);
    assert!(
        refused >= 1 && tries.load(Ordering::SeqCst) >= 1,
        "{} after {} tries",
        zenoh["strangers"],
        tries.load(Ordering::SeqCst)
    );
}
