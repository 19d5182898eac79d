//! Benchmarks of the engine: one whole run per policy at MODEL section 9's defaults (one thread),
//! Monte Carlo experiments on all cores, and the Fig 4-5 workload (16 sensor settings x 4 policies
//! x 100 runs).
//!
//! Run with `cargo bench -p arson-orchestrator --bench engine`.

use arson_orchestrator::config::{RawConfig, RunConfig, validate};
use arson_orchestrator::engine::inproc::InprocFleet;
use arson_orchestrator::engine::run_one;
use arson_orchestrator::experiment::run_inproc;
use divan::{Bencher, black_box};

fn main() {
    divan::main();
}

fn config(policy: &str, ptp: f64, pfp: f64, runs: i64) -> RunConfig {
    let raw = RawConfig {
        policy: Some(policy.into()),
        ptp: Some(ptp),
        pfp: Some(pfp),
        runs: Some(runs),
        ..RawConfig::default()
    };
    validate(&raw).unwrap_or_else(|e| panic!("{e}"))
}

const POLICIES: [&str; 7] = [
    "psychic",
    "random",
    "coverage",
    "greedy",
    "greedy-fee",
    "planned",
    "planned-fee",
];

/// One run at the defaults, on one thread; runs 0, 1, 2, ... in turn so the fire moves.
#[divan::bench(args = POLICIES)]
fn whole_run(bencher: Bencher, policy: &str) {
    let cfg = config(policy, 0.9, 0.05, 1);
    let mut fleet = InprocFleet::new(&cfg);
    let mut run = 0u64;
    bencher.bench_local(|| {
        run += 1;
        black_box(run_one(&cfg, &mut fleet, run % 1000).map(|r| r.samples))
    });
}

/// 100 runs of greedy at the defaults on all cores.
#[divan::bench(sample_count = 20)]
fn monte_carlo_100_greedy_runs(bencher: Bencher) {
    let cfg = config("greedy", 0.9, 0.05, 100);
    bencher.bench(|| black_box(run_inproc(&cfg).map(|r| r.len())));
}

/// The Fig 4-5 workload: P_TP in {1, 0.9, 0.75, 0.5} x P_FP in {0, 0.05, 0.1, 0.15} x
/// {psychic, random, coverage, greedy} x 100 runs, on all cores.
#[divan::bench(sample_count = 5)]
fn fig_4_5_workload(bencher: Bencher) {
    let mut cfgs = Vec::new();
    for ptp in [1.0, 0.9, 0.75, 0.5] {
        for pfp in [0.0, 0.05, 0.1, 0.15] {
            for policy in ["psychic", "random", "coverage", "greedy"] {
                cfgs.push(config(policy, ptp, pfp, 100));
            }
        }
    }
    bencher.bench(|| {
        let mut samples = 0u64;
        for cfg in &cfgs {
            if let Ok(runs) = run_inproc(cfg) {
                samples += runs.iter().map(|r| r.samples).sum::<u64>();
            }
        }
        black_box(samples)
    });
}
