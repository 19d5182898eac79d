//! The experiment scripts (`scripts/*.sh`) with `--out DIR` (issue 18): everything goes into DIR
//! and nothing into the checkout, so they run from a checkout nobody may write to. Each runs on
//! a copy of the checkout's scripts and sweep files, with `--runs 1` (a smoke run), against the
//! arson under test.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use arson_tests::arson_bin;

fn checkout() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap_or_else(|| panic!("the tests crate has a parent"))
        .to_path_buf()
}

/// Every file under `dir` with its bytes.
fn contents(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut files = BTreeMap::new();
    let mut todo = vec![dir.to_path_buf()];
    while let Some(d) = todo.pop() {
        for entry in std::fs::read_dir(&d).unwrap_or_else(|e| panic!("{}: {e}", d.display())) {
            let path = entry.unwrap_or_else(|e| panic!("{e}")).path();
            if path.is_dir() {
                todo.push(path);
            } else {
                let bytes = std::fs::read(&path).unwrap_or_else(|e| panic!("{e}"));
                files.insert(path, bytes);
            }
        }
    }
    files
}

/// A copy of the checkout's `scripts/` and `experiments/*.toml` in `root`.
fn copy_checkout(root: &Path) {
    for (folder, only_toml) in [("scripts", false), ("experiments", true)] {
        std::fs::create_dir_all(root.join(folder)).unwrap_or_else(|e| panic!("{e}"));
        for entry in std::fs::read_dir(checkout().join(folder)).unwrap_or_else(|e| panic!("{e}")) {
            let path = entry.unwrap_or_else(|e| panic!("{e}")).path();
            let is_toml = path.extension().is_some_and(|x| x == "toml");
            if path.is_file() && (is_toml || !only_toml) {
                let name = path.file_name().unwrap_or_default();
                std::fs::copy(&path, root.join(folder).join(name))
                    .unwrap_or_else(|e| panic!("{e}"));
            }
        }
    }
}

fn script(copy: &Path, cwd: &Path, name: &str, args: &[&str]) -> Output {
    Command::new("bash")
        .arg(copy.join("scripts").join(name))
        .args(args)
        .env("ARSON_BIN", arson_bin())
        .current_dir(cwd)
        .output()
        .unwrap_or_else(|e| panic!("cannot start bash: {e}"))
}

fn succeeded(out: &Output, what: &str) -> String {
    assert!(
        out.status.success(),
        "{what}: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).to_string()
}

/// Regression: the scripts wrote into the checkout (results/, experiments/results/) and could not
/// run on a read-only one.
#[test]
fn the_scripts_write_only_into_the_folder_out_names() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let copy = dir.path().join("checkout");
    copy_checkout(&copy);
    let before = contents(&copy);
    let cwd = dir.path().join("elsewhere");
    std::fs::create_dir_all(&cwd).unwrap_or_else(|e| panic!("{e}"));

    // A relative --out is the caller's, not the checkout's.
    let said = succeeded(
        &script(
            &copy,
            &cwd,
            "reproduce-thesis.sh",
            &["--out", "thesis", "--runs", "1"],
        ),
        "reproduce-thesis.sh",
    );
    assert!(said.contains("chapter 4 reproduced into"), "{said}");
    for fig in ["fig4-5", "fig4-6", "fig4-7", "fig4-8", "fig4-9"] {
        let summary = cwd.join("thesis").join(fig).join("summary.csv");
        assert!(summary.is_file(), "{} missing", summary.display());
    }
    assert!(
        cwd.join("thesis/fig4-8/theoretical_individual.csv")
            .is_file()
    );
    assert!(cwd.join("thesis/fig4-8/references.csv").is_file());

    // Regression (issue 35, item 9): one figure could not be made alone. fig4-8 alone makes
    // fig4-7 too (its theoretical individual comes from it), and nothing else.
    let said = succeeded(
        &script(
            &copy,
            &cwd,
            "reproduce-thesis.sh",
            &["--out", "one", "--runs", "1", "--only", "fig4-8"],
        ),
        "reproduce-thesis.sh --only fig4-8",
    );
    assert!(
        said.contains("fig4-8 of chapter 4 reproduced into"),
        "{said}"
    );
    let mut made: Vec<String> = std::fs::read_dir(cwd.join("one"))
        .unwrap_or_else(|e| panic!("{e}"))
        .map(|e| e.map(|e| e.file_name().to_string_lossy().into_owned()))
        .collect::<Result<_, _>>()
        .unwrap_or_else(|e| panic!("{e}"));
    made.sort();
    assert_eq!(made, ["fig4-7", "fig4-8"]);
    assert!(cwd.join("one/fig4-8/theoretical_individual.csv").is_file());

    let said = succeeded(
        &script(
            &copy,
            &cwd,
            "cooperation.sh",
            &["--out", "coop", "--runs", "1"],
        ),
        "cooperation.sh",
    );
    assert!(said.contains("cooperation experiments"), "{said}");
    let sweeps = std::fs::read_dir(cwd.join("coop"))
        .unwrap_or_else(|e| panic!("{e}"))
        .count();
    assert_eq!(sweeps, 9, "one folder per comm sweep");
    assert!(cwd.join("coop/comm-drop/baselines.csv").is_file());

    let figures = dir.path().join("figures");
    let figures_arg = figures.to_str().unwrap_or_default();
    succeeded(
        &script(
            &copy,
            &cwd,
            "coverage-figures.sh",
            &["--out", figures_arg, "--built-sqrt-n", "10"],
        ),
        "coverage-figures.sh",
    );
    assert!(figures.join("fig3-14-built.svg").is_file());

    // The README's demo pictures (issue 35, item 8: the demo's fire is no longer in the start
    // cell), redrawn by a script into --out only.
    let said = succeeded(
        &script(&copy, &cwd, "replay-demo.sh", &["--out", "demo"]),
        "replay-demo.sh",
    );
    assert!(said.contains("replay-demo-late.png"), "{said}");
    for name in ["replay-demo-early.png", "replay-demo-late.png"] {
        let png = std::fs::read(cwd.join("demo").join(name)).unwrap_or_else(|e| panic!("{e}"));
        assert!(png.starts_with(b"\x89PNG"), "{name} is not a PNG");
    }

    assert!(
        contents(&copy) == before,
        "a script wrote into the checkout"
    );
    assert!(!copy.join("results").exists() && !copy.join("experiments/results").exists());

    // Options that do not exist or do not apply are refused by name (exit 2), before any work.
    for (name, args, says) in [
        (
            "reproduce-thesis.sh",
            &["--bogus"][..],
            "unknown option --bogus",
        ),
        (
            "cooperation.sh",
            &["--runs", "0"][..],
            "--runs 0: a whole number >= 1",
        ),
        ("coverage-figures.sh", &["--runs", "3"][..], "do not apply"),
        (
            "reproduce-thesis.sh",
            &["--transport", "tcp"][..],
            "--transport tcp: ipc or inproc",
        ),
        ("cooperation.sh", &["--out"][..], "--out needs a value"),
        (
            "reproduce-thesis.sh",
            &["--only", "fig4-10"][..],
            "--only fig4-10: one of fig4-5",
        ),
    ] {
        let out = script(&copy, &cwd, name, args);
        assert_eq!(out.status.code(), Some(2), "{name} {args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(says), "{name} {args:?}: {err}");
    }
    let help = succeeded(
        &script(&copy, &cwd, "cooperation.sh", &["--help"]),
        "--help",
    );
    assert!(
        help.contains("Usage: scripts/cooperation.sh [--out DIR]"),
        "{help}"
    );
}
