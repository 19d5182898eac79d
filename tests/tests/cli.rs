//! `arson run` as a user calls it: the real binary, its JSON schema, its refusals, determinism.

use std::process::{Command, Output};

use arson_tests::arson_bin;
use serde_json::Value;

fn arson(args: &[&str], threads: Option<usize>) -> Output {
    let mut cmd = Command::new(arson_bin());
    cmd.args(args);
    if let Some(n) = threads {
        cmd.env("RAYON_NUM_THREADS", n.to_string());
    }
    cmd.output()
        .unwrap_or_else(|e| panic!("cannot start arson: {e}"))
}

fn json_of(args: &[&str]) -> Value {
    let out = arson(args, None);
    assert!(
        out.status.success(),
        "arson {args:?} failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("not JSON: {e}"))
}

fn keys(v: &Value) -> Vec<String> {
    let mut k: Vec<String> = v
        .as_object()
        .map(|o| o.keys().cloned().collect())
        .unwrap_or_default();
    k.sort();
    k
}

#[test]
fn json_follows_the_schema_for_every_policy() {
    for policy in [
        "psychic",
        "random",
        "coverage",
        "greedy",
        "greedy-fee",
        "planned",
        "planned-fee",
    ] {
        let v = json_of(&[
            "run", "--policy", policy, "--agents", "3", "--runs", "6", "--json", "--seed", "4",
        ]);
        assert_eq!(keys(&v), ["arson", "config", "runs", "summary"], "{policy}");
        let config = &v["config"];
        assert_eq!(config["policy"], policy);
        assert_eq!(config["agents"], 3);
        for key in [
            "grid",
            "cell-m",
            "speed",
            "circle-m",
            "ptp",
            "pfp",
            "prior",
            "p-sure",
            "fires",
            "plan-len",
            "runs",
            "seed",
            "max-time-h",
            "transport",
        ] {
            assert!(config.get(key).is_some(), "config lacks {key}");
        }
        let runs = v["runs"]
            .as_array()
            .unwrap_or_else(|| panic!("runs is not an array"));
        assert_eq!(runs.len(), 6);
        for (i, r) in runs.iter().enumerate() {
            for key in [
                "run",
                "run_seed",
                "fires",
                "found",
                "censored",
                "search_time_s",
                "errors",
                "samples",
                "distance_m",
                "lost",
                "restarted",
                "rejected_messages",
                "messages",
            ] {
                assert!(r.get(key).is_some(), "{policy} run lacks {key}");
            }
            assert_eq!(r["run"], i);
            let fires = r["fires"].as_array().unwrap_or_else(|| panic!("fires"));
            assert_eq!(fires.len(), 1);
            let ab: Vec<u64> = ["a", "b"]
                .iter()
                .map(|k| fires[0][k].as_u64().unwrap_or(0))
                .collect();
            assert!(
                ab.len() == 2 && (1..=10).contains(&ab[0]) && (1..=10).contains(&ab[1]),
                "{ab:?}"
            );
            assert_eq!(r["distance_m"].as_array().map(Vec::len), Some(3));
            assert_eq!(
                r["found"].as_bool(),
                Some(!r["censored"].as_bool().unwrap_or(true))
            );
            assert!(r["search_time_s"].as_f64().unwrap_or(-1.0) > 0.0);
            assert_eq!(r["lost"], Value::Array(vec![]));
            assert_eq!(r["restarted"], Value::Array(vec![]));
            assert_eq!(
                keys(&r["rejected_messages"]),
                [
                    "cell",
                    "duplicate_seq",
                    "out_of_order_seq",
                    "plan_length",
                    "run_id",
                    "uav_id",
                    "version"
                ]
            );
        }
        let s = &v["summary"];
        assert_eq!(
            keys(s),
            [
                "censored",
                "ci95_hi_s",
                "ci95_lo_s",
                "error_ratio",
                "found",
                "mean_search_time_s",
                "median_search_time_s",
                "q1_s",
                "q3_s",
                "runs"
            ]
        );
        assert_eq!(s["runs"], 6);
        let mean = s["mean_search_time_s"].as_f64().unwrap_or(f64::NAN);
        assert!(
            s["ci95_lo_s"].as_f64().unwrap_or(f64::NAN) <= mean
                && mean <= s["ci95_hi_s"].as_f64().unwrap_or(f64::NAN)
        );
    }
}

#[test]
fn no_flags_runs_the_defaults_and_prints_a_summary() {
    let out = arson(&["run"], None);
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "greedy",
        "runs 100",
        "found",
        "censored",
        "mean",
        "median",
        "95% CI",
        "error ratio",
    ] {
        assert!(text.contains(needle), "summary lacks {needle:?}:\n{text}");
    }
}

