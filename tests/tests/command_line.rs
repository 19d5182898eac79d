//! The command line a researcher expects (issue 18), through the real binary: provenance from
//! the build, quick overrides, clear refusals (exit code 2, naming the parameter), shell
//! completions and a man page.

use std::path::Path;
use std::process::{Command, Output};

use arson_tests::arson_bin;
use serde_json::Value;

fn arson_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(arson_bin())
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("cannot start arson: {e}"))
}

fn git(dir: &Path, args: &[&str]) -> String {
    let out = Command::new("git")
        .args([
            "-c",
            "user.name=t",
            "-c",
            "user.email=t@t",
            "-c",
            "init.defaultBranch=main",
        ])
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("git: {e}"));
    assert!(
        out.status.success(),
        "git {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).trim().to_string()
}

fn stdout(out: &Output) -> String {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// Regression: `manifest.json` recorded the commit of the directory arson ran in (a paper's
/// repository), and `arson run --json` no version at all.
#[test]
fn version_and_commit_are_the_builds_wherever_arson_runs() {
    let checkout = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap_or_else(|| panic!("the tests crate has a parent"));
    let built_from = git(checkout, &["rev-parse", "HEAD"]);
    // Run from another repository with another HEAD.
    let paper = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    git(paper.path(), &["init", "-q"]);
    git(
        paper.path(),
        &["commit", "-q", "--allow-empty", "-m", "paper"],
    );
    let paper_head = git(paper.path(), &["rev-parse", "HEAD"]);
    assert_ne!(built_from, paper_head);

    let version = stdout(&arson_in(paper.path(), &["--version"]));
    assert!(
        version.contains(env!("CARGO_PKG_VERSION")) && version.contains(&built_from),
        "{version}"
    );
    // Regression (issue 35, item 2): arson-agent --version named no commit.
    let agent = std::process::Command::new(arson_tests::agent_bin())
        .arg("--version")
        .current_dir(paper.path())
        .output()
        .unwrap_or_else(|e| panic!("arson-agent: {e}"));
    let agent_version = String::from_utf8_lossy(&agent.stdout);
    assert!(
        agent.status.success() && agent_version.contains(&built_from),
        "{agent_version}"
    );
    for args in [
        vec![
            "run",
            "--grid",
            "4x4",
            "--runs",
            "2",
            "--transport",
            "inproc",
            "--json",
        ],
        vec!["bound", "--grid", "4x4", "--runs", "2", "--json"],
        vec![
            "compare", "greedy", "random", "--grid", "4x4", "--runs", "2", "--json",
        ],
        vec!["coverage", "--hex", "4x4", "--json"],
    ] {
        let v: Value = serde_json::from_str(&stdout(&arson_in(paper.path(), &args)))
            .unwrap_or_else(|e| panic!("{args:?}: {e}"));
        assert_eq!(v["arson"]["git_commit"], built_from.as_str(), "{args:?}");
        assert_eq!(v["arson"]["version"], env!("CARGO_PKG_VERSION"), "{args:?}");
    }
    let sweep = paper.path().join("s.toml");
    std::fs::write(&sweep, "runs = 2\n[base]\ngrid = \"4x4\"\n").unwrap_or_else(|e| panic!("{e}"));
    stdout(&arson_in(
        paper.path(),
        &["sweep", "s.toml", "--out", "out", "--quiet"],
    ));
    let manifest: Value = serde_json::from_str(
        &std::fs::read_to_string(paper.path().join("out/manifest.json"))
            .unwrap_or_else(|e| panic!("{e}")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(manifest["arson"]["git_commit"], built_from.as_str());

    // A trace starts with the build, and replay and plot-run still read it.
    stdout(&arson_in(
        paper.path(),
        &[
            "run",
            "--grid",
            "4x4",
            "--runs",
            "2",
            "--transport",
            "inproc",
            "--trace",
            "t.jsonl",
        ],
    ));
    let trace =
        std::fs::read_to_string(paper.path().join("t.jsonl")).unwrap_or_else(|e| panic!("{e}"));
    let first: Value = serde_json::from_str(trace.lines().next().unwrap_or_default())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(first["type"], "build");
    assert_eq!(first["git_commit"], built_from.as_str());
    assert_eq!(first["version"], env!("CARGO_PKG_VERSION"));
    let second: Value = serde_json::from_str(trace.lines().nth(1).unwrap_or_default())
        .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(second["type"], "start");
    stdout(&arson_in(
        paper.path(),
        &["replay", "t.jsonl", "--run", "1", "--out", "r.html"],
    ));
    stdout(&arson_in(
        paper.path(),
        &["plot-run", "t.jsonl", "--run", "1", "--out", "r.svg"],
    ));
}

fn refused(dir: &Path, args: &[&str], says: &str) {
    let out = arson_in(dir, args);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
    assert!(
        stderr.contains(says),
        "{args:?}: expected {says:?} in {stderr}"
    );
}

#[test]
fn a_sweep_is_shortened_by_runs_seed_and_set_and_a_run_takes_set() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = tmp.path();
    std::fs::write(
        d.join("long.toml"),
        "runs = 500\nseed = 1\npolicies = [\"greedy\", \"random\"]\n[base]\ngrid = \"20x20\"\n\
         [axes]\nagents = [1, 2]\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let smoke = [
        "sweep",
        "long.toml",
        "--runs",
        "3",
        "--seed",
        "9",
        "--set",
        "grid=5x5",
    ];
    let listed = stdout(&arson_in(d, &[&smoke[..], &["--dry-run"]].concat()));
    assert!(listed.contains("4 job(s), 12 run(s) in all"), "{listed}");
    stdout(&arson_in(
        d,
        &[&smoke[..], &["--out", "smoke", "--quiet"]].concat(),
    ));
    let manifest: Value = serde_json::from_str(
        &std::fs::read_to_string(d.join("smoke/manifest.json")).unwrap_or_else(|e| panic!("{e}")),
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let config = &manifest["configs"][3]["config"];
    assert_eq!(
        (
            &config["runs"],
            &config["seed"],
            &config["grid"],
            &config["agents"]
        ),
        (
            &Value::from(3),
            &Value::from(9),
            &Value::from("5x5"),
            &Value::from(2)
        )
    );
    assert_eq!(manifest["overrides"]["set"][0], "grid=5x5");
    // The smoke test is another sweep: the file's own jobs never mix with it.
    refused(
        d,
        &[
            "sweep",
            "long.toml",
            "--out",
            "smoke",
            "--resume",
            "--quiet",
        ],
        "holds job 0 of another sweep file",
    );
    for (extra, says) in [
        (["--runs", "0"], "runs"),
        (["--set", "nope=1"], "nope"),
        (["--set", "agents=3"], "is an axis"),
        (["--set", "policy=greedy"], "--runs N or --seed S"),
        (["--seed", "-1"], "invalid seed = -1"),
    ] {
        let args = [&["sweep", "long.toml", "--dry-run"][..], &extra[..]].concat();
        refused(d, &args, says);
    }

    // `arson run --set`: any config-file key, over --config, under the flags.
    let v: Value = serde_json::from_str(&stdout(&arson_in(
        d,
        &[
            "run",
            "--set",
            "ptp=0.75",
            "--set",
            "grid=6x6",
            "--set",
            "pfp=0.2",
            "--pfp",
            "0.1",
            "--runs",
            "2",
            "--transport",
            "inproc",
            "--json",
        ],
    )))
    .unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(v["config"]["ptp"], 0.75);
    assert_eq!(v["config"]["grid"], "6x6");
    assert_eq!(v["config"]["pfp"], 0.1, "the flag wins over --set");
    refused(
        d,
        &["run", "--set", "ptp=high", "--runs", "1"],
        "--set ptp=high",
    );
    refused(d, &["run", "--set", "ptp"], "write KEY=VALUE");
    refused(d, &["run", "--set", "ptpp=0.5"], "ptpp");
}

/// Regression: `--grid -5x10` and `--seed -1` were refused by the argument parser as an
/// "unexpected argument '-5'", and sweep file syntax errors had no line number.
#[test]
fn negative_values_and_file_syntax_errors_are_refused_naming_the_parameter_and_line() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = tmp.path();
    refused(d, &["run", "--grid", "-5x10"], "invalid grid");
    refused(d, &["run", "--seed", "-1"], "invalid seed = -1");
    std::fs::write(d.join("bad.toml"), "runs = 3\nseed = x\n").unwrap_or_else(|e| panic!("{e}"));
    refused(d, &["sweep", "bad.toml", "--dry-run"], "line 2, key `seed`");
}

/// Regression: `arson merge` of one shard out of two exited 0 and said nothing.
#[test]
fn a_partial_merge_is_refused_naming_the_missing_jobs_unless_allowed() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = tmp.path();
    std::fs::write(
        d.join("s.toml"),
        "runs = 2\n[base]\ngrid = \"4x4\"\n[axes]\nptp = [0.9, 0.8, 0.7, 0.6, 0.5]\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    for shard in ["0/2", "1/2"] {
        let out = format!("shard{}", &shard[..1]);
        stdout(&arson_in(
            d,
            &[
                "sweep", "s.toml", "--shard", shard, "--out", &out, "--quiet",
            ],
        ));
    }
    refused(
        d,
        &["merge", "shard0", "--out", "merged"],
        "2 of the sweep's 5 jobs are missing: 1, 3",
    );
    assert!(
        !d.join("merged/runs.csv").exists(),
        "nothing written when refused"
    );
    let partial = arson_in(
        d,
        &["merge", "shard0", "--out", "merged", "--allow-partial"],
    );
    assert!(partial.status.success());
    assert!(
        String::from_utf8_lossy(&partial.stderr).contains("merging a partial sweep"),
        "{}",
        String::from_utf8_lossy(&partial.stderr)
    );
    stdout(&arson_in(
        d,
        &["merge", "shard0", "shard1", "--out", "whole"],
    ));
    refused(d, &["merge", "shard0", "--out", "x", "--bogus"], "--bogus");
}

/// Regression: `plot-run --out x.png` wrote the SVG over the PNG, `--out xx` an SVG without an
/// extension, and a truncated trace was drawn with no warning.
#[test]
fn plot_run_writes_the_format_its_out_names_and_warns_of_a_cut_trace() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = tmp.path();
    stdout(&arson_in(
        d,
        &[
            "run",
            "--grid",
            "5x5",
            "--runs",
            "2",
            "--transport",
            "inproc",
            "--trace",
            "t.jsonl",
        ],
    ));
    stdout(&arson_in(d, &["plot-run", "t.jsonl", "--out", "x.png"]));
    let png = std::fs::read(d.join("x.png")).unwrap_or_else(|e| panic!("{e}"));
    assert!(png.starts_with(b"\x89PNG"), "x.png is a PNG");
    stdout(&arson_in(d, &["plot-run", "t.jsonl", "--out", "x.pdf"]));
    let pdf = std::fs::read(d.join("x.pdf")).unwrap_or_else(|e| panic!("{e}"));
    assert!(pdf.starts_with(b"%PDF-"));
    let leftovers: Vec<String> = std::fs::read_dir(d)
        .unwrap_or_else(|e| panic!("{e}"))
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".svg"))
        .collect();
    assert!(leftovers.is_empty(), "no SVG left behind: {leftovers:?}");
    stdout(&arson_in(d, &["plot-run", "t.jsonl", "--out", "x.svg"]));
    assert!(d.join("x.svg").exists() && d.join("x.png").exists());
    refused(
        d,
        &["plot-run", "t.jsonl", "--out", "xx"],
        "name the figure FILE.svg",
    );
    refused(
        d,
        &["plot-run", "t.jsonl", "--out", "x.jpg"],
        "FILE.png or FILE.pdf",
    );

    // Cut the trace in the middle of run 0: drawn, with a warning.
    let trace = std::fs::read_to_string(d.join("t.jsonl")).unwrap_or_else(|e| panic!("{e}"));
    let first_run_end = trace
        .lines()
        .position(|l| l.contains("\"type\":\"end\""))
        .unwrap_or_else(|| panic!("no end event in {trace}"));
    let cut: String = trace
        .lines()
        .take(first_run_end / 2)
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(d.join("cut.jsonl"), &cut[..cut.len() - 5]).unwrap_or_else(|e| panic!("{e}"));
    let out = arson_in(d, &["plot-run", "cut.jsonl", "--out", "cut.svg"]);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("stops before run 0 ends (its last line is cut)"),
        "{stderr}"
    );
}

