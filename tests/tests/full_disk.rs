//! What fails beside the results never loses them: a trace or an export on a disk that fills up
//! (a small tmpfs mounted in a mount namespace of the test's own, so it needs root).

use std::path::Path;
use std::process::{Command, Output};

use arson_tests::ipc::{leftovers, runs_of, unique_name};
use serde_json::Value;

/// Runs `program args` with a tmpfs of `size` (e.g. `64k`) mounted at `disk`, in a mount
/// namespace of its own (gone with the process: nothing to unmount).
fn on_a_small_disk(disk: &Path, size: &str, program: &Path, args: &[&str]) -> Output {
    std::fs::create_dir_all(disk).unwrap_or_else(|e| panic!("{e}"));
    let script = format!(
        "mount -t tmpfs -o size={size} arson-full-disk '{}' || exit 99; exec \"$@\"",
        disk.display()
    );
    let out = Command::new("unshare")
        .args([
            "--mount",
            "--propagation",
            "private",
            "sh",
            "-c",
            &script,
            "sh",
        ])
        .arg(program)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot start unshare (util-linux): {e}"));
    let uid = std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix("Uid:"))
                .map(|l| l.split_whitespace().next().unwrap_or("?").to_string())
        })
        .unwrap_or_default();
    assert_ne!(
        out.status.code(),
        Some(99),
        "mounting a tmpfs needs root (a mount namespace of the test's own), and this test runs \
         as uid {uid}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

/// Issue 32: `arson run --trace FULL_DISK/t.jsonl --json` on a full disk exited 1 with "No space
/// left on device", printed nothing and left the trace cut mid-line: every finished run was lost
/// with the side output. Now the experiment stops after the run whose trace could not be
/// written, and prints the runs before it (those of a run without a trace) with `stopped`.
#[test]
fn a_trace_on_a_full_disk_stops_the_experiment_and_keeps_the_finished_runs() {
    let args = [
        "--agents", "2", "--grid", "10x10", "--runs", "400", "--seed", "3", "--json",
    ];
    let mut plain = vec!["run"];
    plain.extend(args);
    plain.extend(["--transport", "inproc"]);
    let reference = runs_of(&arson_tests::ipc::arson_output(&plain));
    for transport in ["inproc", "ipc"] {
        let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
        let disk = dir.path().join("disk");
        let trace = disk.join("t.jsonl");
        let name = unique_name("full-disk");
        let mut all = vec!["run"];
        all.extend(args);
        let trace_arg = trace.to_str().unwrap_or_default();
        all.extend(["--transport", transport, "--trace", trace_arg]);
        if transport == "ipc" {
            all.extend(["--ipc-name", &name]);
        }
        let out = on_a_small_disk(&disk, "64k", &arson_tests::arson_bin(), &all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{transport}: {stderr}");
        let v: Value = serde_json::from_slice(&out.stdout)
            .unwrap_or_else(|e| panic!("{transport}: no results on stdout ({e}): {stderr}"));
        let runs = v["runs"].as_array().cloned().unwrap_or_default();
        assert!(
            !runs.is_empty() && runs.len() < 400,
            "{transport}: {} runs: the disk should fill after some",
            runs.len()
        );
        assert_eq!(
            &runs[..],
            reference.as_array().map_or(&[][..], |r| &r[..runs.len()]),
            "{transport}: the finished runs are not those of a run without a trace"
        );
        assert_eq!(v["stopped"]["run"].as_u64(), Some(runs.len() as u64), "{v}");
        let reason = v["stopped"]["reason"].as_str().unwrap_or_default();
        assert!(
            reason.contains("trace") && reason.contains("No space left on device"),
            "{transport}: {reason}"
        );
        assert!(
            stderr.contains("the experiment stopped at run"),
            "{transport}: {stderr}"
        );
        assert_eq!(leftovers(&name), Vec::<std::path::PathBuf>::new());
    }
}

/// Issue 32: `arson coverage --export DIR` on a full disk left a 0-byte mission file behind and
/// printed the OS error twice ("... No space left on device ... Caused by: No space left on
/// device"). Now every file is written under a temporary name and renamed once whole, and the
/// error says its cause once.
#[test]
fn an_export_on_a_full_disk_leaves_no_cut_file_and_says_why_once() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let coverage = |export: &str| {
        [
            "coverage",
            "--area",
            "2000x1500",
            "--radius",
            "25",
            "--uavs",
            "3",
            "--origin",
            "47.0,8.0",
            "--export",
            export,
        ]
        .map(String::from)
    };
    let reference = dir.path().join("reference");
    let args = coverage(reference.to_str().unwrap_or_default());
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let whole = arson_tests::ipc::arson_output(&args);
    assert!(
        whole.status.success(),
        "{}",
        String::from_utf8_lossy(&whole.stderr)
    );
    let disk = dir.path().join("disk");
    let out_dir = disk.join("missions");
    // What the export left, copied out of the namespace before its tmpfs goes.
    let left = dir.path().join("left");
    let script = format!(
        "\"$@\"; code=$?; mkdir -p '{left}'; cp -a '{out}'/. '{left}'/ 2>/dev/null; exit $code",
        left = left.display(),
        out = out_dir.display()
    );
    let bin = arson_tests::arson_bin();
    let args = coverage(out_dir.to_str().unwrap_or_default());
    let mut all = vec!["-c", &script, "sh", bin.to_str().unwrap_or_default()];
    all.extend(args.iter().map(String::as_str));
    let out = on_a_small_disk(&disk, "24k", Path::new("sh"), &all);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert_eq!(
        stderr.matches("No space left on device").count(),
        1,
        "the cause once: {stderr}"
    );
    let mut kept = 0;
    for entry in std::fs::read_dir(&left)
        .unwrap_or_else(|e| panic!("{e}"))
        .flatten()
    {
        let name = entry.file_name();
        let here = std::fs::read(entry.path()).unwrap_or_else(|e| panic!("{e}"));
        let there = std::fs::read(reference.join(&name)).unwrap_or_default();
        assert!(
            here == there,
            "{name:?} was left cut ({} of {} bytes)",
            here.len(),
            there.len()
        );
        kept += 1;
    }
    let all = std::fs::read_dir(&reference).map_or(0, Iterator::count);
    assert!(
        kept < all,
        "the disk did not fill: {kept} of {all} files written"
    );
}
