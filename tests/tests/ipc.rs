//! The multi-process engine with real `arson-agent` processes over real iceoryx2: identical
//! results to the in-process engine, isolation, cleanup, and faults that must not hang.
//!
//! Every test uses its own experiment name (or, where it tests slots, none), every wait has a
//! bound, every started process is killed and reaped on drop, and no test asserts a run time.

use std::process::Stdio;
use std::time::Duration;

use arson_tests::ipc::{
    Guard, arson_command, arson_output, children_of, eventually, is_running, kill_9, leftovers,
    lock_file_left, management_file_left, runs_of, unique_name,
};

fn compare(policy: &str, agents: u32, seed: u64, runs: u32, extra: &[&str]) {
    let name = unique_name(policy);
    let (m, s, r) = (agents.to_string(), seed.to_string(), runs.to_string());
    let mut args = vec![
        "run", "--policy", policy, "--agents", &m, "--seed", &s, "--runs", &r, "--json",
    ];
    args.extend_from_slice(extra);
    let mut ipc = args.clone();
    ipc.extend_from_slice(&["--transport", "ipc", "--ipc-name", &name]);
    let mut inproc = args.clone();
    inproc.extend_from_slice(&["--transport", "inproc"]);
    let ipc_runs = runs_of(&arson_output(&ipc));
    let inproc_runs = runs_of(&arson_output(&inproc));
    assert_eq!(ipc_runs.as_array().map(Vec::len), Some(runs as usize));
    assert_eq!(
        ipc_runs, inproc_runs,
        "{policy} M={agents} seed={seed}: ipc and inproc differ"
    );
    assert_eq!(
        leftovers(&name),
        Vec::<std::path::PathBuf>::new(),
        "{policy} M={agents}: left in shared memory"
    );
}

// Every registered policy under ipc against inproc: `tests/policies.rs`, made from the registry.

/// The runs of `arson ARGS --transport ipc --in-flight K` under a name of its own, checked to
/// name K in its configuration and to leave nothing behind.
fn runs_in_flight(args: &[&str], in_flight: &str) -> serde_json::Value {
    let name = unique_name("flight");
    let mut ipc = args.to_vec();
    ipc.extend([
        "--transport",
        "ipc",
        "--ipc-name",
        &name,
        "--in-flight",
        in_flight,
    ]);
    let out = arson_output(&ipc);
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        v["config"]["in-flight"].as_u64(),
        in_flight.parse().ok(),
        "the configuration names the runs in flight"
    );
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
    runs_of(&out)
}

/// Issue 31: runs in flight give the runs of one run at a time and of the in-process engine,
/// however many are in flight (one, a number that does not divide the runs, all of them),
/// under the channel's drop, latency (the clock's lookahead) and range, and with decisions
/// whose confirmations take several replies.
#[test]
fn runs_in_flight_give_the_runs_of_one_at_a_time_and_of_inproc() {
    let channel: &[&str] = &["--drop", "0.3", "--latency-s", "20", "--range-m", "600"];
    let confirmations: &[&str] = &[
        "--grid", "12x12", "--fires", "100", "--prior", "0.5", "--p-sure", "0.6",
    ];
    let common = [
        "run",
        "--policy",
        "greedy-fee",
        "--agents",
        "4",
        "--seed",
        "21",
        "--runs",
        "13",
        "--json",
    ];
    for extra in [channel, confirmations] {
        let mut inproc = common.to_vec();
        inproc.extend_from_slice(extra);
        inproc.extend(["--transport", "inproc"]);
        let reference = runs_of(&arson_output(&inproc));
        assert_eq!(reference.as_array().map(Vec::len), Some(13));
        for in_flight in ["1", "5", "13"] {
            let mut args = common.to_vec();
            args.extend_from_slice(extra);
            assert_eq!(
                runs_in_flight(&args, in_flight),
                reference,
                "{extra:?}, {in_flight} in flight: ipc and inproc differ"
            );
        }
    }
}