#[test]
fn completions_and_the_man_page_come_from_the_command_definitions() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = tmp.path();
    for (shell, marker) in [
        ("bash", "_arson()"),
        ("zsh", "#compdef arson"),
        ("fish", "complete -c arson"),
    ] {
        let text = stdout(&arson_in(d, &["completions", shell]));
        assert!(text.contains(marker), "{shell}: no {marker}");
        // Fish names options without their dashes (`-l allow-partial`).
        for option in ["plot-run", "allow-partial", "baselines", "wait-for-agents"] {
            assert!(text.contains(option), "{shell} completions lack {option}");
        }
        // Regression (issue 35, item 9): --policy and --transport were completed with file
        // names; they offer their values.
        for value in ["greedy-fee", "odds-time-claim", "inproc", "zenoh"] {
            assert!(
                text.contains(value),
                "{shell} completions do not offer {value}"
            );
        }
    }
    refused(d, &["completions", "tcsh"], "bash");
    let man = stdout(&arson_in(d, &["man"]));
    assert!(
        man.contains(".TH arson 1"),
        "not a man page: {}",
        &man[..man.len().min(200)]
    );
    for page in [".TH arson-sweep", ".TH arson-run", ".TH arson-plot"] {
        assert!(man.contains(page), "no {page}");
    }
    assert!(
        man.contains("allow\\-partial"),
        "the merge option in the man page"
    );
    assert!(
        !man.contains(".TH arson-agent"),
        "the hidden agent mode has no page"
    );
}

