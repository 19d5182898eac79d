//! The baselines of a sweep's cells (issue 17): what no policy of the cell can beat, computed
//! when the sweep runs and kept in its job files, so `arson plot` redraws them without
//! rerunning anything.
//!
//! - *psychic*: the same configuration and seeds with the psychic policy (told where the fires
//!   are; 4-3-1), run in-process (both engines give the same numbers). The time any policy
//!   needs to fly to the fires.
//! - *lower bound*: [`arson_orchestrator::bound`] over the same seeds: no policy that acts on the
//!   evidence has a lower mean search time (psychic, acting on the truth, may).

use serde::{Deserialize, Serialize};

use arson_agents::policy::{Policy, psychic};
use arson_orchestrator::config::{RunConfig, Transport};
use arson_orchestrator::experiment::run_inproc;
use arson_orchestrator::scoring::summarize;

/// The baselines of one cell, seconds (`baselines.csv`'s names).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(from = "BaselineFields")]
pub struct Baselines {
    /// Psychic's mean search time over the cell's runs.
    pub psychic_mean_search_time_s: f64,
    /// Low end of its 95% confidence interval (Student's t); `None` for fewer than 2 runs.
    pub psychic_ci95_lo_s: Option<f64>,
    /// High end of that interval; `None` for fewer than 2 runs.
    pub psychic_ci95_hi_s: Option<f64>,
    /// The lower bound on the mean search time of any policy acting on the evidence.
    pub bound_s: f64,
    /// The bound's standard error (it is a Monte Carlo estimate over the same seeds); `None`
    /// for a one-run cell (job files of such cells written before it was an option hold `null`,
    /// which reads as `None`).
    pub bound_se_s: Option<f64>,
}

/// [`Baselines`] as read: also as job files written before issue 35 hold them
/// (`psychic_mean_s`, the interval as one pair `psychic_ci95_s`).
#[derive(Deserialize)]
struct BaselineFields {
    #[serde(alias = "psychic_mean_s")]
    psychic_mean_search_time_s: f64,
    #[serde(default)]
    psychic_ci95_lo_s: Option<f64>,
    #[serde(default)]
    psychic_ci95_hi_s: Option<f64>,
    #[serde(default)]
    psychic_ci95_s: Option<[f64; 2]>,
    bound_s: f64,
    #[serde(default)]
    bound_se_s: Option<f64>,
}

impl From<BaselineFields> for Baselines {
    fn from(f: BaselineFields) -> Self {
        let [lo, hi] = f
            .psychic_ci95_s
            .map_or([f.psychic_ci95_lo_s, f.psychic_ci95_hi_s], |[lo, hi]| {
                [Some(lo), Some(hi)]
            });
        Self {
            psychic_mean_search_time_s: f.psychic_mean_search_time_s,
            psychic_ci95_lo_s: lo,
            psychic_ci95_hi_s: hi,
            bound_s: f.bound_s,
            bound_se_s: f.bound_se_s,
        }
    }
}

/// Why the baselines of a cell could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum BaselineError {
    /// The psychic runs failed in the in-process engine.
    #[error("the psychic runs of the cell: {0}")]
    Psychic(String),
}

/// The baselines of the cell whose configuration is `cfg` (its policy and engine are ignored).
pub fn baselines(cfg: &RunConfig) -> Result<Baselines, BaselineError> {
    let mut psychic = cfg.clone();
    psychic.policy = Policy::of(&psychic::PSYCHIC);
    psychic.transport = Transport::Inproc;
    let runs = run_inproc(&psychic).map_err(|e| BaselineError::Psychic(e.to_string()))?;
    let summary = summarize(&runs);
    let bound = arson_orchestrator::bound::bound(cfg);
    Ok(Baselines {
        psychic_mean_search_time_s: summary.mean_search_time_s,
        psychic_ci95_lo_s: summary.ci95_lo_s,
        psychic_ci95_hi_s: summary.ci95_hi_s,
        bound_s: bound.bound_s,
        bound_se_s: bound.bound_se_s,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use arson_orchestrator::config::{RawConfig, validate};

    fn config(agents: u32, policy: &str) -> RunConfig {
        let raw = RawConfig {
            agents: Some(i64::from(agents)),
            grid: Some("8x8".into()),
            policy: Some(policy.into()),
            runs: Some(40),
            seed: Some(5),
            transport: Some("inproc".into()),
            ..RawConfig::default()
        };
        validate(&raw).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn psychic_is_the_psychic_policy_on_the_same_seeds_and_the_bound_is_below_greedy() {
        let greedy = config(2, "greedy");
        let b = baselines(&greedy).unwrap_or_else(|e| panic!("{e}"));
        // The psychic baseline is exactly what `arson run --policy psychic` gives.
        let psychic = run_inproc(&config(2, "psychic")).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(
            b.psychic_mean_search_time_s,
            summarize(&psychic).mean_search_time_s
        );
        // And the bound is the bound of the same configuration, whatever its policy.
        assert_eq!(b.bound_s, arson_orchestrator::bound::bound(&greedy).bound_s);
        let greedy_mean =
            summarize(&run_inproc(&greedy).unwrap_or_else(|e| panic!("{e}"))).mean_search_time_s;
        assert!(
            b.bound_s > 0.0 && b.bound_s < greedy_mean,
            "{b:?} {greedy_mean}"
        );
        assert!(
            b.psychic_mean_search_time_s < greedy_mean,
            "{b:?} {greedy_mean}"
        );
    }
}
