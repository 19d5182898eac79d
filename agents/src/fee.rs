//! Future evidence estimation (thesis 4-3-6, MODEL section 5).
//!
//! For every cell, `K` is the number of visits still planned by the other UAVs' latest announced
//! plans. The estimated future evidence is `round(O K)` positives and `K - round(O K)` negatives,
//! and the FEE policies use the posterior `O'` after that pseudo-evidence instead of `O`. The
//! tracker keeps `K` and `O'` up to date incrementally: a plan changes a few cells, a sample one.

use crate::belief::{Belief, CONFIRMED_WEIGHT};

/// The other UAVs' announced plans and the estimated posteriors they imply.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct FutureEvidence {
    /// Latest announced plan of every UAV (this UAV's own entry stays empty).
    peer_plans: Vec<Vec<u32>>,
    /// Visits still planned by the others, per cell.
    pending: Vec<u32>,
    /// `O'` of unconfirmed cells, [`CONFIRMED_WEIGHT`] for confirmed ones and those of prior 0.
    weight: Vec<f64>,
}

impl FutureEvidence {
    /// A tracker for `agents` UAVs over the cells of `belief`, with no plans known yet.
    pub fn new(agents: usize, belief: &Belief) -> Self {
        Self {
            peer_plans: vec![Vec::new(); agents],
            pending: vec![0; belief.cells()],
            weight: belief.target_weights().to_vec(),
        }
    }

    /// Forgets every plan (start of a run); `belief` must be at its prior.
    pub fn reset(&mut self, belief: &Belief) {
        self.peer_plans.iter_mut().for_each(Vec::clear);
        self.pending.fill(0);
        self.weight.copy_from_slice(belief.target_weights());
    }

    /// Replaces the plan of `peer` by `cells`.
    pub fn set_plan(&mut self, peer: u32, cells: &[u32], belief: &Belief) {
        let Some(old) = self.peer_plans.get_mut(peer as usize) else {
            return;
        };
        for &c in old.iter() {
            self.pending[c as usize] -= 1;
        }
        for &c in cells {
            self.pending[c as usize] += 1;
        }
        for &c in old.iter().chain(cells) {
            self.weight[c as usize] = Self::weight_of(c, self.pending[c as usize], belief);
        }
        old.clear();
        old.extend_from_slice(cells);
    }

    /// Recomputes `O'` of `cell` after its evidence changed.
    pub fn refresh(&mut self, cell: u32, belief: &Belief) {
        self.weight[cell as usize] = Self::weight_of(cell, self.pending[cell as usize], belief);
    }

    fn weight_of(cell: u32, pending: u32, belief: &Belief) -> f64 {
        if belief.is_settled(cell) {
            CONFIRMED_WEIGHT
        } else {
            belief.posterior_after_estimate(cell, pending)
        }
    }

    /// Visits of `cell` still planned by the other UAVs.
    pub fn pending(&self, cell: u32) -> u32 {
        self.pending[cell as usize]
    }

    /// Greedy-FEE's weights: `O'` of unconfirmed cells, [`CONFIRMED_WEIGHT`] otherwise.
    pub fn weights(&self) -> &[f64] {
        &self.weight
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::belief::SensorModel;

    const M: SensorModel = SensorModel {
        p_tp: 0.9,
        p_fp: 0.05,
        prior: 0.01,
        p_sure: 0.95,
    };

    #[test]
    fn plans_add_and_replace_pseudo_evidence() {
        let belief = Belief::new(M, 6);
        let mut fee = FutureEvidence::new(3, &belief);
        fee.set_plan(1, &[2, 2, 4], &belief);
        fee.set_plan(2, &[2], &belief);
        assert_eq!(fee.pending(2), 3);
        assert_eq!(fee.pending(4), 1);
        assert_eq!(fee.weights()[2], M.posterior(0, 3));
        assert_eq!(fee.weights()[4], M.posterior(0, 1));
        assert_eq!(fee.weights()[0], M.prior);
        fee.set_plan(1, &[5], &belief);
        assert_eq!(fee.pending(2), 1);
        assert_eq!(fee.pending(4), 0);
        assert_eq!(fee.weights()[4], M.prior);
        assert_eq!(fee.weights()[2], M.posterior(0, 1));
        fee.reset(&belief);
        assert_eq!(fee.pending(5), 0);
    }
}