/// Issue 31: with runs in flight a scheduled loss (listed or random) drops the UAV in its own
/// run only and the restart takes that run up again from the journal in the same process,
/// while the process's other runs go on untouched: the runs of the in-process engine, under
/// the channel too, with as many losses and restarts as one run at a time reports.
#[test]
fn runs_in_flight_through_scheduled_kills_and_restarts_give_the_runs_of_inproc() {
    let listed = ["--kill", "1@60s,2@120s,1@240s", "--restart-after", "90s"];
    let random = [
        "--kill-random",
        "2",
        "--kill-window",
        "600s",
        "--restart-after",
        "2min",
    ];
    let channel = ["--drop", "0.2", "--latency-s", "12", "--range-m", "600"];
    let cases: [(&str, Vec<&str>); 4] = [
        ("greedy-fee", listed.to_vec()),
        ("odds-time-pair", listed.to_vec()),
        ("greedy-fee", [&random[..], &channel[..]].concat()),
        (
            "planned-fee",
            [&listed[..], &["--pso-iterations", "10"][..]].concat(),
        ),
    ];
    for (policy, faults) in cases {
        let mut args = vec![
            "run", "--policy", policy, "--agents", "4", "--grid", "16x16", "--runs", "7", "--seed",
            "5", "--ptp", "0.6", "--pfp", "0.15", "--json",
        ];
        args.extend_from_slice(&faults);
        let mut inproc = args.clone();
        inproc.extend(["--transport", "inproc"]);
        let reference = runs_of(&arson_output(&inproc));
        let runs = reference.as_array().cloned().unwrap_or_default();
        assert_eq!(runs.len(), 7, "{policy} {faults:?}");
        let restarts: usize = runs
            .iter()
            .map(|r| r["restarted"].as_array().map_or(0, Vec::len))
            .sum();
        assert!(
            restarts >= 7,
            "{policy} {faults:?}: only {restarts} restarts in 7 runs"
        );
        assert_eq!(
            runs_in_flight(&args, "3"),
            reference,
            "{policy} {faults:?}, 3 in flight: ipc and inproc differ"
        );
    }
}

#[test]
fn ipc_equals_inproc_with_many_fires_and_confirmations() {
    // Many fires and a prior near p_sure: decisions confirm many cells at once, more than one
    // reply carries (64), so the chunked replies are exercised.
    compare(
        "greedy",
        3,
        5,
        2,
        &[
            "--grid", "12x12", "--fires", "100", "--prior", "0.5", "--p-sure", "0.6",
        ],
    );
}

#[test]
fn sixty_four_agent_processes_finish_a_50x50_greedy_fee_run() {
    compare("greedy-fee", 64, 1, 1, &["--grid", "50x50"]);
}

#[test]
fn concurrent_experiments_are_isolated_and_give_their_lone_results() {
    // No names given: each claims a free slot. Started at the same moment.
    let args = |seed: &str| -> Vec<String> {
        [
            "run",
            "--policy",
            "greedy-fee",
            "--agents",
            "4",
            "--runs",
            "8",
            "--json",
            "--seed",
            seed,
        ]
        .iter()
        .map(|s| s.to_string())
        .collect()
    };
    let a = std::thread::spawn(move || arson_command().args(args("21")).output());
    let b = std::thread::spawn(move || arson_command().args(args("22")).output());
    let a = a
        .join()
        .unwrap_or_else(|_| panic!("thread"))
        .unwrap_or_else(|e| panic!("{e}"));
    let b = b
        .join()
        .unwrap_or_else(|_| panic!("thread"))
        .unwrap_or_else(|e| panic!("{e}"));
    for (out, seed) in [(&a, "21"), (&b, "22")] {
        let mut alone = args(seed);
        alone.extend(["--transport".to_string(), "inproc".to_string()]);
        let alone: Vec<&str> = alone.iter().map(String::as_str).collect();
        let alone = arson_output(&alone);
        assert_eq!(runs_of(out), runs_of(&alone), "seed {seed}");
    }
}

