//! `arson sweep` and `arson merge` with the real binary: sharded and merged output equals an
//! unsharded sweep byte for byte, an interrupted sweep is completed by `--resume` without lost or
//! duplicated rows, and bad sweep files are refused before any run.

use std::path::{Path, PathBuf};
use std::process::Output;

use arson_tests::ipc::arson_output;

const SWEEP: &str = "runs = 7\nseed = 3\npolicies = [\"coverage\", \"greedy\", \"random\"]\n[base]\ngrid = \"6x5\"\n[axes]\nptp = [0.9, 0.6]\npfp = [0.0, 0.1]\n";

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn read(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(name))
        .unwrap_or_else(|e| panic!("{}: {e}", dir.join(name).display()))
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap_or_default()
}

/// A temporary folder with the sweep file `text` and its whole (unsharded) sweep in `whole/`.
fn whole_sweep(text: &str) -> (tempfile::TempDir, PathBuf, PathBuf) {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let file = tmp.path().join("sweep.toml");
    std::fs::write(&file, text).unwrap_or_else(|e| panic!("{e}"));
    let whole = tmp.path().join("whole");
    ok(&arson_output(&[
        "sweep",
        path(&file),
        "--out",
        path(&whole),
        "--quiet",
    ]));
    (tmp, file, whole)
}

#[test]
fn shards_merged_equal_the_unsharded_sweep() {
    let (tmp, file, whole) = whole_sweep(SWEEP);
    let mut shards = Vec::new();
    for i in 0..3 {
        let dir = tmp.path().join(format!("shard{i}"));
        ok(&arson_output(&[
            "sweep",
            path(&file),
            "--out",
            path(&dir),
            "--shard",
            &format!("{i}/3"),
            "--quiet",
        ]));
        shards.push(dir);
    }
    let merged = tmp.path().join("merged");
    let mut args = vec!["merge"];
    args.extend(shards.iter().map(|d| path(d)));
    args.extend(["--out", path(&merged)]);
    ok(&arson_output(&args));
    for name in ["runs.csv", "summary.csv", "figures/boxplots.svg"] {
        assert_eq!(read(&whole, name), read(&merged, name), "{name}");
    }
    // The time unit follows the data: seconds below 2 min, minutes below 2 h, else hours.
    let runs_csv = read(&whole, "runs.csv");
    let column = runs_csv
        .lines()
        .next()
        .and_then(|h| h.split(',').position(|c| c == "search_time_s"))
        .unwrap_or_else(|| panic!("runs.csv has no search_time_s"));
    let longest_s = runs_csv
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').nth(column).and_then(|t| t.parse::<f64>().ok()))
        .fold(0.0, f64::max);
    let unit = match longest_s {
        t if t < 120.0 => "s",
        t if t < 7200.0 => "min",
        _ => "h",
    };
    let boxes = read(&whole, "figures/boxplots.svg");
    assert!(
        boxes.contains(&format!("search time ({unit})")),
        "{longest_s} s: not in {unit}"
    );
    // The mean figure's unit follows the means' intervals, not the longest single run.
    let summary = read(&whole, "summary.csv");
    let header: Vec<&str> = summary
        .lines()
        .next()
        .unwrap_or_default()
        .split(',')
        .collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or(usize::MAX);
    let (mean_col, hi_col) = (col("mean_search_time_s"), col("ci95_hi_s"));
    let highest_s = summary
        .lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            let hi = f.get(hi_col).and_then(|t| t.parse::<f64>().ok());
            hi.or_else(|| f.get(mean_col).and_then(|t| t.parse().ok()))
                .unwrap_or(0.0)
        })
        .fold(0.0, f64::max);
    let unit = match highest_s {
        t if t < 120.0 => "s",
        t if t < 7200.0 => "min",
        _ => "h",
    };
    let mean = read(&whole, "figures/mean.svg");
    assert!(
        mean.contains(&format!("mean search time ({unit}), 95% CI")),
        "{highest_s} s: not in {unit}"
    );
    // 2 x 2 cells x 3 policies = 12 jobs, 7 runs each, plus the header.
    assert_eq!(read(&whole, "runs.csv").lines().count(), 12 * 7 + 1);
    assert_eq!(read(&whole, "summary.csv").lines().count(), 12 + 1);
    let header = read(&whole, "runs.csv")
        .lines()
        .next()
        .unwrap_or_default()
        .to_string();
    assert!(
        header.starts_with("job,cell,policy,ptp,pfp,")
            && header.contains(",run,run_seed,found,censored,search_time_s,"),
        "{header}"
    );
    // Issue 35: every setting of the job beside its runs (the axes' once), so a table joins
    // others without the manifest.
    for setting in [
        ",grid,",
        ",agents,",
        ",seed,",
        ",transport,",
        ",p-sure,",
        ",runs,",
    ] {
        assert!(header.contains(setting), "{setting}: {header}");
    }
    assert_eq!(header.matches(",ptp,").count(), 1, "{header}");
    let manifest: serde_json::Value =
        serde_json::from_str(&read(&whole, "manifest.json")).unwrap_or_else(|e| panic!("{e}"));
    for key in [
        "arson",
        "command",
        "sweep_source",
        "configs",
        "start_unix_s",
        "end_unix_s",
        "machine",
    ] {
        assert!(manifest.get(key).is_some(), "manifest lacks {key}");
    }
    // Regression (issue 35, item 6): the merged manifest dropped the sweep's provenance. It
    // keeps what the unsharded one records, and each shard's wall.
    let merged_manifest: serde_json::Value =
        serde_json::from_str(&read(&merged, "manifest.json")).unwrap_or_else(|e| panic!("{e}"));
    for key in ["configs", "sweep_source", "fingerprint", "jobs_in_sweep"] {
        assert_eq!(
            merged_manifest[key], manifest[key],
            "merged manifest's {key}"
        );
    }
    let names = |m: &serde_json::Value| -> Vec<String> {
        m["figures"]
            .as_array()
            .into_iter()
            .flatten()
            .filter_map(|f| f.as_str())
            .filter_map(|f| {
                Path::new(f)
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
            })
            .collect()
    };
    assert_eq!(names(&merged_manifest), names(&manifest));
    assert!(!names(&manifest).is_empty());
    // Each shard's process left its record in its folder's `shards/` (a shard folder alone is
    // not a complete sweep: it has no tables or manifest of its own).
    let walls: Vec<f64> = (0..3)
        .map(|i| {
            let records: Vec<serde_json::Value> = std::fs::read_dir(shards[i].join("shards"))
                .unwrap_or_else(|e| panic!("{e}"))
                .flatten()
                .map(|e| {
                    serde_json::from_str(&std::fs::read_to_string(e.path()).unwrap_or_default())
                        .unwrap_or_else(|e| panic!("{e}"))
                })
                .collect();
            assert_eq!(records.len(), 1, "shard {i}");
            assert!(!shards[i].join("manifest.json").exists(), "shard {i}");
            records[0]["wall_s"].as_f64().unwrap_or(f64::NAN)
        })
        .collect();
    let total = merged_manifest["wall_s"].as_f64().unwrap_or(f64::NAN);
    assert!(
        (total - walls.iter().sum::<f64>()).abs() < 1e-9,
        "{total} {walls:?}"
    );
    assert_eq!(merged_manifest["shards"].as_array().map(Vec::len), Some(3));
}

