//! Odds per time (issue 15): the next waypoint is the unconfirmed cell maximising
//! `lo_i - ln dt(cur, i)`, with `lo_i = ln(p_i / (1 - p_i))` the log-odds of its posterior and
//! `dt` the time to its next sample from the current cell (`|W_i - W_cur| / v`, or `d_circle / v`
//! for a loiter); ties go to the lowest index. The speed only shifts every score by `ln v`, so
//! it is left out. `odds-time-claim` scores only the cells no other UAV has announced as its
//! next target (its last plan heard; a lost UAV's claim is released), and drops the exclusion
//! when it leaves no cell. Confirmation is the model's, unchanged.
//!
//! `odds-time-pair` looks one sample further: of the [`PAIR_CANDIDATES`] cells of highest score,
//! it flies to the first cell `i` of the pair `(i, j)` of highest odds per time,
//! `(o_i + o_j) / (dt(cur, i) + dt(i, j))` with `o` the odds `p / (1 - p)`; `j` ranges over the
//! unconfirmed cells the claims leave (`i` itself, a loiter, at the odds a negative sample would
//! leave it). It announces the pair as its plan (`[i, j]`, decided again at `i`), and both
//! cells are claims: a claim is any of the first [`CLAIM_DEPTH`] waypoints of a plan (the
//! others' plans of odds-time-claim hold one).

use std::collections::VecDeque;

use crate::belief::CONFIRMED_WEIGHT;

use super::context::DecisionContext;
use super::params::PolicyParams;
use super::regions;
use super::spec::{DynPolicy, PolicySpec, SearchPolicy};

/// How many waypoints of another UAV's plan count as its claims: the pair of odds-time-pair.
pub const CLAIM_DEPTH: usize = 2;

/// Which cells a UAV of the odds-time family looks at first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Regions {
    /// The whole grid.
    All,
    /// Its run of the equal split of the cells in snake order (`odds-time-split`).
    Split,
    /// Its run of the split of the unconfirmed cells in snake order into M equal shares of
    /// posterior mass, made again at every decision (`odds-time-mass`).
    Mass,
}

/// `odds-time`.
pub static ODDS_TIME: PolicySpec = PolicySpec::new(
    "odds-time",
    "the unconfirmed cell of highest log-odds per log of the time to sample it",
    |params| boxed(params, false, Regions::All),
);

/// `odds-time-claim`.
pub static ODDS_TIME_CLAIM: PolicySpec = PolicySpec::new(
    "odds-time-claim",
    "odds-time over the cells no other UAV has announced as its next target",
    |params| boxed(params, true, Regions::All),
);

/// `odds-time-split`.
pub static ODDS_TIME_SPLIT: PolicySpec = PolicySpec::new(
    "odds-time-split",
    "odds-time over the UAV's own run of an equal split of the cells",
    |params| boxed(params, false, Regions::Split),
)
.alone_as("odds-time");

/// `odds-time-mass`.
pub static ODDS_TIME_MASS: PolicySpec = PolicySpec::new(
    "odds-time-mass",
    "odds-time-claim over the UAV's own share of the posterior mass, split again at every decision",
    |params| boxed(params, true, Regions::Mass),
)
.alone_as("odds-time-claim");

/// `odds-time-pair`.
pub static ODDS_TIME_PAIR: PolicySpec = PolicySpec::new(
    "odds-time-pair",
    "odds-time-claim scoring pairs of next samples; it announces both cells of its pair",
    |params| Box::new(OddsTime::pair(params.uav_id, params.agents)),
);

/// The odds-time policy of `params`'s UAV.
fn boxed(params: &PolicyParams<'_>, claim: bool, regions: Regions) -> Box<dyn DynPolicy> {
    Box::new(OddsTime::new(claim, regions, params.uav_id, params.agents))
}

