//! The channel between UAVs (MODEL section 7): its contracts, and the multi-process engine (real
//! `arson-agent` processes, each applying the channel in its own radio) giving the in-process
//! engine's results under every setting.

use std::collections::BTreeMap;
use std::path::Path;

use arson_tests::ipc::{arson_output, leftovers, runs_of, unique_name};
use arson_tests::trace::sample_term;
use serde_json::Value;

fn traced(args: &[&str], dir: &Path, tag: &str) -> (Value, Vec<Value>) {
    let trace = dir.join(format!("{tag}.jsonl"));
    let mut all = vec!["run", "--transport", "inproc", "--json", "--trace"];
    let t = trace.to_str().unwrap_or_default().to_string();
    all.push(&t);
    all.extend_from_slice(args);
    let out = arson_output(&all);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let json: Value = serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}"));
    let events = std::fs::read_to_string(&trace)
        .unwrap_or_else(|e| panic!("{e}"))
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}")))
        .collect();
    (json, events)
}

/// The `runs` of a traced in-process run of 3 UAVs with `runs` runs and `extra` options.
fn runs_of_3(runs: &str, extra: &[&str], dir: &Path, tag: &str) -> Vec<Value> {
    let mut args = vec!["--agents", "3", "--runs", runs];
    args.extend_from_slice(extra);
    let (v, _) = traced(&args, dir, tag);
    v["runs"].as_array().cloned().unwrap_or_default()
}

/// Each decision's belief holds exactly the samples of its own UAV: nothing was shared.
fn every_uav_holds_only_its_own_samples(events: &[Value]) -> usize {
    let mut a = 0;
    let mut own: BTreeMap<u64, u64> = BTreeMap::new();
    let mut checked = 0;
    for e in events {
        match e["type"].as_str() {
            Some("start") => {
                a = e["grid"]["a"].as_u64().unwrap_or(0);
                own.clear();
            }
            Some("decision") => {
                let uav = e["uav"].as_u64().unwrap_or(0);
                let d = own.entry(uav).or_insert(0);
                if let Some(term) = sample_term(e, a) {
                    *d = d.wrapping_add(term);
                }
                assert_eq!(e["belief_digest"].as_u64(), Some(*d), "{e}");
                checked += 1;
            }
            _ => {}
        }
    }
    checked
}

#[test]
fn no_delivery_gives_m_independent_uavs() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let base = ["--agents", "3", "--runs", "20", "--seed", "4"];
    for (tag, limit) in [("drop", ["--drop", "1"]), ("range", ["--range-m", "0"])] {
        let mut args = base.to_vec();
        args.extend(limit);
        args.extend(["--policy", "greedy"]);
        let (greedy, events) = traced(&args, dir.path(), tag);
        assert!(every_uav_holds_only_its_own_samples(&events) > 60, "{tag}");
        // Without plans future evidence estimation has nothing to estimate: greedy-fee is greedy.
        let mut fee_args = base.to_vec();
        fee_args.extend(limit);
        fee_args.extend(["--policy", "greedy-fee"]);
        let (fee, _) = traced(&fee_args, dir.path(), &format!("{tag}-fee"));
        assert_eq!(fee["runs"], greedy["runs"], "{tag}");
    }
    // And sharing helps: the perfect channel finds fires sooner on average.
    let mut perfect = vec!["--agents", "3", "--runs", "200", "--seed", "4"];
    perfect.extend(["--policy", "greedy"]);
    let mut none = perfect.clone();
    none.extend(["--drop", "1"]);
    let mean = |v: &Value| {
        v["summary"]["mean_search_time_s"]
            .as_f64()
            .unwrap_or(f64::NAN)
    };
    let (p, _) = traced(&perfect, dir.path(), "perfect");
    let (n, _) = traced(&none, dir.path(), "none");
    assert!(mean(&p) < mean(&n), "{} vs {}", mean(&p), mean(&n));
}

