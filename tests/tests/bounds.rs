//! Issue 14: every input has a bound, and what exceeds it is refused (exit code 2) before it is
//! read whole or built. Each test runs the real binary under an address-space limit
//! (`ulimit -v`; a run's memory under a data limit, `ulimit -d`) and a time limit (`timeout 60`,
//! exit code 124), so that a regression shows as a failed allocation or a timeout, not as a
//! swapping machine or a sweep that runs for hours.

use std::path::Path;
use std::process::Output;

use arson_tests::arson_bin;

/// `arson ARGS` after the shell lines `prelude` (limits, environment), killed after 60 s.
fn arson_after(prelude: &str, args: &[&str]) -> Output {
    let quoted: Vec<String> = std::iter::once(arson_bin().display().to_string())
        .chain(args.iter().map(|a| a.to_string()))
        .map(|a| format!("'{}'", a.replace('\'', r"'\''")))
        .collect();
    let script = format!("{prelude}; exec timeout 60 {}", quoted.join(" "));
    std::process::Command::new("sh")
        .args(["-c", &script])
        .output()
        .unwrap_or_else(|e| panic!("cannot start sh: {e}"))
}

/// `arson ARGS` with at most `limit_mib` MiB of address space, killed after 60 s.
fn arson_limited(args: &[&str], limit_mib: u64) -> Output {
    arson_after(&format!("ulimit -v {}", limit_mib * 1024), args)
}

/// `arson sweep PATH --out DIR` is refused (in 1 GiB), saying each of `says`; returns DIR.
fn refused_sweep(path: &Path, says: &[&str]) -> std::path::PathBuf {
    let out = path.with_extension("out");
    refused_within(
        &[
            "sweep",
            &path.display().to_string(),
            "--out",
            &out.display().to_string(),
        ],
        1024,
        says,
    );
    out
}

fn refused_within(args: &[&str], limit_mib: u64, says: &[&str]) {
    let out = arson_limited(args, limit_mib);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "arson {args:?}: {err}");
    for s in says {
        assert!(err.contains(s), "arson {args:?} does not say {s:?}: {err}");
    }
    assert!(out.stdout.is_empty(), "arson {args:?} printed results");
}

/// Regression: `arson run --config /dev/zero` grew past 8 GB.
#[test]
fn an_endless_config_file_is_refused_at_its_bound() {
    refused_within(
        &["run", "--config", "/dev/zero"],
        1024,
        &["/dev/zero", "more than 1 MiB", "config file"],
    );
}

/// Regression: an 80 MB sweep file with a 20M-value axis passed 8 GB.
#[test]
fn a_sweep_file_larger_than_its_bound_is_refused_unread() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let path = dir.path().join("huge.toml");
    let values: Vec<String> = (0..400_000).map(|i| format!("{}", i % 90 + 1)).collect();
    let text = format!("[axes]\nfires = [{}]\n", values.join(", "));
    assert!(text.len() > 1 << 20);
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("{e}"));
    let out = refused_sweep(&path, &["huge.toml", "more than 1 MiB", "sweep file"]);
    assert!(!out.exists(), "a refused sweep made its folder");
}

/// Regression: a sweep whose axes multiply to 10^9 jobs aborted in `Sweep::parse` with "memory
/// allocation of 296000000000 bytes failed" (exit 134).
#[test]
fn a_sweep_of_a_billion_jobs_is_refused_before_it_is_built() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let path = dir.path().join("billion.toml");
    let axis = (1..=10)
        .map(|i| format!("{}", 0.5 + f64::from(i) / 100.0))
        .collect::<Vec<_>>()
        .join(", ");
    let text: String = std::iter::once("[axes]\n".to_string())
        .chain(
            [
                "ptp",
                "pfp",
                "prior",
                "cell-m",
                "speed",
                "circle-m",
                "p-sure",
                "max-time-h",
                "pso-w",
            ]
            .iter()
            .map(|k| format!("{k} = [{axis}]\n")),
        )
        .collect();
    std::fs::write(&path, text).unwrap_or_else(|e| panic!("{e}"));
    let out = refused_sweep(
        &path,
        &[
            "the product of the axes",
            "ptp (10) x pfp (10)",
            "more than 100000 jobs",
        ],
    );
    assert!(!out.exists(), "a refused sweep made its folder");
}

/// A trace is read up to its bound (1 GiB), then refused.
#[test]
fn an_endless_trace_is_refused_at_its_bound() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let out = dir.path().join("run.svg");
    refused_within(
        &["plot-run", "/dev/zero", "--out", &out.display().to_string()],
        4096,
        &["/dev/zero", "more than 1 GiB", "trace"],
    );
    assert!(!Path::new(&out).exists());
}

/// `arson ARGS` on one thread (`RAYON_NUM_THREADS=1`: no thread stacks that grow with the
/// machine's cores) with at most `limit_mib` MiB of data (`ulimit -d`: the heap, anonymous
/// mappings, thread stacks), killed after 60 s.
fn arson_with_data_limit(args: &[&str], limit_mib: u64) -> Output {
    arson_after(
        &format!("ulimit -d {}; export RAYON_NUM_THREADS=1", limit_mib * 1024),
        args,
    )
}

/// The data a run may use whatever its length: the fixed code's run below needs about 6 MiB.
const RUN_DATA_MIB: u64 = 16;

