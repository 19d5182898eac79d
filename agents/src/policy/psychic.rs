//! Psychic (4-3-1): knows where the fires are, flies to the nearest unfound one and loiters there.
//! The lower bound of every other policy.

use std::collections::VecDeque;

use super::context::DecisionContext;
use super::spec::{PolicySpec, RunInfo, SearchPolicy};

/// `psychic`.
pub static PSYCHIC: PolicySpec = PolicySpec::new(
    "psychic",
    "knows the fires: flies to the nearest unfound one and loiters there (4-3-1)",
    |_| Box::new(Psychic::default()),
)
.with_fires();

/// The psychic policy: the fire cells are its oracle.
#[derive(Debug, Clone, Default, serde::Serialize, serde::Deserialize)]
pub struct Psychic {
    /// Fire cells, ascending.
    fires: Vec<u32>,
}

impl SearchPolicy for Psychic {
    fn start_run(&mut self, run: &RunInfo<'_>) {
        self.fires.clear();
        self.fires.extend_from_slice(run.fires);
        self.fires.sort_unstable();
    }

    fn decide(&mut self, ctx: &DecisionContext<'_>, route: &mut VecDeque<u32>) {
        route.clear();
        route.push_back(self.target(ctx).unwrap_or(ctx.position));
    }
}

impl Psychic {
    /// The nearest fire this UAV has not confirmed (ties: lowest index), or `None`.
    pub fn target(&self, ctx: &DecisionContext<'_>) -> Option<u32> {
        let mut best: Option<(f64, u32)> = None;
        for &fire in &self.fires {
            if ctx.belief.is_confirmed(fire) {
                continue;
            }
            let (dx, dy) = ctx.grid.offset(ctx.position, fire);
            let d = ctx.offsets.distance_m(dx, dy);
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, fire));
            }
        }
        best.map(|(_, c)| c)
    }
}