/// Regression: `arson run --runs 2` printed a 95% CI of `[-0.668, 1.119] h`, below the least
/// possible search time, and did not say that two runs are too few for it.
#[test]
fn an_interval_never_leaves_what_is_possible_and_few_runs_are_said() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = tmp.path();
    let args = ["run", "--runs", "2", "--seed", "3", "--transport", "inproc"];
    let v: Value = serde_json::from_str(&stdout(&arson_in(d, &[&args[..], &["--json"]].concat())))
        .unwrap_or_else(|e| panic!("{e}"));
    let times: Vec<f64> = v["runs"]
        .as_array()
        .unwrap_or_else(|| panic!("no runs"))
        .iter()
        .map(|r| r["search_time_s"].as_f64().unwrap_or(f64::NAN))
        .collect();
    // Student's t with one degree of freedom: 12.706 standard errors each side.
    let mean = (times[0] + times[1]) / 2.0;
    let se = (times[0] - times[1]).abs() / 2.0;
    assert!(
        mean - 12.706 * se < 0.0,
        "these runs need the clip: {times:?}"
    );
    let lo = v["summary"]["ci95_lo_s"].as_f64().unwrap_or(f64::NAN);
    assert_eq!(lo, 0.0, "clipped at the least possible time");
    let text = stdout(&arson_in(d, &args));
    assert!(text.contains("95% CI of mean [0, "), "{text}");
    assert!(
        text.contains("only 2 runs: too few for this interval"),
        "{text}"
    );
    let many = stdout(&arson_in(
        d,
        &["run", "--runs", "40", "--transport", "inproc"],
    ));
    assert!(!many.contains("too few"), "{many}");
}