#[test]
fn an_interrupted_sweep_is_completed_by_resume() {
    let (tmp, file, whole) = whole_sweep(SWEEP);
    // An interrupted sweep: some jobs done, one torn temporary file, stale tables.
    let part = tmp.path().join("part");
    ok(&arson_output(&[
        "sweep",
        path(&file),
        "--out",
        path(&part),
        "--shard",
        "0/2",
        "--quiet",
    ]));
    std::fs::write(part.join("jobs/job-000001.json.tmp"), "{\"torn")
        .unwrap_or_else(|e| panic!("{e}"));
    let refused = arson_output(&["sweep", path(&file), "--out", path(&part), "--quiet"]);
    assert_eq!(
        refused.status.code(),
        Some(2),
        "rerunning into a used folder needs --resume"
    );
    resume_to_whole(&file, &part, &whole);
}

/// `--resume` into `part` completes it to the tables of the whole sweep `whole`.
fn resume_to_whole(file: &Path, part: &Path, whole: &Path) {
    ok(&arson_output(&[
        "sweep",
        path(file),
        "--out",
        path(part),
        "--resume",
        "--quiet",
    ]));
    for name in ["runs.csv", "summary.csv"] {
        assert_eq!(read(whole, name), read(part, name), "{name}");
    }
}

