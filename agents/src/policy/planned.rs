//! Planned (4-3-5): Particle Swarm Optimisation over a path of `L` waypoints, with fitness (4-20):
//!
//! `f = (l_max L - sum |W_{n+l} - W_{n+l-1}|) / (l_max L) * (sum O_{W_{n+l}}) / L`.
//!
//! A particle is a point in `D = 2L` dimensions, the `(column, row)` of every waypoint in
//! continuous cell units; it is rounded to the nearest valid waypoint before every evaluation and
//! for the returned plan (with a prior map, a waypoint on a cell of prior 0 snaps to the nearest
//! cell above 0). The swarm follows the standard update (4-22, 4-23) with the global best
//! updated synchronously after each iteration. Confirmed cells add nothing to the sum. With FEE
//! the posterior of a waypoint is `O'` after the visits the other UAVs still plan plus the
//! visits earlier in the same candidate path. Choices the thesis leaves open: positions start
//! uniform over the grid and velocities at half the distance to another uniform point (SPSO
//! 2006), velocities are clamped to the grid's span and positions to the grid.

use std::collections::VecDeque;

use arson_protocol::keys::{Purpose, agent_stream_seed};
use nalgebra::DVector;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use super::context::DecisionContext;
use super::params::{PolicyParams, PsoParams};
use super::spec::{PolicySpec, RunInfo, SearchPolicy};

const TWO_POW_MINUS_32: f64 = 1.0 / 4_294_967_296.0;

/// `planned`.
pub static PLANNED: PolicySpec = PolicySpec::new(
    "planned",
    "PSO over L waypoints with fitness (4-20) (4-3-5)",
    |params| Box::new(Planned::for_params(params, false)),
)
.costly();

/// `planned-fee`.
pub static PLANNED_FEE: PolicySpec = PolicySpec::new(
    "planned-fee",
    "planned with future evidence estimation from the other UAVs' plans (4-3-6)",
    |params| Box::new(Planned::for_params(params, true)),
)
.with_fee()
.costly();

/// The planned policy: flies `replan_every` waypoints of each plan, then plans again.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Planned {
    uav_id: u32,
    fee: bool,
    plan_len: usize,
    replan_every: usize,
    params: PsoParams,
    reached_since_plan: usize,
    rng: ChaCha8Rng,
    /// Scratch of each plan (cleared before use): not part of a checkpoint.
    #[serde(skip)]
    swarm: Swarm,
}

#[derive(Debug, Clone, Default)]
struct Swarm {
    x: Vec<DVector<f64>>,
    v: Vec<DVector<f64>>,
    best_x: Vec<DVector<f64>>,
    best_f: Vec<f64>,
    cells: Vec<u32>,
}

impl Planned {
    /// A planner for UAV `uav_id`; with `fee`, posteriors account for other UAVs' plans.
    pub fn new(
        uav_id: u32,
        fee: bool,
        plan_len: u32,
        replan_every: u32,
        params: PsoParams,
    ) -> Self {
        Self {
            uav_id,
            fee,
            plan_len: plan_len as usize,
            replan_every: replan_every as usize,
            params,
            reached_since_plan: 0,
            rng: ChaCha8Rng::seed_from_u64(0),
            swarm: Swarm::default(),
        }
    }

    /// The planner of `params`'s UAV with its plan length, replanning and swarm.
    fn for_params(params: &PolicyParams<'_>, fee: bool) -> Self {
        Self::new(
            params.uav_id,
            fee,
            params.planner.plan_len,
            params.planner.replan_every,
            params.planner.pso,
        )
    }
}

impl SearchPolicy for Planned {
    /// Reseeds the swarm's stream for a run.
    fn start_run(&mut self, run: &RunInfo<'_>) {
        self.rng =
            ChaCha8Rng::seed_from_u64(agent_stream_seed(run.run_seed, self.uav_id, Purpose::Pso));
        self.reached_since_plan = 0;
    }

    fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>) {
        if ctx.arrived {
            self.reached_since_plan += 1;
        }
        if !route.is_empty() && self.reached_since_plan < self.replan_every {
            return;
        }
        route.clear();
        let plan = self.optimise(ctx);
        route.extend(plan);
        self.reached_since_plan = 0;
    }
}