/// Regression: `--fires 100` on 10x10 and `--grid 1x1` were refused as an "invalid prior" (never
/// given); more UAVs than cells, or than observation points, ran without a word.
#[test]
fn refusals_name_the_parameter_the_user_set_and_limits_are_in_the_help() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = tmp.path();
    for (args, says) in [
        (
            vec!["run", "--fires", "100"],
            "invalid fires = 100: fewer than the grid's 100 cells (a whole number from 1 to 99)",
        ),
        (
            vec!["run", "--grid", "1x1"],
            "invalid grid = 1x1: at least 2 cells",
        ),
        (
            vec!["run", "--agents", "200", "--transport", "inproc"],
            "invalid agents = 200: at most one UAV per cell: the grid 10x10 has 100 cells",
        ),
        (
            vec!["coverage", "--hex", "3x3", "--uavs", "100"],
            "more UAVs than the 9 observation points",
        ),
    ] {
        let out = arson_in(d, &args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(
            stderr.contains(says),
            "{args:?}: expected {says:?} in {stderr}"
        );
        assert!(
            !stderr.contains("invalid prior"),
            "{args:?} blames the prior: {stderr}"
        );
    }
    // One name for the UAVs everywhere: --agents and --uavs both work in both commands.
    stdout(&arson_in(
        d,
        &[
            "run",
            "--uavs",
            "2",
            "--grid",
            "4x4",
            "--runs",
            "1",
            "--transport",
            "inproc",
        ],
    ));
    stdout(&arson_in(d, &["coverage", "--hex", "4x4", "--agents", "2"]));
    let help = stdout(&arson_in(d, &["run", "--help"]));
    let ipc_max = arson_orchestrator::ipc_limits::MAX_IPC_AGENTS.to_string();
    let all_max = arson_protocol::MAX_AGENTS.to_string();
    assert!(help.contains(&ipc_max) && help.contains(&all_max), "{help}");
    for text in [help, stdout(&arson_in(d, &["coverage", "--help"]))] {
        assert!(!text.contains("[default: 0] [default: 0]"), "{text}");
        assert!(!text.contains("[default: 1] [default: 1]"), "{text}");
    }
}

