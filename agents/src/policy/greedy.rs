//! Greedy (4-3-4) and greedy with future evidence estimation (4-3-6).
//!
//! The next waypoint is the unconfirmed cell maximising `(l_max - |W - W_cur|) / l_max * O_W`
//! (with `O'` in place of `O` for greedy-FEE); ties go to the lowest linear index. Confirmed cells
//! carry a negative weight, so one pass over the weight array, multiplied row by row with a
//! precomputed table of distance factors, finds the maximum.

use std::collections::VecDeque;

use super::context::DecisionContext;
use super::regions;
use super::spec::{PolicySpec, SearchPolicy};
use crate::belief::CONFIRMED_WEIGHT;

/// `greedy`.
pub static GREEDY: PolicySpec = PolicySpec::new(
    "greedy",
    "one-step greedy on distance and posterior (4-3-4)",
    |_| Box::new(Greedy::new(false, None)),
);

/// `greedy-fee`.
pub static GREEDY_FEE: PolicySpec = PolicySpec::new(
    "greedy-fee",
    "greedy with future evidence estimation from the other UAVs' plans (4-3-6)",
    |_| Box::new(Greedy::new(true, None)),
)
.with_fee();

/// `greedy-split`.
pub static GREEDY_SPLIT: PolicySpec = PolicySpec::new(
    "greedy-split",
    "greedy over the UAV's own run of an equal split of the cells (the fair-split individual)",
    |params| Box::new(Greedy::new(false, Some((params.uav_id, params.agents)))),
)
.alone_as("greedy");

/// The greedy policy.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Greedy {
    /// Whether the weights are the FEE posteriors `O'`.
    pub fee: bool,
    /// With `greedy-split`, this UAV and the number of UAVs: it looks only at its run of the
    /// equal split of the cells in snake order (the whole grid once that run is confirmed).
    pub split: Option<(u32, u32)>,
    /// Scratch of a decision: the weights outside its run set to confirmed.
    #[serde(skip)]
    masked: Vec<f64>,
}

impl Greedy {
    /// Greedy (with `fee`, greedy-FEE), over the whole grid or (with `split`) a region.
    pub fn new(fee: bool, split: Option<(u32, u32)>) -> Self {
        Self {
            fee,
            split,
            masked: Vec::new(),
        }
    }

    /// The next waypoint; the current cell (a loiter) when every cell is confirmed.
    pub fn choose(&mut self, ctx: &DecisionContext<'_>) -> u32 {
        let weights = match (self.fee, ctx.fee) {
            (true, Some(fee)) => fee.weights(),
            _ => ctx.belief.target_weights(),
        };
        if let Some((uav, agents)) = self.split {
            self.masked.clear();
            self.masked
                .extend(weights.iter().enumerate().map(|(cell, &w)| {
                    if regions::in_split(ctx.grid, cell as u32, uav, agents) {
                        w
                    } else {
                        CONFIRMED_WEIGHT
                    }
                }));
            if let Some(cell) = argmax_weighted(ctx, &self.masked) {
                return cell;
            }
        }
        argmax_weighted(ctx, weights).unwrap_or(ctx.position)
    }
}

impl SearchPolicy for Greedy {
    fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>) {
        route.push_back(self.choose(ctx));
    }
}