/// One run of about 1.5 x 10^6 decisions (4 UAVs for 480 simulated hours, censored) with the
/// extra flags, in [`RUN_DATA_MIB`] of data. A UAV that kept 16 bytes a decision would need
/// 24 MB more than that, so the limit catches the growth in a run a tenth as long as the one
/// of the regression (which took 374 s of the suite's time under `ulimit -v 400 MiB`).
fn a_long_run_fits_in_bounded_memory(extra: &[&str]) {
    let mut args = vec![
        "run",
        "--ptp",
        "0.500001",
        "--pfp",
        "0.5",
        "--max-time-h",
        "480",
        "--runs",
        "1",
        "--agents",
        "4",
        "--transport",
        "inproc",
        "--json",
    ];
    args.extend_from_slice(extra);
    let out = arson_with_data_limit(&args, RUN_DATA_MIB);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{extra:?}: {}: {err}", out.status);
    let v: serde_json::Value =
        serde_json::from_slice(&out.stdout).unwrap_or_else(|e| panic!("{e}: {err}"));
    assert_eq!(
        v["runs"][0]["censored"].as_bool(),
        Some(true),
        "{}",
        v["runs"][0]
    );
}

/// Regression (issue 14): one run's memory grew with its length (`--ptp 0.500001 --pfp 0.5
/// --max-time-h 1e12` reached 18.6 GB in-process: each UAV kept its whole track of decisions,
/// used only under a finite radio range). Now it is not kept without a range, and only the part
/// a message can still be judged against with one. The bound checked does not depend on the
/// run's length, so the run is short (issue 30): with the track kept whole again (the code
/// before the fix), both cases fail here, out of memory (docs/TESTING.md).
#[test]
fn a_run_of_a_million_decisions_fits_in_bounded_memory() {
    a_long_run_fits_in_bounded_memory(&[]);
    a_long_run_fits_in_bounded_memory(&["--range-m", "500", "--latency-s", "12"]);
}

/// Issue 32: `plot-run` held the whole trace and a line per decision in its figure (a 196 MB
/// trace of 10^6 events took 1.79 GB). It now reads the trace line by line, keeps no message,
/// and draws a leg flown again once: an 18 MB trace (a 12-hour random walk of 4 UAVs, about
/// 110 000 events) is drawn in 48 MiB of data, where the code before needed more than 96 MiB.
#[test]
fn a_long_trace_is_drawn_in_bounded_memory() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let trace = dir.path().join("walk.jsonl");
    let t = trace.to_str().unwrap_or_default();
    let out = arson_tests::ipc::arson_output(&[
        "run",
        "--transport",
        "inproc",
        "--agents",
        "4",
        "--grid",
        "10x10",
        "--policy",
        "random",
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
        "--trace",
        t,
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let bytes = std::fs::metadata(&trace).map_or(0, |m| m.len());
    assert!(bytes > 10 << 20, "the trace is too short: {bytes} bytes");
    let svg = dir.path().join("walk.svg");
    let out = arson_with_data_limit(
        &[
            "plot-run",
            t,
            "--run",
            "0",
            "--out",
            svg.to_str().unwrap_or_default(),
        ],
        48,
    );
    assert!(
        out.status.success(),
        "{}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(svg.with_extension("png").exists());
}

/// Issue 32: under a small `ulimit -v` an experiment of processes ended saying "UAV 1 broke
/// the protocol: its process died while starting, 5 times" (an allocation failure, not a
/// protocol fault), or that its shared memory "is damaged" (it could not be mapped). Each
/// refusal now names how the agent ended and the limit, and the agents' own last words
/// ("memory allocation of 41 bytes failed") reach the terminal as whole lines that name their
/// agent.
#[test]
fn an_address_space_limit_too_small_for_the_agents_is_named() {
    for (limit_mib, says) in [
        (
            110,
            "agent could not be started: its process died while starting, 5 times",
        ),
        (64, "its services cannot be made"),
    ] {
        let name = arson_tests::ipc::unique_name("ulimit");
        let out = arson_limited(
            &[
                "run",
                "--agents",
                "16",
                "--grid",
                "30x30",
                "--runs",
                "40",
                "--ipc-name",
                &name,
            ],
            limit_mib,
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{limit_mib} MiB: {err}");
        assert!(err.contains(says), "{limit_mib} MiB: {err}");
        assert!(
            err.contains(&format!(
                "the address-space limit (ulimit -v) is {limit_mib} MiB"
            )),
            "{limit_mib} MiB: {err}"
        );
        assert!(
            !err.contains("broke the protocol") && !err.contains("is damaged"),
            "{limit_mib} MiB: {err}"
        );
        // The agents' last words come through whole lines, each naming its agent (they were
        // written to the terminal directly, and two agents failing together interleaved).
        for line in err.lines().filter(|l| l.contains("memory allocation of")) {
            let words: Vec<&str> = line.split_whitespace().collect();
            assert!(
                matches!(
                    words.as_slice(),
                    ["arson-agent", uav, "memory", "allocation", "of", bytes, "bytes", "failed"]
                        if uav.trim_end_matches(':').parse::<u32>().is_ok()
                            && uav.ends_with(':')
                            && bytes.parse::<u64>().is_ok()
                ),
                "{limit_mib} MiB: a line not whole or not named: {line:?}"
            );
        }
        assert_eq!(
            arson_tests::ipc::leftovers(&name),
            Vec::<std::path::PathBuf>::new()
        );
    }
}
