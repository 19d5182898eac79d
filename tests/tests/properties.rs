//! Properties of whole runs over random small configurations.

use arson_orchestrator::config::{RawConfig, validate};
use arson_orchestrator::engine::inproc::InprocFleet;
use arson_orchestrator::engine::run_one;
use proptest::prelude::*;

const POLICIES: [&str; 7] = [
    "psychic",
    "random",
    "coverage",
    "greedy",
    "greedy-fee",
    "planned",
    "planned-fee",
];

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Every run ends found or censored within max time, and a fleet reused after another run
    /// gives exactly what a fresh fleet gives (the per-run reset is complete).
    #[test]
    fn runs_are_well_formed_and_reset_completely(
        policy in 0usize..7,
        agents in 1i64..5,
        a in 1u32..7,
        b in 1u32..7,
        p_fp in 0.0f64..0.3,
        gap in 0.1f64..0.7,
        fires in 1i64..3,
        seed in any::<u64>(),
        run in 0u64..1000,
    ) {
        let policy = POLICIES[policy];
        // At most one UAV per cell (more are refused), and per column for coverage.
        let agents = agents.min(i64::from(a * b));
        let agents = if policy == "coverage" { agents.min(i64::from(a)) } else { agents };
        let raw = RawConfig {
            policy: Some(policy.into()),
            agents: Some(agents),
            grid: Some(format!("{a}x{b}")),
            pfp: Some(p_fp),
            ptp: Some((p_fp + gap).min(1.0)),
            fires: Some(fires.min(i64::from(a * b))),
            prior: Some(0.2),
            plan_len: Some(3),
            pso_particles: Some(8),
            pso_iterations: Some(8),
            max_time_h: Some(2.0),
            seed: Some(seed),
            ..RawConfig::default()
        };
        let cfg = validate(&raw).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let mut fresh = InprocFleet::new(&cfg);
        let rec = run_one(&cfg, &mut fresh, run).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(rec.found != rec.censored);
        prop_assert!(rec.search_time_s <= cfg.max_time_s());
        prop_assert_eq!(rec.distance_m.len(), cfg.agents as usize);
        prop_assert_eq!(rec.fires.len(), cfg.fires as usize);
        prop_assert!(rec.fires.iter().all(|f| (1..=a).contains(&f.a) && (1..=b).contains(&f.b)));
        if rec.found {
            prop_assert_eq!(rec.fires_found, cfg.fires);
        }

        let mut reused = InprocFleet::new(&cfg);
        run_one(&cfg, &mut reused, run + 1).map_err(|e| TestCaseError::fail(e.to_string()))?;
        let again = run_one(&cfg, &mut reused, run).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(rec, again);
    }
}