impl Planned {
    /// Runs the swarm from the UAV's position and returns the best plan found.
    pub fn optimise(&mut self, ctx: &DecisionContext<'_>) -> Vec<u32> {
        let dims = 2 * self.plan_len;
        let n = self.params.particles as usize;
        let (lo_x, hi_x) = (-0.5, f64::from(ctx.grid.a) - 0.5);
        let (lo_y, hi_y) = (-0.5, f64::from(ctx.grid.b) - 0.5);
        let bounds = |d: usize| {
            if d.is_multiple_of(2) {
                (lo_x, hi_x)
            } else {
                (lo_y, hi_y)
            }
        };
        let fee = self.fee;
        let sw = &mut self.swarm;
        let rng = &mut self.rng;
        sw.x.clear();
        sw.v.clear();
        sw.best_x.clear();
        sw.best_f.clear();
        let mut g_best = DVector::<f64>::zeros(dims);
        let mut g_fit = f64::NEG_INFINITY;
        for _ in 0..n {
            let mut x = DVector::<f64>::zeros(dims);
            let mut v = DVector::<f64>::zeros(dims);
            for d in 0..dims {
                let (lo, hi) = bounds(d);
                x[d] = rng.random_range(lo..hi);
                let other: f64 = rng.random_range(lo..hi);
                v[d] = (other - x[d]) / 2.0;
            }
            let f = fitness_of(ctx, &x, fee, &mut sw.cells);
            if f > g_fit {
                g_fit = f;
                g_best.copy_from(&x);
            }
            sw.best_x.push(x.clone());
            sw.best_f.push(f);
            sw.x.push(x);
            sw.v.push(v);
        }
        let p = self.params;
        let lo: Vec<f64> = (0..dims).map(|d| bounds(d).0).collect();
        let hi: Vec<f64> = (0..dims).map(|d| bounds(d).1).collect();
        for _ in 0..p.iterations {
            for i in 0..n {
                let x = sw.x[i].as_mut_slice();
                let v = sw.v[i].as_mut_slice();
                let best = sw.best_x[i].as_slice();
                let global = g_best.as_slice();
                for d in 0..dims {
                    // One 64-bit draw gives both coefficients, 32 bits of resolution each.
                    let bits: u64 = rng.random();
                    let r1 = (bits >> 32) as f64 * TWO_POW_MINUS_32;
                    let r2 = (bits & 0xFFFF_FFFF) as f64 * TWO_POW_MINUS_32;
                    let span = hi[d] - lo[d];
                    let vd =
                        p.w * v[d] + p.c1 * r1 * (best[d] - x[d]) + p.c2 * r2 * (global[d] - x[d]);
                    let vd = vd.clamp(-span, span);
                    v[d] = vd;
                    x[d] = (x[d] + vd).clamp(lo[d], hi[d]);
                }
            }
            for i in 0..n {
                let f = fitness_of(ctx, &sw.x[i], fee, &mut sw.cells);
                if f > sw.best_f[i] {
                    sw.best_f[i] = f;
                    let (best, x) = (&mut sw.best_x[i], &sw.x[i]);
                    best.copy_from(x);
                }
            }
            for i in 0..n {
                if sw.best_f[i] > g_fit {
                    g_fit = sw.best_f[i];
                    g_best.copy_from(&sw.best_x[i]);
                }
            }
        }
        let mut plan = Vec::with_capacity(self.plan_len);
        round_to_cells(ctx, &g_best, &mut plan);
        plan
    }
}

/// The nearest whole coordinate in `0..=max` to `x` (halves round up): the column or row of the
/// nearest valid waypoint. `x + 0.5` truncated is the rounding for `x >= -0.5`, and the clamp
/// covers the rest, without a call to `round`.
fn nearest(x: f64, max: f64) -> u32 {
    (x + 0.5).clamp(0.0, max) as u32
}

