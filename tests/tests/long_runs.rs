//! Issue 14, item 2: a long run under real agent processes keeps its journals and its agents
//! bounded (checkpoints, and the orchestrator's keep-from mark), and its restarts, from a
//! checkpoint and even from a damaged journal, give the in-process engine's results.

use std::path::Path;

use arson_agents::journal::{self, Record};
use arson_protocol::orchestrator_to_agent::checkpoint_every;
use arson_tests::arson_bin;
use arson_tests::ipc::{arson_output, corrupting_agent, leftovers, unique_name};
use arson_tests::trace::events;
use serde_json::Value;

/// Twelve hours of a sensor that tells nothing (no cell is ever confirmed): about 9 600
/// decisions a UAV, nine checkpoints (one every 1 024 at M = 4), three losses with restarts.
const LONG: [&str; 18] = [
    "--agents",
    "4",
    "--grid",
    "10x10",
    "--ptp",
    "0.500001",
    "--pfp",
    "0.5",
    "--max-time-h",
    "12",
    "--runs",
    "1",
    "--seed",
    "5",
    "--kill",
    "1@3h,2@5h,1@8h",
    "--restart-after",
    "10min",
];

/// `arson run LONG EXTRA --json --trace DIR/TAG.jsonl`: its JSON, trace and stderr.
fn run(dir: &Path, tag: &str, extra: &[&str]) -> (Value, Vec<Value>, String) {
    let trace = dir.join(format!("{tag}.jsonl"));
    let mut all = vec!["run"];
    all.extend_from_slice(&LONG);
    all.extend_from_slice(extra);
    all.extend(["--json", "--trace", trace.to_str().unwrap_or_default()]);
    let out = arson_output(&all);
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    assert!(out.status.success(), "{tag}: {stderr}");
    let json: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}"));
    (json, events(&trace), stderr)
}

fn decisions_of(events: &[Value], uav: u64) -> usize {
    events
        .iter()
        .filter(|e| e["type"] == "decision" && e["uav"] == uav)
        .count()
}

#[test]
fn a_long_run_keeps_its_journals_bounded_and_restarts_from_checkpoints() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (inproc, inproc_events, _) = run(dir.path(), "inproc", &["--transport", "inproc"]);
    let kept = dir.path().join("journals");
    let name = unique_name("long");
    let (ipc, ipc_events, stderr) = run(
        dir.path(),
        "ipc",
        &[
            "--transport",
            "ipc",
            "--ipc-name",
            &name,
            "--journal-dir",
            kept.to_str().unwrap_or_default(),
        ],
    );
    assert_eq!(ipc["runs"], inproc["runs"], "{stderr}");
    assert_eq!(ipc_events, inproc_events, "traces differ");
    assert_eq!(
        ipc["runs"][0]["restarted"].as_array().map(Vec::len),
        Some(3)
    );
    let every = checkpoint_every(4);
    assert!(
        decisions_of(&ipc_events, 0) as u64 > 8 * every,
        "the run is too short to checkpoint often"
    );
    for uav in 0..4 {
        let path = journal::journal_path(&kept, uav);
        let bytes = std::fs::metadata(&path).map_or(0, |m| m.len());
        // A run start, two checkpoints (the newer one with the messages kept for others:
        // about 2 x 1 024 decisions of 4 UAVs, 2 messages each, some 40 bytes a message) and
        // at most 1 024 decisions with what was heard between them (about 300 kB). Without
        // checkpoints this journal held every message of the run: 2.4 MB.
        assert!(
            bytes < 1_200_000,
            "{} holds {bytes} bytes: not bounded by the checkpoints",
            path.display()
        );
        let read = journal::read(&path).unwrap_or_else(|e| panic!("{e}"));
        let checkpoints = read
            .records
            .iter()
            .filter(|r| matches!(r, Record::Checkpoint { .. }))
            .count();
        assert_eq!(checkpoints, 2, "{}", path.display());
        assert_eq!(read.skipped_bytes, 0);
    }
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
}

/// A restart late in a long run whose journal is damaged, in its newer checkpoint or in the
/// records after it: the last whole checkpoint restores, the rest is rebuilt from what the
/// other UAVs still hold (their keep-from mark leaves them the messages since the older
/// checkpoint), with the in-process results.
#[test]
fn a_damaged_journal_late_in_a_long_run_rebuilds_from_its_last_whole_checkpoint() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (inproc, inproc_events, _) = run(dir.path(), "inproc", &["--transport", "inproc"]);
    for seek in ["size / 2", "size - 200"] {
        let wrapper = corrupting_agent(dir.path(), seek);
        let name = unique_name("longc");
        let (ipc, ipc_events, stderr) = run(
            dir.path(),
            "ipc-corrupt",
            &[
                "--transport",
                "ipc",
                "--ipc-name",
                &name,
                "--agent-bin",
                wrapper.to_str().unwrap_or_default(),
            ],
        );
        assert!(stderr.contains("corrupted "), "{seek}: {stderr}");
        assert!(
            stderr.contains("rebuilding the run from what the other UAVs hold"),
            "{seek}: {stderr}"
        );
        assert_eq!(ipc["runs"], inproc["runs"], "{seek}: {stderr}");
        assert_eq!(ipc_events, inproc_events, "{seek}: traces differ");
        assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
    }
}

