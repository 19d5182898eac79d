//! Fault injection under real agent processes: scheduled and random losses, kills from outside,
//! restarts that lose no evidence, and hostile messages from a rogue process.

use std::path::Path;
use std::time::Duration;

use arson_tests::ipc::{
    Guard, arson_command, arson_output, children_of, corrupting_agent, eventually, kill_9,
    leftovers, runs_of, unique_name,
};
use arson_tests::trace::{events, sample_term};
use serde_json::Value;

/// Checks, event by event, that with a perfect channel every decision's belief holds exactly the
/// samples taken so far (its own included): what a UAV that never died would hold. A restarted
/// UAV that lost a piece of evidence, or counted one twice, fails here. Returns how many
/// decisions of restarted UAVs were checked.
fn every_belief_holds_every_sample(events: &[Value]) -> usize {
    let mut a = 0;
    let mut digest = 0u64;
    let mut restarted = std::collections::BTreeSet::new();
    let mut checked_after_restart = 0;
    for e in events {
        match e["type"].as_str() {
            Some("start") => {
                a = e["grid"]["a"].as_u64().unwrap_or(0);
                digest = 0;
                restarted.clear();
            }
            Some("restarted") => {
                restarted.insert(e["uav"].as_u64().unwrap_or(0));
            }
            Some("decision") => {
                if let Some(term) = sample_term(e, a) {
                    digest = digest.wrapping_add(term);
                }
                assert_eq!(
                    e["belief_digest"].as_u64(),
                    Some(digest),
                    "a belief misses or repeats evidence at {e}"
                );
                if restarted.contains(&e["uav"].as_u64().unwrap_or(u64::MAX)) {
                    checked_after_restart += 1;
                }
            }
            _ => {}
        }
    }
    checked_after_restart
}

fn traced(args: &[&str], transport: &str, dir: &Path) -> (Value, Vec<Value>) {
    arson_tests::trace::traced(args, transport, &dir.join(format!("{transport}.jsonl")))
}

#[test]
fn scheduled_kills_and_restarts_agree_across_engines_and_lose_no_evidence() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    // Random and coverage keep state in their policies (a stream, a place on the path), planned
    // also its plan: the restarted agent must rebuild all of it from its journal.
    for policy in [
        "random",
        "coverage",
        "greedy-fee",
        "planned-fee",
        "odds-time-claim",
        "odds-time-mass",
        "odds-time-pair",
    ] {
        let args = arson_tests::ipc::kills_and_restarts(policy);
        let (inproc, inproc_events) = traced(&args, "inproc", dir.path());
        let (ipc, ipc_events) = traced(&args, "ipc", dir.path());
        assert_eq!(ipc["runs"], inproc["runs"], "{policy}");
        assert_eq!(ipc_events, inproc_events, "{policy}: traces differ");
        let run0 = &ipc["runs"][0];
        assert_eq!(run0["lost"][0]["uav"], 1, "{policy}");
        assert_eq!(run0["lost"][0]["t_s"], 60.0, "{policy}");
        assert_eq!(run0["restarted"][0]["uav"], 1, "{policy}");
        assert_eq!(run0["restarted"][0]["t_s"], 150.0, "{policy}");
        let checked = every_belief_holds_every_sample(&ipc_events);
        assert!(checked > 0, "{policy}: no decision after a restart");
    }
}

/// Two UAVs of three lost and restarted in each of three runs, policies with state to rebuild.
const RESTARTS_IN_EVERY_RUN: [&str; 14] = [
    "--policy",
    "planned-fee",
    "--agents",
    "3",
    "--grid",
    "12x12",
    "--runs",
    "3",
    "--seed",
    "8",
    "--kill",
    "1@60s,2@100s",
    "--restart-after",
    "45s",
];

/// With `--journal-dir` each agent's one journal keeps every run of the experiment; restarts in
/// later runs find their own run in it, and the results are still those of the in-process engine.
#[test]
fn a_kept_journal_holds_every_run_and_restarts_find_theirs() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let kept = dir.path().join("kept");
    let kept_arg = kept.to_str().unwrap_or_default().to_string();
    let mut args = RESTARTS_IN_EVERY_RUN.to_vec();
    let (inproc, inproc_events) = traced(&args, "inproc", dir.path());
    args.extend(["--journal-dir", &kept_arg]);
    let (ipc, ipc_events) = traced(&args, "ipc", dir.path());
    assert_eq!(ipc["runs"], inproc["runs"]);
    assert_eq!(ipc_events, inproc_events, "traces differ");
    let restarts_after_run_0 = (1..3)
        .filter(|&k| {
            ipc["runs"][k]["restarted"]
                .as_array()
                .is_some_and(|r| !r.is_empty())
        })
        .count();
    assert!(
        restarts_after_run_0 > 0,
        "no restart in a later run: {}",
        ipc["runs"]
    );
    for uav in 0..3 {
        let path = arson_agents::journal::journal_path(&kept, uav);
        let read = arson_agents::journal::read(&path).unwrap_or_else(|e| panic!("{e}"));
        let runs: Vec<u32> = read
            .records
            .iter()
            .filter_map(|r| match r {
                arson_agents::journal::Record::RunStart { run, .. } => Some(*run),
                _ => None,
            })
            .collect();
        assert_eq!(runs, vec![0, 1, 2], "UAV {uav}'s journal");
        assert_eq!(read.skipped_bytes, 0);
    }
}