/// Rounds a particle to the nearest valid waypoints.
fn round_to_cells(ctx: &DecisionContext<'_>, x: &DVector<f64>, out: &mut Vec<u32>) {
    out.clear();
    let max_a = f64::from(ctx.grid.a - 1);
    let max_b = f64::from(ctx.grid.b - 1);
    let map = ctx.belief.prior_map();
    for pair in x.as_slice().chunks_exact(2) {
        let cell = ctx
            .grid
            .index(nearest(pair[0], max_a), nearest(pair[1], max_b));
        out.push(map.map_or(cell, |m| m.nearest_open(cell)));
    }
}

/// Fitness (4-20) of the particle `x`, rounded; `cells` is scratch space.
///
/// Works on the rounded column and row directly, so no cell index is divided back into them.
fn fitness_of(ctx: &DecisionContext<'_>, x: &DVector<f64>, fee: bool, cells: &mut Vec<u32>) -> f64 {
    let max_a = f64::from(ctx.grid.a - 1);
    let max_b = f64::from(ctx.grid.b - 1);
    let (mut pa, mut pb) = ctx.grid.coords(ctx.position);
    let mut distance_m = 0.0;
    let mut posterior_sum = 0.0;
    let map = ctx.belief.prior_map();
    cells.clear();
    for (l, pair) in x.as_slice().chunks_exact(2).enumerate() {
        let (mut ax, mut by) = (nearest(pair[0], max_a), nearest(pair[1], max_b));
        if let Some(m) = map {
            (ax, by) = ctx.grid.coords(m.nearest_open(ctx.grid.index(ax, by)));
        }
        distance_m += ctx.offsets.distance_m(ax.abs_diff(pa), by.abs_diff(pb));
        (pa, pb) = (ax, by);
        let cell = ctx.grid.index(ax, by);
        cells.push(cell);
        posterior_sum += waypoint_weight(ctx, cells, l, cell, fee);
    }
    let len = cells.len() as f64;
    let l_max = ctx.grid.l_max_m();
    (l_max * len - distance_m) / (l_max * len) * posterior_sum / len
}

/// Fitness (4-20) of flying `cells` from the UAV's position.
pub fn path_fitness(ctx: &DecisionContext<'_>, cells: &[u32], fee: bool) -> f64 {
    let len = cells.len() as f64;
    let l_max = ctx.grid.l_max_m();
    let mut distance_m = 0.0;
    let mut posterior_sum = 0.0;
    let mut prev = ctx.position;
    for (l, &cell) in cells.iter().enumerate() {
        let (dx, dy) = ctx.grid.offset(prev, cell);
        distance_m += ctx.offsets.distance_m(dx, dy);
        prev = cell;
        posterior_sum += waypoint_weight(ctx, cells, l, cell, fee);
    }
    (l_max * len - distance_m) / (l_max * len) * posterior_sum / len
}