#[test]
fn latency_delays_evidence_and_drops_are_keyed_per_link() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let args = ["--agents", "3", "--runs", "10", "--latency-s", "30"];
    let (_, events) = traced(&args, dir.path(), "latency");
    // A decision holds its own samples and the others' sent at least 30 s before it.
    let mut a = 0;
    let mut samples: Vec<(f64, u64, u64)> = Vec::new();
    for e in &events {
        match e["type"].as_str() {
            Some("start") => {
                a = e["grid"]["a"].as_u64().unwrap_or(0);
                samples.clear();
            }
            Some("decision") => {
                let t = e["t_s"].as_f64().unwrap_or(0.0);
                let uav = e["uav"].as_u64().unwrap_or(0);
                if let Some(term) = sample_term(e, a) {
                    samples.push((t, uav, term));
                }
                let expected = samples
                    .iter()
                    .filter(|(ts, u, _)| *u == uav || *ts + 30.0 <= t)
                    .fold(0u64, |d, (_, _, term)| d.wrapping_add(*term));
                assert_eq!(e["belief_digest"].as_u64(), Some(expected), "{e}");
            }
            _ => {}
        }
    }
    // The same seed and drop probability give the same runs; another drop probability others.
    let (a1, _) = traced(
        &["--agents", "3", "--runs", "10", "--drop", "0.5"],
        dir.path(),
        "d1",
    );
    let (a2, _) = traced(
        &["--agents", "3", "--runs", "10", "--drop", "0.5"],
        dir.path(),
        "d2",
    );
    assert_eq!(a1["runs"], a2["runs"]);
    assert_eq!(a1["config"]["drop"], 0.5);
}

/// `arson run` with `args` under both engines: the same `runs`, and nothing left behind.
fn ipc_equals_inproc(args: &[&str], tag: &str) -> Value {
    let name = unique_name(tag);
    let mut base = vec!["run", "--json"];
    base.extend_from_slice(args);
    let mut ipc = base.clone();
    ipc.extend_from_slice(&["--transport", "ipc", "--ipc-name", &name]);
    let mut inproc = base;
    inproc.extend_from_slice(&["--transport", "inproc"]);
    let ipc_runs = runs_of(&arson_output(&ipc));
    let inproc_runs = runs_of(&arson_output(&inproc));
    assert!(
        ipc_runs.as_array().is_some_and(|r| !r.is_empty()),
        "{tag}: no runs"
    );
    assert_eq!(
        ipc_runs, inproc_runs,
        "{tag} {args:?}: ipc and inproc differ"
    );
    assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new(), "{tag}");
    ipc_runs
}

fn total(runs: &Value, key: &str) -> u64 {
    runs.as_array()
        .map(|r| {
            r.iter()
                .map(|r| r["messages"][key].as_u64().unwrap_or(0))
                .sum()
        })
        .unwrap_or(0)
}

/// Drop, range and latency at once.
const COMBINED: &str = "--drop 0.2 --range-m 400 --latency-s 7.5";

#[test]
fn ipc_equals_inproc_under_every_channel_setting() {
    let all = format!("{COMBINED} --bandwidth 0.3");
    let settings = [
        ("drop", "--drop 0.3"),
        ("none", "--drop 1"),
        ("range", "--range-m 250"),
        ("latency", "--latency-s 20"),
        ("bandwidth", "--bandwidth 0.1 --bandwidth-queue 2"),
        ("all", all.as_str()),
    ];
    // odds-time-claim and odds-time-pair: the claims they use are those their radio delivered.
    for policy in ["greedy", "greedy-fee", "odds-time-claim", "odds-time-pair"] {
        for (tag, limit) in settings {
            let mut args = vec!["--policy", policy, "--agents", "4", "--runs", "4"];
            args.extend(limit.split_whitespace());
            let runs = ipc_equals_inproc(&args, tag);
            // Every setting does something, so equal results are not equal by doing nothing.
            let key = match tag {
                "drop" | "none" | "range" | "all" => "dropped",
                "latency" => "delayed",
                _ => "queued",
            };
            assert!(total(&runs, key) > 0, "{policy} {tag}: nothing {key}");
        }
    }
    // The planned policy, whose plans run far ahead, under the combined limits.
    let mut args = vec!["--policy", "planned-fee", "--agents", "3", "--runs", "2"];
    args.extend(["--pso-iterations", "20"]);
    args.extend(COMBINED.split_whitespace());
    ipc_equals_inproc(&args, "planned");
}

