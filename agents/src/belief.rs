//! The thesis's occupancy grid (MODEL section 4): an independent fire posterior per cell.
//!
//! A cell's posterior depends only on how many positive and negative samples of it were seen,
//! so the belief stores those two counts and computes the posterior from them in closed form:
//! `logit O = logit prior + n_pos ln(P_TP / P_FP) + n_neg ln((1 - P_TP) / (1 - P_FP))`.
//! This is exact and independent of the order in which evidence arrives, never underflows
//! (after 10^5 negatives a cell still recovers with positives), and handles the deterministic
//! sensors `P_FP = 0` (a positive proves a fire) and `P_TP = 1` (a negative proves none).
//!
//! With a [`PriorMap`] every cell starts from its own prior; a cell of prior 0 stays at 0 and is
//! never a target (its weight is [`CONFIRMED_WEIGHT`], though it is not confirmed).

use std::sync::Arc;

use crate::prior::PriorMap;

pub use arson_protocol::params::{SensorModel, sigmoid};

/// Weight of a confirmed cell in the greedy weight array: below every posterior.
pub const CONFIRMED_WEIGHT: f64 = -1.0;

/// What one update did to a cell.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum UpdateOutcome {
    /// The posterior changed, the cell's confirmation state did not.
    Updated,
    /// This update raised the posterior to `p_sure` or above for the first time: confirmed now.
    Confirmed,
}

/// One UAV's belief over the grid.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Belief {
    model: SensorModel,
    /// `[n_pos, n_neg]` per cell.
    counts: Vec<[u32; 2]>,
    /// The posterior per cell, cached from `counts`.
    posterior: Vec<f64>,
    /// The posterior of unconfirmed cells, [`CONFIRMED_WEIGHT`] for confirmed ones (greedy's input).
    target_weight: Vec<f64>,
    confirmed: Vec<bool>,
    n_confirmed: usize,
    /// The per-cell prior, if any (a constant of the experiment: not part of a checkpoint, put
    /// back by [`Belief::attach_prior_map`]).
    #[serde(skip)]
    prior_map: Option<Arc<PriorMap>>,
}

impl Belief {
    /// A belief over `cells` cells, all at the prior.
    pub fn new(model: SensorModel, cells: usize) -> Self {
        let p0 = model.posterior(0, 0);
        Self {
            model,
            counts: vec![[0, 0]; cells],
            posterior: vec![p0; cells],
            target_weight: vec![p0; cells],
            confirmed: vec![false; cells],
            n_confirmed: 0,
            prior_map: None,
        }
    }

    /// A belief that starts every cell at its prior in `map` (uniform at `model.prior` without
    /// one).
    pub fn with_prior_map(model: SensorModel, cells: usize, map: Option<Arc<PriorMap>>) -> Self {
        let mut belief = Self::new(model, cells);
        belief.prior_map = map;
        belief.reset();
        belief
    }

    /// Gives a belief restored from a checkpoint its prior map back.
    pub fn attach_prior_map(&mut self, map: Option<Arc<PriorMap>>) {
        self.prior_map = map;
    }

    /// The prior of `cell`.
    pub fn prior(&self, cell: u32) -> f64 {
        self.prior_map
            .as_ref()
            .map_or(self.model.prior, |m| m.prior(cell))
    }

    /// The per-cell prior, if the experiment has one.
    pub fn prior_map(&self) -> Option<&PriorMap> {
        self.prior_map.as_deref()
    }

    /// Whether `cell` may hold a fire (a prior above 0).
    pub fn is_open(&self, cell: u32) -> bool {
        self.prior_map.as_ref().is_none_or(|m| m.is_open(cell))
    }

    /// Whether `cell` is out of the search: confirmed, or of prior 0.
    pub fn is_settled(&self, cell: u32) -> bool {
        self.confirmed[cell as usize] || !self.is_open(cell)
    }

    /// Back to the prior everywhere, keeping the allocation.
    pub fn reset(&mut self) {
        self.counts.fill([0, 0]);
        self.confirmed.fill(false);
        self.n_confirmed = 0;
        match &self.prior_map {
            None => {
                let p0 = self.model.posterior(0, 0);
                self.posterior.fill(p0);
                self.target_weight.fill(p0);
            }
            Some(map) => {
                for (i, &prior) in map.values().iter().enumerate() {
                    let p0 = self.model.posterior_from(prior, 0, 0);
                    self.posterior[i] = p0;
                    self.target_weight[i] = if prior > 0.0 { p0 } else { CONFIRMED_WEIGHT };
                }
            }
        }
    }

    /// The sensor model.
    pub fn model(&self) -> &SensorModel {
        &self.model
    }