#[test]
fn bad_sweep_files_are_refused_before_any_run() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    for (i, (text, names)) in [
        ("[axes]\nptpp = [0.9]\n", "ptpp"),
        ("[axes]\nptp = []\n", "ptp"),
        ("[axes]\nruns = [3]\n", "runs"),
        ("[axes]\nptp = [\"high\"]\n", "ptp"),
        ("[axes]\nptp = [0.9, 0.05]\npfp = [0.1]\n", "ptp"),
        ("policies = [\"clever\"]\n", "policy"),
        ("colour = \"red\"\n", "colour"),
    ]
    .into_iter()
    .enumerate()
    {
        let file = tmp.path().join(format!("bad{i}.toml"));
        std::fs::write(&file, text).unwrap_or_else(|e| panic!("{e}"));
        let out_dir = tmp.path().join(format!("out{i}"));
        let out = arson_output(&["sweep", path(&file), "--out", path(&out_dir), "--quiet"]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(names), "{text}: {err}");
        assert!(!out_dir.join("jobs").exists(), "{text}: ran something");
    }
    let out = arson_output(&[
        "sweep",
        "/nonexistent.toml",
        "--out",
        path(tmp.path()),
        "--quiet",
    ]);
    assert_eq!(out.status.code(), Some(2));
    let out = arson_output(&[
        "sweep",
        path(&tmp.path().join("bad0.toml")),
        "--out",
        path(tmp.path()),
        "--shard",
        "3/3",
    ]);
    assert_eq!(out.status.code(), Some(2));
}

#[test]
fn a_sweep_killed_mid_way_is_completed_by_resume() {
    use std::time::Duration;
    // Planned runs are slow enough that the kill lands between jobs.
    let text = "runs = 6\nseed = 4\npolicies = [\"planned\", \"greedy\"]\n[base]\ngrid = \"6x6\"\n[axes]\nplan-len = [2, 3, 4, 5, 6, 7]\n";
    let (tmp, file, whole) = whole_sweep(text);
    let part = tmp.path().join("part");
    let mut cmd = arson_tests::ipc::arson_command();
    cmd.args(["sweep", path(&file), "--out", path(&part), "--quiet"]);
    let mut child = arson_tests::ipc::Guard::spawn(cmd);
    let jobs = part.join("jobs");
    let started = arson_tests::ipc::eventually(Duration::from_secs(60), || {
        std::fs::read_dir(&jobs)
            .map(|d| d.count() > 0)
            .unwrap_or(false)
    });
    assert!(started, "no job finished");
    arson_tests::ipc::kill_9(child.pid());
    assert!(child.wait_for(Duration::from_secs(10)).is_some());
    resume_to_whole(&file, &part, &whole);
}

/// Every channel setting is a sweep axis; the summary says what cooperation did in each cell, and
/// the figures show search time, duplicate looks and belief spread against the last axis.
#[test]
fn channel_settings_are_sweep_axes() {
    let text = "runs = 6\nseed = 8\npolicies = [\"greedy-fee\"]\n[base]\ngrid = \"8x8\"\nagents = 3\n\
                [axes]\ndrop = [0.0, 1.0]\nlatency-s = [0.0, 30.0]\n";
    let (_tmp, _file, whole) = whole_sweep(text);
    let summary = read(&whole, "summary.csv");
    let mut rows = csv::Reader::from_reader(summary.as_bytes());
    let header = rows.headers().unwrap_or_else(|e| panic!("{e}")).clone();
    let col = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .unwrap_or_else(|| panic!("no column {name} in {header:?}"))
    };
    let (drop, latency, share) = (col("drop"), col("latency-s"), col("delivered_share"));
    let looks = col("mean_duplicate_looks");
    let mut cells = 0;
    for row in rows.records() {
        let row = row.unwrap_or_else(|e| panic!("{e}"));
        let share: f64 = row[share].parse().unwrap_or(f64::NAN);
        match (&row[drop], &row[latency]) {
            ("1.0" | "1", _) => assert_eq!(share, 0.0, "{row:?}"),
            (_, "0.0" | "0") => assert!(share > 0.9, "{row:?}"),
            // Delivered 30 s late: what was still on its way at the end is not delivered.
            _ => assert!(share > 0.0 && share < 1.0, "{row:?}"),
        }
        assert!(row[looks].parse::<f64>().is_ok_and(|l| l >= 0.0), "{row:?}");
        cells += 1;
    }
    assert_eq!(cells, 4);
    for figure in ["mean", "duplicate_looks", "belief_gap"] {
        let svg = read(&whole, &format!("figures/{figure}.svg"));
        assert!(
            svg.contains("loss = 1") && svg.contains("loss = 0"),
            "{figure}: a panel per value of the first axis"
        );
    }
}