#[test]
fn a_restarted_uav_catches_up_through_its_radio() {
    // The restarted agent replays its journal and asks the others for what it missed; what it
    // gets goes through the channel as if it had been there.
    let runs = ipc_equals_inproc(
        &[
            "--policy",
            "greedy-fee",
            "--agents",
            "4",
            "--runs",
            "3",
            "--kill",
            "1@40s,2@90s",
            "--restart-after",
            "25s",
            "--drop",
            "0.3",
            "--range-m",
            "500",
            "--latency-s",
            "12",
        ],
        "restart",
    );
    let restarted: usize = runs
        .as_array()
        .map(|r| {
            r.iter()
                .map(|r| r["restarted"].as_array().map_or(0, Vec::len))
                .sum()
        })
        .unwrap_or(0);
    assert!(restarted > 0, "no restart happened");
}

#[test]
fn bad_channel_values_are_refused() {
    for (flag, bad) in [
        ("--drop", "1.5"),
        ("--range-m", "-1"),
        ("--latency-s", "inf"),
    ] {
        let out = arson_output(&["run", "--transport", "inproc", flag, bad]);
        assert_eq!(out.status.code(), Some(2), "{flag} {bad}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(&flag[2..]),
            "{flag}"
        );
    }
}

#[test]
fn each_run_counts_what_the_channel_did_with_the_messages() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let counts = |extra: &[&str], tag: &str| -> Vec<[u64; 4]> {
        runs_of_3("10", extra, dir.path(), tag)
            .iter()
            .map(|r| {
                let m = &r["messages"];
                ["sent", "delivered", "dropped", "delayed"].map(|k| m[k].as_u64().unwrap_or(0))
            })
            .collect()
    };
    for [sent, delivered, dropped, delayed] in counts(&[], "perfect") {
        assert!(
            sent > 0 && dropped == 0 && delayed == 0,
            "{sent} {dropped} {delayed}"
        );
        // What is not delivered was still queued for a receiver's next decision at the end.
        assert!(delivered > 0 && delivered <= sent, "{delivered} of {sent}");
    }
    for [sent, delivered, dropped, delayed] in counts(&["--drop", "1"], "all-dropped") {
        assert!(sent > 0 && dropped == sent && delivered == 0 && delayed == 0);
    }
    let late = counts(&["--latency-s", "30"], "late");
    for [sent, delivered, dropped, delayed] in &late {
        assert!(delayed == delivered && *dropped == 0 && delivered <= sent);
    }
    let (sent, delivered) = late.iter().fold((0, 0), |(s, d), c| (s + c[0], d + c[1]));
    assert!(delivered > 0 && delivered < sent, "{delivered} of {sent}");
    let half = counts(&["--drop", "0.5"], "half");
    let (sent, dropped) = half.iter().fold((0, 0), |(s, d), c| (s + c[0], d + c[2]));
    let share = dropped as f64 / sent as f64;
    assert!((0.4..0.6).contains(&share), "{share}");
}

#[test]
fn future_evidence_estimation_avoids_looking_where_another_uav_just_looked() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let looks = |extra: &[&str], tag: &str| -> u64 {
        runs_of_3("50", extra, dir.path(), tag)
            .iter()
            .map(|r| r["duplicate_looks"].as_u64().unwrap_or(0))
            .sum()
    };
    let (alone, _) = traced(&["--runs", "20"], dir.path(), "one");
    assert!(
        alone["runs"]
            .as_array()
            .unwrap_or_else(|| panic!("runs"))
            .iter()
            .all(|r| r["duplicate_looks"] == 0),
        "one UAV cannot look twice with another"
    );
    // Shared evidence draws greedy UAVs to the same promising cells; announced plans keep
    // greedy-fee UAVs apart (measured: 2985 against 69 duplicate looks in these 50 runs).
    let greedy = looks(&["--policy", "greedy"], "greedy");
    let fee = looks(&["--policy", "greedy-fee"], "fee");
    assert!(fee * 5 < greedy, "greedy-fee {fee} vs greedy {greedy}");
}

