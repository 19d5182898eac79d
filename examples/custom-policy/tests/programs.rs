//! `arson-example` and `arson-example-agent` run `nearest-likely` like any policy of ARSOn's:
//! listed in the help, the same runs in-process, over iceoryx2 and over Zenoh, refused by name
//! by programs that lack it.

use std::path::PathBuf;
use std::process::Command;

use arson_agents::policy::Policy;
use arson_example_policy::NEAREST_LIKELY;
use arson_tests::equality::{self, Programs};

fn programs() -> Programs {
    Programs {
        arson: PathBuf::from(env!("CARGO_BIN_EXE_arson-example")),
        agent: PathBuf::from(env!("CARGO_BIN_EXE_arson-example-agent")),
    }
}

fn nearest_likely() -> Policy {
    Policy::of(&NEAREST_LIKELY)
}

#[test]
fn nearest_likely_over_iceoryx2_gives_the_runs_of_inproc() {
    equality::ipc_equals_inproc(&programs(), nearest_likely());
}

#[test]
fn nearest_likely_over_zenoh_gives_the_runs_and_trace_of_inproc() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    equality::zenoh_equals_inproc(&programs(), nearest_likely(), dir.path());
}

#[test]
fn the_help_and_the_policy_list_name_it_beside_the_builtins() {
    let output = |args: &[&str]| {
        let out = Command::new(&programs().arson)
            .args(args)
            .output()
            .unwrap_or_else(|e| panic!("{e}"));
        String::from_utf8_lossy(&out.stdout).into_owned()
    };
    let help = output(&["run", "--help"]);
    let policy = help
        .lines()
        .find(|l| l.trim_start().starts_with("--policy"))
        .unwrap_or_else(|| panic!("no --policy in:\n{help}"));
    assert!(
        policy.contains("odds-time-pair, nearest-likely"),
        "{policy}"
    );
    let table = output(&["policies"]);
    let line = table
        .lines()
        .find(|l| l.trim_start().starts_with("nearest-likely"))
        .unwrap_or_else(|| panic!("no nearest-likely line in:\n{table}"));
    assert!(line.contains(NEAREST_LIKELY.summary), "{line}");
    let list = Command::new(&programs().arson)
        .args(["policies", "--json"])
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let list: serde_json::Value =
        serde_json::from_slice(&list.stdout).unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<&str> = list["policies"]
        .as_array()
        .map(|a| a.iter().filter_map(|p| p["name"].as_str()).collect())
        .unwrap_or_default();
    assert_eq!(names.first(), Some(&"psychic"));
    assert_eq!(names.last(), Some(&"nearest-likely"));
}

#[test]
fn it_searches_the_whole_grid_and_finds_the_fires() {
    let json = programs().run(
        &[
            "--policy",
            "nearest-likely",
            "--agents",
            "2",
            "--runs",
            "20",
        ],
        "inproc",
        None,
    );
    let runs = json["runs"].as_array().cloned().unwrap_or_default();
    assert_eq!(runs.len(), 20);
    // At the default sensor every run of a policy that reaches every cell confirms its fire
    // well before the censoring time.
    assert!(
        runs.iter()
            .all(|r| r["censored"] == false && r["found"] == true),
        "{runs:?}"
    );
}

#[test]
fn arson_agent_without_the_policy_refuses_it_by_name() {
    let lacking = Programs {
        agent: arson_tests::agent_bin(),
        ..programs()
    };
    let out = lacking
        .command()
        .args(["run", "--policy", "nearest-likely", "--runs", "1"])
        .args(["--transport", "ipc", "--ipc-name"])
        .arg(arson_tests::ipc::unique_name("lacking"))
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stderr}");
    assert!(
        stderr.contains("agent program has no policy \"nearest-likely\""),
        "{stderr}"
    );
}

#[test]
fn arson_without_the_policy_refuses_the_name_and_lists_what_it_has() {
    let out = Command::new(arson_tests::arson_bin())
        .args(["run", "--policy", "nearest-likely", "--runs", "1"])
        .output()
        .unwrap_or_else(|e| panic!("{e}"));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("\"nearest-likely\""), "{stderr}");
    assert!(stderr.contains("one of psychic, random"), "{stderr}");
}

/// The policy lives in this crate only: outside `examples/` its name is in docs alone.
#[test]
fn outside_examples_only_docs_name_the_policy() {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let out = Command::new("git")
        .current_dir(&root)
        .args(["grep", "-l", "nearest-likely", "--", ".", ":!examples"])
        .output()
        .unwrap_or_else(|e| panic!("git grep: {e}"));
    // Found in the docs (POLICIES.md walks through it), so an empty answer would be git failing.
    assert!(
        out.status.success(),
        "git grep: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let files = String::from_utf8_lossy(&out.stdout);
    assert!(files.lines().any(|f| f == "docs/POLICIES.md"), "{files}");
    let outside: Vec<&str> = files
        .lines()
        .filter(|f| !(f.ends_with(".md") || f.starts_with("docs/")))
        .collect();
    assert_eq!(outside, Vec::<&str>::new());
}