#[test]
fn a_dry_run_lists_every_job_and_the_run_count_and_runs_nothing() {
    let tmp = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let file = tmp.path().join("sweep.toml");
    std::fs::write(&file, SWEEP).unwrap_or_else(|e| panic!("{e}"));
    let out = arson_output(&["sweep", path(&file), "--dry-run"]);
    ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    let lines: Vec<&str> = text.lines().collect();
    // 2 x 2 cells x 3 policies, then the totals.
    assert_eq!(lines.len(), 13, "{text}");
    assert_eq!(
        lines[0],
        "job 0: ptp = 0.9, pfp = 0.0, policy = coverage (7 runs)"
    );
    assert_eq!(
        lines[11],
        "job 11: ptp = 0.6, pfp = 0.1, policy = random (7 runs)"
    );
    assert_eq!(lines[12], "12 job(s), 84 run(s) in all");
    let shard = arson_output(&["sweep", path(&file), "--dry-run", "--shard", "1/4"]);
    ok(&shard);
    assert!(
        String::from_utf8_lossy(&shard.stdout).ends_with("3 job(s), 21 run(s) in all\n"),
        "{}",
        String::from_utf8_lossy(&shard.stdout)
    );
    assert_eq!(
        std::fs::read_dir(tmp.path()).map(Iterator::count).ok(),
        Some(1),
        "a dry run wrote something"
    );
}

