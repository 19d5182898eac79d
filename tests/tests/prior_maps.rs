//! Per-cell prior maps (`arson run --prior-map`, `--fire-map`; issue 19): Monte Carlo means of
//! psychic and coverage against exact expectations under a non-uniform prior and a wrong one, no
//! policy ever flying to a cell of prior 0, the multi-process engines equal to the in-process one
//! with a map (through kills and restarts, which send the map again), and bad maps refused.

use std::path::Path;

use arson_agents::policy::registry;
use arson_orchestrator::config::{RawConfig, RunConfig, validate};
use arson_orchestrator::experiment::run_inproc;
use arson_tests::exact::{assert_mean_near, coverage_mean_map_s, psychic_mean_map_s, setting_of};
use arson_tests::maps::{Dry, in_lake, lake_values, write_map};

const A: u32 = 9;
const B: u32 = 6;

fn maps(dir: &Path) -> (String, String) {
    let east = write_map(dir, "east.csv", A, B, &lake_values(A, B, Dry::East));
    let west = write_map(dir, "west.csv", A, B, &lake_values(A, B, Dry::West));
    let s = |p: std::path::PathBuf| p.to_string_lossy().into_owned();
    (s(east), s(west))
}

fn config(
    policy: &str,
    agents: i64,
    prior_map: &str,
    fire_map: Option<&str>,
    seed: u64,
) -> RunConfig {
    let raw = RawConfig {
        policy: Some(policy.into()),
        agents: Some(agents),
        grid: Some(format!("{A}x{B}")),
        ptp: Some(0.75),
        pfp: Some(0.1),
        runs: Some(4000),
        seed: Some(seed),
        prior_map: Some(prior_map.into()),
        fire_map: fire_map.map(str::to_string),
        transport: Some("inproc".into()),
        ..RawConfig::default()
    };
    validate(&raw).unwrap_or_else(|e| panic!("test configuration refused: {e}"))
}

#[test]
fn psychic_and_coverage_means_match_exact_expectations_under_a_map() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (east, west) = maps(dir.path());
    let priors = lake_values(A, B, Dry::East);
    let wrong = lake_values(A, B, Dry::West);
    for (policy, agents, fire_map, seed) in [
        ("psychic", 1, None, 1),
        ("psychic", 3, Some(west.as_str()), 2),
        ("coverage", 1, None, 3),
        ("coverage", 3, None, 4),
        ("coverage", 2, Some(west.as_str()), 5),
    ] {
        let c = config(policy, agents, &east, fire_map, seed);
        let weights = if fire_map.is_some() { &wrong } else { &priors };
        let s = setting_of(&c);
        let exact = if policy == "psychic" {
            psychic_mean_map_s(&s, &priors, weights)
        } else {
            coverage_mean_map_s(&s, &priors, weights)
        };
        assert_mean_near(&c, exact);
    }
    // The fires follow the map: none in the lake, nine times as many in the driest column as in
    // the wettest (weights 0.018 and 0.002, six cells each).
    let c = config("psychic", 1, &east, None, 6);
    let runs = run_inproc(&c).unwrap_or_else(|e| panic!("{e}"));
    let mut per_column = [0u32; A as usize];
    for r in &runs {
        let [a, b] = r.fires[0].pair();
        assert!(!in_lake(A, B, a - 1, b - 1), "a fire in the lake: {r:?}");
        per_column[(a - 1) as usize] += 1;
    }
    let ratio = f64::from(per_column[8]) / f64::from(per_column[0]);
    assert!((6.0..14.0).contains(&ratio), "{per_column:?}");
}

#[test]
fn no_policy_flies_to_a_cell_of_prior_zero() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (east, west) = maps(dir.path());
    for policy in registry::policies() {
        let planned = matches!(policy.name(), "planned" | "planned-fee");
        let args = [
            "--policy",
            policy.name(),
            "--agents",
            "3",
            "--grid",
            "9x6",
            "--prior-map",
            &east,
            "--fire-map",
            &west,
            "--runs",
            "3",
            "--seed",
            "7",
            "--max-time-h",
            "2",
            "--pso-iterations",
            if planned { "10" } else { "50" },
        ];
        let trace = dir.path().join(format!("{}.jsonl", policy.name()));
        let (_, events) = arson_tests::trace::traced(&args, "inproc", &trace);
        let mut decisions = 0;
        for e in events.iter().filter(|e| e["type"] == "decision") {
            let next = &e["next"];
            let (a, b) = (next["a"].as_u64(), next["b"].as_u64());
            let (Some(a), Some(b)) = (a, b) else {
                panic!("{e}")
            };
            // The start cell (1, 1) is open in these maps, so every waypoint must be.
            assert!(
                !in_lake(A, B, a as u32 - 1, b as u32 - 1),
                "{}: flies to ({a}, {b}) in the lake: {e}",
                policy.name()
            );
            decisions += 1;
        }
        assert!(decisions > 10, "{}: {decisions} decisions", policy.name());
    }
}

