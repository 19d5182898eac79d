//! Random (4-3-2): a random walk of N, S, E or W steps, chosen uniformly; a step off the grid stays
//! put (a loiter).

use std::collections::VecDeque;

use arson_protocol::keys::{Purpose, agent_stream_seed};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::DecisionContext;

/// The four steps, in the thesis's order (4-16): N, S, E, W.
pub const STEPS: [(i32, i32); 4] = [(0, 1), (0, -1), (1, 0), (-1, 0)];

/// The random-walk policy with its own random stream.
#[derive(Debug, Clone)]
pub struct RandomWalk {
    uav_id: u32,
    rng: ChaCha8Rng,
}

impl RandomWalk {
    pub(crate) fn new(uav_id: u32) -> Self {
        Self {
            uav_id,
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }

    pub(crate) fn start_run(&mut self, run_seed: u64) {
        let seed = agent_stream_seed(run_seed, self.uav_id, Purpose::RandomPolicy);
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    pub(crate) fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>) {
        let (dx, dy) = STEPS[self.rng.random_range(0..STEPS.len())];
        route.clear();
        route.push_back(ctx.grid.step(ctx.position, dx, dy).unwrap_or(ctx.position));
    }
}