/// The cell maximising `factor(offset) * weight` over cells of non-negative weight, or `None`.
///
/// On small grids the offset table holds every cell's factor as seen from every cell, so the
/// factors are one contiguous array, scanned in segments of [`SEGMENT`] cells; on larger grids
/// each grid row is a segment, its factors a contiguous slice of the table. The first pass finds
/// each segment's largest score with four independent lanes (so it vectorises) and keeps the first
/// segment that holds the overall maximum; a second pass finds the first cell of that segment with
/// exactly that score. Together: the lowest index among the maxima.
pub fn argmax_weighted(ctx: &DecisionContext<'_>, weights: &[f64]) -> Option<u32> {
    let (score, cell) = match ctx.offsets.greedy_factors_from(ctx.position) {
        Some(factors) => {
            let mut best = (f64::NEG_INFINITY, 0usize);
            for (k, (f, w)) in factors
                .chunks(SEGMENT)
                .zip(weights.chunks(SEGMENT))
                .enumerate()
            {
                let m = segment_max(f, w);
                if m > best.0 {
                    best = (m, k);
                }
            }
            let start = best.1 * SEGMENT;
            let end = (start + SEGMENT).min(weights.len());
            (
                best.0,
                start + locate(&factors[start..end], &weights[start..end], best.0),
            )
        }
        None => {
            let a = ctx.grid.a as usize;
            let (px, py) = ctx.grid.coords(ctx.position);
            let mut best = (f64::NEG_INFINITY, 0usize);
            for (by, row) in weights.chunks_exact(a).enumerate() {
                let m = segment_max(ctx.offsets.greedy_row((by as u32).abs_diff(py), px), row);
                if m > best.0 {
                    best = (m, by);
                }
            }
            let by = best.1;
            let factors = ctx.offsets.greedy_row((by as u32).abs_diff(py), px);
            (
                best.0,
                by * a + locate(factors, &weights[by * a..(by + 1) * a], best.0),
            )
        }
    };
    (score >= 0.0).then_some(cell as u32)
}

/// Cells per segment of the one-array scan on small grids.
pub const SEGMENT: usize = 32;

/// `max_i f[i] * w[i]` (`-inf` when empty).
fn segment_max(f: &[f64], w: &[f64]) -> f64 {
    let (f4, f_rest) = f.as_chunks::<4>();
    let (w4, w_rest) = w.as_chunks::<4>();
    let mut lanes = [f64::NEG_INFINITY; 4];
    for (fc, wc) in f4.iter().zip(w4) {
        for i in 0..4 {
            let s = fc[i] * wc[i];
            lanes[i] = if s > lanes[i] { s } else { lanes[i] };
        }
    }
    let mut m = lanes[0].max(lanes[1]).max(lanes[2].max(lanes[3]));
    for (fi, wi) in f_rest.iter().zip(w_rest) {
        let s = fi * wi;
        m = if s > m { s } else { m };
    }
    m
}