#[test]
fn random_kills_come_from_the_run_seed_and_a_fleet_with_no_uav_left_is_censored() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let args = [
        "--agents",
        "3",
        "--grid",
        "16x16",
        "--runs",
        "4",
        "--kill-random",
        "2",
        "--kill-window",
        "5min",
    ];
    let (inproc, _) = traced(&args, "inproc", dir.path());
    let (ipc, _) = traced(&args, "ipc", dir.path());
    assert_eq!(ipc["runs"], inproc["runs"]);
    let runs = ipc["runs"].as_array().unwrap_or_else(|| panic!("runs"));
    let mut times = Vec::new();
    for r in runs {
        let lost = r["lost"].as_array().unwrap_or_else(|| panic!("lost"));
        assert!(lost.len() <= 2);
        if lost.len() == 2 {
            assert_ne!(lost[0]["uav"], lost[1]["uav"]);
        }
        for l in lost {
            let t = l["t_s"].as_f64().unwrap_or(-1.0);
            assert!(t > 0.0 && t <= 300.0, "{t}");
            times.push(t);
        }
    }
    assert!(!times.is_empty(), "no random loss in 4 runs");
    times.dedup();
    assert!(times.len() > 1, "every run drew the same times");

    // Both UAVs lost, none restarts: censored, never found.
    let args = [
        "--agents",
        "2",
        "--grid",
        "20x20",
        "--runs",
        "3",
        "--kill",
        "0@30s,1@60s",
    ];
    let (inproc, _) = traced(&args, "inproc", dir.path());
    let (ipc, ipc_events) = traced(&args, "ipc", dir.path());
    assert_eq!(ipc["runs"], inproc["runs"]);
    for r in ipc["runs"].as_array().unwrap_or_else(|| panic!("runs")) {
        if r["found"] == true {
            // Found before the second loss.
            assert!(r["search_time_s"].as_f64().unwrap_or(f64::MAX) <= 60.0);
            continue;
        }
        assert_eq!(r["censored"], true);
        assert_eq!(r["lost"].as_array().map(Vec::len), Some(2));
    }
    // After its loss a UAV takes no decision.
    let mut lost = std::collections::BTreeSet::new();
    for e in &ipc_events {
        match e["type"].as_str() {
            Some("start") => lost.clear(),
            Some("lost") => {
                lost.insert(e["uav"].as_u64());
            }
            Some("decision") => assert!(!lost.contains(&e["uav"].as_u64()), "{e}"),
            _ => {}
        }
    }
}

/// Runs of 3 UAVs long enough to kill one of them from outside while they are under way.
const LONG_RUN: [&str; 13] = [
    "run",
    "--agents",
    "3",
    "--policy",
    "planned-fee",
    "--pso-iterations",
    "300",
    "--grid",
    "20x20",
    "--ptp",
    "0.6",
    "--pfp",
    "0.2",
];

/// Starts one long ipc run of 3 UAVs (traced to `trace`, output to `out`, logging to `log`) and
/// waits until it is under way.
fn long_run(
    name: &str,
    trace: &Path,
    (out, log): (std::fs::File, std::fs::File),
    extra: &[&str],
) -> (Guard, Vec<u32>) {
    let mut cmd = arson_command();
    cmd.args(LONG_RUN)
        .args([
            "--runs",
            "1",
            "--json",
            "--ipc-name",
            name,
            "--trace",
            trace.to_str().unwrap_or_default(),
        ])
        .args(extra)
        .stdout(out)
        .stderr(log);
    let orchestrator = Guard::spawn(cmd);
    let pid = orchestrator.pid();
    // The trace is buffered: bytes in it mean some forty decisions were taken.
    let under_way = eventually(Duration::from_secs(30), || {
        children_of(pid).len() == 3 && std::fs::metadata(trace).is_ok_and(|m| m.len() > 0)
    });
    assert!(under_way, "the run did not get under way");
    let agents = children_of(pid);
    (orchestrator, agents)
}

/// Where a test's orchestrator writes its log.
fn log_file(dir: &Path) -> (std::fs::File, std::path::PathBuf) {
    let path = dir.join("stderr.log");
    let f = std::fs::File::create(&path).unwrap_or_else(|e| panic!("{e}"));
    (f, path)
}

