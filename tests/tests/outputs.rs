//! Issue 35 item 5: every field ARSOn writes is described in docs/OUTPUTS.md. Each output is
//! made by the real binary (a run with faults, a channel and a prior map, its trace, the bound,
//! a comparison, a sharded sweep and its merge, a coverage plan), and each field's name is
//! looked for, in backticks, in its file's section of the page. A new field that the page does
//! not name fails here.

use std::path::Path;
use std::process::Command;

use arson_tests::arson_bin;
use serde_json::Value;

fn doc() -> String {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/OUTPUTS.md");
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The text under the heading line `heading` (whole, e.g. "### `start`"), up to the next
/// heading of its level or above.
fn section<'a>(doc: &'a str, heading: &str) -> &'a str {
    let level = heading.chars().take_while(|&c| c == '#').count();
    let start = doc
        .match_indices(heading)
        .find(|(i, _)| *i == 0 || doc[..*i].ends_with('\n'))
        .map(|(i, _)| i + heading.len())
        .unwrap_or_else(|| panic!("docs/OUTPUTS.md has no heading {heading:?}"));
    let rest = &doc[start..];
    let end = rest
        .match_indices("\n#")
        .find(|(i, _)| {
            let hashes = rest[i + 1..].chars().take_while(|&c| c == '#').count();
            hashes <= level
        })
        .map_or(rest.len(), |(i, _)| i);
    &rest[..end]
}

fn named(section: &str, name: &str) -> bool {
    section.contains(&format!("`{name}`"))
}

/// Every field of `v` as a dotted path (array elements under their array's path); a cell
/// `{"a", "b"}` is one field.
fn paths(v: &Value, prefix: &str, out: &mut Vec<String>) {
    match v {
        Value::Object(map) => {
            let cell = map.len() == 2 && map.contains_key("a") && map.contains_key("b");
            if cell && !prefix.is_empty() {
                return;
            }
            for (k, x) in map {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                out.push(p.clone());
                paths(x, &p, out);
            }
        }
        Value::Array(items) => items.iter().for_each(|x| paths(x, prefix, out)),
        _ => {}
    }
}

fn all_paths(v: &Value) -> Vec<String> {
    let mut out = Vec::new();
    paths(v, "", &mut out);
    out.sort();
    out.dedup();
    out
}

