//! Planned (4-3-5): Particle Swarm Optimisation over a path of `L` waypoints, with fitness (4-20):
//!
//! `f = (l_max L - sum |W_{n+l} - W_{n+l-1}|) / (l_max L) * (sum O_{W_{n+l}}) / L`.
//!
//! A particle is a point in `D = 2L` dimensions, the `(column, row)` of every waypoint in
//! continuous cell units; it is rounded to the nearest valid waypoint before every evaluation and
//! for the returned plan. The swarm follows the standard update (4-22, 4-23) with the global best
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

use super::DecisionContext;

/// Parameters of the particle swarm.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PsoParams {
    /// Particles in the swarm. Default 30.
    pub particles: u32,
    /// Iterations. Default 50.
    pub iterations: u32,
    /// Inertia weight `w`. Default 0.72.
    pub w: f64,
    /// Cognitive coefficient `c1`. Default 1.49.
    pub c1: f64,
    /// Social coefficient `c2`. Default 1.49.
    pub c2: f64,
}

impl Default for PsoParams {
    fn default() -> Self {
        Self {
            particles: 30,
            iterations: 50,
            w: 0.72,
            c1: 1.49,
            c2: 1.49,
        }
    }
}

/// The planned policy: flies `replan_every` waypoints of each plan, then plans again.
#[derive(Debug, Clone)]
pub struct Planned {
    uav_id: u32,
    fee: bool,
    plan_len: usize,
    replan_every: usize,
    params: PsoParams,
    reached_since_plan: usize,
    rng: ChaCha8Rng,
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

    /// Reseeds the swarm's stream for a run.
    pub fn start_run(&mut self, run_seed: u64) {
        self.rng =
            ChaCha8Rng::seed_from_u64(agent_stream_seed(run_seed, self.uav_id, Purpose::Pso));
        self.reached_since_plan = 0;
    }

    pub(crate) fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>) {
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
        for _ in 0..p.iterations {
            for i in 0..n {
                for d in 0..dims {
                    let (lo, hi) = bounds(d);
                    let span = hi - lo;
                    let r1: f64 = rng.random();
                    let r2: f64 = rng.random();
                    let xd = sw.x[i][d];
                    let vd = p.w * sw.v[i][d]
                        + p.c1 * r1 * (sw.best_x[i][d] - xd)
                        + p.c2 * r2 * (g_best[d] - xd);
                    let vd = vd.clamp(-span, span);
                    sw.v[i][d] = vd;
                    sw.x[i][d] = (xd + vd).clamp(lo, hi);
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

/// Rounds a particle to the nearest valid waypoints.
fn round_to_cells(ctx: &DecisionContext<'_>, x: &DVector<f64>, out: &mut Vec<u32>) {
    out.clear();
    let max_a = f64::from(ctx.grid.a - 1);
    let max_b = f64::from(ctx.grid.b - 1);
    for pair in x.as_slice().chunks_exact(2) {
        let ax = pair[0].round().clamp(0.0, max_a) as u32;
        let by = pair[1].round().clamp(0.0, max_b) as u32;
        out.push(ctx.grid.index(ax, by));
    }
}

fn fitness_of(ctx: &DecisionContext<'_>, x: &DVector<f64>, fee: bool, cells: &mut Vec<u32>) -> f64 {
    round_to_cells(ctx, x, cells);
    path_fitness(ctx, cells, fee)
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
    if ctx.belief.is_confirmed(cell) {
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
            position: 0,
            arrived: true,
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
            position: 0,
            arrived: true,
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
            position: 0,
            arrived: false,
        };
        let mut p = Planned::new(0, false, 3, 3, PsoParams::default());
        p.start_run(11);
        let plan = p.optimise(&ctx);
        assert_eq!(plan.len(), 3);
        assert!(plan.iter().all(|&c| c < 100));
        assert!(plan.contains(&g.index(1, 1)), "{plan:?}");
        // Same seed, same plan.
        p.start_run(11);
        assert_eq!(p.optimise(&ctx), plan);
    }
}