/// Waits for the orchestrator, then parses the JSON it wrote to `out`.
fn finish(mut orchestrator: Guard, out: &Path, log: &Path) -> Value {
    let status = orchestrator
        .wait_for(Duration::from_secs(120))
        .unwrap_or_else(|| panic!("the orchestrator hangs after an agent was killed"));
    assert!(
        status.success(),
        "{status}: {}",
        std::fs::read_to_string(log).unwrap_or_default()
    );
    let out = std::fs::read(out).unwrap_or_else(|e| panic!("{e}"));
    serde_json::from_slice(&out).unwrap_or_else(|e| panic!("{e}"))
}

/// Files for a test orchestrator's output and log (a file, not a pipe: a pipe nobody reads
/// until the end would block a large JSON).
fn output_files(
    dir: &Path,
) -> (
    std::fs::File,
    std::path::PathBuf,
    std::fs::File,
    std::path::PathBuf,
) {
    let out = dir.join("stdout.json");
    let f = std::fs::File::create(&out).unwrap_or_else(|e| panic!("{e}"));
    let (log, log_path) = log_file(dir);
    (f, out, log, log_path)
}

fn pid_of_uav(agents: &[u32], uav: u32) -> u32 {
    agents
        .iter()
        .copied()
        .find(|&p| {
            std::fs::read(format!("/proc/{p}/cmdline")).is_ok_and(|c| {
                let args: Vec<&[u8]> = c.split(|&b| b == 0).collect();
                args.windows(2)
                    .any(|w| w[0] == b"--uav-id" && w[1] == uav.to_string().as_bytes())
            })
        })
        .unwrap_or_else(|| panic!("no agent process for UAV {uav}"))
}

/// Regression of the behaviour before fault handling: an agent killed from outside used to end
/// the whole experiment with an error.
#[test]
fn an_agent_killed_from_outside_is_lost_and_the_others_go_on() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let trace = dir.path().join("t.jsonl");
    let name = unique_name("outside-kill");
    let (out, out_path, log, log_path) = output_files(dir.path());
    let (orchestrator, agents) = long_run(&name, &trace, (out, log), &[]);
    kill_9(pid_of_uav(&agents, 1));
    let v = finish(orchestrator, &out_path, &log_path);
    let run = &v["runs"][0];
    assert_eq!(run["lost"].as_array().map(Vec::len), Some(1), "{run}");
    assert_eq!(run["lost"][0]["uav"], 1);
    let lost_t = run["lost"][0]["t_s"].as_f64().unwrap_or(-1.0);
    assert!(lost_t > 0.0);
    assert!(run["found"] == true || run["censored"] == true);
    let ev = events(&trace);
    let after: Vec<&Value> = ev
        .iter()
        .skip_while(|e| e["type"] != "lost")
        .filter(|e| e["type"] == "decision")
        .collect();
    assert!(!after.is_empty(), "nobody decided after the loss");
    assert!(after.iter().all(|e| e["uav"] != 1), "the lost UAV decided");
    assert!(after.iter().all(|e| e["t_s"].as_f64() >= Some(lost_t)));
    every_belief_holds_every_sample(&ev);
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
}

#[test]
fn an_agent_killed_from_outside_restarts_with_every_piece_of_evidence() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let trace = dir.path().join("t.jsonl");
    let name = unique_name("outside-restart");
    let journals = dir.path().join("journals");
    let (out, out_path, log, log_path) = output_files(dir.path());
    let (orchestrator, agents) = long_run(
        &name,
        &trace,
        (out, log),
        &[
            "--restart-after",
            "60s",
            "--journal-dir",
            journals.to_str().unwrap_or_default(),
        ],
    );
    kill_9(pid_of_uav(&agents, 2));
    let v = finish(orchestrator, &out_path, &log_path);
    let run = &v["runs"][0];
    assert_eq!(run["lost"][0]["uav"], 2, "{run}");
    assert_eq!(run["restarted"][0]["uav"], 2, "{run}");
    let lost_t = run["lost"][0]["t_s"].as_f64().unwrap_or(0.0);
    assert_eq!(run["restarted"][0]["t_s"].as_f64(), Some(lost_t + 60.0));
    let ev = events(&trace);
    let checked = every_belief_holds_every_sample(&ev);
    assert!(checked > 0, "the restarted UAV took no decision");
    // The journals were kept where asked, one per UAV.
    let kept = std::fs::read_dir(&journals).map_or(0, |d| d.count());
    assert_eq!(kept, 3);
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
}