/// `args` under the in-process engine and under `transport` with `in_flight` runs under way
/// at once: the same runs and the same trace.
fn same_in_both(args: &[&str], transport: &str, in_flight: &str, tag: &str, dir: &Path) {
    let (inproc, inproc_events) =
        arson_tests::trace::traced(args, "inproc", &dir.join(format!("{tag}-inproc.jsonl")));
    let mut other_args = args.to_vec();
    other_args.extend(["--in-flight", in_flight]);
    let (other, other_events) = arson_tests::trace::traced(
        &other_args,
        transport,
        &dir.join(format!("{tag}-{transport}-{in_flight}.jsonl")),
    );
    assert!(!inproc_events.is_empty());
    assert_eq!(other["runs"], inproc["runs"], "{tag}: runs differ");
    assert_eq!(other_events, inproc_events, "{tag}: traces differ");
}

#[test]
fn ipc_and_zenoh_equal_inproc_with_a_map_through_kills_and_restarts() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (east, west) = maps(dir.path());
    // A map of more cells than one PRIOR piece holds (512): 30 x 20.
    let big = write_map(
        dir.path(),
        "big.csv",
        30,
        20,
        &lake_values(30, 20, Dry::East),
    );
    let big = big.to_string_lossy().into_owned();
    for (policy, grid, map) in [
        ("greedy-fee", "9x6", &east),
        ("planned", "9x6", &east),
        ("odds-time-pair", "9x6", &east),
        ("coverage", "30x20", &big),
    ] {
        let fire_map = if grid == "9x6" {
            west.as_str()
        } else {
            map.as_str()
        };
        let args = [
            "--policy",
            policy,
            "--agents",
            "3",
            "--grid",
            grid,
            "--prior-map",
            map,
            "--fire-map",
            fire_map,
            "--runs",
            "2",
            "--seed",
            "9",
            "--pso-iterations",
            "10",
        ];
        same_in_both(&args, "ipc", "2", policy, dir.path());
    }
    // The restarted agents are sent the map again.
    let square = write_map(
        dir.path(),
        "square.csv",
        16,
        16,
        &lake_values(16, 16, Dry::East),
    );
    let square = square.to_string_lossy().into_owned();
    let mut faults = arson_tests::ipc::kills_and_restarts("greedy-fee");
    faults.extend(["--prior-map", &square]);
    // One run at a time (a loss kills the process) and both runs in flight (issue 31: a
    // scheduled loss drops the UAV's state of its run alone, taken up again from the journal).
    for transport in ["ipc", "zenoh"] {
        for in_flight in ["1", "2"] {
            same_in_both(
                &faults,
                transport,
                in_flight,
                &format!("faults-{transport}-{in_flight}"),
                dir.path(),
            );
        }
    }
}

#[test]
fn bad_maps_are_refused_with_what_is_allowed() {
    let dir = tempfile::tempdir().unwrap_or_else(|e| panic!("{e}"));
    let (east, _) = maps(dir.path());
    let write = |name: &str, text: &str| {
        let p = dir.path().join(name);
        std::fs::write(&p, text).unwrap_or_else(|e| panic!("{e}"));
        p.to_string_lossy().into_owned()
    };
    let short = write("short.csv", "0.1,0.1\n0.1,0.1\n");
    let value = write("value.csv", "0.1,0.1\n0.1,1.5\n");
    let lake_fire = write(
        "fire.csv",
        &arson_tests::maps::map_text(A, B, &vec![0.01; 54]),
    );
    let grid = format!("{A}x{B}");
    let cases: [(Vec<&str>, &str); 6] = [
        (
            vec!["--grid", "3x2", "--prior-map", &short],
            "line 1: 2 values; the grid is 3 cells wide",
        ),
        (
            vec!["--grid", "2x3", "--prior-map", &short],
            "2 rows of numbers; the 2x3 grid needs 3",
        ),
        (
            vec!["--grid", "2x2", "--prior-map", &value],
            "line 2, value 2: \"1.5\" is invalid",
        ),
        (
            vec!["--grid", "2x2", "--prior-map", "/nonexistent/map.csv"],
            "cannot read it",
        ),
        (
            vec![
                "--grid",
                &grid,
                "--prior-map",
                &east,
                "--fire-map",
                &lake_fire,
            ],
            "fires only where the prior map is above 0",
        ),
        (
            vec!["--grid", &grid, "--prior-map", &east, "--prior", "0.01"],
            "unset with --prior-map",
        ),
    ];
    for (args, needle) in cases {
        let mut all = vec!["run", "--transport", "inproc", "--runs", "1"];
        all.extend(args.iter().copied());
        let out = arson_tests::ipc::arson_output(&all);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(needle), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}