#[test]
fn a_bandwidth_limit_queues_broadcasts_and_drops_what_overflows_the_queue() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let totals = |extra: &[&str], tag: &str| -> BTreeMap<String, u64> {
        let mut t = BTreeMap::new();
        for r in runs_of_3("10", extra, dir.path(), tag) {
            for (k, v) in r["messages"].as_object().cloned().unwrap_or_default() {
                *t.entry(k).or_insert(0) += v.as_u64().unwrap_or(0);
            }
        }
        t
    };
    // One broadcast per 20 s of simulation time, one waiting at most.
    let t = totals(&["--bandwidth", "0.05", "--bandwidth-queue", "1"], "narrow");
    assert!(t["queued"] > 0 && t["queue_dropped"] > 0, "{t:?}");
    assert_eq!(t["dropped"], 0, "{t:?}");
    assert!(t["delayed"] > 0 && t["delayed"] <= t["delivered"], "{t:?}");
    // A wide queue drops nothing; every broadcast waits behind the one before it.
    let t = totals(
        &["--bandwidth", "0.05", "--bandwidth-queue", "100000"],
        "wide",
    );
    assert_eq!(t["queue_dropped"], 0, "{t:?}");
    assert!(t["queued"] > 0, "{t:?}");
    // Unlimited: nothing waits.
    let t = totals(&[], "unlimited");
    assert_eq!((t["queued"], t["queue_dropped"]), (0, 0), "{t:?}");
    for (flag, bad) in [("--bandwidth", "0"), ("--bandwidth-queue", "0")] {
        let out = arson_output(&["run", "--transport", "inproc", flag, bad]);
        assert_eq!(out.status.code(), Some(2), "{flag} {bad}");
    }
}

#[test]
fn the_perfect_channel_ends_with_equal_beliefs_and_no_channel_with_apart_ones() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let spread = |extra: &[&str], tag: &str| -> Vec<(f64, u64)> {
        let mut args = vec!["--policy", "greedy-fee"];
        args.extend_from_slice(extra);
        runs_of_3("20", &args, dir.path(), tag)
            .iter()
            .map(|r| {
                let s = &r["belief_spread"];
                (
                    s["max_log_odds_gap"].as_f64().unwrap_or(f64::NAN),
                    s["confirmation_disagreements"].as_u64().unwrap_or(u64::MAX),
                )
            })
            .collect()
    };
    // Everything shared at once: every UAV holds every sample, the confirming one included.
    assert!(spread(&[], "perfect").iter().all(|&s| s == (0.0, 0)));
    // Nothing shared: each UAV knows only its own samples, so the finder alone has confirmed.
    let alone = spread(&["--drop", "1"], "alone");
    assert!(
        alone
            .iter()
            .all(|&(gap, disagree)| gap > 0.0 && disagree >= 1),
        "{alone:?}"
    );
    // Late messages: the last samples have not reached the others when the search ends.
    let late = spread(&["--latency-s", "30"], "late");
    assert!(late.iter().all(|&(gap, _)| gap > 0.0), "{late:?}");
}

/// With latency the orchestrator dispatches arrivals closer than the lookahead to their agent
/// processes at once; the results are those of one decision at a time, in both engines.
#[test]
fn the_lookahead_changes_no_result() {
    let cases: [(&str, &str); 3] = [
        (
            "lat",
            "--policy greedy-fee --agents 6 --runs 4 --latency-s 10 --drop 0.2",
        ),
        (
            "faults",
            "--policy greedy-fee --agents 5 --runs 3 --latency-s 30 --range-m 600 --kill 2@50s,4@50s \
             --restart-after 20s",
        ),
        (
            "queue",
            "--policy planned-fee --agents 4 --runs 2 --pso-iterations 15 --latency-s 4 \
             --bandwidth 0.2 --bandwidth-queue 3",
        ),
    ];
    for (tag, args) in cases {
        let args: Vec<&str> = args.split_whitespace().collect();
        let batched = ipc_equals_inproc(&args, tag);
        let mut lockstep = args.clone();
        lockstep.push("--lockstep");
        let one_at_a_time = ipc_equals_inproc(&lockstep, &format!("{tag}-lockstep"));
        assert_eq!(
            batched, one_at_a_time,
            "{tag}: the lookahead changed a result"
        );
    }
}