#[test]
fn runs_are_byte_identical_whatever_the_thread_count() {
    for policy in ["random", "greedy-fee", "planned"] {
        let args = [
            "run",
            "--policy",
            policy,
            "--agents",
            "2",
            "--runs",
            "24",
            "--seed",
            "77",
            "--json",
            "--transport",
            "inproc",
        ];
        let one = arson(&args, Some(1));
        let two = arson(&args, Some(2));
        assert!(one.status.success() && two.status.success());
        assert_eq!(one.stdout, two.stdout, "{policy}: 1 and 2 threads differ");
        let other_seed = arson(
            &[
                "run",
                "--policy",
                policy,
                "--agents",
                "2",
                "--runs",
                "24",
                "--seed",
                "78",
                "--json",
                "--transport",
                "inproc",
            ],
            Some(2),
        );
        assert_ne!(
            one.stdout, other_seed.stdout,
            "{policy}: the seed changes nothing"
        );
    }
}

#[test]
fn run_seed_is_a_function_of_seed_and_index_only() {
    let a = json_of(&["run", "--runs", "5", "--seed", "3", "--json"]);
    let b = json_of(&[
        "run", "--runs", "9", "--seed", "3", "--json", "--policy", "random",
    ]);
    for i in 0..5 {
        assert_eq!(a["runs"][i]["run_seed"], b["runs"][i]["run_seed"]);
        assert_eq!(
            a["runs"][i]["fires"], b["runs"][i]["fires"],
            "same seed, same fires, any policy"
        );
    }
}

fn refused(args: &[&str], names: &str) {
    let out = arson(args, None);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(
        out.status.code(),
        Some(2),
        "arson {args:?} should be refused; stderr: {err}"
    );
    assert!(!err.contains("panicked"), "arson {args:?} panicked: {err}");
    assert!(
        err.contains(names),
        "arson {args:?}: message does not name {names:?}: {err}"
    );
    assert!(
        out.stdout.is_empty(),
        "arson {args:?} printed results although refused"
    );
}

#[test]
fn every_invalid_input_is_refused_with_exit_code_2_naming_the_parameter() {
    let cases: &[(&[&str], &str)] = &[
        (&["--ptp", "1.5"], "ptp"),
        (&["--ptp", "NaN"], "ptp"),
        (&["--pfp", "-0.1"], "pfp"),
        (&["--ptp", "0.4", "--pfp", "0.4"], "ptp"),
        (&["--prior", "0"], "prior"),
        (&["--prior", "1"], "prior"),
        (&["--p-sure", "1"], "p-sure"),
        (&["--prior", "0.5", "--p-sure", "0.4"], "p-sure"),
        (&["--grid", "10"], "grid"),
        (&["--grid", "0x5"], "grid"),
        (&["--grid", "axb"], "grid"),
        (&["--grid", "100000x100000"], "grid"),
        (&["--cell-m", "0"], "cell-m"),
        (&["--speed", "-1"], "speed"),
        (&["--circle-m", "inf"], "circle-m"),
        (&["--agents", "0"], "agents"),
        (&["--agents", "-2"], "agents"),
        (&["--runs", "0"], "runs"),
        (&["--fires", "101"], "fires"),
        (&["--fires", "0"], "fires"),
        (&["--plan-len", "0"], "plan-len"),
        (&["--max-time-h", "-5"], "max-time-h"),
        (&["--policy", "clever"], "policy"),
        (&["--transport", "carrier-pigeon"], "transport"),
        (&["--agents", "257"], "agents"),
        (&["--ipc-name", "no/slashes"], "ipc-name"),
        (&["--ipc-name", ""], "ipc-name"),
        (&["--ipc-timeout-s", "0"], "ipc-timeout-s"),
        (&["--ipc-timeout-s", "-3"], "ipc-timeout-s"),
        (&["--circle-m", "0.01", "--grid", "50x50"], "circle-m"),
        (&["--policy", "coverage", "--agents", "11"], "agents"),
        (&["--ptp", "abc"], "--ptp"),
        (&["--agents", "1.5"], "--agents"),
        (&["--no-such-flag"], "--no-such-flag"),
        (&["--kill", "2@300s"], "kill"),
        (&["--agents", "3", "--kill", "1@-5s"], "kill"),
        (&["--agents", "3", "--kill", "1"], "kill"),
        (&["--agents", "3", "--kill", "x@5"], "kill"),
        (&["--agents", "3", "--kill", "1@5parsecs"], "kill"),
        (&["--agents", "3", "--kill-random", "4"], "kill-random"),
        (&["--kill-random", "-1"], "kill-random"),
        (&["--kill-window", "0"], "kill-window"),
        (&["--kill-window", "soon"], "kill-window"),
        (&["--restart-after", "0s"], "restart-after"),
        (&["--restart-after", "-60"], "restart-after"),
        (&["--in-flight", "0"], "in-flight"),
        (&["--in-flight", "-1"], "in-flight"),
        (&["--in-flight", "257"], "in-flight"),
        (&["--in-flight", "2", "--transport", "inproc"], "in-flight"),
    ];
    for (extra, names) in cases {
        let mut args = vec!["run"];
        args.extend_from_slice(extra);
        refused(&args, names);
    }
}