    /// Adds one sample of `cell`.
    pub fn update(&mut self, cell: u32, positive: bool) -> UpdateOutcome {
        let i = cell as usize;
        let prior = self.prior(cell);
        let c = &mut self.counts[i];
        if positive {
            c[0] = c[0].saturating_add(1);
        } else {
            c[1] = c[1].saturating_add(1);
        }
        let p = self.model.posterior_from(prior, c[0], c[1]);
        self.posterior[i] = p;
        if self.confirmed[i] || prior <= 0.0 {
            return UpdateOutcome::Updated;
        }
        if p >= self.model.p_sure {
            self.confirmed[i] = true;
            self.n_confirmed += 1;
            self.target_weight[i] = CONFIRMED_WEIGHT;
            UpdateOutcome::Confirmed
        } else {
            self.target_weight[i] = p;
            UpdateOutcome::Updated
        }
    }

    /// Reads every per-cell entry an update of `cell` reads or writes and returns a value made
    /// of them, for [`std::hint::black_box`]. A caller about to update many beliefs in turn
    /// (the vector environment's worlds) reads them all first, so that their cache misses
    /// overlap instead of each update waiting for its own (issue 34). Changes nothing.
    pub fn warm(&self, cell: u32) -> f64 {
        let i = cell as usize;
        let (Some(c), Some(p), Some(w), Some(k)) = (
            self.counts.get(i),
            self.posterior.get(i),
            self.target_weight.get(i),
            self.confirmed.get(i),
        ) else {
            return 0.0;
        };
        f64::from(c[0]) + p + w + f64::from(u8::from(*k))
    }

    /// The posterior `O` of `cell`.
    pub fn posterior(&self, cell: u32) -> f64 {
        self.posterior[cell as usize]
    }

    /// Every cell's posterior, by linear index.
    pub fn posteriors(&self) -> &[f64] {
        &self.posterior
    }

    /// Greedy's weights: the posterior of unconfirmed cells, [`CONFIRMED_WEIGHT`] otherwise.
    pub fn target_weights(&self) -> &[f64] {
        &self.target_weight
    }

    /// `[n_pos, n_neg]` of `cell`.
    pub fn counts(&self, cell: u32) -> [u32; 2] {
        self.counts[cell as usize]
    }

    /// Whether `cell` has been confirmed.
    pub fn is_confirmed(&self, cell: u32) -> bool {
        self.confirmed[cell as usize]
    }

    /// How many cells are confirmed.
    pub fn confirmed_count(&self) -> usize {
        self.n_confirmed
    }

    /// Number of cells.
    pub fn cells(&self) -> usize {
        self.counts.len()
    }