fn nodes_of(name: &str) -> usize {
    let root = arson_transport::ipc::Experiment::new(name)
        .map(|e| e.root_dir())
        .unwrap_or_default();
    std::fs::read_dir(root.join("nodes"))
        .map(|d| {
            d.flatten()
                .filter(|e| e.file_name().to_string_lossy().ends_with(".node_monitor"))
                .count()
        })
        .unwrap_or(0)
}

/// Starts a long ipc experiment named `name` with `agents` agents and waits until every process
/// has its node.
fn long_experiment(name: &str, agents: u32) -> (Guard, Vec<u32>) {
    let mut cmd = arson_command();
    cmd.args([
        "run",
        "--agents",
        &agents.to_string(),
        "--runs",
        "10000000",
        "--ipc-name",
        name,
    ])
    .stdout(Stdio::null())
    .stderr(Stdio::piped());
    let orchestrator = Guard::spawn(cmd);
    let pid = orchestrator.pid();
    let up = eventually(Duration::from_secs(20), || {
        children_of(pid).len() == agents as usize && nodes_of(name) == agents as usize + 1
    });
    assert!(
        up,
        "the experiment did not come up: {} agents, {} nodes",
        children_of(pid).len(),
        nodes_of(name)
    );
    let agents = children_of(pid);
    (orchestrator, agents)
}

#[test]
fn agents_exit_by_themselves_when_the_orchestrator_is_killed() {
    let name = unique_name("killed-orch");
    let (orchestrator, agents) = long_experiment(&name, 3);
    kill_9(orchestrator.pid());
    // Agents notice within their liveness period and exit by themselves.
    let gone = eventually(Duration::from_secs(2), || {
        agents.iter().all(|&p| !is_running(p))
    });
    assert!(
        gone,
        "agents still running 2 s after the orchestrator died: {agents:?}"
    );
    drop(orchestrator);
    // Leaving cleanly, the agents removed what the dead orchestrator left.
    assert!(
        eventually(Duration::from_secs(2), || leftovers(&name).is_empty()),
        "{:?}",
        leftovers(&name)
    );
}

/// SIGKILLs the orchestrator and its agents at once (nobody is left to clean up) and waits for
/// the agents to be gone.
fn kill_all(orchestrator: Guard, agents: &[u32]) {
    let mut pids: Vec<String> = agents.iter().map(u32::to_string).collect();
    pids.push(orchestrator.pid().to_string());
    let _ = std::process::Command::new("kill")
        .arg("-9")
        .args(&pids)
        .status();
    assert!(eventually(Duration::from_secs(5), || agents
        .iter()
        .all(|&p| !is_running(p))));
    drop(orchestrator);
}

#[test]
fn what_a_killed_experiment_left_is_removed_by_the_next_one() {
    let name = unique_name("killed-all");
    let (orchestrator, agents) = long_experiment(&name, 3);
    kill_all(orchestrator, &agents);
    assert!(
        !leftovers(&name).is_empty(),
        "a SIGKILLed experiment should leave stale resources"
    );
    let out = arson_output(&[
        "run",
        "--agents",
        "3",
        "--runs",
        "2",
        "--ipc-name",
        &name,
        "--json",
    ]);
    assert_eq!(runs_of(&out).as_array().map(Vec::len), Some(2));
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
    assert!(!lock_file_left(&name), "the lock file of {name} is left");
    assert!(
        !management_file_left(&name),
        "the management file of {name} is left"
    );
}