/// Regression: `--cell-m 1e308` was refused naming a 309-digit number.
#[test]
fn a_refused_huge_number_is_named_as_written() {
    let out = arson(&["run", "--cell-m", "1e308"], None);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("invalid cell-m = 1e308"), "{err}");
    assert!(err.lines().all(|l| l.len() < 300), "{err}");
}

#[test]
fn config_file_keys_match_the_flags_and_flags_override_the_file() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let path = dir.path().join("exp.toml");
    std::fs::write(&path, "policy = \"coverage\"\nptp = 0.75\nruns = 3\ngrid = \"6x4\"\ncell-m = 50.0\nmax-time-h = 10.0\n")
        .unwrap_or_else(|e| panic!("{e}"));
    let p = path.to_str().unwrap_or_default();
    let v = json_of(&["run", "--config", p, "--ptp", "0.6", "--json"]);
    let c = &v["config"];
    assert_eq!(c["policy"], "coverage");
    assert_eq!(c["ptp"], 0.6);
    assert_eq!(
        (c["runs"].as_u64(), c["grid"].as_str()),
        (Some(3), Some("6x4"))
    );
    assert_eq!(c["cell-m"], 50.0);
    assert_eq!(c["max-time-h"], 10.0);

    let bad = |name: &str, text: &str, names: &str| {
        let f = dir.path().join(name);
        std::fs::write(&f, text).unwrap_or_else(|e| panic!("{e}"));
        refused(&["run", "--config", f.to_str().unwrap_or_default()], names);
    };
    bad("unknown.toml", "ptp = 0.9\nspeeed = 3.0\n", "speeed");
    bad("malformed.toml", "ptp = = 0.9\n", "malformed.toml");
    bad("wrongtype.toml", "runs = \"many\"\n", "runs");
    bad("badvalue.toml", "pfp = 2.0\n", "pfp");
    bad("badkill.toml", "agents = 2\nkill = \"2@10s\"\n", "kill");
    bad("badrestart.toml", "restart-after = -1\n", "restart-after");
    let missing = dir.path().join("missing.toml");
    refused(
        &["run", "--config", missing.to_str().unwrap_or_default()],
        "missing.toml",
    );
}

#[test]
fn a_traced_run_is_the_same_run_and_can_be_drawn() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let trace = dir.path().join("t.jsonl");
    let t = trace.to_str().unwrap_or_default();
    let base = [
        "run",
        "--agents",
        "3",
        "--policy",
        "greedy-fee",
        "--runs",
        "3",
        "--seed",
        "8",
        "--json",
        "--transport",
        "inproc",
    ];
    let plain = json_of(&base);
    let mut traced_args = base.to_vec();
    traced_args.extend(["--trace", t]);
    let traced = json_of(&traced_args);
    assert_eq!(plain["runs"], traced["runs"], "tracing changed the runs");
    let text = std::fs::read_to_string(&trace).unwrap_or_else(|e| panic!("{e}"));
    let events: Vec<Value> = text
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect();
    for run in 0..3u64 {
        let of_run: Vec<&Value> = events.iter().filter(|e| e["run"] == run).collect();
        assert_eq!(
            of_run.first().map(|e| e["type"].clone()),
            Some(Value::from("start"))
        );
        assert_eq!(
            of_run.last().map(|e| e["type"].clone()),
            Some(Value::from("end"))
        );
        let decisions = of_run.iter().filter(|e| e["type"] == "decision").count() as u64;
        let samples = plain["runs"][run as usize]["samples"].as_u64().unwrap_or(0);
        assert_eq!(
            decisions,
            samples + 3,
            "run {run}: one decision per sample plus three at t = 0"
        );
    }
    let svg = dir.path().join("run.svg");
    let out = arson(
        &[
            "plot-run",
            t,
            "--out",
            svg.to_str().unwrap_or_default(),
            "--run",
            "2",
        ],
        None,
    );
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let drawn = std::fs::read_to_string(&svg).unwrap_or_else(|e| panic!("{e}"));
    assert!(drawn.contains("UAV 2") && drawn.contains("run 2"));
    assert!(svg.with_extension("png").exists());
    // Regression (issue 35, item 7): plot-run had no --title, and an empty title kept its band.
    let titled = |title: &str| {
        let out = arson(
            &[
                "plot-run",
                t,
                "--out",
                svg.to_str().unwrap_or_default(),
                "--run",
                "2",
                "--title",
                title,
            ],
            None,
        );
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        std::fs::read_to_string(&svg).unwrap_or_else(|e| panic!("{e}"))
    };
    assert!(titled("Fig. 2: a greedy run").contains("Fig. 2: a greedy run"));
    // Without the band the map starts higher: its y description, centred on it, too.
    let y_desc = |svg: &str| arson_tests::svg_text_y(svg, "b (cell row)");
    assert!(
        y_desc(&titled("")) < y_desc(&drawn),
        "an empty title kept its band"
    );
    let missing = arson(
        &[
            "plot-run",
            t,
            "--out",
            svg.to_str().unwrap_or_default(),
            "--run",
            "9",
        ],
        None,
    );
    assert_eq!(missing.status.code(), Some(2));
}