    /// The posterior `O'` of `cell` after `k` more samples of which `round(O k)` are positive:
    /// the future evidence estimate of thesis (4-25).
    pub fn posterior_after_estimate(&self, cell: u32, k: u32) -> f64 {
        let i = cell as usize;
        if k == 0 {
            return self.posterior[i];
        }
        let est_pos = (self.posterior[i] * f64::from(k)).round() as u32;
        let [n_pos, n_neg] = self.counts[i];
        self.model.posterior_from(
            self.prior(cell),
            n_pos.saturating_add(est_pos),
            n_neg.saturating_add(k - est_pos),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DEFAULT: SensorModel = SensorModel {
        p_tp: 0.9,
        p_fp: 0.05,
        prior: 0.01,
        p_sure: 0.95,
    };

    fn bayes(o: f64, positive: bool, m: &SensorModel) -> f64 {
        if positive {
            m.p_tp * o / (m.p_tp * o + m.p_fp * (1.0 - o))
        } else {
            (1.0 - m.p_tp) * o / ((1.0 - m.p_tp) * o + (1.0 - m.p_fp) * (1.0 - o))
        }
    }

    #[test]
    fn update_matches_hand_computed_values() {
        // By hand: 0.9*0.01 / (0.9*0.01 + 0.05*0.99) = 0.009 / 0.0585 = 0.153846...
        let mut b = Belief::new(DEFAULT, 4);
        b.update(2, true);
        assert!((b.posterior(2) - 0.009 / 0.0585).abs() < 1e-15);
        // Then a negative: 0.1*o / (0.1*o + 0.95*(1-o)) with o = 2/13: 0.2/13 / (0.2/13 + 0.95*11/13)
        b.update(2, false);
        let expect = 0.2 / (0.2 + 0.95 * 11.0);
        assert!((b.posterior(2) - expect).abs() < 1e-15);
        assert_eq!(b.posterior(1), 0.01);
        assert_eq!(b.counts(2), [1, 1]);
    }

    #[test]
    fn sequential_bayes_agrees_with_closed_form() {
        let mut b = Belief::new(DEFAULT, 1);
        let mut o = DEFAULT.prior;
        for k in 0..40u32 {
            let positive = (k * 7) % 3 == 0;
            o = bayes(o, positive, &DEFAULT);
            b.update(0, positive);
            assert!((b.posterior(0) - o).abs() < 1e-12, "step {k}");
        }
    }

    #[test]
    fn confirmation_happens_once_at_p_sure() {
        let mut b = Belief::new(DEFAULT, 3);
        // Two positives from 0.01: 0.1538 -> 0.7660, three: 0.9833 >= 0.95.
        assert_eq!(b.update(1, true), UpdateOutcome::Updated);
        assert_eq!(b.update(1, true), UpdateOutcome::Updated);
        assert_eq!(b.update(1, true), UpdateOutcome::Confirmed);
        assert!(b.is_confirmed(1));
        assert_eq!(b.target_weights()[1], CONFIRMED_WEIGHT);
        assert_eq!(b.update(1, true), UpdateOutcome::Updated);
        assert_eq!(b.confirmed_count(), 1);
        // Falling below p_sure does not unconfirm.
        for _ in 0..5 {
            b.update(1, false);
        }
        assert!(b.posterior(1) < 0.95 && b.is_confirmed(1));
    }

    #[test]
    fn stable_after_a_hundred_thousand_negatives() {
        let mut b = Belief::new(DEFAULT, 1);
        for _ in 0..100_000 {
            b.update(0, false);
        }
        assert_eq!(b.counts(0), [0, 100_000]);
        let p = b.posterior(0);
        assert!((0.0..1e-300).contains(&p), "{p}");
        // The log-odds are still exact: as many positives as needed to cancel bring it back.
        let ratio = -DEFAULT.llr_negative() / DEFAULT.llr_positive();
        let n_pos = (100_000.0 * ratio).ceil() as u32;
        for _ in 0..n_pos {
            b.update(0, true);
        }
        let logit = (0.01f64 / 0.99).ln()
            + f64::from(n_pos) * DEFAULT.llr_positive()
            + 100_000.0 * DEFAULT.llr_negative();
        assert!((b.posterior(0) - sigmoid(logit)).abs() < 1e-12);
        assert!(b.posterior(0) > 0.005, "recovered to {}", b.posterior(0));
    }

    #[test]
    fn deterministic_sensors_give_certainty() {
        let perfect = SensorModel {
            p_tp: 1.0,
            p_fp: 0.0,
            prior: 0.01,
            p_sure: 0.95,
        };
        let mut b = Belief::new(perfect, 2);
        assert_eq!(b.update(0, true), UpdateOutcome::Confirmed);
        assert_eq!(b.posterior(0), 1.0);
        b.update(1, false);
        assert_eq!(b.posterior(1), 0.0);
        let no_fp = SensorModel {
            p_tp: 0.5,
            p_fp: 0.0,
            prior: 0.01,
            p_sure: 0.95,
        };
        let mut b = Belief::new(no_fp, 1);
        b.update(0, false);
        assert!(b.posterior(0) > 0.0 && b.posterior(0) < 0.01);
        assert_eq!(b.update(0, true), UpdateOutcome::Confirmed);
    }

    #[test]
    fn future_evidence_estimate_rounds_expected_positives() {
        let mut b = Belief::new(DEFAULT, 1);
        // O = 0.01, K = 3: round(0.03) = 0 positives, 3 negatives.
        let expect = DEFAULT.posterior(0, 3);
        assert_eq!(b.posterior_after_estimate(0, 3), expect);
        b.update(0, true);
        b.update(0, true);
        // O = 0.766, K = 2: round(1.53) = 2 positives.
        assert_eq!(b.posterior_after_estimate(0, 2), DEFAULT.posterior(4, 0));
        assert_eq!(b.posterior_after_estimate(0, 0), b.posterior(0));
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The posterior is a function of the evidence counts only, and agrees with Bayes' rule
        /// applied one sample at a time.
        #[test]
        fn order_independent_and_equal_to_sequential_bayes(
            samples in prop::collection::vec(any::<bool>(), 0..80),
            p_fp in 0.01f64..0.4,
            gap in 0.05f64..0.59,
            prior in 0.001f64..0.5,
        ) {
            let model = SensorModel { p_tp: p_fp + gap, p_fp, prior, p_sure: 0.99 };
            let mut forward = Belief::new(model, 1);
            let mut o = prior;
            for &s in &samples {
                forward.update(0, s);
                o = if s {
                    model.p_tp * o / (model.p_tp * o + model.p_fp * (1.0 - o))
                } else {
                    (1.0 - model.p_tp) * o / ((1.0 - model.p_tp) * o + (1.0 - model.p_fp) * (1.0 - o))
                };
            }
            let mut backward = Belief::new(model, 1);
            for &s in samples.iter().rev() {
                backward.update(0, s);
            }
            prop_assert_eq!(forward.posterior(0), backward.posterior(0));
            prop_assert!((forward.posterior(0) - o).abs() < 1e-9, "{} vs {}", forward.posterior(0), o);
        }
    }
}