/// Regression: `--kill-window 5min` took a unit but `--latency-s 5s` and `--max-time-h 2h` were
/// refused. One syntax now: a bare number in the option's own unit, or a number with a unit.
#[test]
fn every_time_option_takes_the_same_duration_syntax() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = tmp.path();
    let config = |extra: &[&str]| -> Value {
        let base = [
            "run",
            "--grid",
            "4x4",
            "--runs",
            "1",
            "--transport",
            "inproc",
            "--json",
        ];
        let v: Value = serde_json::from_str(&stdout(&arson_in(d, &[&base[..], extra].concat())))
            .unwrap_or_else(|e| panic!("{e}"));
        v["config"].clone()
    };
    let bare = config(&["--max-time-h", "2", "--latency-s", "120", "--agents", "2"]);
    let units = config(&["--max-time-h", "2h", "--latency-s", "2min", "--agents", "2"]);
    assert_eq!(bare["max-time-h"], 2.0);
    assert_eq!(bare["latency-s"], 120.0);
    assert_eq!(bare, units);
    assert_eq!(config(&["--max-time-h", "90min"])["max-time-h"], 1.5);
    // The same in a config file, and the old names keep their meaning.
    std::fs::write(
        d.join("c.toml"),
        "max-time-h = \"90min\"\nlatency-s = \"5s\"\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    let file = config(&["--config", "c.toml"]);
    assert_eq!(
        (file["max-time-h"].clone(), file["latency-s"].clone()),
        (1.5.into(), 5.0.into())
    );
    refused(
        d,
        &["run", "--latency-s", "5parsecs"],
        "\"5parsecs\" is not a duration",
    );
    refused(d, &["run", "--max-time-h", "-2h"], "not a duration");
    refused(d, &["run", "--max-time-h", "-2"], "max-time-h");
    // The agent's --connect-timeout-s takes the same syntax.
    for bad in ["0", "5parsecs", "25h"] {
        let out = Command::new(arson_tests::agent_bin())
            .args(["--connect-timeout-s", bad, "--help"])
            .output()
            .unwrap_or_else(|e| panic!("{e}"));
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{bad}: {err}");
        assert!(
            err.contains("at most 24h, in seconds or with a unit"),
            "{bad}: {err}"
        );
    }
    for good in ["90", "2min", "1.5h"] {
        let out = Command::new(arson_tests::agent_bin())
            .args(["--connect-timeout-s", good, "--help"])
            .output()
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(
            out.status.success(),
            "{good}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// `arson run --print-config` prints the TOML that `--config` reads back to the same run, and the
/// JSON `config` speaks the same names as the files and flags (was `p_tp`, `cell_m`, `grid_a`).
#[test]
fn a_printed_configuration_reads_back_to_the_same_run_under_the_same_names() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = dir.path();
    let options = [
        "run",
        "--agents",
        "2",
        "--grid",
        "6x5",
        "--ptp",
        "0.8",
        "--fires",
        "2",
        "--kill",
        "1@450.5s",
        "--restart-after",
        "10min",
        "--latency-s",
        "30s",
        "--range-m",
        "350",
        "--seed",
        "18446744073709551615",
        "--runs",
        "4",
        "--transport",
        "inproc",
    ];
    let printed = stdout(&arson_in(d, &[&options[..], &["--print-config"]].concat()));
    assert!(
        printed.starts_with("# arson run configuration"),
        "{printed}"
    );
    assert!(!printed.contains("\"runs\""), "nothing was run: {printed}");
    for line in [
        "grid = \"6x5\"",
        "ptp = 0.8",
        "prior = 0.06666666666666667",
        "kill = \"1@450.5s\"",
        "restart-after = 600.0",
        "latency-s = 30.0",
        "seed = \"18446744073709551615\"",
    ] {
        assert!(
            printed.lines().any(|l| l == line),
            "{line} not in\n{printed}"
        );
    }
    std::fs::write(d.join("saved.toml"), &printed).unwrap_or_else(|e| panic!("{e}"));

    let json = |args: &[&str]| -> Value {
        serde_json::from_str(&stdout(&arson_in(d, &[args, &["--json"]].concat())))
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let direct = json(&options);
    let again = json(&["run", "--config", "saved.toml"]);
    assert_eq!(direct["config"], again["config"]);
    assert_eq!(
        direct["runs"], again["runs"],
        "the same runs, not only the same options"
    );
    assert_eq!(direct["summary"], again["summary"]);
    // The JSON names are the file's names.
    let table: toml::Table = toml::from_str(&printed).unwrap_or_else(|e| panic!("{e}"));
    let config = direct["config"]
        .as_object()
        .unwrap_or_else(|| panic!("config is an object"));
    for (key, value) in &table {
        assert!(config.contains_key(key), "JSON config lacks {key}");
        let as_json = serde_json::to_value(value).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(config[key], as_json, "{key}");
    }
    for (key, value) in config {
        assert!(
            table.contains_key(key) || value.is_null(),
            "{key} = {value} is in the JSON but not in the printed file"
        );
    }
    // `arson compare` runs three configurations: it refuses to print one, or to trace.
    for flag in [&["--print-config"][..], &["--trace", "t.jsonl"][..]] {
        let args = [&["compare", "greedy", "random", "--runs", "2"][..], flag].concat();
        refused(
            d,
            &args,
            &format!("arson compare does not take {}", flag[0]),
        );
    }
    assert!(!d.join("t.jsonl").exists());
    // `arson bound` takes the same options and prints the same file.
    let bound = stdout(&arson_in(
        d,
        &[&["bound"][..], &options[1..], &["--print-config"]].concat(),
    ));
    assert_eq!(bound, printed);
}

/// `args` run by arson on a pseudo-terminal (util-linux `script`): what the terminal shows,
/// standard output and standard error together.
fn on_a_terminal(dir: &Path, args: &[&str], env: &[(&str, &str)]) -> String {
    let line = std::iter::once(arson_bin().display().to_string())
        .chain(args.iter().map(|a| (*a).to_string()))
        .map(|a| format!("'{a}'"))
        .collect::<Vec<_>>()
        .join(" ");
    let out = Command::new("script")
        .args(["-q", "-e", "-c", &line, "/dev/null"])
        .env_remove("RUST_LOG")
        .envs(env.iter().copied())
        .current_dir(dir)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap_or_else(|e| panic!("cannot start script (util-linux): {e}"));
    let shown = String::from_utf8_lossy(&out.stdout).to_string();
    assert!(out.status.success(), "{line}: {shown}");
    shown
}

/// Regression: `arson run` printed nothing for minutes on long work, and `coverage-figures` for
/// 12 s; there was no `-q` or `-v` outside `sweep`.
#[test]
fn long_work_shows_a_progress_bar_on_a_terminal_and_logs_follow_v_unless_rust_log() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = dir.path();
    let run = [
        "run",
        "--grid",
        "12x12",
        "--runs",
        "30",
        "--transport",
        "inproc",
    ];
    let shown = on_a_terminal(d, &run, &[]);
    assert!(shown.contains("/30 runs of greedy, ETA"), "{shown}");
    assert!(shown.contains("runs 30"), "the summary follows: {shown}");
    for quiet in [&["-q"][..], &["--quiet"][..]] {
        let shown = on_a_terminal(d, &[quiet, &run[..]].concat(), &[]);
        assert!(
            !shown.contains("runs of") && shown.contains("runs 30"),
            "{shown}"
        );
    }
    let shown = on_a_terminal(d, &[&run[..], &["--quiet"]].concat(), &[]);
    assert!(
        !shown.contains("runs of"),
        "-q after the subcommand too: {shown}"
    );
    // Not a terminal: no bar, whatever the length.
    let piped = arson_in(d, &run);
    assert!(piped.status.success());
    assert!(!String::from_utf8_lossy(&piped.stderr).contains("runs of"));
    let figures = on_a_terminal(
        d,
        &["coverage-figures", "--out", "figs", "--built-sqrt-n", "10"],
        &[],
    );
    assert!(figures.contains("/100 plans of the built map"), "{figures}");
    let compare = on_a_terminal(
        d,
        &[
            "compare",
            "greedy",
            "random",
            "--grid",
            "6x6",
            "--runs",
            "5",
            "--transport",
            "inproc",
        ],
        &[],
    );
    assert!(compare.contains("/5 runs of random"), "{compare}");

    // Logs: none by default, arson's info with -v, its debug with -vv, and never a third
    // party's below warn; RUST_LOG wins.
    let stderr_of = |args: &[&str], env: &[(&str, &str)]| {
        let out = Command::new(arson_bin())
            .args(args)
            .env_remove("RUST_LOG")
            .envs(env.iter().copied())
            .current_dir(d)
            .output()
            .unwrap_or_else(|e| panic!("{e}"));
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stderr).to_string()
    };
    let small = ["run", "--grid", "5x5", "--runs", "2", "--agents", "2"];
    assert_eq!(stderr_of(&small, &[]), "");
    let info = stderr_of(&[&["-v"][..], &small[..]].concat(), &[]);
    assert!(
        info.contains(" INFO arson_cli::run: experiment starts"),
        "{info}"
    );
    assert!(
        !info.contains("DEBUG") && !info.contains('\u{1b}'),
        "plain text when piped: {info}"
    );
    let debug = stderr_of(&[&small[..], &["-vv"]].concat(), &[]);
    assert!(debug.contains(" DEBUG arson_orchestrator"), "{debug}");
    for line in debug
        .lines()
        .filter(|l| l.contains("DEBUG") || l.contains("INFO"))
    {
        let target = line.split_whitespace().nth(2).unwrap_or_default();
        assert!(target.starts_with("arson"), "a third party's log: {line}");
    }
    assert_eq!(
        stderr_of(
            &[&["-v"][..], &small[..]].concat(),
            &[("RUST_LOG", "error")]
        ),
        "",
        "RUST_LOG wins over -v"
    );
    let theirs = stderr_of(&small, &[("RUST_LOG", "arson_cli=info")]);
    assert!(theirs.contains("experiment starts"), "{theirs}");
}

/// Regression: an unknown axis was refused with a list of allowed keys that named `policy`, and
/// a `policy` axis was then refused.
#[test]
fn an_unknown_sweep_key_is_refused_with_the_keys_a_sweep_takes() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = dir.path();
    for (name, text, extra, what) in [
        (
            "axis.toml",
            "runs = 2\n[axes]\nfoo = [1, 2]\n",
            None,
            "axis `foo`",
        ),
        (
            "base.toml",
            "runs = 2\n[base]\nfoo = 1\n",
            None,
            "[base] key `foo`",
        ),
        ("set.toml", "runs = 2\n", Some("foo=1"), "--set foo"),
    ] {
        std::fs::write(d.join(name), text).unwrap_or_else(|e| panic!("{e}"));
        let mut args = vec!["sweep", name, "--out", "out", "--dry-run"];
        if let Some(set) = extra {
            args.extend(["--set", set]);
        }
        let out = arson_in(d, &args);
        assert_eq!(out.status.code(), Some(2), "{name}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!("{what}: no option is called `foo`")),
            "{err}"
        );
        let listed = err
            .split_once(" take ")
            .and_then(|(_, rest)| rest.split_once(" ("))
            .map_or("", |(list, _)| list);
        let keys: Vec<&str> = listed.split(", ").collect();
        assert!(
            keys.contains(&"ptp") && keys.contains(&"latency-s"),
            "{err}"
        );
        for top_level in ["policy", "runs", "seed"] {
            assert!(!keys.contains(&top_level), "{top_level} offered in {err}");
        }
        // Every key offered is one an axis takes (a map: the default 10x10 grid's, beside the
        // sweep file).
        let map = "0.01,0.01,0.01,0.01,0.01,0.01,0.01,0.01,0.01,0.01\n".repeat(10);
        std::fs::write(d.join("map.csv"), map).unwrap_or_else(|e| panic!("{e}"));
        for key in keys {
            let value = match key {
                "grid" => "\"4x4\"",
                "prior-map" | "fire-map" => "\"map.csv\"",
                "transport" => "\"inproc\"",
                "kill" => "\"0@5s\"",
                "lockstep" => "true",
                "kill-window" | "restart-after" | "latency-s" | "max-time-h" => "\"5min\"",
                "agents" | "fires" | "plan-len" | "replan-every" | "pso-particles"
                | "pso-iterations" | "bandwidth-queue" | "kill-random" | "in-flight" => "1",
                _ => "0.5",
            };
            std::fs::write(
                d.join("one.toml"),
                format!("runs = 1\n[axes]\n{key} = [{value}]\n"),
            )
            .unwrap_or_else(|e| panic!("{e}"));
            let out = arson_in(d, &["sweep", "one.toml", "--out", "one", "--dry-run"]);
            assert!(
                out.status.success(),
                "axis {key}: {}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
    }
}

/// Regression: a one-run sweep cell's lower bound had a NaN standard error, written as `null`
/// into its job file, which the sweep then could not read back ("invalid type: null, expected
/// f64"); `arson bound --runs 1` printed "standard error NaN s".
#[test]
fn one_run_cells_have_no_standard_error_and_their_job_files_read_back() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = dir.path();
    std::fs::write(d.join("one.toml"), "runs = 1\n[axes]\nagents = [1, 2]\n")
        .unwrap_or_else(|e| panic!("{e}"));
    stdout(&arson_in(
        d,
        &["sweep", "one.toml", "--out", "out", "--quiet"],
    ));
    let baselines =
        std::fs::read_to_string(d.join("out/baselines.csv")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(baselines.lines().count(), 3, "{baselines}");
    stdout(&arson_in(d, &["plot", "out"]));
    let v: Value = serde_json::from_str(&stdout(&arson_in(d, &["bound", "--runs", "1", "--json"])))
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        v["bound_se_s"].is_null() && v["bound_s"].as_f64().is_some_and(|b| b > 0.0),
        "{v}"
    );
    let text = stdout(&arson_in(d, &["bound", "--runs", "1"]));
    assert!(
        text.contains("standard error n/a: one run") && !text.contains("NaN"),
        "{text}"
    );
    let two: Value =
        serde_json::from_str(&stdout(&arson_in(d, &["bound", "--runs", "2", "--json"])))
            .unwrap_or_else(|e| panic!("{e}"));
    assert!(
        two["bound_se_s"].as_f64().is_some_and(|se| se > 0.0),
        "{two}"
    );
}

/// Issue 30: the README's list of the options that are flags only (not config keys) missed
/// `--key-file` and `--trace`. Every option `arson run --help` lists is a config key, a flag of
/// that list, or one of the options about the invocation itself.
#[test]
fn every_run_flag_is_a_config_key_or_in_the_readmes_flag_only_list() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let help = stdout(&arson_in(dir.path(), &["run", "--help"]));
    let flags: Vec<String> = help
        .lines()
        .filter_map(|l| {
            let l = l.trim_start();
            let l = l.split_once(", ").map_or(
                l,
                |(short, long)| {
                    if short.len() == 2 { long } else { l }
                },
            );
            l.strip_prefix("--")
                .map(|f| {
                    f.split(|c: char| !(c.is_ascii_alphanumeric() || c == '-'))
                        .next()
                        .unwrap_or("")
                })
                .filter(|f| !f.is_empty())
                .map(str::to_string)
        })
        .collect();
    assert!(flags.len() > 40, "read only {flags:?} from {help}");
    let readme =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../README.md"))
            .unwrap_or_else(|e| panic!("{e}"));
    let joined = readme.split_whitespace().collect::<Vec<_>>().join(" ");
    let sentence = joined
        .split(". ")
        .find(|s| s.contains("are flags only"))
        .unwrap_or_else(|| panic!("the README has no sentence of the flags that are flags only"));
    let flag_only: Vec<&str> = sentence
        .split('`')
        .skip(1)
        .step_by(2)
        .filter_map(|w| w.strip_prefix("--"))
        .collect();
    let keys = arson_orchestrator::config::RawConfig::keys();
    let keys: Vec<&str> = keys.iter().map(String::as_str).collect();
    // About the invocation, not the run: where options come from and how results are printed.
    let invocation = [
        "config",
        "set",
        "json",
        "print-config",
        "help",
        "quiet",
        "verbose",
    ];
    for flag in &flags {
        assert!(
            keys.contains(&flag.as_str())
                || flag_only.contains(&flag.as_str())
                || invocation.contains(&flag.as_str()),
            "--{flag} is neither a config key nor in the README's flag-only list {flag_only:?}"
        );
        assert!(
            !(keys.contains(&flag.as_str()) && flag_only.contains(&flag.as_str())),
            "--{flag} is a config key, yet the README lists it as a flag only"
        );
    }
    for f in &flag_only {
        // An alias (`--experiment`) is in the help beside its option.
        assert!(
            flags.iter().any(|g| g == f)
                || help.contains(&format!("--{f} "))
                || help.contains(&format!("--{f}]")),
            "the README lists --{f} as a flag only, but arson run has no such option"
        );
    }
}

