//! Monte Carlo means of the engine against exact expected search times derived independently
//! (`arson_tests::exact`). Psychic and coverage fly fixed paths, so their expectations are exact;
//! the engine's mean over n runs must lie within 4 standard errors (a false alarm rate of about
//! 6e-5 per check; the seeds are fixed, so a pass or a fail is reproducible).

use arson_orchestrator::config::{RawConfig, RunConfig, validate};
use arson_orchestrator::experiment::run_inproc;
use arson_tests::exact::{assert_mean_near, coverage_mean_s, psychic_mean_s, setting_of};

fn config(
    policy: &str,
    agents: i64,
    grid: &str,
    ptp: f64,
    pfp: f64,
    runs: i64,
    seed: u64,
) -> RunConfig {
    let raw = RawConfig {
        policy: Some(policy.into()),
        agents: Some(agents),
        grid: Some(grid.into()),
        ptp: Some(ptp),
        pfp: Some(pfp),
        runs: Some(runs),
        seed: Some(seed),
        transport: Some("inproc".into()),
        ..RawConfig::default()
    };
    match validate(&raw) {
        Ok(c) => c,
        Err(e) => panic!("test configuration refused: {e}"),
    }
}

#[test]
fn psychic_mean_matches_exact_expectation() {
    for (agents, grid, ptp, pfp, seed) in [
        (1, "10x10", 0.9, 0.05, 1),
        (1, "10x10", 0.5, 0.15, 2),
        (3, "7x5", 0.75, 0.1, 3),
        (4, "10x10", 0.6, 0.2, 4),
    ] {
        let c = config("psychic", agents, grid, ptp, pfp, 4000, seed);
        assert_mean_near(&c, psychic_mean_s(&setting_of(&c)));
    }
}

#[test]
fn coverage_mean_matches_exact_expectation() {
    for (agents, grid, ptp, pfp, seed) in [
        (1, "10x10", 0.9, 0.05, 5),
        (1, "6x4", 0.5, 0.15, 6),
        (3, "10x10", 0.75, 0.1, 7),
        (4, "9x6", 0.9, 0.0, 8),
    ] {
        let c = config("coverage", agents, grid, ptp, pfp, 4000, seed);
        assert_mean_near(&c, coverage_mean_s(&setting_of(&c)));
    }
}

#[test]
fn perfect_sensor_coverage_is_exact_for_every_run() {
    // With P_TP = 1, P_FP = 0 the first visit confirms: every run's time is its fire's first visit.
    let c = config("coverage", 1, "10x10", 1.0, 0.0, 200, 9);
    let runs = run_inproc(&c).unwrap_or_else(|e| panic!("{e}"));
    for r in &runs {
        let [a, b] = r.fires[0].pair();
        let row = b - 1;
        let pos = if row.is_multiple_of(2) {
            row * 10 + (a - 1)
        } else {
            row * 10 + (10 - a)
        };
        let expect = 100.0 / 22.0 * f64::from(pos + 1);
        assert!((r.search_time_s - expect).abs() < 1e-9, "{r:?}");
        assert_eq!(r.errors, 0);
    }
}
