//! The search policies of thesis section 4-3 (SPEC section 5).
//!
//! Every policy decides at the UAV's arrival, after the sample there and all evidence delivered
//! by then, and appends the waypoints it chose to the UAV's route. Ties are broken by the lowest
//! linear cell index. Each policy that draws random numbers owns its own stream, keyed by
//! `(run seed, UAV id, purpose)`.

mod context;
pub mod coverage;
pub mod greedy;
pub mod odds_time;
pub mod planned;
pub mod psychic;
pub mod random;
pub mod regions;

use std::collections::VecDeque;

use arson_protocol::orchestrator_to_agent::PolicyKind;

pub use context::DecisionContext;

use crate::config::AgentConfig;
use odds_time::Regions;

/// One UAV's policy and its private state.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub enum Policy {
    /// [`psychic::Psychic`].
    Psychic(psychic::Psychic),
    /// [`random::RandomWalk`].
    Random(random::RandomWalk),
    /// [`coverage::Coverage`].
    Coverage(coverage::Coverage),
    /// [`greedy::Greedy`].
    Greedy(greedy::Greedy),
    /// [`planned::Planned`].
    Planned(planned::Planned),
    /// [`odds_time::OddsTime`].
    OddsTime(odds_time::OddsTime),
}

impl Policy {
    /// The policy `config.policy` for the UAV `config.uav_id`.
    pub fn new(config: &AgentConfig) -> Self {
        match config.policy {
            PolicyKind::Psychic => Policy::Psychic(psychic::Psychic::default()),
            PolicyKind::Random => Policy::Random(random::RandomWalk::new(config.uav_id)),
            PolicyKind::Coverage => Policy::Coverage(coverage::Coverage::new(
                &config.grid,
                config.uav_id,
                config.agents,
                config.prior_map.as_deref(),
            )),
            PolicyKind::Greedy => Policy::Greedy(greedy::Greedy::new(false, None)),
            PolicyKind::GreedyFee => Policy::Greedy(greedy::Greedy::new(true, None)),
            PolicyKind::GreedySplit => Policy::Greedy(greedy::Greedy::new(
                false,
                Some((config.uav_id, config.agents)),
            )),
            PolicyKind::OddsTime
            | PolicyKind::OddsTimeClaim
            | PolicyKind::OddsTimeSplit
            | PolicyKind::OddsTimeMass => {
                let (claim, regions) = match config.policy {
                    PolicyKind::OddsTime => (false, Regions::All),
                    PolicyKind::OddsTimeClaim => (true, Regions::All),
                    PolicyKind::OddsTimeSplit => (false, Regions::Split),
                    _ => (true, Regions::Mass),
                };
                Policy::OddsTime(odds_time::OddsTime::new(
                    claim,
                    regions,
                    config.uav_id,
                    config.agents,
                ))
            }
            PolicyKind::OddsTimePair => {
                Policy::OddsTime(odds_time::OddsTime::pair(config.uav_id, config.agents))
            }
            PolicyKind::Planned | PolicyKind::PlannedFee => Policy::Planned(planned::Planned::new(
                config.uav_id,
                config.policy == PolicyKind::PlannedFee,
                config.plan_len,
                config.replan_every,
                config.pso,
            )),
        }
    }

    /// Resets the policy for a run: its random streams restart from `run_seed`.
    pub fn start_run(&mut self, run_seed: u64, fires: &[u32]) {
        match self {
            Policy::Psychic(p) => p.start_run(fires),
            Policy::Random(p) => p.start_run(run_seed),
            Policy::Coverage(p) => p.start_run(),
            Policy::Greedy(_) | Policy::OddsTime(_) => {}
            Policy::Planned(p) => p.start_run(run_seed),
        }
    }

    /// Decides; on return `route` holds at least one waypoint, the next one first.
    pub fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>) {
        match self {
            Policy::Psychic(p) => p.decide(ctx, route),
            Policy::Random(p) => p.decide(ctx, route),
            Policy::Coverage(p) => p.decide(route),
            Policy::Greedy(p) => route.push_back(p.choose(ctx)),
            Policy::OddsTime(p) => p.decide(ctx, route),
            Policy::Planned(p) => p.decide(ctx, route),
        }
        if route.is_empty() {
            route.push_back(ctx.position);
        }
    }
}