/// Regression: `arson prior-map --help` said "[default: 100] [default: 100]" for `--cell-m` and
/// twice "[default: wgs84]" for `--coordinates` (the text named the default that clap adds
/// itself). No option of any command says its default twice.
#[test]
fn no_option_of_any_command_says_its_default_twice() {
    let dir = std::env::temp_dir();
    let help = stdout(&arson_in(&dir, &["--help"]));
    let commands: Vec<String> = help
        .lines()
        .skip_while(|l| !l.starts_with("Commands:"))
        .skip(1)
        .take_while(|l| !l.trim().is_empty())
        .filter_map(|l| l.split_whitespace().next().map(str::to_string))
        .filter(|c| c != "help")
        .collect();
    assert!(commands.len() > 5, "{help}");
    for command in &commands {
        let text = stdout(&arson_in(&dir, &[command, "--help"]));
        // Over wrapped lines too: a default right after another one.
        let flat = text.split_whitespace().collect::<Vec<_>>().join(" ");
        for (at, _) in flat.match_indices("] [default:") {
            let before = &flat[..at];
            let open = before.rfind('[').unwrap_or(0);
            let default = &before[open..];
            assert!(
                !default.starts_with("[default:") || default.contains(']'),
                "arson {command} --help: {default}{}",
                flat[at..].chars().take(30).collect::<String>()
            );
        }
    }
}

