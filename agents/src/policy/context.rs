//! What a policy may look at when it decides: shared by every policy, so it lives apart from the
//! dispatch in `policy/mod.rs`.

use crate::belief::Belief;
use crate::fee::FutureEvidence;
use crate::grid::{Grid, OffsetTable};

/// What a policy may look at when it decides.
#[derive(Debug, Clone, Copy)]
pub struct DecisionContext<'a> {
    /// The grid.
    pub grid: &'a Grid,
    /// Per-offset distances and greedy factors of the grid.
    pub offsets: &'a OffsetTable,
    /// The UAV's belief.
    pub belief: &'a Belief,
    /// The other UAVs' plans, for the FEE policies.
    pub fee: Option<&'a FutureEvidence>,
    /// The cells the other UAVs claim: per UAV, the first [`super::odds_time::CLAIM_DEPTH`]
    /// waypoints of its last plan heard, UAV after UAV (`None` for this UAV, for a plan shorter
    /// than that, before any plan and once it is lost). Only their set matters.
    pub claims: &'a [Option<u32>],
    /// Loiter circle length `d_circle`, metres.
    pub circle_m: f64,
    /// The cell the UAV is at.
    pub position: u32,
    /// Whether the UAV has just arrived at a waypoint (false for the decision at `t = 0`).
    pub arrived: bool,
    /// Simulation time of the decision, seconds. ARSOn's own policies do not read it (they
    /// choose from the belief alone); a policy written in Python is shown it.
    pub t_s: f64,
}