/// Each process of a 24-hour run (about 19 000 decisions a UAV) within 96 MiB of address space,
/// and no UAV lost but the three the schedule kills. The bug it guards: without the keep-from
/// mark every agent kept every message of the run for catch-ups (some 150 000 in 24 hours, about
/// 40 MB). The bound does not depend on the length (the fixed code ran 20 and 60 hours in 72 MiB
/// but not in 68), so the run is 24 hours, not the 60 it was (issue 30: 42-82 s of the suite).
/// With the mark ignored by the agent (the code before the fix, patched in and reverted), this
/// run's agents aborted ("memory allocation of 2242426 bytes failed") from the eighth hour on and
/// again after each restart, while the experiment itself still ended with exit 0: hence the
/// check of `lost`, which then listed 158 losses instead of 3.
#[test]
fn every_process_of_a_long_run_fits_in_bounded_memory() {
    let name = unique_name("longm");
    let mut args: Vec<String> = vec!["run".into()];
    args.extend(LONG.iter().map(|a| a.to_string()));
    let at = args.iter().position(|a| a == "12").unwrap_or(0);
    args[at] = "24".into();
    args.extend(
        ["--transport", "ipc", "--ipc-name", &name, "--json"]
            .iter()
            .map(|a| a.to_string()),
    );
    let quoted: Vec<String> = std::iter::once(arson_bin().display().to_string())
        .chain(args)
        .map(|a| format!("'{a}'"))
        .collect();
    let script = format!(
        "ulimit -v {}; exec timeout 300 {}",
        96 * 1024,
        quoted.join(" ")
    );
    let out = std::process::Command::new("sh")
        .args(["-c", &script])
        .env("ARSON_AGENT_BIN", arson_tests::agent_bin())
        .output()
        .unwrap_or_else(|e| panic!("cannot start sh: {e}"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(!stderr.contains("crashed"), "{stderr}");
    let json: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}"));
    let run = &json["runs"][0];
    assert_eq!(run["censored"], true, "{run}");
    let lost: Vec<(f64, u64)> = run["lost"]
        .as_array()
        .unwrap_or_else(|| panic!("no lost list: {run}"))
        .iter()
        .map(|l| {
            (
                l["t_s"].as_f64().unwrap_or(-1.0),
                l["uav"].as_u64().unwrap_or(99),
            )
        })
        .collect();
    // 1@3h, 2@5h, 1@8h of LONG, and no other.
    assert_eq!(
        lost,
        vec![(10_800.0, 1), (18_000.0, 2), (28_800.0, 1)],
        "{stderr}"
    );
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
}

/// Issue 32: a live journal removed from outside (a tmp reaper, a clean-up of its folder)
/// stopped the experiment at once, even with no kill ("journal DIR/uav-1.journal: No such file
/// or directory"). Now each agent finds its journal gone within a few decisions and writes it
/// again from a checkpoint; the experiment goes on, and the restarts after it replay the
/// journals written again (none has to rebuild its run from the other UAVs).
#[test]
fn a_journal_folder_removed_during_a_run_is_written_again_and_the_run_goes_on() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (inproc, _, _) = run(dir.path(), "inproc", &["--transport", "inproc"]);
    let kept = dir.path().join("journals");
    let name = unique_name("vanish");
    let mut cmd = arson_tests::ipc::arson_command();
    cmd.arg("run")
        .args(LONG)
        .args(["--transport", "ipc", "--ipc-name", &name, "--json"])
        .args(["--journal-dir", kept.to_str().unwrap_or_default()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped());
    let orchestrator = arson_tests::ipc::Guard::spawn(cmd);
    let journals: Vec<_> = (0..4)
        .map(|uav| journal::journal_path(&kept, uav))
        .collect();
    let written = |p: &Path| std::fs::metadata(p).is_ok_and(|m| m.len() > 0);
    assert!(
        arson_tests::ipc::eventually(std::time::Duration::from_secs(30), || journals
            .iter()
            .all(|p| written(p))),
        "the journals never appeared"
    );
    std::fs::remove_dir_all(&kept).unwrap_or_else(|e| panic!("{e}"));
    // Written again before the first loss (3 h of simulated time, some seconds here).
    let (ipc, stderr) =
        orchestrator.finished_json_and_log(std::time::Duration::from_secs(300), "vanish");
    assert_eq!(ipc["runs"], inproc["runs"], "{stderr}");
    assert!(
        stderr.contains("written again from a checkpoint"),
        "no agent found its journal gone: {stderr}"
    );
    assert!(
        !stderr.contains("rebuilding the run from what the other UAVs hold"),
        "a restart found no journal: {stderr}"
    );
    assert_eq!(
        ipc["runs"][0]["restarted"].as_array().map(Vec::len),
        Some(3)
    );
    for p in &journals {
        assert!(written(p), "{} was not written again", p.display());
    }
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
}
