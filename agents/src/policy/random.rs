//! Random (4-3-2): a random walk of N, S, E or W steps, chosen uniformly; a step off the grid stays
//! put (a loiter). With a prior map a step over cells of prior 0 goes on in its direction to the
//! first cell above 0 (across the lake to the far shore), and stays put if there is none before
//! the edge: so a walk that starts among such cells is not trapped there.

use std::collections::VecDeque;

use arson_protocol::keys::{Purpose, agent_stream_seed};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::context::DecisionContext;
use super::spec::{PolicySpec, RunInfo, SearchPolicy};

/// `random`.
pub static RANDOM: PolicySpec = PolicySpec::new(
    "random",
    "random walk: N, S, E or W uniformly, a move off the grid is a loiter (4-3-2)",
    |params| Box::new(RandomWalk::new(params.uav_id)),
);

/// The four steps, in the thesis's order (4-16): N, S, E, W.
pub const STEPS: [(i32, i32); 4] = [(0, 1), (0, -1), (1, 0), (-1, 0)];

/// The random-walk policy with its own random stream.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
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
}

impl SearchPolicy for RandomWalk {
    fn start_run(&mut self, run: &RunInfo<'_>) {
        let seed = agent_stream_seed(run.run_seed, self.uav_id, Purpose::RandomPolicy);
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }

    fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>) {
        let (dx, dy) = STEPS[self.rng.random_range(0..STEPS.len())];
        route.clear();
        let mut next = ctx.grid.step(ctx.position, dx, dy);
        while let Some(cell) = next.filter(|&c| !ctx.belief.is_open(c)) {
            next = ctx.grid.step(cell, dx, dy);
        }
        route.push_back(next.unwrap_or(ctx.position));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::{Belief, SensorModel};
    use crate::grid::{Grid, OffsetTable};

    #[test]
    fn off_grid_steps_are_loiters_and_steps_are_uniform() {
        let g = Grid {
            a: 4,
            b: 3,
            cell_m: 100.0,
        };
        let t = OffsetTable::new(&g);
        let b = Belief::new(
            SensorModel {
                p_tp: 0.9,
                p_fp: 0.05,
                prior: 0.1,
                p_sure: 0.95,
            },
            12,
        );
        let mut walk = RandomWalk::new(2);
        walk.start_run(&RunInfo::seeded(99));
        let mut route = VecDeque::new();
        let mut at_corner = [0u32; 12];
        let mut at_interior = [0u32; 12];
        let n = 20_000;
        for (position, counts) in [(0u32, &mut at_corner), (g.index(1, 1), &mut at_interior)] {
            let ctx = DecisionContext {
                grid: &g,
                offsets: &t,
                belief: &b,
                fee: None,
                claims: &[],
                circle_m: 100.0,
                position,
                arrived: true,
                t_s: 0.0,
            };
            for _ in 0..n {
                walk.decide(&ctx, &mut route);
                counts[route[0] as usize] += 1;
            }
        }
        // From (1,1): N -> (1,2), E -> (2,1); S and W leave the grid and stay put.
        let near = |c: u32, p: f64| (f64::from(c) / f64::from(n) - p).abs() < 0.015;
        assert!(near(at_corner[0], 0.5), "{at_corner:?}");
        assert!(
            near(at_corner[1], 0.25) && near(at_corner[4], 0.25),
            "{at_corner:?}"
        );
        assert_eq!(at_corner[0] + at_corner[1] + at_corner[4], n);
        // From (2,2) the four neighbours, never a loiter.
        assert_eq!(at_interior[5], 0);
        for c in [1, 4, 6, 9] {
            assert!(near(at_interior[c], 0.25), "{at_interior:?}");
        }
    }

    #[test]
    fn each_uav_and_run_has_its_own_stream() {
        let g = Grid {
            a: 9,
            b: 9,
            cell_m: 100.0,
        };
        let t = OffsetTable::new(&g);
        let b = Belief::new(
            SensorModel {
                p_tp: 0.9,
                p_fp: 0.05,
                prior: 0.1,
                p_sure: 0.95,
            },
            81,
        );
        let ctx = DecisionContext {
            grid: &g,
            offsets: &t,
            belief: &b,
            fee: None,
            claims: &[],
            circle_m: 100.0,
            position: 40,
            arrived: true,
            t_s: 0.0,
        };
        let walk_of = |uav: u32, seed: u64| {
            let mut w = RandomWalk::new(uav);
            w.start_run(&RunInfo::seeded(seed));
            let mut route = VecDeque::new();
            (0..32)
                .map(|_| {
                    w.decide(&ctx, &mut route);
                    route[0]
                })
                .collect::<Vec<_>>()
        };
        assert_eq!(walk_of(0, 1), walk_of(0, 1));
        assert_ne!(walk_of(0, 1), walk_of(1, 1));
        assert_ne!(walk_of(0, 1), walk_of(0, 2));
    }

    #[test]
    fn steps_cross_cells_of_prior_zero_to_the_far_shore() {
        // 5 x 3: a lake over columns 2 and 3 of every row, and the whole of column 1 above row 1.
        let g = Grid {
            a: 5,
            b: 3,
            cell_m: 100.0,
        };
        let t = OffsetTable::new(&g);
        let values: Vec<f64> = (0..15u32)
            .map(|c| {
                let (x, y) = g.coords(c);
                if (1..3).contains(&x) || (x == 0 && y > 0) {
                    0.0
                } else {
                    0.1
                }
            })
            .collect();
        let map = crate::prior::PriorMap::new(&g, values).unwrap_or_else(|e| panic!("{e}"));
        let model = SensorModel {
            p_tp: 0.9,
            p_fp: 0.05,
            prior: 0.1,
            p_sure: 0.95,
        };
        let b = Belief::with_prior_map(model, 15, Some(std::sync::Arc::new(map)));
        let ctx = DecisionContext {
            grid: &g,
            offsets: &t,
            belief: &b,
            fee: None,
            claims: &[],
            circle_m: 100.0,
            position: 0,
            arrived: true,
            t_s: 0.0,
        };
        let mut walk = RandomWalk::new(0);
        walk.start_run(&RunInfo::seeded(3));
        let mut route = VecDeque::new();
        let mut seen = [0u32; 15];
        for _ in 0..4000 {
            walk.decide(&ctx, &mut route);
            seen[route[0] as usize] += 1;
        }
        // From (1, 1): E crosses the lake to (4, 1); N has no open cell before the edge, S and W
        // leave the grid: those stay put.
        assert!(seen[3] > 900 && seen[0] > 2900, "{seen:?}");
        assert_eq!(seen[0] + seen[3], 4000, "{seen:?}");
    }
}