/// `arson prior-map` of the zones `zones` (written into `dir`) on a 10x10 grid in metres, with
/// `--outside outside`.
fn prior_map_of(dir: &Path, zones: &str, outside: &str) -> Output {
    let path = dir.join("zones.geojson");
    std::fs::write(&path, zones).unwrap_or_else(|e| panic!("{e}"));
    let path = path.display().to_string();
    arson_in(
        dir,
        &[
            "prior-map",
            "--zones",
            &path,
            "--grid",
            "10x10",
            "--coordinates",
            "metres",
            "--outside",
            outside,
        ],
    )
}

/// Regression (issue 32): `prior-map --outside 1e308`, and a zone whose prior is 1e308, were
/// refused with the number in 309 digits. A refusal shows it in a short form (1e308, 1e+308).
#[test]
fn prior_map_refusals_show_huge_numbers_as_written() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let zone = |prior: &str| {
        format!(
            r#"{{"type":"FeatureCollection","features":[{{"type":"Feature","properties":{{"prior":{prior}}},"geometry":{{"type":"Polygon","coordinates":[[[0,0],[500,0],[500,500],[0,500],[0,0]]]}}}}]}}"#
        )
    };
    let cases = [
        ("0.5", "1e308", "--outside 1e308 is invalid"),
        ("1e308", "0.1", "prior 1e+308 is invalid"),
    ];
    for (zone_prior, outside, says) in cases {
        let out = prior_map_of(dir.path(), &zone(zone_prior), outside);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{stderr}");
        assert!(stderr.contains(says), "{stderr}");
        assert!(!stderr.contains("0000000000"), "{stderr}");
    }
}