fn waypoint_weight(
    ctx: &DecisionContext<'_>,
    cells: &[u32],
    l: usize,
    cell: u32,
    fee: bool,
) -> f64 {
    if ctx.belief.is_settled(cell) {
        return 0.0;
    }
    match (fee, ctx.fee) {
        (true, Some(tracker)) => {
            let earlier = cells[..l].iter().filter(|&&c| c == cell).count() as u32;
            if earlier == 0 {
                tracker.weights()[cell as usize]
            } else {
                ctx.belief
                    .posterior_after_estimate(cell, tracker.pending(cell) + earlier)
            }
        }
        (true, None) => {
            let earlier = cells[..l].iter().filter(|&&c| c == cell).count() as u32;
            ctx.belief.posterior_after_estimate(cell, earlier)
        }
        (false, _) => ctx.belief.posterior(cell),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::{Belief, SensorModel};
    use crate::fee::FutureEvidence;
    use crate::grid::{Grid, OffsetTable};

    const M: SensorModel = SensorModel {
        p_tp: 0.9,
        p_fp: 0.05,
        prior: 0.01,
        p_sure: 0.95,
    };

    #[test]
    fn fitness_matches_formula_4_20() {
        let g = Grid {
            a: 10,
            b: 10,
            cell_m: 100.0,
        };
        let t = OffsetTable::new(&g);
        let mut b = Belief::new(M, 100);
        b.update(22, true);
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
        let cells = [1, 22, 22];
        let l_max = g.l_max_m();
        let dist = 100.0 + (1.0f64 + 4.0).sqrt() * 100.0 + 0.0;
        let osum = 0.01 + 2.0 * b.posterior(22);
        let expect = (l_max * 3.0 - dist) / (l_max * 3.0) * osum / 3.0;
        assert!((path_fitness(&ctx, &cells, false) - expect).abs() < 1e-15);
        // With FEE the repeated 22 counts the first visit as estimated evidence.
        let osum_fee = 0.01 + b.posterior(22) + b.posterior_after_estimate(22, 1);
        let expect_fee = (l_max * 3.0 - dist) / (l_max * 3.0) * osum_fee / 3.0;
        assert!((path_fitness(&ctx, &cells, true) - expect_fee).abs() < 1e-15);
        let fee = FutureEvidence::new(1, &b);
        let ctx = DecisionContext {
            fee: Some(&fee),
            ..ctx
        };
        assert!((path_fitness(&ctx, &cells, true) - expect_fee).abs() < 1e-15);
    }

    #[test]
    fn particle_fitness_equals_path_fitness_of_its_rounded_cells() {
        use rand::{Rng, SeedableRng};
        let g = Grid {
            a: 7,
            b: 5,
            cell_m: 80.0,
        };
        let t = OffsetTable::new(&g);
        let mut b = Belief::new(M, 35);
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..60 {
            b.update(rng.random_range(0..35), rng.random_bool(0.4));
        }
        let mut fee = FutureEvidence::new(3, &b);
        fee.set_plan(1, &[3, 3, 20], &b);
        fee.set_plan(2, &[20, 34], &b);
        for &with_fee in &[false, true] {
            let ctx = DecisionContext {
                grid: &g,
                offsets: &t,
                belief: &b,
                fee: with_fee.then_some(&fee),
                claims: &[],
                circle_m: 100.0,
                position: 17,
                arrived: true,
                t_s: 0.0,
            };
            let mut scratch = Vec::new();
            let mut cells = Vec::new();
            for _ in 0..200 {
                let x = DVector::from_fn(8, |d, _| {
                    if d % 2 == 0 {
                        rng.random_range(-1.0..7.5)
                    } else {
                        rng.random_range(-1.0..5.5)
                    }
                });
                round_to_cells(&ctx, &x, &mut cells);
                let f = fitness_of(&ctx, &x, with_fee, &mut scratch);
                assert_eq!(f, path_fitness(&ctx, &cells, with_fee));
                assert_eq!(scratch, cells);
            }
        }
    }

    #[test]
    fn rounding_goes_to_the_nearest_valid_waypoint() {
        let g = Grid {
            a: 4,
            b: 3,
            cell_m: 100.0,
        };
        let t = OffsetTable::new(&g);
        let b = Belief::new(M, 12);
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
        let x = DVector::from_vec(vec![-0.5, -0.2, 3.49, 2.5, 1.51, 0.49, 9.0, -9.0]);
        let mut cells = Vec::new();
        round_to_cells(&ctx, &x, &mut cells);
        assert_eq!(cells, [0, g.index(3, 2), g.index(2, 0), g.index(3, 0)]);
    }

    #[test]
    fn swarm_finds_a_strong_cell_and_stays_on_the_grid() {
        let g = Grid {
            a: 10,
            b: 10,
            cell_m: 100.0,
        };
        let t = OffsetTable::new(&g);
        let mut b = Belief::new(M, 100);
        for _ in 0..2 {
            b.update(g.index(1, 1), true);
        }
        let ctx = DecisionContext {
            grid: &g,
            offsets: &t,
            belief: &b,
            fee: None,
            claims: &[],
            circle_m: 100.0,
            position: 0,
            arrived: false,
            t_s: 0.0,
        };
        let mut p = Planned::new(0, false, 3, 3, PsoParams::default());
        p.start_run(&RunInfo::seeded(11));
        let plan = p.optimise(&ctx);
        assert_eq!(plan.len(), 3);
        assert!(plan.iter().all(|&c| c < 100));
        assert!(plan.contains(&g.index(1, 1)), "{plan:?}");
        // Same seed, same plan.
        p.start_run(&RunInfo::seeded(11));
        assert_eq!(p.optimise(&ctx), plan);
    }
}