/// Regression (issue 14): random bytes in the shared memory a killed experiment left made every
/// later run of that name fail ("iceoryx2 creating node failed: UnableToGenerateUniqueNodeId":
/// the node-id counter, kept by the cleanup, was garbage). Whatever is damaged is removed by
/// name, under the name's lock, and the next run gives the results of an undisturbed one.
#[test]
fn damaged_shared_memory_of_a_killed_experiment_never_leaves_its_name_unusable() {
    let name = unique_name("damaged");
    let (orchestrator, agents) = long_experiment(&name, 2);
    kill_all(orchestrator, &agents);
    // Every byte of every file of the experiment, the persistent counter included.
    let prefix = arson_transport::services::file_prefix(&name);
    let mut files: Vec<std::path::PathBuf> = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .map(|e| e.path())
                .filter(|p| {
                    p.file_name()
                        .is_some_and(|f| f.to_string_lossy().starts_with(&prefix))
                })
                .collect()
        })
        .unwrap_or_default();
    files.extend(leftovers(&name));
    assert!(files.len() > 10, "too few files to damage: {files:?}");
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    for f in &files {
        let len = std::fs::metadata(f).map_or(0, |m| m.len()) as usize;
        let bytes: Vec<u8> = (0..len)
            .map(|_| {
                state ^= state << 13;
                state ^= state >> 7;
                state ^= state << 17;
                state as u8
            })
            .collect();
        let _ = std::fs::write(f, bytes);
    }
    let args = ["run", "--agents", "2", "--runs", "5", "--json"];
    let mut named = args.to_vec();
    named.extend(["--ipc-name", &name]);
    let out = arson_output(&named);
    let reference = arson_output(&args);
    assert_eq!(runs_of(&out), runs_of(&reference));
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
    assert!(!lock_file_left(&name));
    assert!(!management_file_left(&name));
}

#[test]
fn ctrl_c_and_sigterm_shut_the_agents_down_cleanly() {
    for signal in ["-INT", "-TERM"] {
        let name = unique_name("signal");
        let (mut orchestrator, agents) = long_experiment(&name, 2);
        let _ = std::process::Command::new("kill")
            .args([signal, &orchestrator.pid().to_string()])
            .status();
        let status = orchestrator.wait_for(Duration::from_secs(10));
        assert_eq!(status.and_then(|s| s.code()), Some(130), "{signal}");
        assert!(
            agents.iter().all(|&p| !is_running(p)),
            "{signal}: agents left running"
        );
        assert_eq!(
            leftovers(&name),
            Vec::<std::path::PathBuf>::new(),
            "{signal}"
        );
        assert!(!lock_file_left(&name), "{signal}: the lock file is left");
        assert!(
            !management_file_left(&name),
            "{signal}: the management file is left"
        );
    }
}