/// Issue 32: `prior-map --zones` took a zone that crosses itself (a bow tie), an area that
/// `arson coverage` refuses; and it panicked (exit 101, in the geojson crate's conversion) on a
/// position of one number, which fuzzing found. Both are refused (exit 2), naming the feature
/// and why.
#[test]
fn prior_map_refuses_a_zone_that_crosses_itself_or_has_a_position_of_one_number() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    for (ring, says) in [
        (
            "[[0,0],[500,500],[500,0],[0,500],[0,0]]",
            "not a valid polygon",
        ),
        (
            "[[0,0],[500],[500,500],[0,0]]",
            "position [500.0] is invalid: two numbers",
        ),
    ] {
        let zones = format!(
            r#"{{"type":"FeatureCollection","features":[{{"type":"Feature","properties":{{"prior":0.2}},"geometry":{{"type":"Polygon","coordinates":[{ring}]}}}}]}}"#
        );
        let out = prior_map_of(dir.path(), &zones, "0.1");
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{ring}: {stderr}");
        assert!(
            stderr.contains("feature 0") && stderr.contains(says),
            "{ring}: {stderr}"
        );
    }
}

/// Issue 32: a huge number given to a prior map file, an origin or the sensor radius came back
/// in its 309 digits; each is now named as written.
#[test]
fn refusals_of_maps_origins_and_radii_show_huge_numbers_as_written() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let map = dir.path().join("huge.map");
    std::fs::write(&map, "0.01,1e308\n0.01,0.01\n").unwrap_or_else(|e| panic!("{e}"));
    let map = map.display().to_string();
    let cases: [(&[&str], &str); 4] = [
        (
            &["run", "--grid", "2x2", "--prior-map", &map],
            "\"1e308\" is invalid",
        ),
        (
            &["coverage", "--area", "500x300", "--radius", "-1e308"],
            "--radius -1e308 is invalid",
        ),
        (
            &[
                "coverage", "--area", "500x300", "--radius", "25", "--origin", "1e308,8",
                "--export", "out",
            ],
            "latitude 1e308 is invalid",
        ),
        (
            &[
                "coverage",
                "--area",
                "500x300",
                "--radius",
                "25",
                "--origin",
                "47,-1e308",
                "--export",
                "out",
            ],
            "longitude -1e308 is invalid",
        ),
    ];
    for (args, says) in cases {
        let out = arson_in(dir.path(), args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
        assert!(!stderr.contains("0000000000"), "{args:?}: {stderr}");
    }
}
