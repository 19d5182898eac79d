//! Odds per time (issue 15): the next waypoint is the unconfirmed cell maximising
//! `lo_i - ln dt(cur, i)`, with `lo_i = ln(p_i / (1 - p_i))` the log-odds of its posterior and
//! `dt` the time to its next sample from the current cell (`|W_i - W_cur| / v`, or `d_circle / v`
//! for a loiter); ties go to the lowest index. The speed only shifts every score by `ln v`, so
//! it is left out. `odds-time-claim` scores only the cells no other UAV has announced as its
//! next target (its last plan heard; a lost UAV's claim is released), and drops the exclusion
//! when it leaves no cell. Confirmation is SPEC's, unchanged.

use crate::belief::CONFIRMED_WEIGHT;

use super::context::DecisionContext;

/// The odds-time policy.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct OddsTime {
    /// Whether the other UAVs' next targets are left to them.
    pub claim: bool,
}

impl OddsTime {
    /// The next waypoint; the current cell (a loiter) when every cell is confirmed.
    pub fn choose(&self, ctx: &DecisionContext<'_>) -> u32 {
        let claimed = |cell: u32| ctx.claims.iter().flatten().any(|&c| c == cell);
        let pick = |exclude: bool| best(ctx, |cell| !(exclude && claimed(cell)));
        let exclude = self.claim && ctx.claims.iter().any(Option::is_some);
        pick(exclude)
            .or_else(|| pick(false))
            .unwrap_or(ctx.position)
    }
}

/// The unconfirmed cell of highest score among those `allowed`, the lowest index among ties.
fn best(ctx: &DecisionContext<'_>, allowed: impl Fn(u32) -> bool) -> Option<u32> {
    let grid = ctx.grid;
    let (px, py) = grid.coords(ctx.position);
    let posteriors = ctx.belief.posteriors();
    let mut top: Option<(u32, f64)> = None;
    for (i, &weight) in ctx.belief.target_weights().iter().enumerate() {
        let cell = i as u32;
        if weight == CONFIRMED_WEIGHT {
            continue;
        }
        let p = posteriors[i];
        let (x, y) = grid.coords(cell);
        let dist_m = if cell == ctx.position {
            ctx.circle_m
        } else {
            f64::from(x.abs_diff(px)).hypot(f64::from(y.abs_diff(py))) * grid.cell_m
        };
        let score = (p / (1.0 - p)).ln() - dist_m.ln();
        // Whether it is allowed is asked only of a cell that would lead (the claims are M
        // entries; asking every cell would cost cells x M a decision).
        if top.is_none_or(|(_, s)| score > s) && allowed(cell) {
            top = Some((cell, score));
        }
    }
    top.map(|(cell, _)| cell)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::{Belief, SensorModel};
    use crate::grid::{Grid, OffsetTable};

    fn model() -> SensorModel {
        SensorModel {
            p_tp: 0.75,
            p_fp: 0.1,
            prior: 0.01,
            p_sure: 0.95,
        }
    }

    fn decide(belief: &Belief, position: u32, claims: &[Option<u32>], claim: bool) -> u32 {
        let grid = Grid {
            a: 4,
            b: 3,
            cell_m: 100.0,
        };
        let offsets = OffsetTable::new(&grid);
        let ctx = DecisionContext {
            grid: &grid,
            offsets: &offsets,
            belief,
            fee: None,
            claims,
            circle_m: 100.0,
            position,
            arrived: true,
        };
        OddsTime { claim }.choose(&ctx)
    }

    #[test]
    fn equal_odds_go_to_the_nearest_and_a_loiter_costs_a_circle() {
        let belief = Belief::new(model(), 12);
        // From cell 5 (1, 1): the loiter and the four neighbours all cost 100 m; the loiter
        // is not the lowest index, cell 1 (1, 0) is.
        assert_eq!(decide(&belief, 5, &[], false), 1);
        // A positive sample makes a far cell worth the trip.
        let mut belief = Belief::new(model(), 12);
        belief.update(11, true);
        assert_eq!(decide(&belief, 0, &[], false), 11);
        // From 5 (1, 1), 11 (3, 2) is 224 m away, its neighbours at the prior 100 m: the odds of
        // one positive (about 7.6 times the prior's) outweigh 2.24 times the distance.
        assert_eq!(decide(&belief, 5, &[], false), 11);
    }

    #[test]
    fn claimed_cells_are_left_unless_nothing_else_is_left() {
        let mut belief = Belief::new(model(), 12);
        belief.update(11, true);
        // Cell 11 is claimed: at the prior everywhere else, a loiter at 0 ties with the moves
        // to 1 and 4 (100 m each) and has the lowest index.
        assert_eq!(decide(&belief, 0, &[None, Some(11)], true), 0);
        assert_eq!(decide(&belief, 0, &[None, Some(11)], false), 11);
        // Every cell but one confirmed, and that one claimed: the exclusion is dropped.
        let mut sure = Belief::new(
            SensorModel {
                p_tp: 0.99,
                p_fp: 0.01,
                prior: 0.5,
                p_sure: 0.9,
            },
            12,
        );
        for c in 0..11 {
            sure.update(c, true);
        }
        assert_eq!(decide(&sure, 0, &[None, Some(11)], true), 11);
        // Nothing left at all: a loiter.
        sure.update(11, true);
        assert_eq!(decide(&sure, 4, &[None, Some(11)], true), 4);
    }
}