/// The odds-time policy.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct OddsTime {
    /// Whether the other UAVs' next targets are left to them.
    pub claim: bool,
    /// Which cells it looks at first.
    pub regions: Regions,
    /// Whether it scores pairs of next samples (`odds-time-pair`) rather than one.
    pub pair: bool,
    /// This UAV.
    pub uav_id: u32,
    /// UAVs of the experiment.
    pub agents: u32,
    /// Scratch of a decision: the equal-mass region.
    #[serde(skip)]
    mask: Vec<bool>,
}

impl OddsTime {
    /// The policy of UAV `uav_id` of `agents`, scoring one sample ahead.
    pub fn new(claim: bool, regions: Regions, uav_id: u32, agents: u32) -> Self {
        Self {
            claim,
            regions,
            pair: false,
            uav_id,
            agents,
            mask: Vec::new(),
        }
    }

    /// `odds-time-pair` for UAV `uav_id` of `agents`: two samples ahead, the claims left.
    pub fn pair(uav_id: u32, agents: u32) -> Self {
        Self {
            pair: true,
            ..Self::new(true, Regions::All, uav_id, agents)
        }
    }
}

impl SearchPolicy for OddsTime {
    /// Decides: `route` becomes the next waypoint, then for odds-time-pair the second cell of
    /// its pair (announced with the plan; the policy decides again at the first).
    fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>) {
        let (next, then) = self.choose_pair(ctx);
        route.clear();
        route.push_back(next);
        route.extend(then);
    }
}

impl OddsTime {
    /// The next waypoint; the current cell (a loiter) when every cell is confirmed.
    pub fn choose(&mut self, ctx: &DecisionContext<'_>) -> u32 {
        self.choose_pair(ctx).0
    }

    /// The next waypoint, and for odds-time-pair the second cell of its pair. The cells looked
    /// at narrow down by region, then by the others' claims; a narrowing that leaves no cell is
    /// dropped (the claims first, then the region).
    fn choose_pair(&mut self, ctx: &DecisionContext<'_>) -> (u32, Option<u32>) {
        let claimed = |cell: u32| ctx.claims.iter().flatten().any(|&c| c == cell);
        let exclude = self.claim && ctx.claims.iter().any(Option::is_some);
        if self.regions == Regions::Mass {
            let b = ctx.belief;
            regions::mass_region(
                ctx.grid,
                b.posteriors(),
                b.target_weights(),
                self.uav_id,
                self.agents,
                &mut self.mask,
            );
        }
        let (uav, agents, mask) = (self.uav_id, self.agents, &self.mask);
        let in_region = |cell: u32| match self.regions {
            Regions::All => true,
            Regions::Split => regions::in_split(ctx.grid, cell, uav, agents),
            Regions::Mass => mask[cell as usize],
        };
        let narrowed = self.regions != Regions::All;
        let pair = self.pair;
        let pick = |region: bool, claims: bool| {
            let allowed = |cell| (!region || in_region(cell)) && !(claims && claimed(cell));
            if pair {
                best_pair(ctx, allowed).map(|(next, then)| (next, Some(then)))
            } else {
                best(ctx, allowed).map(|next| (next, None))
            }
        };
        pick(narrowed, exclude)
            .or_else(|| pick(narrowed, false))
            .or_else(|| pick(false, exclude))
            .or_else(|| pick(false, false))
            .unwrap_or((ctx.position, None))
    }
}

/// The distance flown from `from` to the next sample at `to`: the circle for a loiter.
fn leg_m(ctx: &DecisionContext<'_>, from: u32, to: u32) -> f64 {
    if from == to {
        return ctx.circle_m;
    }
    let (fx, fy) = ctx.grid.coords(from);
    let (x, y) = ctx.grid.coords(to);
    f64::from(x.abs_diff(fx)).hypot(f64::from(y.abs_diff(fy))) * ctx.grid.cell_m
}