/// Issue 36: eight shard processes at once into one folder (each `--shard i/8`, started
/// together), and five `--task t/5` processes splitting the jobs' runs (`--chunk-runs`) into
/// another: whichever finishes last writes the tables and figures, byte for byte those of one
/// machine's sweep; no unit is run twice (every unit's file is there once, no claim is left).
#[test]
fn concurrent_shards_into_one_folder_equal_one_machines_sweep() {
    let (tmp, file, whole) = whole_sweep(SWEEP);
    for (folder, processes, option, chunk) in [
        ("shared", 8usize, "--shard", None),
        ("chunked", 5, "--task", Some("3")),
    ] {
        let out = tmp.path().join(folder);
        let mut children: Vec<arson_tests::ipc::Guard> = (0..processes)
            .map(|i| {
                let mut cmd = arson_tests::ipc::arson_command();
                let part = if option == "--task" {
                    format!("{}/{processes}", i + 1)
                } else {
                    format!("{i}/{processes}")
                };
                cmd.args([
                    "sweep",
                    path(&file),
                    "--out",
                    path(&out),
                    option,
                    &part,
                    "--quiet",
                ]);
                if let Some(c) = chunk {
                    cmd.args(["--chunk-runs", c]);
                }
                cmd.stderr(std::process::Stdio::null());
                arson_tests::ipc::Guard::spawn(cmd)
            })
            .collect();
        for child in &mut children {
            let status = child.wait_for(std::time::Duration::from_secs(120));
            assert!(
                status.is_some_and(|s| s.success()),
                "{folder}: a shard failed"
            );
        }
        for name in ["runs.csv", "summary.csv", "baselines.csv"] {
            assert_eq!(read(&whole, name), read(&out, name), "{folder}: {name}");
        }
        let figures = |dir: &Path| -> Vec<(String, Vec<u8>)> {
            let mut all: Vec<(String, Vec<u8>)> = std::fs::read_dir(dir.join("figures"))
                .unwrap_or_else(|e| panic!("{e}"))
                .flatten()
                .map(|e| {
                    let name = e.file_name().to_string_lossy().into_owned();
                    (name, std::fs::read(e.path()).unwrap_or_default())
                })
                .collect();
            all.sort();
            all
        };
        assert_eq!(figures(&whole), figures(&out), "{folder}: figures");
        let names: Vec<String> = std::fs::read_dir(out.join("jobs"))
            .unwrap_or_else(|e| panic!("{e}"))
            .flatten()
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .collect();
        assert!(
            names.iter().all(|n| n.ends_with(".json")),
            "{folder}: a claim or temporary file left: {names:?}"
        );
        // 12 jobs of 7 runs: whole, or in ranges of 3 runs (0-2, 3-5, 6).
        let expected = if chunk.is_some() { 36 } else { 12 };
        assert_eq!(names.len(), expected, "{folder}: {names:?}");
        let manifest: serde_json::Value =
            serde_json::from_str(&read(&out, "manifest.json")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(manifest["jobs_in_folder"], 12, "{folder}");
    }
}

/// Issue 36: two processes given the same shard (both with `--resume`) never run a unit twice:
/// they split it (each runs what the other does not hold), and `--shard n/n` and `--task 0/n` are refused naming
/// the other option.
#[test]
fn two_processes_of_one_shard_split_it_and_the_bases_are_refused_clearly() {
    let (tmp, file, whole) = whole_sweep(SWEEP);
    let out = tmp.path().join("twice");
    let mut children: Vec<arson_tests::ipc::Guard> = (0..2)
        .map(|_| {
            let mut cmd = arson_tests::ipc::arson_command();
            // --resume: whichever starts second may find units of its shard done already
            // (without it, a folder with finished units of its shard is refused).
            cmd.args([
                "sweep",
                path(&file),
                "--out",
                path(&out),
                "--resume",
                "--quiet",
            ]);
            cmd.stderr(std::process::Stdio::null());
            arson_tests::ipc::Guard::spawn(cmd)
        })
        .collect();
    for child in &mut children {
        let status = child.wait_for(std::time::Duration::from_secs(120));
        assert!(status.is_some_and(|s| s.success()));
    }
    let records: Vec<serde_json::Value> = std::fs::read_dir(out.join("shards"))
        .unwrap_or_else(|e| panic!("{e}"))
        .flatten()
        .map(|e| {
            serde_json::from_str(&std::fs::read_to_string(e.path()).unwrap_or_default())
                .unwrap_or_default()
        })
        .collect();
    let ran: u64 = records.iter().filter_map(|r| r["units_run"].as_u64()).sum();
    assert_eq!(records.len(), 2);
    assert_eq!(
        ran, 12,
        "every unit run exactly once between them: {records:?}"
    );
    assert_eq!(read(&whole, "summary.csv"), read(&out, "summary.csv"));
    for (option, value, other) in [
        ("--shard", "4/4", "--task 4/4"),
        ("--task", "0/4", "--shard 0/4"),
    ] {
        let refused = arson_output(&["sweep", path(&file), "--out", path(&out), option, value]);
        assert_eq!(refused.status.code(), Some(2));
        let err = String::from_utf8_lossy(&refused.stderr);
        assert!(err.contains(other), "{option} {value}: {err}");
    }
}

/// Issue 36: SIGTERM (what Slurm's `scancel` and time limits send) stops a sweep after the runs
/// under way with exit 130, its finished units kept and no claim left behind; `--resume`
/// completes it to the unsharded sweep's bytes.
#[test]
fn a_sweep_stopped_by_sigterm_gives_its_claims_back_and_resume_completes_it() {
    use std::time::Duration;
    let text = "runs = 6\nseed = 4\npolicies = [\"planned\", \"greedy\"]\n[base]\ngrid = \"6x6\"\n[axes]\nplan-len = [2, 3, 4, 5, 6, 7]\n";
    let (tmp, file, whole) = whole_sweep(text);
    let part = tmp.path().join("part");
    let mut cmd = arson_tests::ipc::arson_command();
    cmd.args(["sweep", path(&file), "--out", path(&part), "--quiet"]);
    cmd.stderr(std::process::Stdio::null());
    let mut child = arson_tests::ipc::Guard::spawn(cmd);
    let jobs = part.join("jobs");
    let started = arson_tests::ipc::eventually(Duration::from_secs(60), || {
        std::fs::read_dir(&jobs)
            .map(|d| {
                d.flatten()
                    .any(|e| e.path().extension().is_some_and(|x| x == "json"))
            })
            .unwrap_or(false)
    });
    assert!(started, "no job finished");
    let _ = std::process::Command::new("kill")
        .args(["-TERM", &child.pid().to_string()])
        .status();
    let status = child.wait_for(Duration::from_secs(30));
    let names: Vec<String> = std::fs::read_dir(&jobs)
        .unwrap_or_else(|e| panic!("{e}"))
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .collect();
    match status.and_then(|s| s.code()) {
        // Stopped mid-way: interrupted, and its claim given back.
        Some(130) => assert!(names.iter().all(|n| n.ends_with(".json")), "{names:?}"),
        // The sweep had ended before the signal came.
        Some(0) => {}
        other => panic!("exit {other:?}"),
    }
    resume_to_whole(&file, &part, &whole);
}