#[test]
fn a_missing_agent_binary_is_an_error_not_a_hang() {
    let name = unique_name("no-agent");
    let out = arson_output(&[
        "run",
        "--agent-bin",
        "/nonexistent/arson-agent",
        "--ipc-name",
        &name,
        "--runs",
        "1",
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot start agent process"));
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
    assert!(!lock_file_left(&name), "the lock file is left");
    assert!(!management_file_left(&name), "the management file is left");
}

#[test]
fn ipc_and_inproc_traces_are_identical_event_by_event() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let name = unique_name("trace");
    let mut traces = Vec::new();
    for transport in ["ipc", "inproc"] {
        let path = dir.path().join(format!("{transport}.jsonl"));
        let out = arson_output(&[
            "run",
            "--agents",
            "4",
            "--policy",
            "greedy-fee",
            "--runs",
            "2",
            "--seed",
            "31",
            "--transport",
            transport,
            "--ipc-name",
            &name,
            "--trace",
            path.to_str().unwrap_or_default(),
        ]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        traces.push(std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{e}")));
    }
    assert!(traces[0].lines().count() > 10);
    assert_eq!(traces[0], traces[1]);
}

/// Regression: `--ipc-name isoq` deleted the live shared memory of a running `isoq_b` (the file
/// prefix was `isoq_` and cleanup matched by prefix), and the running experiment then died.
#[test]
fn an_experiment_whose_name_is_a_prefix_of_a_running_ones_leaves_it_alone() {
    let base = unique_name("iso");
    let long: Vec<String> = ["_b", "-b", "b"]
        .iter()
        .map(|s| format!("{base}{s}"))
        .collect();
    let running: Vec<(Guard, Vec<u32>)> = long.iter().map(|n| long_experiment(n, 2)).collect();
    let files_before: Vec<Vec<std::path::PathBuf>> = long.iter().map(|n| leftovers(n)).collect();
    for (n, files) in long.iter().zip(&files_before) {
        assert!(!files.is_empty(), "{n} has no shared memory to lose");
    }
    // The short name starts, cleans its own name up before and after, twice.
    for _ in 0..2 {
        let out = arson_output(&[
            "run",
            "--agents",
            "2",
            "--runs",
            "5",
            "--ipc-name",
            &base,
            "--json",
        ]);
        assert_eq!(runs_of(&out).as_array().map(Vec::len), Some(5));
    }
    for ((n, (orchestrator, agents)), before) in long.iter().zip(&running).zip(&files_before) {
        assert!(is_running(orchestrator.pid()), "{n} died");
        assert!(agents.iter().all(|&p| is_running(p)), "{n} lost an agent");
        // A live experiment may add files (connections), but loses none to another's cleanup.
        let after = leftovers(n);
        let lost: Vec<_> = before.iter().filter(|f| !after.contains(f)).collect();
        assert!(lost.is_empty(), "{base}'s cleanup removed {n}'s {lost:?}");
    }
}

/// Below the open files M agents need, the experiment stops before any agent starts, with an
/// error naming the limit (iceoryx2 keeps a file open for every connection).
#[test]
fn a_hard_open_file_limit_below_the_need_is_a_clear_error() {
    let name = unique_name("nofile");
    let arson = arson_tests::arson_bin();
    let script = format!(
        "ulimit -n 300 && ulimit -Hn 300 && exec {} run --agents 64 --runs 1 --ipc-name {name}",
        arson.display()
    );
    let out = std::process::Command::new("sh")
        .args(["-c", &script])
        .env("ARSON_AGENT_BIN", arson_tests::agent_bin())
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("open files are needed") && stderr.contains("hard limit is 300"),
        "{stderr}"
    );
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
    // Regression (issue 32): the refusal left an empty journal folder behind.
    let roots = [
        Some(std::path::PathBuf::from("/dev/shm")),
        std::env::var_os("XDG_RUNTIME_DIR").map(std::path::PathBuf::from),
        Some(std::env::temp_dir()),
    ];
    for root in roots.into_iter().flatten() {
        let folder = root.join("arson-journals").join(&name);
        assert!(!folder.exists(), "{} left", folder.display());
    }
}

#[test]
fn two_hundred_fifty_six_agent_processes_finish_a_50x50_greedy_fee_run() {
    compare("greedy-fee", 256, 3, 1, &["--grid", "50x50"]);
}

/// Waking the UAV likely to decide next ahead of its command (the `prewake` hint, off by default
/// since issue 31 measured it slower on two cores) changes no result: M = 4 and 16, one run at a
/// time and four in flight, the same runs as in-process.
#[test]
fn the_prewake_hint_changes_no_result() {
    use arson_orchestrator::config::{RawConfig, validate};
    use arson_orchestrator::engine::ipc::{AgentCommand, IpcOptions};
    use arson_orchestrator::experiment::{NO_PROGRESS, run_inproc, run_ipc};
    for (agents, in_flight) in [(4, 1), (16, 1), (4, 4)] {
        let raw = RawConfig {
            agents: Some(agents),
            runs: Some(6),
            seed: Some(11),
            policy: Some("greedy-fee".into()),
            in_flight: Some(in_flight),
            ..RawConfig::default()
        };
        let cfg = validate(&raw).unwrap_or_else(|e| panic!("{e}"));
        let agent = AgentCommand::resolve(Some(arson_tests::agent_bin()));
        let mut options = IpcOptions::new(agent, cfg.agents);
        options.prewake = Some(Duration::from_micros(200));
        options.experiment = Some(unique_name("prewake"));
        let (records, _, stopped) =
            run_ipc(&cfg, &options, NO_PROGRESS).unwrap_or_else(|e| panic!("{e}"));
        assert!(stopped.is_none(), "M={agents} K={in_flight}: {stopped:?}");
        let inproc = run_inproc(&cfg).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            records, inproc,
            "M={agents} K={in_flight}: ipc and inproc differ"
        );
    }
}
