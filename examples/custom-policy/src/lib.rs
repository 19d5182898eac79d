//! A search policy from outside ARSOn: `nearest-likely` flies to the unconfirmed cell of highest
//! posterior divided by the square of its travel time.
//!
//! This crate edits nothing of ARSOn. It implements [`SearchPolicy`] for its policy, describes it
//! in a [`PolicySpec`], and hands the list of its policies to ARSOn's two entry points, which
//! make its programs: `arson-example` (the `arson` command line) and `arson-example-agent` (the
//! agent process that `arson-example run --transport ipc` or `zenoh` starts beside it).

use std::collections::VecDeque;

use arson_agents::policy::{DecisionContext, PolicySpec, SearchPolicy};

/// The policies this crate adds to ARSOn's: give it to `arson_cli::main_with` and to
/// `arson_agents::process::entry::main_with`.
pub const POLICIES: &[&PolicySpec] = &[&NEAREST_LIKELY];

/// `nearest-likely`: registered under that name, one policy per UAV, no state to make.
pub static NEAREST_LIKELY: PolicySpec = PolicySpec::new(
    "nearest-likely",
    "the unconfirmed cell of highest posterior over the square of its travel time",
    |_config| Box::new(NearestLikely),
);

/// The policy. It keeps no state between decisions, so its checkpoint is empty; a policy with
/// state derives serde for it, and a restarted agent gets it back.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct NearestLikely;

impl SearchPolicy for NearestLikely {
    fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>) {
        route.clear();
        let mut best: Option<(f64, u32)> = None;
        for cell in 0..ctx.belief.cells() as u32 {
            let posterior = ctx.belief.posterior(cell);
            if ctx.belief.is_confirmed(cell) || posterior <= 0.0 {
                continue;
            }
            // Time is distance over the common speed, so distance ranks alike; a look at the
            // cell the UAV is at costs a loiter circle.
            let (dx, dy) = ctx.grid.offset(ctx.position, cell);
            let travel_m = ctx.offsets.distance_m(dx, dy).max(ctx.circle_m);
            let score = posterior / (travel_m * travel_m);
            // Strictly greater: ties go to the lowest cell index, as in every ARSOn policy.
            if best.is_none_or(|(b, _)| score > b) {
                best = Some((score, cell));
            }
        }
        // None left: the route stays empty and the UAV loiters where it is.
        route.extend(best.map(|(_, cell)| cell));
    }
}
