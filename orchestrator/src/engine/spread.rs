//! What each UAV knows, as the event loop sees it: the samples it holds (its own and those the
//! channel delivered to it) and the cells it confirmed. A UAV's belief is a function of the
//! samples it holds, so this gives the spread between the UAVs' beliefs at the end of a run
//! without asking any agent for its grid; the belief digest every decision reports is checked
//! against it.

use arson_agents::agent::digest_term;
use arson_agents::belief::SensorModel;

use crate::scoring::{BeliefSpread, LOG_ODDS_BOUND};

/// Per UAV and cell: positive and negative samples held, and whether it is confirmed. A UAV
/// alone has no spread, so for one UAV only the digest is kept (the per-cell tables are empty:
/// they would be touched at every sample for nothing).
#[derive(Debug, Clone)]
pub(crate) struct Knowledge {
    cells: usize,
    counts: Vec<[u32; 2]>,
    confirmed: Vec<bool>,
    digest: Vec<u64>,
}

impl Knowledge {
    /// Nothing known by any of `agents` UAVs over `cells` cells.
    pub(crate) fn new(agents: usize, cells: usize) -> Self {
        let tables = if agents < 2 { 0 } else { agents * cells };
        Self {
            cells,
            counts: vec![[0; 2]; tables],
            confirmed: vec![false; tables],
            digest: vec![0; agents],
        }
    }

    /// UAV `uav` now holds a sample of `cell`.
    pub(crate) fn sample(&mut self, uav: usize, cell: u32, positive: bool) {
        if !self.counts.is_empty() {
            self.counts[uav * self.cells + cell as usize][usize::from(positive)] += 1;
        }
        self.digest[uav] = self.digest[uav].wrapping_add(digest_term(cell, positive));
    }

    /// UAV `uav` confirmed `cell`.
    pub(crate) fn confirm(&mut self, uav: usize, cell: u32) {
        if !self.confirmed.is_empty() {
            self.confirmed[uav * self.cells + cell as usize] = true;
        }
    }

    /// The digest of the samples UAV `uav` holds (as [`arson_agents::Agent::belief_digest`]).
    pub(crate) fn digest(&self, uav: usize) -> u64 {
        self.digest[uav]
    }

    /// The spread between the beliefs of the UAVs in `uavs`: the largest log-odds gap of a cell,
    /// and the cells some of them have confirmed (or whose posterior reached `p_sure` with the
    /// samples they hold) and others have not. `priors`: the per-cell prior, if not every cell
    /// is at `model.prior`.
    pub(crate) fn spread(
        &self,
        model: &SensorModel,
        priors: Option<&[f64]>,
        uavs: &[usize],
    ) -> BeliefSpread {
        let mut out = BeliefSpread::default();
        if uavs.len() < 2 || self.counts.is_empty() {
            return out;
        }
        let logit = |p: f64| (p / (1.0 - p)).ln().clamp(-LOG_ODDS_BOUND, LOG_ODDS_BOUND);
        let uniform = logit(model.prior);
        let sure = (model.p_sure / (1.0 - model.p_sure)).ln();
        let (llr_pos, llr_neg) = (model.llr_positive(), model.llr_negative());
        let log_odds = |prior: f64, [n_neg, n_pos]: [u32; 2]| {
            if n_pos > 0 && model.p_fp == 0.0 {
                return LOG_ODDS_BOUND;
            }
            if n_neg > 0 && model.p_tp == 1.0 {
                return -LOG_ODDS_BOUND;
            }
            let mut l = prior;
            if n_pos > 0 {
                l += f64::from(n_pos) * llr_pos;
            }
            if n_neg > 0 {
                l += f64::from(n_neg) * llr_neg;
            }
            l.clamp(-LOG_ODDS_BOUND, LOG_ODDS_BOUND)
        };
        for cell in 0..self.cells {
            let prior = priors.map_or(uniform, |p| logit(p[cell]));
            let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
            let mut confirmed = 0;
            for &u in uavs {
                let i = u * self.cells + cell;
                let l = log_odds(prior, self.counts[i]);
                lo = lo.min(l);
                hi = hi.max(l);
                // Confirmed, or confirmed by the samples it holds now.
                confirmed += usize::from(self.confirmed[i] || l >= sure);
            }
            out.max_log_odds_gap = out.max_log_odds_gap.max(hi - lo);
            if confirmed > 0 && confirmed < uavs.len() {
                out.confirmation_disagreements += 1;
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MODEL: SensorModel = SensorModel {
        p_tp: 0.9,
        p_fp: 0.1,
        prior: 0.5,
        p_sure: 0.95,
    };

    #[test]
    fn equal_knowledge_has_no_spread_and_one_sample_has_its_llr() {
        let mut k = Knowledge::new(3, 4);
        for u in 0..3 {
            k.sample(u, 2, true);
            k.confirm(u, 2);
        }
        assert_eq!(k.spread(&MODEL, None, &[0, 1, 2]), BeliefSpread::default());
        assert_eq!(k.digest(0), k.digest(2));
        k.sample(1, 3, false);
        k.confirm(1, 3);
        let s = k.spread(&MODEL, None, &[0, 1, 2]);
        assert!((s.max_log_odds_gap - 9f64.ln()).abs() < 1e-12, "{s:?}");
        assert_eq!(s.confirmation_disagreements, 1);
        assert_ne!(k.digest(0), k.digest(1));
        // Among UAVs 0 and 2 only, or one UAV: nothing apart.
        assert_eq!(k.spread(&MODEL, None, &[0, 2]), BeliefSpread::default());
        assert_eq!(k.spread(&MODEL, None, &[1]), BeliefSpread::default());
    }

    #[test]
    fn a_perfect_sensor_gives_a_bounded_gap() {
        let model = SensorModel { p_fp: 0.0, ..MODEL };
        let mut k = Knowledge::new(2, 1);
        k.sample(0, 0, true);
        let s = k.spread(&model, None, &[0, 1]);
        assert_eq!(s.max_log_odds_gap, LOG_ODDS_BOUND);
    }
}