/// The unconfirmed cell of highest score among those `allowed`, the lowest index among ties.
fn best(ctx: &DecisionContext<'_>, allowed: impl Fn(u32) -> bool) -> Option<u32> {
    let posteriors = ctx.belief.posteriors();
    let mut top: Option<(u32, f64)> = None;
    for (i, &weight) in ctx.belief.target_weights().iter().enumerate() {
        let cell = i as u32;
        if weight == CONFIRMED_WEIGHT {
            continue;
        }
        let p = posteriors[i];
        let score = (p / (1.0 - p)).ln() - leg_m(ctx, ctx.position, cell).ln();
        // Whether it is allowed is asked only of a cell that would lead (the claims are M
        // entries; asking every cell would cost cells x M a decision).
        if top.is_none_or(|(_, s)| score > s) && allowed(cell) {
            top = Some((cell, score));
        }
    }
    top.map(|(cell, _)| cell)
}

/// How many first cells `odds-time-pair` scores pairs for: those of highest one-sample score.
/// (On 10 x 10 at (0.75, 0.10), one UAV, 4000 runs: 583.6 s with 6, 583.3 s with 12, 583.4 s
/// with 25.)
pub const PAIR_CANDIDATES: usize = 8;

/// The pair of highest odds per time (see the module's text) among the `allowed` unconfirmed
/// cells; ties go to the first cell of higher one-sample score, then to the lowest index, and
/// among second cells to the lowest index.
fn best_pair(ctx: &DecisionContext<'_>, allowed: impl Fn(u32) -> bool) -> Option<(u32, u32)> {
    let posteriors = ctx.belief.posteriors();
    let weights = ctx.belief.target_weights();
    let odds = |cell: usize| posteriors[cell] / (1.0 - posteriors[cell]);
    let model = ctx.belief.model();
    let after_negative = (1.0 - model.p_tp) / (1.0 - model.p_fp);
    // The first cells, best score first, the lowest index among ties (a fixed-size list: no
    // allocation per decision).
    let mut firsts = [(u32::MAX, f64::NEG_INFINITY); PAIR_CANDIDATES];
    for (i, &weight) in weights.iter().enumerate() {
        let cell = i as u32;
        if weight == CONFIRMED_WEIGHT {
            continue;
        }
        let score = odds(i).ln() - leg_m(ctx, ctx.position, cell).ln();
        let last = PAIR_CANDIDATES - 1;
        if score > firsts[last].1 && allowed(cell) {
            firsts[last] = (cell, score);
            let mut k = last;
            while k > 0 && firsts[k].1 > firsts[k - 1].1 {
                firsts.swap(k, k - 1);
                k -= 1;
            }
        }
    }
    let mut top: Option<(u32, u32, f64)> = None;
    for &(first, _) in firsts.iter().filter(|f| f.0 != u32::MAX) {
        let o_first = odds(first as usize);
        let to_first_m = leg_m(ctx, ctx.position, first);
        // The loiter is always a candidate second: never left without one.
        let mut then = first;
        let mut rate = f64::NEG_INFINITY;
        for (j, &weight) in weights.iter().enumerate() {
            let second = j as u32;
            if weight == CONFIRMED_WEIGHT || (second != first && !allowed(second)) {
                continue;
            }
            let o_second = if second == first {
                o_first * after_negative
            } else {
                odds(j)
            };
            let r = (o_first + o_second) / (to_first_m + leg_m(ctx, first, second));
            if r > rate {
                rate = r;
                then = second;
            }
        }
        // Ties go to the first cell of higher score (the candidates' order): of two pairs that
        // take the same time for the same odds, the one that samples the likelier cell first
        // finds the fire sooner.
        if top.is_none_or(|(_, _, best)| rate > best) {
            top = Some((first, then, rate));
        }
    }
    top.map(|(first, then, _)| (first, then))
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
        choose(
            belief,
            position,
            claims,
            OddsTime::new(claim, Regions::All, 0, 2),
        )
    }

    /// What `policy` chooses on a 4 x 3 grid from `position`.
    fn choose(belief: &Belief, position: u32, claims: &[Option<u32>], mut policy: OddsTime) -> u32 {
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
            t_s: 0.0,
        };
        policy.choose(&ctx)
    }

    /// A sensor one positive confirms with.
    fn sure_sensor() -> Belief {
        Belief::new(
            SensorModel {
                p_tp: 0.99,
                p_fp: 0.01,
                prior: 0.5,
                p_sure: 0.9,
            },
            12,
        )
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
        let mut sure = sure_sensor();
        for c in 0..11 {
            sure.update(c, true);
        }
        assert_eq!(decide(&sure, 0, &[None, Some(11)], true), 11);
        // Nothing left at all: a loiter.
        sure.update(11, true);
        assert_eq!(decide(&sure, 4, &[None, Some(11)], true), 4);
    }

    #[test]
    fn a_pair_prefers_a_good_cell_with_a_good_neighbour_and_leaves_claimed_seconds() {
        // One positive each at 2 (2, 0), 8 (0, 2) and 9 (1, 2); from 0, 2 and 8 are 200 m away.
        let mut belief = Belief::new(model(), 12);
        for c in [2, 8, 9] {
            belief.update(c, true);
        }
        // One sample ahead they tie, and 2 has the lower index.
        assert_eq!(decide(&belief, 0, &[None, None], false), 2);
        // Two ahead, 8 then 9 (300 m for two positives) beats 2 then 9 (424 m).
        assert_eq!(choose(&belief, 0, &[None, None], OddsTime::pair(0, 2)), 8);
        // With 9 claimed by the other UAV, 9 is no second cell: the best pairs are 1 then 2 and
        // 4 then 8 (200 m each), whose first cells tie on one sample: the lower index.
        assert_eq!(
            choose(&belief, 0, &[None, Some(9)], OddsTime::pair(0, 2)),
            1
        );
    }

    #[test]
    fn a_pair_picks_up_a_near_cell_on_the_way_to_a_far_one() {
        // Two positives at 0 (0, 0), one at 1 (1, 0); the UAV is at 5 (1, 1).
        let mut belief = Belief::new(model(), 12);
        belief.update(0, true);
        belief.update(0, true);
        belief.update(1, true);
        // One sample ahead: 0 (odds 7.5 times 1's, 141 m) beats 1 (100 m).
        assert_eq!(decide(&belief, 5, &[], false), 0);
        // Two ahead: 1 then 0 (200 m) beats 0 then 1 (241 m) for the same odds.
        assert_eq!(choose(&belief, 5, &[], OddsTime::pair(0, 1)), 1);
        // At 0 itself, the loiter's pair (the second look at the odds a negative leaves)
        // still beats moving on.
        assert_eq!(choose(&belief, 0, &[], OddsTime::pair(0, 1)), 0);
    }

    fn decide_in(belief: &Belief, position: u32, regions: Regions, uav: u32) -> u32 {
        choose(
            belief,
            position,
            &[None, None],
            OddsTime::new(false, regions, uav, 2),
        )
    }

    #[test]
    fn a_uav_of_a_split_looks_at_its_own_region_first() {
        // 4 x 3 in snake order: 0 1 2 3 | 7 6 5 4 | 8 9 10 11; UAV 0 holds 0-3 and 7, 6, UAV 1
        // holds 5, 4 and the last row.
        let mut belief = Belief::new(model(), 12);
        belief.update(11, true);
        assert_eq!(decide_in(&belief, 0, Regions::All, 0), 11);
        assert_eq!(decide_in(&belief, 0, Regions::Split, 1), 11);
        // UAV 0 stays in its region: at the prior everywhere there, the loiter at 0 (lowest
        // index of the 100 m ties).
        assert_eq!(decide_in(&belief, 0, Regions::Split, 0), 0);
        // By mass: cell 11's positive puts it in the second half, UAV 0 keeps the rest nearby.
        assert_eq!(decide_in(&belief, 0, Regions::Mass, 1), 11);
        assert_eq!(decide_in(&belief, 0, Regions::Mass, 0), 0);
        // A region all confirmed is dropped: the whole grid again.
        let mut sure = sure_sensor();
        for c in [0, 1, 2, 3, 7, 6] {
            sure.update(c, true);
        }
        assert!(!([0, 1, 2, 3, 7, 6].contains(&decide_in(&sure, 0, Regions::Split, 0))));
    }
}