fn arson(dir: &Path, args: &[&str]) -> Vec<u8> {
    let out = Command::new(arson_bin())
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot start arson: {e}"));
    assert!(
        out.status.success(),
        "arson {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out.stdout
}

fn json(bytes: &[u8]) -> Value {
    serde_json::from_slice(bytes).unwrap_or_else(|e| panic!("not JSON: {e}"))
}

/// What the page does not name of `fields`, each checked by `check`.
struct Missing(Vec<String>);

impl Missing {
    fn check(&mut self, what: &str, field: &str, ok: bool) {
        if !ok {
            self.0.push(format!("{what}: {field}"));
        }
    }
}

/// Whether `key` is an option of `arson run` (its `--help` names `--key`).
fn is_option(help: &str, key: &str) -> bool {
    [" ", "\n", "["]
        .iter()
        .any(|end| help.contains(&format!("--{key}{end}")))
}

/// The fields of a document whose run records, summary, settings and build are described in
/// their own sections.
fn check_document(doc: &str, help: &str, what: &str, own: &str, v: &Value, missing: &mut Missing) {
    let conventions = section(doc, "## Conventions");
    let record = section(doc, "## A run's record");
    let summary = section(doc, "## Summary");
    for p in all_paths(v) {
        let (head, rest) = p.split_once('.').unwrap_or((&p, ""));
        let ok = match (head, rest) {
            ("arson", "") => named(own, "arson") || named(conventions, "arson"),
            ("arson", _) => named(conventions, &p),
            ("config" | "settings", "") => named(own, head),
            ("config" | "settings", key) => is_option(help, key),
            ("runs", "") => named(own, "runs"),
            ("runs", field) => named(record, field),
            ("summary", "") => named(own, "summary"),
            ("summary", field) => named(summary, field),
            ("configs", key) if key.starts_with("config.") => {
                is_option(help, &key["config.".len()..])
            }
            _ => named(own, &p),
        };
        missing.check(what, &p, ok);
    }
}

fn csv_header(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.lines()
        .next()
        .unwrap_or("")
        .split(',')
        .map(String::from)
        .collect()
}

#[test]
fn every_field_written_is_described_in_outputs_md() {
    let doc = doc();
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let d = dir.path();
    let help = String::from_utf8_lossy(&arson(d, &["run", "--help"])).into_owned();
    let mut missing = Missing(Vec::new());

    // A run with everything that adds fields: losses and restarts, a channel that drops,
    // delays and queues, a prior map.
    let map: String = (0..6).map(|_| "0.02,0.02,0.02,0.02,0.02,0.0\n").collect();
    std::fs::write(d.join("map.txt"), map).unwrap_or_else(|e| panic!("{e}"));
    let run_args = [
        "run",
        "--transport",
        "inproc",
        "--grid",
        "6x6",
        "--agents",
        "3",
        "--runs",
        "3",
        "--policy",
        "greedy-fee",
        "--prior-map",
        "map.txt",
        "--kill",
        "1@30s",
        "--restart-after",
        "20s",
        "--latency-s",
        "5",
        "--drop",
        "0.3",
        "--bandwidth",
        "0.5",
        "--bandwidth-queue",
        "1",
        "--json",
        "--trace",
        "trace.jsonl",
    ];
    let run = json(&arson(d, &run_args));
    assert!(
        run["runs"][0]["lost"]
            .as_array()
            .is_some_and(|l| !l.is_empty())
            && run["runs"][0]["restarted"]
                .as_array()
                .is_some_and(|l| !l.is_empty()),
        "the run lost and restarted no UAV: {}",
        run["runs"][0]
    );
    let own = section(&doc, "## `arson run --json`");
    check_document(&doc, &help, "arson run --json", own, &run, &mut missing);

    // Its trace: each record's fields in the section of its type.
    let trace = std::fs::read_to_string(d.join("trace.jsonl")).unwrap_or_else(|e| panic!("{e}"));
    let mut types = std::collections::BTreeSet::new();
    for line in trace.lines() {
        let event = json(line.as_bytes());
        let kind = event["type"].as_str().unwrap_or("?").to_string();
        let own = section(&doc, &format!("### `{kind}`"));
        for p in all_paths(&event).into_iter().filter(|p| p != "type") {
            missing.check(&format!("trace {kind}"), &p, named(own, &p));
        }
        types.insert(kind);
    }
    for kind in [
        "build",
        "start",
        "decision",
        "message",
        "lost",
        "restarted",
        "end",
    ] {
        assert!(types.contains(kind), "the trace has no {kind}: {types:?}");
    }
    assert!(trace.contains("\"due_s\"") && trace.contains("\"positive\""));

    let bound = json(&arson(
        d,
        &["bound", "--runs", "5", "--grid", "6x6", "--json"],
    ));
    let own = section(&doc, "## `arson bound --json`");
    check_document(&doc, &help, "bound", own, &bound, &mut missing);
    let compare = json(&arson(
        d,
        &[
            "compare",
            "greedy",
            "random",
            "--runs",
            "5",
            "--grid",
            "6x6",
            "--transport",
            "inproc",
            "--json",
        ],
    ));
    let own = section(&doc, "## `arson compare --json`");
    check_document(&doc, &help, "compare", own, &compare, &mut missing);

    // A sweep in two shards, merged, with a reference line.
    std::fs::write(
        d.join("s.toml"),
        "runs = 4\nseed = 2\npolicies = [\"greedy\", \"greedy-fee\"]\n[base]\ngrid = \"5x5\"\n\
         [axes]\nagents = [1, 2]\ndrop = [0.0, 0.5]\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    std::fs::write(
        d.join("ref.csv"),
        "agents,mean_search_time_s\n1,900\n2,500\n",
    )
    .unwrap_or_else(|e| panic!("{e}"));
    for shard in ["0/2", "1/2"] {
        let out = format!("shard{}", &shard[..1]);
        arson(
            d,
            &[
                "--quiet",
                "sweep",
                "s.toml",
                "--out",
                &out,
                "--shard",
                shard,
                "--reference",
                "thesis=ref.csv",
            ],
        );
    }
    arson(
        d,
        &["--quiet", "merge", "shard0", "shard1", "--out", "merged"],
    );
    // The same sweep in two tasks sharing one folder, its jobs in ranges of runs; the second
    // task completes the folder. And the Slurm scripts of it, not submitted.
    for task in ["1/2", "2/2"] {
        arson(
            d,
            &[
                "--quiet",
                "sweep",
                "s.toml",
                "--out",
                "shared",
                "--task",
                task,
                "--chunk-runs",
                "3",
                "--reference",
                "thesis=ref.csv",
            ],
        );
    }
    arson(
        d,
        &[
            "--quiet",
            "sweep",
            "s.toml",
            "--out",
            "slurm",
            "--slurm",
            "2",
            "--slurm-dry-run",
        ],
    );
    for folder in ["shared", "merged"] {
        let manifest = json(
            &std::fs::read(d.join(folder).join("manifest.json")).unwrap_or_else(|e| panic!("{e}")),
        );
        let own = section(&doc, "### `manifest.json`");
        check_document(&doc, &help, "manifest.json", own, &manifest, &mut missing);
    }
    let own = section(&doc, "### `jobs/job-NNNNNN.json`");
    let mut parts = 0;
    for folder in ["merged/jobs", "shared/jobs"] {
        for entry in std::fs::read_dir(d.join(folder)).unwrap_or_else(|e| panic!("{e}")) {
            let path = entry.unwrap_or_else(|e| panic!("{e}")).path();
            let job = json(&std::fs::read(&path).unwrap_or_else(|e| panic!("{e}")));
            parts += usize::from(job.get("first_run").is_some());
            check_document(&doc, &help, "job file", own, &job, &mut missing);
        }
    }
    assert!(parts > 0, "no job file in ranges of runs");
    let own = section(&doc, "### `shards/shard-I-of-N.HOST-PID.MS.json`");
    for entry in std::fs::read_dir(d.join("shared/shards")).unwrap_or_else(|e| panic!("{e}")) {
        let path = entry.unwrap_or_else(|e| panic!("{e}")).path();
        let record = json(&std::fs::read(&path).unwrap_or_else(|e| panic!("{e}")));
        check_document(&doc, &help, "shard record", own, &record, &mut missing);
    }
    let plan =
        json(&std::fs::read(d.join("slurm/slurm/plan.json")).unwrap_or_else(|e| panic!("{e}")));
    check_document(
        &doc,
        &help,
        "slurm plan",
        section(&doc, "### `slurm/`"),
        &plan,
        &mut missing,
    );
    for file in ["runs.csv", "summary.csv", "baselines.csv", "references.csv"] {
        let own = section(&doc, &format!("### `{file}`"));
        for column in csv_header(&d.join("merged").join(file)) {
            let ok = named(own, &column) || is_option(&help, &column);
            missing.check(file, &column, ok);
        }
    }
    let own = section(&doc, "### `figures/`");
    for entry in std::fs::read_dir(d.join("merged/figures")).unwrap_or_else(|e| panic!("{e}")) {
        let path = entry.unwrap_or_else(|e| panic!("{e}")).path();
        let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned());
        let stem = stem.unwrap_or_default();
        missing.check("figures", &stem, named(own, &stem));
    }

    let coverage = json(&arson(
        d,
        &[
            "coverage", "--hex", "6x4", "--uavs", "2", "--json", "--csv", "plan.csv",
        ],
    ));
    let own = section(&doc, "### `--json`");
    check_document(&doc, &help, "coverage --json", own, &coverage, &mut missing);
    let own = section(&doc, "### `--csv`");
    for column in csv_header(&d.join("plan.csv")) {
        missing.check("coverage --csv", &column, named(own, &column));
    }

    assert!(
        missing.0.is_empty(),
        "written but not described in docs/OUTPUTS.md:\n{}",
        missing.0.join("\n")
    );
}

/// The check itself: a field the page does not name is found missing, and a section ends at
/// the next heading of its level (so a name from the next file's section does not count).
#[test]
fn the_check_finds_an_undescribed_field() {
    let doc = doc();
    let record = section(&doc, "## A run's record");
    assert!(named(record, "run_seed"));
    assert!(!named(record, "made_up_field_s"));
    assert!(
        !named(record, "psychic_mean_search_time_s"),
        "the section ran on"
    );
    let start = section(&doc, "### `start`");
    assert!(named(start, "run_seed") && !named(start, "belief_digest"));
}