/// Issue 31: a `kill -9` from outside with runs in flight loses the UAV in every run its
/// process held, each at its own time, and `--restart-after` brings it back in each: the first
/// restart starts a new process, the others take their runs up in that same process (a second
/// restart used to start yet another process, killing the first and losing the UAV a second
/// time in the run that had it back). The new process hears nothing of the runs it is still
/// lost in (no packet of theirs is refused as stray), and the runs started after the kill are
/// those of the in-process engine.
#[test]
fn an_agent_killed_from_outside_with_runs_in_flight_is_lost_in_each_and_comes_back_in_each() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let name = unique_name("outside-flight");
    let journals = dir.path().join("journals");
    let (out, out_path, log, log_path) = output_files(dir.path());
    let mut common = LONG_RUN.to_vec();
    common.extend([
        "--runs",
        "4",
        "--seed",
        "9",
        "--restart-after",
        "60s",
        "--json",
    ]);
    let mut cmd = arson_command();
    cmd.args(&common)
        .args(["--in-flight", "2", "--ipc-name", &name])
        .args(["--journal-dir", journals.to_str().unwrap_or_default()])
        .stdout(out)
        .stderr(log);
    let orchestrator = Guard::spawn(cmd);
    let pid = orchestrator.pid();
    // Both slots' journals of UAV 1 written to: both runs in flight are under way.
    let slot_journal = |slot: &str| journals.join(format!("uav-1{slot}.journal"));
    let under_way = eventually(Duration::from_secs(60), || {
        children_of(pid).len() == 3
            && ["", ".slot-1"]
                .iter()
                .all(|s| std::fs::metadata(slot_journal(s)).is_ok_and(|m| m.len() > 0))
    });
    assert!(under_way, "the two runs in flight did not get under way");
    kill_9(pid_of_uav(&children_of(pid), 1));
    let v = finish(orchestrator, &out_path, &log_path);
    let runs = v["runs"].as_array().cloned().unwrap_or_default();
    assert_eq!(runs.len(), 4, "{v}");
    assert_eq!(v["incidents"].as_array().map_or(0, Vec::len), 0, "{v}");
    let mut inproc = common.clone();
    inproc.extend(["--transport", "inproc"]);
    let reference = runs_of(&arson_output(&inproc));
    let mut hit = 0;
    for (run, expected) in runs.iter().zip(reference.as_array().into_iter().flatten()) {
        let rejected: u64 = run["rejected_messages"]
            .as_object()
            .map_or(0, |kinds| kinds.values().filter_map(Value::as_u64).sum());
        assert_eq!(rejected, 0, "a message was refused: {run}");
        let lost = run["lost"].as_array().cloned().unwrap_or_default();
        if lost.is_empty() {
            assert_eq!(run, expected, "a run without the loss differs from inproc");
            continue;
        }
        hit += 1;
        assert_eq!(lost.len(), 1, "lost more than once: {run}");
        assert_eq!(lost[0]["uav"], 1, "{run}");
        let lost_t = lost[0]["t_s"].as_f64().unwrap_or(-1.0);
        let end_t = run["search_time_s"].as_f64().unwrap_or(0.0);
        let restarted = run["restarted"].as_array().cloned().unwrap_or_default();
        if end_t > lost_t + 60.0 {
            assert_eq!(restarted.len(), 1, "not back exactly once: {run}");
            assert_eq!(restarted[0]["uav"], 1, "{run}");
            assert_eq!(restarted[0]["t_s"].as_f64(), Some(lost_t + 60.0), "{run}");
        } else {
            assert!(restarted.is_empty(), "{run}");
        }
    }
    assert!(
        (1..=2).contains(&hit),
        "{hit} runs lost the UAV; the two in flight should: {v}"
    );
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
}

/// `runs` without their refusal counts.
fn without_refusals(runs: &Value) -> Vec<Value> {
    runs.as_array()
        .unwrap_or_else(|| panic!("not a list of runs"))
        .iter()
        .map(|r| {
            let mut r = r.clone();
            if let Some(o) = r.as_object_mut() {
                o.remove("rejected_messages");
            }
            r
        })
        .collect()
}

/// Refusals of `json`'s runs, summed per kind.
fn refusals(json: &Value) -> std::collections::BTreeMap<String, u64> {
    let mut total = std::collections::BTreeMap::new();
    for r in json["runs"].as_array().unwrap_or_else(|| panic!("runs")) {
        for (k, n) in r["rejected_messages"]
            .as_object()
            .unwrap_or_else(|| panic!("rejected_messages"))
        {
            *total.entry(k.clone()).or_insert(0) += n.as_u64().unwrap_or(0);
        }
    }
    total
}