/// The first `i` with `f[i] * w[i] == score` (0 if none, which cannot happen for a segment's max).
fn locate(f: &[f64], w: &[f64], score: f64) -> usize {
    f.iter()
        .zip(w)
        .position(|(fi, wi)| fi * wi == score)
        .unwrap_or(0)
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

    fn ctx<'a>(
        grid: &'a Grid,
        offsets: &'a OffsetTable,
        belief: &'a Belief,
        fee: Option<&'a FutureEvidence>,
        position: u32,
    ) -> DecisionContext<'a> {
        DecisionContext {
            grid,
            offsets,
            belief,
            fee,
            claims: &[],
            circle_m: 100.0,
            position,
            arrived: true,
            t_s: 0.0,
        }
    }

    /// A brute-force reference: the thesis formula evaluated cell by cell.
    fn reference(grid: &Grid, weights: &[f64], position: u32) -> u32 {
        let l_max = grid.l_max_m();
        let mut best = (f64::NEG_INFINITY, 0);
        for c in 0..grid.cells() as u32 {
            let s = (l_max - grid.distance_m(position, c)) / l_max * weights[c as usize];
            if s > best.0 {
                best = (s, c);
            }
        }
        best.1
    }

    #[test]
    fn segment_max_and_locate() {
        let f = [1.0; 11];
        let w = [0.1, 0.5, 0.2, 0.9, 0.5, 0.0, 0.0, 0.9, 0.0, 0.0, 0.95];
        assert_eq!(segment_max(&f, &w), 0.95);
        assert_eq!(segment_max(&f[..10], &w[..10]), 0.9);
        assert_eq!(locate(&f, &w, 0.9), 3);
        assert_eq!(segment_max(&[], &[]), f64::NEG_INFINITY);
    }

    #[test]
    fn uniform_belief_loiters_at_current_cell() {
        let g = Grid {
            a: 10,
            b: 10,
            cell_m: 100.0,
        };
        let t = OffsetTable::new(&g);
        let b = Belief::new(M, 100);
        assert_eq!(
            Greedy::new(false, None).choose(&ctx(&g, &t, &b, None, 0)),
            0
        );
        assert_eq!(
            Greedy::new(false, None).choose(&ctx(&g, &t, &b, None, 57)),
            57
        );
    }

    #[test]
    fn tie_breaks_by_lowest_index() {
        let g = Grid {
            a: 5,
            b: 5,
            cell_m: 100.0,
        };
        let t = OffsetTable::new(&g);
        let mut b = Belief::new(M, 25);
        // The centre's own cell gets a negative: its four neighbours tie, the lowest index wins.
        b.update(12, false);
        assert_eq!(
            Greedy::new(false, None).choose(&ctx(&g, &t, &b, None, 12)),
            7
        );
    }

    #[test]
    fn confirmed_cells_are_not_targets() {
        let g = Grid {
            a: 3,
            b: 1,
            cell_m: 100.0,
        };
        let t = OffsetTable::new(&g);
        let mut b = Belief::new(M, 3);
        for _ in 0..3 {
            b.update(0, true);
        }
        assert!(b.is_confirmed(0));
        assert_eq!(
            Greedy::new(false, None).choose(&ctx(&g, &t, &b, None, 0)),
            1
        );
        for c in 1..3 {
            for _ in 0..3 {
                b.update(c, true);
            }
        }
        assert_eq!(
            Greedy::new(false, None).choose(&ctx(&g, &t, &b, None, 2)),
            2
        );
    }

    #[test]
    fn fee_avoids_a_cell_another_uav_plans() {
        let g = Grid {
            a: 4,
            b: 4,
            cell_m: 100.0,
        };
        let t = OffsetTable::new(&g);
        let mut b = Belief::new(M, 16);
        b.update(5, true);
        let mut fee = FutureEvidence::new(2, &b);
        assert_eq!(
            Greedy::new(true, None).choose(&ctx(&g, &t, &b, Some(&fee), 0)),
            5
        );
        fee.set_plan(1, &[5, 5], &b);
        // O(5) = 0.154, K = 2: round(0.31) = 0 positives, two negatives: O' = 0.002.
        assert_eq!(fee.weights()[5], M.posterior(1, 2));
        let choice = Greedy::new(true, None).choose(&ctx(&g, &t, &b, Some(&fee), 0));
        assert_eq!(choice, reference(&g, fee.weights(), 0));
        assert_ne!(choice, 5);
        assert_eq!(
            Greedy::new(false, None).choose(&ctx(&g, &t, &b, Some(&fee), 0)),
            5
        );
    }

    #[test]
    fn matches_brute_force_on_random_beliefs() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        for &(a, bb) in &[
            (1, 1),
            (1, 7),
            (7, 1),
            (10, 10),
            (13, 6),
            (16, 16),
            (17, 31),
            (40, 3),
            (5, 33),
        ] {
            let g = Grid {
                a,
                b: bb,
                cell_m: 37.0,
            };
            let t = OffsetTable::new(&g);
            let mut b = Belief::new(M, g.cells());
            for _ in 0..200 {
                let c = rng.random_range(0..g.cells() as u32);
                b.update(c, rng.random_bool(0.3));
                let pos = rng.random_range(0..g.cells() as u32);
                let got = Greedy::new(false, None).choose(&ctx(&g, &t, &b, None, pos));
                if b.confirmed_count() < g.cells() {
                    assert_eq!(got, reference(&g, b.target_weights(), pos));
                }
            }
        }
    }
}
