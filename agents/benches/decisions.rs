//! Benchmarks of the UAV model: one belief update, one pass over the belief array, and one
//! greedy, greedy-FEE, odds-time-claim, odds-time-pair and planned decision at 10x10, 50x50 and
//! 200x200.
//!
//! Run with `cargo bench -p arson-agents --bench decisions`.

use arson_agents::belief::{Belief, SensorModel};
use arson_agents::config::PsoParams;
use arson_agents::fee::FutureEvidence;
use arson_agents::grid::{Grid, OffsetTable};
use arson_agents::policy::greedy::Greedy;
use arson_agents::policy::odds_time::{OddsTime, Regions};
use arson_agents::policy::planned::Planned;
use arson_agents::policy::{DecisionContext, RunInfo, SearchPolicy};
use divan::{Bencher, black_box};
use rand::{Rng, SeedableRng};

const MODEL: SensorModel = SensorModel {
    p_tp: 0.9,
    p_fp: 0.05,
    prior: 0.01,
    p_sure: 0.95,
};
const SIDES: [u32; 3] = [10, 50, 200];

fn main() {
    divan::main();
}

/// A grid of `side x side` whose belief has seen as many random samples as it has cells.
fn setup(side: u32) -> (Grid, OffsetTable, Belief, FutureEvidence) {
    let grid = Grid {
        a: side,
        b: side,
        cell_m: 100.0,
    };
    let offsets = OffsetTable::new(&grid);
    let mut belief = Belief::new(MODEL, grid.cells());
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    let cells = grid.cells() as u32;
    for _ in 0..cells {
        belief.update(rng.random_range(0..cells), rng.random_bool(0.1));
    }
    let mut fee = FutureEvidence::new(8, &belief);
    for peer in 1..8 {
        let plan: Vec<u32> = (0..5).map(|_| rng.random_range(0..cells)).collect();
        fee.set_plan(peer, &plan, &belief);
    }
    (grid, offsets, belief, fee)
}

#[divan::bench]
fn belief_update(bencher: Bencher) {
    let mut belief = Belief::new(MODEL, 100);
    let mut k = 0u32;
    bencher.bench_local(|| {
        k = k.wrapping_add(1);
        black_box(belief.update(black_box(k % 100), k.is_multiple_of(7)))
    });
}

/// The baseline of the greedy target: one pass that reads every cell's posterior.
#[divan::bench(args = SIDES)]
fn belief_pass(bencher: Bencher, side: u32) {
    let (_, _, belief, _) = setup(side);
    bencher.bench_local(|| {
        black_box(belief.posteriors())
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
    });
}

/// The same pass written like greedy's inner loop (four independent lanes), a stricter baseline.
#[divan::bench(args = SIDES)]
fn belief_pass_lanes(bencher: Bencher, side: u32) {
    let (_, _, belief, _) = setup(side);
    bencher.bench_local(|| {
        let (chunks, rest) = black_box(belief.posteriors()).as_chunks::<4>();
        let mut lanes = [f64::NEG_INFINITY; 4];
        for c in chunks {
            for i in 0..4 {
                lanes[i] = if c[i] > lanes[i] { c[i] } else { lanes[i] };
            }
        }
        let m = lanes[0].max(lanes[1]).max(lanes[2].max(lanes[3]));
        rest.iter().copied().fold(m, f64::max)
    });
}

#[divan::bench(args = SIDES)]
fn greedy_decision(bencher: Bencher, side: u32) {
    let (grid, offsets, belief, _) = setup(side);
    let ctx = DecisionContext {
        grid: &grid,
        offsets: &offsets,
        belief: &belief,
        fee: None,
        claims: &[],
        circle_m: 100.0,
        position: grid.index(side / 3, side / 2),
        arrived: true,
        t_s: 0.0,
    };
    let mut greedy = Greedy::new(false, None);
    bencher.bench_local(|| greedy.choose(black_box(&ctx)));
}

#[divan::bench(args = SIDES)]
fn greedy_fee_decision(bencher: Bencher, side: u32) {
    let (grid, offsets, belief, fee) = setup(side);
    let ctx = DecisionContext {
        grid: &grid,
        offsets: &offsets,
        belief: &belief,
        fee: Some(&fee),
        claims: &[],
        circle_m: 100.0,
        position: grid.index(side / 3, side / 2),
        arrived: true,
        t_s: 0.0,
    };
    let mut greedy = Greedy::new(true, None);
    bencher.bench_local(|| greedy.choose(black_box(&ctx)));
}

/// One odds-time decision with three of seven other UAVs' claims heard (`odds-time-claim`), or
/// the pair lookahead over the same (`odds-time-pair`: 8 first cells, each against every cell).
#[divan::bench(args = SIDES, consts = [false, true])]
fn odds_time_decision<const PAIR: bool>(bencher: Bencher, side: u32) {
    let (grid, offsets, belief, _) = setup(side);
    let cells = grid.cells() as u32;
    let claims = [
        None,
        Some(cells / 7),
        None,
        Some(cells / 3),
        None,
        Some(cells / 2),
        None,
    ];
    let ctx = DecisionContext {
        grid: &grid,
        offsets: &offsets,
        belief: &belief,
        fee: None,
        claims: &claims,
        circle_m: 100.0,
        position: grid.index(side / 3, side / 2),
        arrived: true,
        t_s: 0.0,
    };
    let mut policy = if PAIR {
        OddsTime::pair(0, 8)
    } else {
        OddsTime::new(true, Regions::All, 0, 8)
    };
    bencher.bench_local(|| policy.choose(black_box(&ctx)));
}

/// One PSO plan at the defaults (30 particles, 50 iterations, L = 5).
#[divan::bench(args = [10, 50])]
fn planned_fee_decision(bencher: Bencher, side: u32) {
    let (grid, offsets, belief, fee) = setup(side);
    let ctx = DecisionContext {
        grid: &grid,
        offsets: &offsets,
        belief: &belief,
        fee: Some(&fee),
        claims: &[],
        circle_m: 100.0,
        position: 0,
        arrived: true,
        t_s: 0.0,
    };
    let mut planned = Planned::new(0, true, 5, 5, PsoParams::default());
    planned.start_run(&RunInfo::seeded(3));
    bencher.bench_local(|| planned.optimise(black_box(&ctx)));
}