/// `arson run ARGS --json` under ipc (with `ipc_args` too) while `arson-rogue` attacks it for
/// `rogue_ms` from the moment all `agents` processes exist; the runs, refusals aside, must be
/// those of the in-process engine. Returns the ipc run's JSON, its log, and what the rogue sent.
fn under_attack(
    args: &[&str],
    ipc_args: &[&str],
    agents: usize,
    rogue_ms: u64,
) -> (Value, String, Value) {
    let mut reference: Vec<&str> = vec!["run"];
    reference.extend_from_slice(args);
    reference.extend(["--json", "--transport", "inproc"]);
    let reference = runs_of(&arson_output(&reference));
    let name = unique_name("rogue");
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (out, out_path, log, log_path) = output_files(dir.path());
    let mut cmd = arson_command();
    cmd.arg("run")
        .args(args)
        .args(["--json", "--ipc-name", &name])
        .args(ipc_args)
        .stdout(out)
        .stderr(log);
    let orchestrator = Guard::spawn(cmd);
    let pid = orchestrator.pid();
    assert!(eventually(Duration::from_secs(20), || children_of(pid)
        .len()
        >= agents));
    let rogue = std::process::Command::new(arson_tests::rogue_bin())
        .args([&name, &rogue_ms.to_string()])
        .output()
        .unwrap_or_else(|e| panic!("cannot start the rogue: {e}"));
    assert!(
        rogue.status.success(),
        "{}",
        String::from_utf8_lossy(&rogue.stderr)
    );
    let sent: Value = serde_json::from_slice(&rogue.stdout).unwrap_or_else(|e| panic!("{e}"));
    assert!(
        sent["cell"].as_u64() > Some(0),
        "the rogue sent nothing: {sent}"
    );
    let v = finish(orchestrator, &out_path, &log_path);
    let log = std::fs::read_to_string(&log_path).unwrap_or_default();
    // The results, refusals aside, are those of a run nobody interfered with.
    assert!(
        without_refusals(&v["runs"]) == without_refusals(&reference),
        "the runs under attack differ from those of inproc: {log}"
    );
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
    (v, log, sent)
}

#[test]
fn hostile_messages_are_refused_counted_and_change_nothing() {
    let args = [
        "--agents",
        "3",
        "--grid",
        "20x20",
        "--policy",
        "greedy-fee",
        "--runs",
        "300",
        "--seed",
        "9",
    ];
    let (v, _, sent) = under_attack(&args, &[], 3, 3000);
    // Issue 14: the command and control topics admit no other publisher, spurious wake-ups
    // happened, and every catch-up request of another version or run was answered with nothing.
    for kind in [
        "command_publisher_refused",
        "control_publisher_refused",
        "spurious_wakeup",
        "catchup_version",
        "catchup_run_id",
        "catchup_refused",
    ] {
        assert!(sent[kind].as_u64() > Some(0), "no {kind}: {sent}");
    }
    for kind in [
        "command_publisher_created",
        "control_publisher_created",
        "catchup_answered",
    ] {
        assert!(sent.get(kind).is_none(), "{kind}: {sent}");
    }
    let total = refusals(&v);
    for kind in [
        "version",
        "run_id",
        "uav_id",
        "cell",
        "duplicate_seq",
        "out_of_order_seq",
        "plan_length",
    ] {
        assert!(total[kind] > 0, "no {kind} refusal counted: {total:?}");
    }
}

/// Issue 32: with restarts, hostile messages stopped the experiment (4 of 4 tries of `--kill
/// 1@2min --restart-after 1min` with the rogue): a replayed reply of the killed process was
/// taken for its successor's answer ("UAV 1 broke the protocol: reply kind 3 while restarting"),
/// or a replayed peer message reached a resuming agent before its catch-up, which then skipped
/// the messages before it ("peer messages lost ... due=4 expected=5"). Under attack, each phase
/// of a restart refuses what is not its own: a process that forgets a run and resumes it (runs in
/// flight), a new process (one run at a time) that replays its journal, and one whose journal is
/// corrupt and rebuilds the run from the other UAVs.
#[test]
fn hostile_messages_during_kills_and_restarts_change_nothing() {
    let restarted = |v: &Value| -> usize {
        v["runs"].as_array().map_or(0, |r| {
            r.iter()
                .map(|r| r["restarted"].as_array().map_or(0, Vec::len))
                .sum()
        })
    };
    let args = [
        "--agents",
        "4",
        "--grid",
        "20x20",
        "--runs",
        "300",
        "--seed",
        "9",
        "--kill",
        "1@2min",
        "--restart-after",
        "1min",
    ];
    let (v, _, _) = under_attack(&args, &[], 4, 8000);
    assert!(restarted(&v) > 0, "nothing was restarted");
    assert!(refusals(&v).values().sum::<u64>() > 0, "nothing refused");

    let args = [
        "--agents",
        "4",
        "--grid",
        "12x12",
        "--policy",
        "greedy-fee",
        "--runs",
        "40",
        "--seed",
        "9",
        "--kill",
        "1@60s,2@100s",
        "--restart-after",
        "45s",
        "--in-flight",
        "1",
    ];
    let (v, _, _) = under_attack(&args, &[], 4, 8000);
    assert!(restarted(&v) > 0, "nothing was restarted");

    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let wrapper = corrupting_agent(dir.path(), "size / 2");
    let wrapper = wrapper.to_str().unwrap_or_default();
    let (v, log, _) = under_attack(&args, &["--agent-bin", wrapper], 4, 8000);
    assert!(restarted(&v) > 0, "nothing was restarted");
    assert!(
        log.contains("rebuilding the run from what the other UAVs hold"),
        "no run was rebuilt from the other UAVs: {log}"
    );
}