/// Issue 15: `arson bound` prints `c_s E[S*] / M` with its standard error, the same whatever the
/// thread count, divided by M, and refuses bad input like `arson run`.
#[test]
fn the_bound_is_a_function_of_the_configuration_and_refuses_bad_input() {
    let args = [
        "bound", "--ptp", "0.75", "--pfp", "0.1", "--runs", "300", "--json",
    ];
    let one = arson(&args, Some(1));
    let two = arson(&args, Some(2));
    assert!(
        one.status.success(),
        "{}",
        String::from_utf8_lossy(&one.stderr)
    );
    assert_eq!(one.stdout, two.stdout, "the thread count changed the bound");
    let v: Value = serde_json::from_slice(&one.stdout).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        keys(&v),
        [
            "arson",
            "bound_s",
            "bound_se_s",
            "censored",
            "mean_samples",
            "runs",
            "sample_cost_s"
        ]
    );
    let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    assert!((f("sample_cost_s") - 100.0 / 22.0).abs() < 1e-12);
    assert!((f("bound_s") - f("sample_cost_s") * f("mean_samples")).abs() < 1e-9);
    assert!(f("bound_se_s") > 0.0 && f("bound_se_s") < f("bound_s") / 10.0);
    let mut four = args.to_vec();
    four.extend(["--agents", "4"]);
    let v4 = json_of(&four);
    assert_eq!(v4["mean_samples"], v["mean_samples"]);
    assert!((v4["bound_s"].as_f64().unwrap_or(f64::NAN) * 4.0 - f("bound_s")).abs() < 1e-9);
    refused(&["bound", "--ptp", "1.5"], "ptp");
    refused(&["bound", "--runs", "0"], "runs");
}

/// Issue 15: `arson compare A B` pairs the two policies run by run: a policy against itself
/// differs by nothing; against another the difference is the difference of the means; the
/// bound and the psychic time come beside them; bad input is refused.
#[test]
fn compare_pairs_two_policies_run_by_run_and_refuses_bad_input() {
    let base = ["--runs", "60", "--transport", "inproc", "--json"];
    let run = |a: &str, b: &str| {
        let mut args = vec!["compare", a, b];
        args.extend_from_slice(&base);
        json_of(&args)
    };
    let same = run("greedy", "greedy");
    assert_eq!(same["diff_s"].as_f64(), Some(0.0));
    assert_eq!(same["a_faster_share"].as_f64(), Some(0.0));
    let v = run("greedy", "random");
    assert_eq!(
        keys(&v),
        [
            "a",
            "a_faster_share",
            "arson",
            "b",
            "bound_s",
            "diff_ci95_hi_s",
            "diff_ci95_lo_s",
            "diff_s",
            "diff_se_s",
            "error_ratio_a",
            "error_ratio_b",
            "error_ratio_diff_ci95_hi",
            "error_ratio_diff_ci95_lo",
            "mean_search_time_a_s",
            "mean_search_time_b_s",
            "psychic_mean_search_time_s",
            "rel_change",
            "runs"
        ]
    );
    let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    assert!((f("diff_s") - (f("mean_search_time_a_s") - f("mean_search_time_b_s"))).abs() < 1e-6);
    // The same runs as `arson run` gives for each.
    let mean_of = |policy: &str| {
        let mut args = vec!["run", "--policy", policy];
        args.extend_from_slice(&base);
        json_of(&args)["summary"]["mean_search_time_s"].as_f64()
    };
    assert_eq!(mean_of("greedy"), v["mean_search_time_a_s"].as_f64());
    assert_eq!(mean_of("psychic"), v["psychic_mean_search_time_s"].as_f64());
    refused(&["compare", "greedy", "clever"], "policy");
    refused(
        &["compare", "greedy", "random", "--policy", "greedy"],
        "--policy",
    );
}