/// The standard output of `scripts/NAME` run on the binaries under test with `envs`; panics
/// with both outputs when it fails.
fn script_output(name: &str, envs: &[(&str, &str)]) -> String {
    let script = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../scripts")
        .join(name);
    let out = std::process::Command::new("bash")
        .arg(&script)
        .env("ARSON_BIN", arson_tests::arson_bin())
        .env("ARSON_AGENT_BIN", arson_tests::agent_bin())
        .envs(envs.iter().copied())
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", script.display()));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

#[test]
fn a_short_chaos_run_ends_every_run_and_leaves_nothing() {
    let stdout = script_output(
        "chaos.sh",
        &[("CHAOS_RUNS", "4"), ("CHAOS_NAME", &unique_name("chaos"))],
    );
    let last = stdout.lines().last().unwrap_or_default();
    let fields: std::collections::BTreeMap<&str, u64> = last
        .split(',')
        .filter_map(|kv| {
            let (k, v) = kv.trim().split_once('=')?;
            Some((k, v.parse().ok()?))
        })
        .collect();
    assert_eq!(fields.get("runs"), Some(&4), "{stdout}");
    assert_eq!(
        fields.get("found").copied().unwrap_or(0) + fields.get("censored").copied().unwrap_or(0),
        4,
        "{stdout}"
    );
    assert!(fields.get("kills").copied().unwrap_or(0) > 0, "{stdout}");
    assert_eq!(fields.get("hangs"), Some(&0), "{stdout}");
    assert_eq!(fields.get("leftovers"), Some(&0), "{stdout}");
}

#[test]
fn an_agent_that_fails_by_itself_ends_the_experiment_with_an_error_naming_it() {
    // A stand-in agent program: the real agent, ended after a moment, reporting failure (exit
    // code 1, as an agent does on an error), unlike a kill (a signal), which is a lost UAV. The
    // agent is told that the wrapper is its orchestrator (its parent), else it would leave at
    // once.
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let wrapper = dir.path().join("failing-agent.sh");
    let agent = arson_tests::agent_bin();
    std::fs::write(
        &wrapper,
        format!(
            "#!/bin/bash\nargs=(\"$@\")\nfor i in \"${{!args[@]}}\"; do\n  \
             [ \"${{args[$i]}}\" = --orchestrator-pid ] && args[$((i + 1))]=$$\ndone\n\
             {} \"${{args[@]}}\" &\nsleep 1\nkill -9 $!\nexit 1\n",
            agent.display()
        ),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let _ = std::process::Command::new("chmod")
        .args(["+x", wrapper.to_str().unwrap_or_default()])
        .status();
    let name = unique_name("failing");
    let out = arson_output(&[
        "run",
        "--agents",
        "2",
        "--runs",
        "10000000",
        "--ipc-name",
        &name,
        "--agent-bin",
        wrapper.to_str().unwrap_or_default(),
        "--json",
    ]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    // Regression (issue 14): when several agents failed, only the first was named.
    assert!(
        stderr.contains(
            "the agent processes of UAV 0 (exit status: 1), UAV 1 (exit status: 1) failed"
        ) || stderr.contains(
            "the agent processes of UAV 1 (exit status: 1), UAV 0 (exit status: 1) failed"
        ),
        "{stderr}"
    );
    // Regression (issue 14): the runs finished before the failure were thrown away (empty
    // stdout). They are written, with the reason.
    let v: Value = serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("no JSON on stdout ({e}): {stderr}"));
    let done = v["runs"].as_array().map_or(0, Vec::len);
    assert!(done > 0, "no finished run was written: {stderr}");
    assert_eq!(
        v["stopped"]["run"].as_u64(),
        Some(done as u64),
        "{}",
        v["stopped"]
    );
    assert_eq!(v["stopped"]["interrupted"].as_bool(), Some(false));
    assert!(
        v["stopped"]["reason"]
            .as_str()
            .is_some_and(|r| r.contains("UAV 0 (exit status: 1)")),
        "{}",
        v["stopped"]
    );
    assert!(
        stderr.contains(&format!("the experiment stopped at run {done} of 10000000")),
        "{stderr}"
    );
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());

    // A journal folder nobody can write to is refused before any agent starts.
    let file = dir.path().join("not-a-folder");
    std::fs::write(&file, b"").unwrap_or_else(|e| panic!("{e}"));
    let out = arson_output(&[
        "run",
        "--runs",
        "1",
        "--ipc-name",
        &unique_name("badjournal"),
        "--journal-dir",
        file.to_str().unwrap_or_default(),
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("cannot use journal folder"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A greedy-fee experiment of 3 agent processes named `name` with `extra` options, whose UAV 1
/// is sent `signal` (`kill -SIGNAL`) as soon as the fleet is ready and the runs are under way
/// (a UAV that fails while the fleet starts fails the start, naming it). Returns the JSON, the
/// log and UAV 1's process id.
fn uav_1_signalled_once_ready(
    name: &str,
    dir: &Path,
    extra: &[&str],
    signal: &str,
) -> (Value, String, u32) {
    let (out, out_path, log, log_path) = output_files(dir);
    let mut cmd = arson_command();
    cmd.args(["run", "--agents", "3", "--policy", "greedy-fee"])
        .args(extra)
        .args(["--ipc-name", name, "--json"])
        .stdout(out)
        .stderr(log);
    cmd.env("RUST_LOG", "arson_orchestrator=info");
    let orchestrator = Guard::spawn(cmd);
    let pid = orchestrator.pid();
    assert!(eventually(Duration::from_secs(30), || {
        std::fs::read_to_string(&log_path).is_ok_and(|l| l.contains("agent processes ready"))
    }));
    let uav1 = pid_of_uav(&children_of(pid), 1);
    let _ = std::process::Command::new("kill")
        .args([format!("-{signal}"), uav1.to_string()])
        .status();
    let v = finish(orchestrator, &out_path, &log_path);
    (
        v,
        std::fs::read_to_string(&log_path).unwrap_or_default(),
        uav1,
    )
}

/// Regression (issue 14): a hung agent (SIGSTOP) ended the whole experiment after
/// `--ipc-timeout-s` ("UAV 1 did not answer within 3s", exit 1) and threw away every finished
/// run. It is now a lost UAV: killed, recorded as hung, restarted when `--restart-after` says
/// so, and the experiment goes on to its last run. With runs in flight (issue 31) the hung
/// process held the UAV in each of them: it is lost in each (at most K runs), and each brings
/// it back 60 s after its own loss, in one new process.
#[test]
fn a_hung_agent_is_killed_and_lost_and_the_experiment_goes_on() {
    for in_flight in ["1", "4"] {
        let name = unique_name("hung");
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        // The wait is long enough that a busy machine (the suite runs tests side by side) hangs
        // nobody else; the stopped agent is waited for that long once.
        let runs = [
            "--runs",
            "400",
            "--restart-after",
            "60s",
            "--ipc-timeout-s",
            "5",
            "--in-flight",
            in_flight,
        ];
        let (v, _, uav1) = uav_1_signalled_once_ready(&name, dir.path(), &runs, "STOP");
        let tag = format!("{in_flight} in flight");
        assert_eq!(v["runs"].as_array().map(Vec::len), Some(400), "{tag}");
        assert!(v.get("stopped").is_none(), "{tag}: {}", v["stopped"]);
        let incidents = v["incidents"].as_array().cloned().unwrap_or_default();
        assert_eq!(incidents.len(), 1, "{tag}: {incidents:?}");
        assert_eq!(incidents[0]["uav"].as_u64(), Some(1));
        assert_eq!(incidents[0]["kind"].as_str(), Some("hung"));
        let run = incidents[0]["run"].as_u64().unwrap_or(u64::MAX) as usize;
        let losing: Vec<usize> = (0..400)
            .filter(|&r| {
                v["runs"][r]["lost"]
                    .as_array()
                    .is_some_and(|l| l.iter().any(|u| u["uav"] == 1))
            })
            .collect();
        let k: usize = in_flight.parse().unwrap_or(1);
        assert!(
            losing.contains(&run) && losing.len() <= k,
            "{tag}: UAV 1 lost in runs {losing:?}, the incident is of run {run}"
        );
        assert!(
            losing.iter().all(|&r| r >= run && r < run + k),
            "{tag}: UAV 1 lost in runs {losing:?}, not all in flight with run {run}"
        );
        for &r in &losing {
            let record = &v["runs"][r];
            let lost_t_s = record["lost"]
                .as_array()
                .and_then(|l| l.iter().find(|u| u["uav"] == 1))
                .and_then(|u| u["t_s"].as_f64())
                .unwrap_or(f64::NAN);
            // Back 60 s after its loss, if the run lasted that long.
            let back = record["restarted"]
                .as_array()
                .is_some_and(|r| r.iter().any(|u| u["uav"] == 1));
            let lasted = record["search_time_s"].as_f64().unwrap_or(0.0) > lost_t_s + 60.0;
            assert_eq!(back, lasted, "{tag}, run {r}: {record}");
        }
        assert!(
            !arson_tests::ipc::is_running(uav1),
            "{tag}: the hung process was not killed"
        );
        assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new(), "{tag}");
    }
}

/// Issue 14: an agent that dies of SIGSEGV (or SIGBUS, SIGABRT) is a crash, a bug or damaged
/// shared memory, not a fault injection: the UAV is lost like any other, and the crash is
/// named in the JSON and warned about in the summary, apart from the lost UAVs.
///
/// UAV 1's agent is sent SIGABRT (a SIGSEGV sent by `kill` is taken once by the Rust runtime's
/// stack-overflow handler) as soon as the fleet is ready, as the hung agent above is stopped:
/// the crash lands while the runs are under way on a slow machine or a fast one. (It was sent by
/// a wrapper a second after the agent started, and 8000 runs, 63 s here, made sure the
/// experiment was still going then: issue 30.)
#[test]
fn an_agent_that_crashes_is_reported_as_a_crash_not_as_a_lost_uav_only() {
    let name = unique_name("crash");
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (v, stderr, _) = uav_1_signalled_once_ready(&name, dir.path(), &["--runs", "1000"], "ABRT");
    assert!(stderr.contains("crashed (SIGABRT)"), "{stderr}");
    assert_eq!(v["runs"].as_array().map(Vec::len), Some(1000));
    assert!(v.get("stopped").is_none(), "{}", v["stopped"]);
    let incidents = v["incidents"].as_array().cloned().unwrap_or_default();
    assert_eq!(incidents.len(), 1, "{incidents:?}");
    assert_eq!(incidents[0]["kind"].as_str(), Some("crashed"));
    assert_eq!(incidents[0]["uav"].as_u64(), Some(1));
    assert!(
        incidents[0]["detail"]
            .as_str()
            .is_some_and(|d| d.starts_with("SIGABRT")),
        "{incidents:?}"
    );
    // The run it is reported for lost the UAV (also when the crash was found during that run's
    // last decisions: a regression of stop 22's CI), unless it was found between two runs.
    let run_of = incidents[0]["run"].as_u64().unwrap_or(u64::MAX) as usize;
    let between_runs = incidents[0]["detail"]
        .as_str()
        .is_some_and(|d| d.contains(&format!("found before run {run_of} started")));
    assert!(
        between_runs
            || v["runs"][run_of]["lost"]
                .as_array()
                .is_some_and(|l| l.iter().any(|u| u["uav"] == 1)),
        "{incidents:?} {}",
        v["runs"][run_of]
    );
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
}

/// Regression (issue 14): a journal corrupted mid-file made its restart impossible ("the journal
/// holds 13 decisions, the orchestrator saw 26 complete"), although the other UAVs held the
/// evidence. Every restart here finds its journal with eight bytes overwritten halfway; the run
/// is rebuilt from what the other UAVs hold, with the results and traces of the in-process
/// engine (perfect channel).
#[test]
fn a_restart_whose_journal_is_corrupt_mid_file_rebuilds_from_the_other_uavs() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let wrapper = corrupting_agent(dir.path(), "size / 2");
    let args = RESTARTS_IN_EVERY_RUN;
    let (inproc, inproc_events) = traced(&args, "inproc", dir.path());
    let name = unique_name("corrupt");
    let trace = dir.path().join("ipc.jsonl");
    let mut all = vec!["run"];
    all.extend_from_slice(&args);
    all.extend([
        "--json",
        "--trace",
        trace.to_str().unwrap_or_default(),
        "--ipc-name",
        &name,
        "--agent-bin",
        wrapper.to_str().unwrap_or_default(),
    ]);
    let out = arson_output(&all);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("corrupted "),
        "no journal was corrupted: {stderr}"
    );
    assert!(
        stderr.contains("rebuilding the run from what the other UAVs hold"),
        "{stderr}"
    );
    let ipc: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(ipc["runs"], inproc["runs"]);
    assert_eq!(events(&trace), inproc_events, "traces differ");
    let restarted: usize = ipc["runs"].as_array().map_or(0, |r| {
        r.iter()
            .map(|r| r["restarted"].as_array().map_or(0, Vec::len))
            .sum()
    });
    assert!(restarted > 0, "nothing was restarted");
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
}

/// `scripts/soak.sh` (issue 32), shortened: 24 s of M = 4 with an agent killed every 2 s. Every
/// check of the hour-long soak passes (the experiment ends only by its Ctrl-C, memory flat,
/// nothing left).
#[test]
fn a_short_soak_passes_every_check() {
    let stdout = script_output(
        "soak.sh",
        &[
            ("SOAK_SECONDS", "24"),
            ("SOAK_AGENTS", "4"),
            ("SOAK_KILL_EVERY_S", "2"),
            ("SOAK_NAME", &unique_name("soak")),
        ],
    );
    let last = stdout.lines().last().unwrap_or_default();
    assert!(last.ends_with("verdict=ok"), "{stdout}");
    let kills: u64 = last
        .split(", ")
        .find_map(|kv| kv.strip_prefix("kills="))
        .and_then(|n| n.parse().ok())
        .unwrap_or(0);
    assert!(kills >= 5, "{stdout}");
}
